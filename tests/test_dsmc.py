"""Validation of the DSMC engine (granshear.dsmc). Fast by default; `-m slow` for the long ones.

Physics checks: elastic conservation and Maxwellian relaxation, the Boltzmann collision rate,
Grad's anisotropy relaxation rate, Haff's law, the step law's ζ(T) and fraction above v_c, the
steady shear flow against Grad's theory (ratios reported, not tuned), the exact steady energy
balance, reproducibility and input validation.
"""
import math

import numpy as np
import pytest
from scipy import stats as sps

from granshear import dsmc

N_DENS = 6 * 0.01 / math.pi


def bagnold_T(e, gd, n=N_DENS):
    return 5 * (2 + e) / (12 * math.pi * (1 - e) * (1 + e) ** 2 * (3 - e) ** 2) * gd**2 / n**2


# ----------------------------------------------------------------------------- input validation
GOOD = dict(n_particles=200, collisions_per_particle=5)


@pytest.mark.parametrize("args,kw,name", [
    ((0.0, 0.8, 0.02), {}, "e1"),
    ((1.2, 0.8, 0.02), {}, "e1"),
    ((0.8, float("nan"), 0.02), {}, "e2"),
    ((0.8, 0.8, 0.0), {}, "gamma_dot"),
    ((0.8, 0.8, -1.0), {}, "gamma_dot"),
    ((0.8, 0.8, float("inf")), {}, "gamma_dot"),
    ((0.8, 0.8, 0.02), {"n_particles": 1}, "n_particles"),
    ((0.8, 0.8, 0.02), {"n_particles": 10.5}, "n_particles"),
    ((0.8, 0.8, 0.02), {"collisions_per_particle": 0}, "collisions_per_particle"),
    ((0.8, 0.8, 0.02), {"collisions_per_particle": -3}, "collisions_per_particle"),
    ((0.8, 0.8, 0.02), {"phi": 0.0}, "phi"),
    ((0.8, 0.8, 0.02), {"phi": 0.8}, "phi"),
    ((0.8, 0.8, 0.02), {"T_init": -1.0}, "T_init"),
    ((0.8, 0.8, 0.02), {"seed": -1}, "seed"),
    ((0.8, 0.8, 0.02), {"seed": 1.5}, "seed"),
    ((0.8, 0.8, 0.02), {"dt_factor": 0.0}, "dt_factor"),
    ((0.8, 0.8, 0.02), {"dt_factor": 5.0}, "dt_factor"),
    ((0.8, 0.8, 0.02), {"chi": -1.0}, "chi"),
    ((0.8, 0.8, 0.02), {"streaming": "leapfrog"}, "streaming"),
    ((0.8, 0.8, 0.02), {"bogus_option": 1}, "bogus_option"),
    ((1.0, 1.0, 0.02), {}, "T_init"),  # elastic: no steady temperature
])
def test_bad_input_raises_valueerror_naming_argument(args, kw, name):
    with pytest.raises(ValueError, match=name):
        dsmc.run_shear(*args, **{**GOOD, **kw})


def test_T_init_none_is_ambiguous_in_bistable_window():
    sshape = pytest.importorskip("granshear.sshape")
    lo, hi = sshape.bistable_window(0.8, 0.99)
    with pytest.raises(ValueError, match="T_init"):
        dsmc.run_shear(0.8, 0.99, math.sqrt(lo * hi), **GOOD)


def test_T_init_none_starts_at_grad_T():
    r = dsmc.run_shear(0.8, 0.8, 0.02, **GOOD)
    assert r.T_init == pytest.approx(bagnold_T(0.8, 0.02), rel=1e-10)


# ----------------------------------------------------------------------------- bookkeeping
def test_reproducible_bit_for_bit_and_seed_dependent():
    kw = dict(n_particles=500, collisions_per_particle=40, keep_trace=True)
    a = dsmc.run_shear(0.8, 0.95, 0.02, T_init=0.2, seed=7, **kw)
    b = dsmc.run_shear(0.8, 0.95, 0.02, T_init=0.2, seed=7, **kw)
    c = dsmc.run_shear(0.8, 0.95, 0.02, T_init=0.2, seed=8, **kw)
    ta, tb = a.extra["trace"], b.extra["trace"]
    for f in ("t", "dt", "P", "n_coll", "n_above", "e_loss", "M4", "V_final"):
        assert np.array_equal(getattr(ta, f), getattr(tb, f)), f
    for f in ("T", "T_err", "eta", "eta_err", "dT", "P_yy_minus_P_zz", "zeta", "fraction_above"):
        assert getattr(a, f) == getattr(b, f), f
    assert a.T != c.T


def test_budget_is_exact_and_result_fields():
    r = dsmc.run_shear(0.9, 0.9, 0.01, n_particles=300, collisions_per_particle=33.3)
    assert r.engine == "dsmc"
    assert r.n_collisions == round(300 * 33.3)
    assert r.P_xy_collisional == 0.0
    assert r.P_xy_kinetic == r.P_xy < 0
    assert r.eta == pytest.approx(-r.P_xy / 0.01, rel=1e-12)
    assert 0 < r.n_collisions_steady <= r.n_collisions
    assert r.wall_seconds > 0 and r.t_total > r.t_transient >= 0


def test_momentum_conserved_under_shear():
    r = dsmc.run_shear(0.8, 0.8, 0.02, n_particles=1000, collisions_per_particle=50,
                       keep_trace=True)
    tr = r.extra["trace"]
    p = np.abs(tr.V_final.sum(axis=0)) / (tr.n_particles * math.sqrt(r.T))
    assert np.all(p < 1e-12), p


# ----------------------------------------------------------------------------- elastic gas
def test_elastic_energy_and_momentum_conserved():
    c = dsmc.run_cooling(1.0, 1.0, n_particles=2000, collisions_per_particle=50, seed=3)
    assert c.n_collisions == 100_000
    assert np.max(np.abs(c.T / c.T0 - 1.0)) < 1e-12
    assert np.all(np.abs(c.momentum) < 1e-13)
    assert np.all(c.zeta == 0.0)


def test_elastic_relaxes_to_maxwellian():
    P = np.diag([1.8, 0.7, 0.5])  # anisotropic initial Gaussian (P/n)
    c = dsmc.run_cooling(1.0, 1.0, n_particles=20_000, collisions_per_particle=10, seed=4,
                         init_P=P)
    V = c.V_final / math.sqrt(c.T0)
    cov = V.T @ V / V.shape[0]
    # anisotropy gone (noise ~ sqrt(2/N) = 0.01)
    assert np.allclose(np.diag(cov), 1.0, atol=0.05), cov
    assert abs(cov[0, 1]) < 0.05
    # each component N(0, T) (Kolmogorov–Smirnov), kurtosis a2 → 0
    for a in range(3):
        assert sps.kstest(V[:, a], "norm").pvalue > 1e-3
    assert abs(c.a2[-1]) < 0.05


def test_elastic_collision_frequency_is_boltzmann_rate():
    c = dsmc.run_cooling(1.0, 1.0, n_particles=10_000, collisions_per_particle=20, seed=5)
    nu = np.sum(2 * np.diff(c.t) * c.collision_frequency) / (2 * c.t[-1])  # time average
    nu_th = 4 * N_DENS * math.sqrt(math.pi * c.T0)  # n π d² <g>, <g> = 4 √(T/π)
    assert nu / nu_th == pytest.approx(1.0, abs=0.01)


def test_anisotropy_relaxes_at_grads_rate():
    """The anisotropy of a Gaussian decays at Grad's ν(e=1) = (16√π/5) n √T (exact for the
    initial rate; the developing non-Grad moments change it by ~1 % over one 1/ν)."""
    eps = 0.2
    P = np.diag([1 + 2 * eps, 1 - eps, 1 - eps])
    tr = dsmc.simulate(1.0, 1.0, 0.0, n_particles=300_000, collisions_per_particle=0.6, seed=0,
                       T_init=1.0, init_P=P, dt_factor=0.05)
    t = np.concatenate([[0.0], tr.t])
    d = np.concatenate([[tr.P0[0, 0] - tr.P0[1, 1]], tr.P[:, 0] - tr.P[:, 1]]) / tr.n
    rate = -np.polyfit(t, np.log(d), 1)[0]
    nu_grad = 16 * math.sqrt(math.pi) / 5 * N_DENS
    assert rate * t[-1] > 0.8
    assert rate / nu_grad == pytest.approx(1.0, abs=0.04)


# ----------------------------------------------------------------------------- cooling
def test_haff_law_constant_e():
    e = 0.8
    c = dsmc.run_cooling(e, e, n_particles=20_000, collisions_per_particle=20, seed=1)
    # T falls by ~ x16 over the run; Haff with the Maxwellian ζ0 within 2 % (a2 < 0 makes the
    # true HCS cool ~ 3|a2|/16 ≈ 0.3 % slower, which shows up as T/Haff slightly > 1)
    assert c.T[-1] < c.T0 / 5
    ratio = c.T / c.haff()
    assert np.max(np.abs(ratio - 1)) < 0.02
    # measured ζ(T) vs theory ζ(T) after the initial relaxation
    # (the benchmark measures ζ/ζ_Maxwell = 0.997 and a2 ≈ −0.015 precisely; here noise ~ 0.3 %)
    k = len(c.zeta) // 5
    r = np.mean(c.zeta[k:] / dsmc.zeta_theory(e, e, c.T_mid[k:]))
    assert r == pytest.approx(1.0, abs=0.012)
    assert np.mean(c.a2[len(c.a2) // 2:]) == pytest.approx(-0.0147, abs=0.008)


def test_step_law_cooling_zeta_and_fraction_above():
    """Step law (0.8, 0.99): HCS from T0 = 1 through T ~ v_c²: ζ(T) follows the theory within a few
    % and the fraction of collisions above v_c follows exp(−1/4T)."""
    c = dsmc.run_cooling(0.8, 0.99, n_particles=20_000, collisions_per_particle=40, seed=2,
                         T0=1.0)
    assert c.T[-1] < 0.3
    k = len(c.zeta) // 10
    zr = c.zeta[k:] / dsmc.zeta_theory(0.8, 0.99, c.T_mid[k:])
    w = c.zeta[k:] * 0 + 1
    assert np.average(zr, weights=w) == pytest.approx(1.0, abs=0.03)
    fa_th = np.exp(-1 / (4 * c.T_mid[k:]))
    fr = np.nansum(c.fraction_above[k:]) / np.sum(fa_th)
    assert fr == pytest.approx(1.0, abs=0.03)


# ----------------------------------------------------------------------------- shear
def test_shear_constant_e_close_to_grad():
    """e = 0.8: the Boltzmann (DSMC) steady state is a few % below Grad's T (literature: Grad is off
    by a few % at e = 0.8; we measure T/T_Grad ≈ 0.93, see the slow test and the report), with
    P_zz > P_yy. Generous bounds: this guards against gross errors, it is not a fit."""
    gd = 0.02
    r = dsmc.run_shear(0.8, 0.8, gd, n_particles=4000, collisions_per_particle=250, seed=11)
    assert r.steady, r.flags
    assert 0.85 < r.T / bagnold_T(0.8, gd) < 1.02
    assert 0.85 < r.extra["ratio_eta"] < 1.02
    assert 0.85 < r.extra["ratio_dT"] < 1.05
    assert r.P_yy_minus_P_zz < -4 * r.P_yy_minus_P_zz_err  # P_zz > P_yy
    # exact steady energy balance ζ T = −(2/3n) γ̇ P_xy
    assert r.zeta / r.extra["zeta_balance"] == pytest.approx(1.0, abs=0.02)
    # collision rate close to the Maxwellian one at the measured T
    assert r.collision_frequency / r.extra["collision_frequency_maxwell"] == pytest.approx(1, abs=0.03)


def test_streaming_modes_agree():
    kw = dict(n_particles=3000, collisions_per_particle=200, seed=3, dt_factor=0.05)
    a = dsmc.run_shear(0.9, 0.9, 0.01, streaming="strang", **kw)
    b = dsmc.run_shear(0.9, 0.9, 0.01, streaming="exact", **kw)
    for q in ("T", "eta"):
        x, y = getattr(a, q), getattr(b, q)
        s = math.hypot(getattr(a, q + "_err"), getattr(b, q + "_err"))
        assert abs(x - y) < 5 * s + 0.01 * abs(x), (q, x, y, s)


def test_extrapolate_dt_recovers_synthetic_limit():
    f = np.array([0.05, 0.1, 0.2, 0.4])
    y = 2.0 + 0.3 * f**2
    fit = dsmc.extrapolate_dt(f, y, np.full_like(f, 1e-3), order=2)
    assert fit.value == pytest.approx(2.0, abs=1e-10)
    assert fit.slope == pytest.approx(0.3, abs=1e-8)
    fit1 = dsmc.extrapolate_dt(f, 1.0 - 0.1 * f, np.full_like(f, 1e-3), order=1)
    assert fit1.value == pytest.approx(1.0, abs=1e-10)
    with pytest.raises(ValueError):
        dsmc.extrapolate_dt([0.1], [1.0], [0.1])


# ----------------------------------------------------------------------------- slow
@pytest.mark.slow
@pytest.mark.parametrize("e", [0.8, 0.9, 0.95])
def test_slow_shear_vs_grad_table(e, capsys):
    gd = 0.02
    r = dsmc.run_shear(e, e, gd, n_particles=10_000, collisions_per_particle=1500, seed=1)
    ex = r.extra
    with capsys.disabled():
        print(f"\n e={e}: T/Grad={ex['ratio_T']:.4f}±{ex['ratio_T_err']:.4f} "
              f"eta/Grad={ex['ratio_eta']:.4f}±{ex['ratio_eta_err']:.4f} "
              f"dT/Grad={ex['ratio_dT']:.4f}±{ex['ratio_dT_err']:.4f} "
              f"(Pyy-Pzz)/nT={r.P_yy_minus_P_zz / (N_DENS * r.T):.4f}"
              f"±{r.P_yy_minus_P_zz_err / (N_DENS * r.T):.4f} flags={r.flags}")
    assert r.steady
    # Grad within ~10 %, and better as e → 1
    assert abs(ex["ratio_T"] - 1) < 0.1 and abs(ex["ratio_eta"] - 1) < 0.1
    assert r.P_yy_minus_P_zz < 0


@pytest.mark.slow
def test_slow_bistable_branches_persist():
    """(0.80, 0.99) at γ̇ in the middle of Grad's bistable window, started on each branch."""
    sshape = pytest.importorskip("granshear.sshape")
    theory = pytest.importorskip("granshear.theory")
    lo, hi = sshape.bistable_window(0.8, 0.99)
    gd = math.sqrt(lo * hi)
    Ts = theory.temperatures_at(0.8, 0.99, gd)
    res = {}
    for name, T0 in (("lower", Ts[0]), ("upper", Ts[-1])):
        r = dsmc.run_shear(0.8, 0.99, gd, n_particles=5000, collisions_per_particle=1500,
                           T_init=T0, seed=2)
        res[name] = r
        print(f"\n {name}: T_grad={T0:.4f} T_dsmc={r.T:.4f}±{r.T_err:.4f} flags={r.flags}")
    assert res["lower"].T < Ts[1] < res["upper"].T


def test_dt_scan_runs_and_fits():
    sc = dsmc.dt_scan(0.8, 0.8, 0.02, (0.2, 0.8), n_particles=300, collisions_per_particle=40)
    assert len(sc["runs"]) == 2 and set(sc["fits"]) == {"T", "eta", "dT"}
    assert sc["runs"][0].extra["dt_factor"] == 0.2


@pytest.mark.slow
def test_slow_dt_extrapolation_agrees_with_splitting_free_scheme():
    """Strang results at several Δt extrapolated to Δt → 0 agree with the 'exact' (lazy streaming)
    scheme, and the Strang error at dt_factor = 0.8 is measurable (> 1 % in η)."""
    kw = dict(n_particles=5000, collisions_per_particle=600, seeds=(0, 1))
    sc = dsmc.dt_scan(0.8, 0.8, 0.02, (0.1, 0.2, 0.4, 0.8), streaming="strang", **kw)
    ex = dsmc.dt_scan(0.8, 0.8, 0.02, (0.4,), streaming="exact", **kw)
    for q in ("T", "eta"):
        fit = sc["fits"][q]
        x, xe = ex["per_dt"][q][0][0], ex["per_dt"][q][1][0]
        assert abs(fit.value - x) < 4 * math.hypot(fit.err, xe), (q, fit, x, xe)
    assert sc["fits"]["eta"].relative_error_at(0.8) > 0.01


def test_enskog_factor_scales_collision_rate():
    a = dsmc.run_cooling(1.0, 1.0, n_particles=5000, collisions_per_particle=10, seed=1, chi=1.0)
    b = dsmc.run_cooling(1.0, 1.0, n_particles=5000, collisions_per_particle=10, seed=1, chi=2.5)
    ra = a.n_collisions / a.t[-1]
    rb = b.n_collisions / b.t[-1]
    assert rb / ra == pytest.approx(2.5, rel=0.02)


def test_result_is_json_serialisable_with_series(tmp_path):
    from granshear.io import read_json, write_json
    r = dsmc.run_shear(0.8, 0.8, 0.02, n_particles=500, collisions_per_particle=50)
    ser = r.extra["series"]
    assert len(ser["T"]) == len(ser["t"]) <= 256 and ser["cpp"][-1] <= 50
    write_json(tmp_path / "r.json", r.to_dict())
    back = read_json(tmp_path / "r.json")
    assert back["engine"] == "dsmc" and back["n_collisions"] == 25_000


def test_step_law_shear_lower_branch_has_more_collisions_above_vc():
    """(0.80, 0.99) on the lower branch mid-window (T ~ 0.09, x = 1/4T ~ 2.7): the sheared
    distribution has more collisions above v_c than the Maxwellian exp(−1/4T) (measured ~ +19 %),
    so it dissipates less than Grad's ζ(T) (~ −4 %) and runs hotter than Grad (~ +6 %).
    The steady energy balance holds exactly."""
    sshape = pytest.importorskip("granshear.sshape")
    theory = pytest.importorskip("granshear.theory")
    lo, hi = sshape.bistable_window(0.8, 0.99)
    gd = math.sqrt(lo * hi)
    T0 = float(theory.temperatures_at(0.8, 0.99, gd)[0])
    r = dsmc.run_shear(0.8, 0.99, gd, n_particles=2000, collisions_per_particle=300, T_init=T0,
                       seed=1)
    ex = r.extra
    fa_ratio = r.fraction_above / ex["fraction_above_maxwell"]
    assert fa_ratio - 1 > 3 * r.fraction_above_err / ex["fraction_above_maxwell"]
    assert r.zeta / ex["zeta_theory_at_T"] < 0.99
    assert r.zeta / ex["zeta_balance"] == pytest.approx(1.0, abs=0.01)
    assert r.T < 0.5 * float(theory.temperatures_at(0.8, 0.99, gd)[1])  # still on the lower branch


def test_extrapolate_dt_with_curvature():
    f = np.array([0.05, 0.1, 0.2, 0.4, 0.8])
    y = 1.0 - 0.05 * f + 0.02 * f**2
    fit = dsmc.extrapolate_dt(f, y, np.full_like(f, 1e-4), order=1, extra_orders=(2,))
    assert fit.value == pytest.approx(1.0, abs=1e-10)
    assert fit.relative_error_at(0.4) == pytest.approx(-0.05 * 0.4 + 0.02 * 0.16, abs=1e-9)
    with pytest.raises(ValueError):
        dsmc.extrapolate_dt(f[:2], y[:2], np.full(2, 1e-4), order=1, extra_orders=(2,))
