"""Time-dependent Grad moment equations: known solutions, steady states, stability, ramps."""
import numpy as np
import pytest
from scipy import integrate

from granshear import dynamics as dy
from granshear import sshape as ss
from granshear import theory as th

N = th.number_density(0.01)


# ----------------------------------------------------------------------------- known solutions
@pytest.mark.parametrize("e", [0.5, 0.8, 0.99, 0.999999])
def test_unsheared_constant_e_is_haff_cooling(e):
    """gamma_dot = 0, constant e: T(t) = T0 / (1 + zeta0 t / 2)^2 (Haff's law)."""
    T0 = 0.7
    z0 = float(th.zeta(e, e, T0))
    t = np.linspace(0.0, 30.0 / z0, 31)
    tr = dy.integrate_rate(e, e, 0.0, t[-1], T0=T0, t_eval=t)
    np.testing.assert_allclose(tr.T, T0 / (1 + z0 * t / 2) ** 2, rtol=1e-8)
    assert np.all(tr.dT == 0) and np.all(tr.P_xy == 0)


def test_unsheared_step_law_cooling_matches_quadrature():
    """gamma_dot = 0 with the step law: t(T) = int_T^T0 dT' / (zeta(T') T')."""
    e1, e2, T0 = 0.8, 0.99, 2.0
    tr = dy.integrate_rate(e1, e2, 0.0, 2e4, T0=T0, t_eval=np.linspace(0, 2e4, 9))
    for t, T in zip(tr.t[1:], tr.T[1:]):
        q = integrate.quad(lambda u: 1.0 / float(th.zeta(e1, e2, np.exp(u))), np.log(T),
                           np.log(T0), epsabs=0, epsrel=1e-12)[0]
        assert q == pytest.approx(t, rel=1e-8)


@pytest.mark.parametrize("e", [0.8, 0.95])
def test_unsheared_anisotropy_relaxes_at_rate_nu(e):
    """dDeltaT/dt = -nu DeltaT, dP_xy/dt = -nu P_xy with nu(T(t)) on Haff's T(t): both decay as
    (1 + zeta0 t/2)^(-2 nu0/zeta0)."""
    T0, a0, b0 = 0.4, 0.3, -0.2
    z0, w0 = float(th.zeta(e, e, T0)), float(th.nu(e, e, T0))
    t = np.linspace(0.0, 5.0 / w0, 21)
    tr = dy.integrate_rate(e, e, 0.0, t[-1], T0=T0, dT0=a0 * T0, P_xy0=b0 * N * T0, t_eval=t,
                           rtol=1e-12, atol=1e-15)
    decay = (1 + z0 * t / 2) ** (-2 * w0 / z0)
    np.testing.assert_allclose(tr.dT, a0 * T0 * decay, rtol=1e-7)
    np.testing.assert_allclose(tr.P_xy, b0 * N * T0 * decay, rtol=1e-7)


def test_elastic_unsheared_anisotropy_decays_exponentially():
    T0 = 0.3
    w0 = float(th.nu(1.0, 1.0, T0))
    t = np.linspace(0.0, 8.0 / w0, 17)
    tr = dy.integrate_rate(1.0, 1.0, 0.0, t[-1], T0=T0, dT0=0.1, t_eval=t, rtol=1e-12,
                           atol=1e-15)
    np.testing.assert_allclose(tr.T, T0, rtol=1e-13)
    np.testing.assert_allclose(tr.dT, 0.1 * np.exp(-w0 * t), rtol=1e-7)


def test_elastic_shear_is_viscous_heating_with_the_chapman_enskog_viscosity():
    """e = 1 under shear: no dissipation, (3n/2)(T - T0) = -int gamma_dot P_xy dt exactly (here
    for an oscillating gamma_dot(t), to which the stress responds as a Maxwell fluid); at steady
    gamma_dot << nu, eta = -P_xy/gamma_dot is Grad's n T/nu, which for elastic hard spheres is the
    first Sonine Chapman-Enskog value (5/16) sqrt(m T/pi)/d^2; and late on sqrt(T) grows linearly
    at gamma_dot^2 / (3 nu/sqrt(T))."""
    T0 = 0.5
    w0 = float(th.nu(1.0, 1.0, T0))
    g0 = 1e-3 * w0

    def gd(t):
        return g0 * (1.0 + 0.5 * np.sin(0.3 * w0 * t))

    t = np.linspace(0.0, 40.0 / w0, 4001)
    tr = dy.integrate_rate(1.0, 1.0, gd, t[-1], T0=T0, t_eval=t, rtol=1e-12, atol=1e-15)
    work = integrate.simpson(-tr.gamma_dot * tr.P_xy, x=t)
    assert 1.5 * N * (tr.T[-1] - T0) == pytest.approx(work, rel=1e-7)
    # linear viscoelasticity: a Maxwell fluid with relaxation time 1/nu, its stress lagging the
    # oscillating part of the shear rate: P_xy = -(nT g0/nu)[1 + A (sin wt - (w/nu) cos wt)/(1 + (w/nu)^2)]
    late = t > 20.0 / w0
    nu_t = th.nu(1.0, 1.0, tr.T[late])
    wt, wr = 0.3 * w0 * t[late], 0.3 * w0 / nu_t
    maxwell = -(N * tr.T[late] * g0 / nu_t) * (1 + 0.5 * (np.sin(wt) - wr * np.cos(wt)) / (1 + wr**2))
    np.testing.assert_allclose(tr.P_xy[late], maxwell, rtol=0, atol=1e-4 * N * T0 * g0 / w0)
    tc = dy.integrate_rate(1.0, 1.0, g0, 40.0 / w0, T0=T0, t_eval=t[late], rtol=1e-12,
                           atol=1e-15)
    np.testing.assert_allclose(tc.eta, 5.0 / 16.0 * np.sqrt(tc.T / np.pi), rtol=1e-5)
    # strong shear: viscous heating of an elastic gas, sqrt(T) ~ gamma_dot^2 t / (3 c)
    c = w0 / np.sqrt(T0)
    g = 0.5 * w0
    ts = np.array([4e3, 8e3]) / w0
    th_ = dy.integrate_rate(1.0, 1.0, g, ts[-1], T0=T0, t_eval=ts)
    slope = np.diff(np.sqrt(th_.T))[0] / np.diff(ts)[0]
    assert slope == pytest.approx(g * g / (3 * c), rel=0.02)


# ----------------------------------------------------------------------------- steady states
@pytest.mark.parametrize("e1,e2,T", [(0.8, 0.99, 0.05), (0.8, 0.99, 2.0), (0.99, 0.8, 0.3),
                                     (0.8, 0.8, 1.0), (0.6, 1.0, 0.02)])
@pytest.mark.parametrize("chi", [1.0, 1.026])
def test_integration_ends_on_steady_state_to_round_off(e1, e2, T, chi):
    """From an isotropic start 30% off, both controls end on steady_state (to a few ulp)."""
    s = th.steady_state(e1, e2, T, chi=chi)
    t_end = 300.0 / float(s.zeta)
    tr = dy.integrate_rate(e1, e2, float(s.gamma_dot), t_end, T0=1.3 * T, chi=chi, rtol=1e-12,
                           atol=1e-15)
    for got, want in ((tr.T, s.T), (tr.dT, s.dT), (tr.P_xy, s.P_xy)):
        assert got[-1] == pytest.approx(float(want), rel=2e-15)
    ts = dy.integrate_stress(e1, e2, float(-s.P_xy), t_end, T0=0.7 * T, chi=chi, rtol=1e-12,
                             atol=1e-15)
    for got, want in ((ts.T, s.T), (ts.dT, s.dT), (ts.gamma_dot, s.gamma_dot), (ts.eta, s.eta)):
        assert got[-1] == pytest.approx(float(want), rel=2e-15)


def test_middle_branch_leaves_under_rate_control_and_is_reached_under_stress_control():
    folds = ss.fold_points(0.8, 0.99)
    T_mid = float(np.sqrt(folds[0].T * folds[1].T))
    s = th.steady_state(0.8, 0.99, T_mid)
    g = float(s.gamma_dot)
    lower, middle, upper = th.temperatures_at(0.8, 0.99, g)
    assert middle == pytest.approx(T_mid, rel=1e-12)
    y = {}
    for fac in (0.99, 1.01):
        tr = dy.integrate_rate(0.8, 0.99, g, 2e5, T0=T_mid * fac, dT0=float(s.dT) * fac,
                               P_xy0=float(s.P_xy) * fac)
        y[fac] = tr.T[-1]
    assert y[0.99] == pytest.approx(lower, rel=1e-8) and y[1.01] == pytest.approx(upper, rel=1e-8)
    for T0 in (lower, upper):  # from either outer branch's temperature, at the middle stress
        ts = dy.integrate_stress(0.8, 0.99, float(-s.P_xy), 3e4, T0=T0)
        assert ts.T[-1] == pytest.approx(T_mid, rel=1e-9)
        assert ts.gamma_dot[-1] == pytest.approx(g, rel=1e-9)


# ----------------------------------------------------------------------------- eigenvalues
def _fd_jacobian(f, y0, h=1e-7):
    J = np.empty((y0.size, y0.size))
    for j in range(y0.size):
        d = np.zeros_like(y0)
        d[j] = h * max(1.0, abs(y0[j]))
        J[:, j] = (f(y0 + d) - f(y0 - d)) / (2 * d[j])
    return J


def _scaled_state(s):
    return np.array([np.log(float(s.T)), float(s.dT / s.T), float(s.P_xy / (N * s.T))])


def _sorted(lam):
    return lam[np.lexsort((-lam.imag, -lam.real))]


@pytest.mark.parametrize("T", [0.02, 0.1, 0.2, 0.45, 3.0])
def test_eigenvalues_match_the_integrators_finite_difference_jacobian(T):
    """stability() (closed-form Jacobian in (T, dT, P_xy)) against a finite-difference Jacobian of
    the integrator's right-hand sides (in ln T, dT/T, P_xy/nT): the same eigenvalues, as a change
    of variables must give at a fixed point."""
    e1, e2 = 0.8, 0.99
    law = (e1, e2, 0.01, 1.0, 1.0)
    s = th.steady_state(e1, e2, T)
    g = float(s.gamma_dot)
    y0 = _scaled_state(s)
    J = _fd_jacobian(lambda y: dy.rate_rhs(0.0, y, law, lambda t: g), y0)
    lam_fd = _sorted(np.linalg.eigvals(J).astype(complex))
    lam = th.stability(e1, e2, T)
    np.testing.assert_allclose(lam_fd, lam, rtol=1e-6, atol=1e-7 * abs(lam).max())
    Js = _fd_jacobian(lambda y: dy.stress_rhs(0.0, y, law, float(-s.P_xy)), y0[:2])
    lam_fd = _sorted(np.linalg.eigvals(Js).astype(complex))
    np.testing.assert_allclose(lam_fd, th.stability(e1, e2, T, control="stress"), rtol=1e-6,
                               atol=1e-7 * abs(lam).max())


@pytest.mark.parametrize("T", [0.1, 0.3])
def test_eigenvalues_match_the_flow_map_of_the_integrator(T):
    """Perturb the steady state along each variable, integrate over tau, difference: the
    eigenvalues of that flow map are exp(lambda tau) (tests the whole integration path)."""
    e1, e2 = 0.8, 0.99
    s = th.steady_state(e1, e2, T)
    g = float(s.gamma_dot)
    y0 = np.array([float(s.T), float(s.dT), float(s.P_xy)])
    tau = 20.0
    M = np.empty((3, 3))
    for j in range(3):
        cols = []
        for sgn in (1, -1):
            y = y0.copy()
            y[j] += sgn * 1e-6 * abs(y0[j])
            tr = dy.integrate_rate(e1, e2, g, tau, T0=y[0], dT0=y[1], P_xy0=y[2],
                                   t_eval=[tau], rtol=1e-13, atol=1e-16)
            cols.append(np.array([tr.T[-1], tr.dT[-1], tr.P_xy[-1]]))
        M[:, j] = (cols[0] - cols[1]) / (2e-6 * abs(y0[j]))
    lam_map = _sorted(np.log(np.linalg.eigvals(M).astype(complex)) / tau)
    np.testing.assert_allclose(lam_map, th.stability(e1, e2, T), rtol=1e-4, atol=2e-6)


# ----------------------------------------------------------------------------- ramps
@pytest.mark.parametrize("kind,rates", [
    ("log", [1e-6, 1e-7, 1e-8]),
    pytest.param("linear", [1.4e-8, 1.4e-9, 1.4e-10], marks=pytest.mark.slow)])
def test_ramp_jumps_converge_to_the_folds_as_the_ramp_slows(kind, rates):
    """Up-jump beyond the gamma_dot maximum, down-jump below the minimum, both delays shrinking
    to 0 like rate^(2/3) (slow passage through a saddle-node)."""
    ups, downs = [], []
    for r in rates:
        R = dy.ramp(0.8, 0.99, r, gamma_dot_min=0.012, gamma_dot_max=0.0165, kind=kind)
        assert R.gamma_dot_jump_up > R.gamma_dot_fold_up
        assert R.gamma_dot_jump_down < R.gamma_dot_fold_down
        ups.append(np.log(R.gamma_dot_jump_up / R.gamma_dot_fold_up))
        downs.append(-np.log(R.gamma_dot_jump_down / R.gamma_dot_fold_down))
    folds = ss.fold_points(0.8, 0.99)
    assert R.gamma_dot_fold_up == folds[0].gamma_dot and R.gamma_dot_fold_down == folds[1].gamma_dot
    for d in (ups, downs):
        assert d[0] > d[1] > d[2] > 0 and d[2] < 2e-3
        slope = np.log(d[1] / d[2]) / np.log(rates[1] / rates[2])
        assert slope == pytest.approx(2.0 / 3.0, abs=0.03)


def test_ramp_loop_and_a_too_fast_ramp():
    R = dy.ramp(0.8, 0.99, 1e-5, gamma_dot_min=0.012, gamma_dot_max=0.0165, n_out=101)
    lp = R.loop
    assert lp.t.size == 202 and list(np.unique(R.sweep)) == ["down", "up"]
    assert lp.gamma_dot[0] == pytest.approx(0.012) and lp.gamma_dot[-1] == pytest.approx(0.012)
    assert lp.gamma_dot[100] == pytest.approx(0.0165)
    # starts on the lower branch, ends (after the loop) near it again, eta > 0 throughout
    assert lp.T[0] == pytest.approx(th.temperatures_at(0.8, 0.99, 0.012)[0], rel=1e-12)
    assert np.all(lp.eta > 0)
    # hysteresis: at the same gamma_dot in the window the up sweep is colder than the down sweep
    assert np.interp(0.0142, lp.gamma_dot[:101], lp.T[:101]) < \
        np.interp(0.0142, lp.gamma_dot[101:][::-1], lp.T[101:][::-1])
    fast = dy.ramp(0.8, 0.99, 1e-3, gamma_dot_min=0.012, gamma_dot_max=0.0165)
    assert np.isnan(fast.gamma_dot_jump_up)  # T cannot follow: no jump within the up sweep


def test_bad_input_is_rejected_before_any_work():
    with pytest.raises(ValueError, match="no bistable window"):
        dy.ramp(0.99, 0.8, 1e-5, gamma_dot_min=0.001, gamma_dot_max=0.1)
    with pytest.raises(ValueError, match="must contain the bistable window"):
        dy.ramp(0.8, 0.99, 1e-5, gamma_dot_min=0.014, gamma_dot_max=0.02)
    with pytest.raises(ValueError, match="kind must be 'log'"):
        dy.ramp(0.8, 0.99, 1e-5, gamma_dot_min=0.012, gamma_dot_max=0.02, kind="exp")
    with pytest.raises(ValueError, match="rate must be finite and > 0"):
        dy.ramp(0.8, 0.99, -1e-5, gamma_dot_min=0.012, gamma_dot_max=0.02)
    with pytest.raises(ValueError, match="gamma_dot_max must be > gamma_dot_min"):
        dy.ramp(0.8, 0.99, 1e-5, gamma_dot_min=0.02, gamma_dot_max=0.012)
    with pytest.raises(ValueError, match="not a kinetic stress"):
        dy.integrate_rate(0.8, 0.99, 0.01, 10.0, T0=0.1, P_xy0=-0.1)
    with pytest.raises(ValueError, match="gamma_dot must be a finite number >= 0"):
        dy.integrate_rate(0.8, 0.99, -0.01, 10.0, T0=0.1)
    with pytest.raises(ValueError, match="sigma must be finite and > 0"):
        dy.integrate_stress(0.8, 0.99, 0.0, 10.0, T0=0.1)
    with pytest.raises(ValueError, match="t_end must be finite and > 0"):
        dy.integrate_rate(0.8, 0.99, 0.01, 0.0, T0=0.1)
    with pytest.raises(ValueError, match="e1 must be in"):
        dy.integrate_rate(1.2, 0.99, 0.01, 1.0, T0=0.1)
    with pytest.raises(ValueError, match="T0 must be finite and > 0"):
        dy.integrate_stress(0.8, 0.99, 1e-3, 1.0, T0=0.0)


# ----------------------------------------------------------------------------- workflow scripts
class _Named(list):
    """A stand-in for Snakemake's named lists: iterable values, attributes, items()."""

    def __init__(self, **kw):
        super().__init__(v for vs in kw.values() for v in (vs if isinstance(vs, list) else [vs]))
        self._kw = kw
        self.__dict__.update(kw)

    def items(self):
        return self._kw.items()

    def keys(self):
        return self._kw.keys()

    def __getitem__(self, k):
        return self._kw[k] if isinstance(k, str) else list.__getitem__(self, k)


def _run_script(name, tmp_path, **smk):
    import runpy
    from pathlib import Path
    from types import SimpleNamespace

    script = Path(__file__).resolve().parents[1] / "workflow" / "scripts" / name
    ns = SimpleNamespace(log=[str(tmp_path / f"{name}.log")], rule=name[:-3], wildcards={}, **smk)
    runpy.run_path(str(script), init_globals={"snakemake": ns})


@pytest.mark.slow
def test_scurve_scripts_write_tables_and_draw_overlays(tmp_path):
    """The rules' scripts end to end on a coarse grid, with made-up simulation overlays of the
    documented columns (stress-controlled points, ramp jumps, ramp loops) drawn in."""
    import pandas as pd

    t = tmp_path
    law = {"e1": 0.8, "e2": 0.99, "phi": 0.01}
    _run_script("fig_scurve_stability.py", t,
                params=_Named(**law, T_min=1e-3, T_max=1e2, n_T=60),
                output=_Named(curve=str(t / "stab.csv"), summary=str(t / "summary.csv"),
                              relax=str(t / "relax.csv")))
    summ = pd.read_csv(t / "summary.csv").set_index(["branch", "control"])["stable"]
    assert summ.to_dict() == {("lower", "rate"): True, ("lower", "stress"): True,
                              ("middle", "rate"): False, ("middle", "stress"): True,
                              ("upper", "rate"): True, ("upper", "stress"): True}
    relax = pd.read_csv(t / "relax.csv")
    assert np.all(np.isfinite(relax["tau_rate_star"])) and len(relax) == 16
    _run_script("fig_scurve_ramps.py", t,
                params=_Named(**law, kind="log", gamma_dot_min=0.012, gamma_dot_max=0.0165,
                              rates=[1e-5], loops=[1e-5, 1e-4], n_out=51),
                output=_Named(jumps=str(t / "jumps.csv"), loops=str(t / "loops.csv")))
    jumps = pd.read_csv(t / "jumps.csv")
    assert len(jumps) == 4 and list(jumps["completed"]) == [False, False, True, True]
    assert len(pd.read_csv(t / "loops.csv")) == 2 * 2 * 51
    for f in ("stab.csv", "jumps.csv", "loops.csv"):
        assert (t / (f + ".meta.json")).exists()
    pd.DataFrame({"engine": "edmd", **law, "sigma_star": [0.0015], "gamma_dot_star": [0.0142],
                  "gamma_dot_err": [0.0002]}).to_csv(t / "stress.csv", index=False)
    mj = jumps.assign(source="edmd", delay=jumps["delay"] * 1.1)
    mj.to_csv(t / "md_jumps.csv", index=False)
    lp = pd.read_csv(t / "loops.csv").assign(engine="dsmc", **law)
    lp.to_csv(t / "md_loops.csv", index=False)
    _run_script("fig_scurve.py", t,
                input=_Named(stability=str(t / "stab.csv"), jumps=str(t / "jumps.csv"),
                             loops=str(t / "loops.csv"), stress=[str(t / "stress.csv")],
                             md_jumps=[str(t / "md_jumps.csv")], md_loops=[str(t / "md_loops.csv")]),
                params=_Named(),
                output=_Named(pdf=str(t / "s.pdf"), png=str(t / "s.png"), meta=str(t / "s.json")))
    log = (t / "fig_scurve.py.log").read_text()
    assert "overlays: 1 stress, 4 jump, 204 loop rows; 6 panels" in log, log
    assert (t / "s.png").stat().st_size > 10000 and (t / "s.pdf").stat().st_size > 10000


@pytest.mark.parametrize("change,key,allowed", [
    ({"kind": "exp"}, "scurve.ramp.kind", "'log' (rate = d ln gamma_dot*/dt*)"),
    ({"rates": [1e-5, -1e-6]}, "scurve.ramp.rates[1]", "a number > 0"),
    ({"rates": []}, "scurve.ramp.rates", "a non-empty list"),
    ({"n_out": 3}, "scurve.ramp.n_out", "[10, 100000]"),
    ({"gamma_dot_min": 0.014}, "scurve.ramp", "must contain the bistable window [0.0136952"),
    ({"gamma_dot_min": 0.02}, "scurve.ramp", "gamma_dot_min (0.02) must be < gamma_dot_max"),
    ({"e1": 0.99, "e2": 0.8}, "scurve", "has no bistable window"),
    ({"e1": 1.2}, "scurve.e1", "0 < e <= 1"),
])
def test_scurve_config_is_checked_with_key_and_range(change, key, allowed):
    from pathlib import Path

    import yaml

    from granshear import config as gcfg

    root = Path(__file__).resolve().parents[1]
    cfg = yaml.safe_load((root / "config" / "config.yaml").read_text())
    sc = cfg["scurve"]
    for k, v in change.items():
        (sc if k in ("e1", "e2") else sc["ramp"])[k] = v
    msg = "\n".join(gcfg.config_errors(cfg, root / "config" / "schema.yaml"))
    assert f"config key '{key}'" in msg and allowed in msg, msg
