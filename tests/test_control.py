"""granshear.control: the stress controller and the shear-rate ramp, on a synthetic engine, the
linearised theory, and tiny DSMC / EDMD runs (run_stress, run_ramp)."""
import math

import numpy as np
import pytest

from granshear import control, drive, dsmc, edmd, theory

E1, E2, PHI = 0.80, 0.99, 0.01
T_MID = 0.25
SIG_MID = -float(theory.steady_state(E1, E2, T_MID, PHI).P_xy)


class Synthetic:
    """A drive engine whose stress relaxes to eta * gamma_dot at the rate nu (exactly integrated
    over each sample, plus Gaussian noise), at a fixed temperature T: the fast mode the
    controller acts on."""

    name = "synthetic"
    min_samples = 1

    def __init__(self, eta, nu, T, dt, n, gamma_dot, noise=0.0, seed=0):
        self.eta, self.nu, self.T, self.dt, self.n = eta, nu, T, dt, n
        self.gamma_dot, self.noise = gamma_dot, noise
        self.rng = np.random.default_rng(seed)
        self.s = 0.0
        self.series_dt, self.series_s, self.series_gd = [], [], []
        self.flags, self.t = [], 0.0
        self.n_collisions, self.budget = 0, n

    @property
    def n_samples(self):
        return len(self.series_s)

    @property
    def time(self):
        return self.t

    def advance(self):
        if self.n_samples >= self.n:
            return drive.BUDGET
        s_inf = self.eta * self.gamma_dot
        a = math.exp(-self.nu * self.dt)
        mean = s_inf + (self.s - s_inf) * (1.0 - a) / (self.nu * self.dt)   # time average
        self.s = s_inf + (self.s - s_inf) * a
        self.series_dt.append(self.dt)
        self.series_s.append(mean * (1.0 + self.noise * self.rng.standard_normal()))
        self.series_gd.append(self.gamma_dot)
        self.t += self.dt
        return None

    def samples_since(self, i):
        n = self.n_samples
        return (np.asarray(self.series_dt[i:n]), np.asarray(self.series_s[i:n]),
                np.full(n - i, self.T))

    def set_shear_rate(self, g):
        self.gamma_dot = g

    def finish(self):
        pass


@pytest.mark.parametrize("noise", [0.0, 0.2])
def test_controller_converges_on_a_synthetic_engine(noise):
    nu = float(theory.nu(E1, E2, T_MID, PHI))
    eta = 0.09
    sigma = 1.2e-3
    ctrl = control.StressController(sigma, E1, E2, PHI)
    eng = Synthetic(eta, nu, T_MID, dt=0.1 / nu, n=6000, gamma_dot=0.5 * sigma / eta,
                    noise=noise, seed=1)
    samp = drive.sample(eng, None, ctrl)
    assert samp.stop == drive.BUDGET
    gd = np.asarray(eng.series_gd[3000:])
    s = np.asarray(eng.series_s[3000:])
    # the steady rate is sigma / eta, the mean stress sigma; the noisy run's errors are small
    # against the tolerance (3000 samples, relative noise 0.2 per sample)
    assert np.mean(gd) == pytest.approx(sigma / eta, rel=3e-3 if noise else 1e-9)
    assert np.mean(s) == pytest.approx(sigma, rel=2e-2 if noise else 1e-9)
    assert ctrl.n_updates > 100
    # the transient: from half the rate to within 1% in a few tau_c
    t_c = ctrl.tau_c(T_MID)
    k = int(10 * t_c / eng.dt)
    if not noise:
        assert abs(eng.series_gd[k] / (sigma / eta) - 1.0) < 1e-2


def test_controller_sign_and_step_limit():
    eng = Synthetic(0.09, 0.05, T_MID, dt=10.0, n=1, gamma_dot=0.01)
    ctrl = control.StressController(1e-3, E1, E2, PHI, max_step=0.01)
    eng.series_dt, eng.series_s, eng.series_gd = [1e4], [5e-3], [0.01]   # far too much stress
    ctrl.update(eng)
    assert eng.gamma_dot == pytest.approx(0.01 * math.exp(-0.01))          # down, clamped


def test_controlled_stability_all_branches_and_ideal_limit():
    for T in (0.05, 0.1, 0.14, 0.2, 0.3, 0.45, 0.6, 1.0, 3.0):
        for tn in (0.5, 1.0, 2.0, 4.0, 16.0):
            lam = control.controlled_stability(E1, E2, T, tn, PHI)
            assert lam.shape == (4,)
            assert np.all(lam.real < 0), (T, tn, lam)
        # a fast controller is the ideal stress control on the slow mode
        ideal = theory.stability(E1, E2, T, control="stress", phi=PHI)[0].real
        fast = control.controlled_stability(E1, E2, T, 0.02, PHI)
        slow = fast[np.argmin(np.abs(fast.real - ideal))]
        assert slow.real == pytest.approx(ideal, rel=2e-2)
    # the middle branch under rate control is unstable: the controller is what stabilises it
    assert theory.stability(E1, E2, T_MID, control="rate", phi=PHI)[0].real > 0


def test_stress_state_inverts_the_flow_curve():
    for T in (0.05, 0.14, 0.25, 0.6, 2.0):
        sig = -float(theory.steady_state(E1, E2, T, PHI).P_xy)
        assert float(control.stress_state(E1, E2, sig, PHI).T) == pytest.approx(T, rel=1e-10)


@pytest.mark.parametrize("mod", [edmd, dsmc])
@pytest.mark.parametrize("kw, word", [
    (dict(sigma=0.0), "sigma"), (dict(sigma=-1e-3), "sigma"), (dict(sigma=math.nan), "sigma"),
    (dict(sigma="x"), "sigma"), (dict(sigma=1e-30), "sigma"), (dict(tau_nu=0.0), "tau_nu"),
    (dict(gamma_dot_init=-1.0), "gamma_dot_init"), (dict(T_init=0.0), "T_init"),
    (dict(n_particles=1), "n_particles"), (dict(colour=1), "colour"),
    (dict(e1=1.0, e2=1.0), "elastic")])
def test_run_stress_bad_input(mod, kw, word):
    args = dict(e1=E1, e2=E2, sigma=SIG_MID, n_particles=200, collisions_per_particle=10)
    args.update(kw)
    with pytest.raises(ValueError, match=word):
        mod.run_stress(args.pop("e1"), args.pop("e2"), args.pop("sigma"), **args)


@pytest.mark.parametrize("mod", [edmd, dsmc])
@pytest.mark.parametrize("kw, word", [
    (dict(rate=0.0), "rate"), (dict(gamma_dot_min=0.02), "gamma_dot_max"),
    (dict(kind="cubic"), "kind"), (dict(e2=0.8), "bistable"), (dict(step=0.0), "step"),
    (dict(t_settle=-1.0), "t_settle")])
def test_run_ramp_bad_input(mod, kw, word):
    args = dict(e1=E1, e2=E2, rate=1e-4, gamma_dot_min=0.012, gamma_dot_max=0.0165,
                n_particles=200)
    args.update(kw)
    with pytest.raises(ValueError, match=word):
        mod.run_ramp(args.pop("e1"), args.pop("e2"), args.pop("rate"), **args)


def test_dsmc_run_stress_holds_sigma():
    r = dsmc.run_stress(E1, E2, SIG_MID, n_particles=1000, collisions_per_particle=250, seed=2)
    assert isinstance(r, control.StressRunResult)
    assert r.sigma == SIG_MID and r.steady
    sm, se = r.extra["sigma_measured"], r.extra["sigma_measured_err"]
    assert abs(sm - SIG_MID) < 4 * se and se < 0.05 * SIG_MID
    # the middle state of Grad (DSMC solves the same Boltzmann equation: within ~10%)
    g = r.extra["grad_at_sigma"]
    assert abs(g["ratio_gamma_dot"] - 1) < 0.1 and abs(g["ratio_T"] - 1) < 0.15
    assert 0 < r.gamma_dot_err < 0.05 * r.gamma_dot
    assert r.eta == pytest.approx(SIG_MID / r.gamma_dot, rel=0.05)
    assert r.extra["control"]["n_updates"] > 50


def test_edmd_run_stress_tiny_and_reproducible():
    kw = dict(n_particles=250, collisions_per_particle=60, seed=4)
    a = edmd.run_stress(E1, E2, SIG_MID, **kw)
    b = edmd.run_stress(E1, E2, SIG_MID, **kw)
    assert a.n_collisions == b.n_collisions == 250 * 60
    assert (a.T, a.gamma_dot, a.eta, a.P_xy) == (b.T, b.gamma_dot, b.eta, b.P_xy)
    assert a.extra["n_rebuilds"] > 10
    assert np.isfinite(a.gamma_dot) and a.gamma_dot > 0 and np.isfinite(a.gamma_dot_err)


def test_edmd_rebuild_keeps_the_state():
    from granshear.edmd.shear import rebuilt_at_rate
    s = edmd.System(300, phi=PHI, gamma_dot=0.014, e1=E1, e2=E2, T_init=0.25, seed=3)
    s.run(n_collisions=3000)
    s.sync()
    pos, V, strain, nc, t = (s.positions(), s.peculiar_velocities(), s.strain, s.n_collisions,
                             s.time)
    r = rebuilt_at_rate(s, 0.02)
    assert r.gamma_dot == 0.02
    assert np.array_equal(r.positions(), pos)
    np.testing.assert_allclose(r.peculiar_velocities(), V, rtol=0, atol=1e-14)
    assert (r.strain, r.n_collisions, r.time) == (strain, nc, t)
    assert r.check_calendar()
    r.run(n_collisions=3000)
    r.sync()
    assert r.min_distance() > 1.0 - 1e-9 and r.check_calendar()
    # the strain goes on at the new rate
    assert r.strain == pytest.approx(strain + 0.02 * (r.time - t), rel=1e-12)


def test_edmd_rebuild_keeps_the_cell_options():
    """A rate change keeps the cells the run asked for (run_ramp(cell_margin=0), comoving=...):
    the rebuilt System once took the defaults of its size instead."""
    from granshear.edmd.shear import rebuilt_at_rate
    kw = dict(phi=PHI, gamma_dot=0.014, e1=E1, e2=E2, T_init=0.25, seed=3)
    default = rebuilt_at_rate(edmd.System(300, **kw), 0.02)
    assert default.cell_margin > 0.0 and not default.comoving
    s = edmd.System(300, cell_margin=0.0, prefetch=True, **kw)
    s.run(n_collisions=500)
    s.sync()
    r = rebuilt_at_rate(s, 0.02)
    assert r.cell_margin == 0.0 and r.build_options == s.build_options and r.prefetch
    # co-moving cells where the default has lab-frame ones (N < 10^4), with the larger tilt
    s = edmd.System(2000, comoving=True, comoving_tilt=1.0, **kw)
    assert rebuilt_at_rate(edmd.System(2000, **kw), 0.02).comoving is False
    r = rebuilt_at_rate(s, 0.02)
    assert r.comoving and r.build_options["comoving_tilt"] == 1.0
    assert r.nc == s.nc and r.cell_margin == s.cell_margin
    r.run(n_collisions=2000)
    r.sync()
    assert r.min_distance() > 1.0 - 1e-9 and r.check_calendar()


@pytest.mark.parametrize("mod, N", [(dsmc, 400), (edmd, 200)])
def test_ramp_returns_monotone_legs(mod, N):
    r = mod.run_ramp(E1, E2, 2e-3, gamma_dot_min=0.012, gamma_dot_max=0.0165, n_particles=N,
                     t_settle=100.0, step=1e-2, seed=1)
    assert isinstance(r, control.RampResult)
    assert "ramp_incomplete" not in r.flags and not any(f.startswith("stopped") for f in r.flags)
    sw, g = r.sweep, r.gamma_dot
    up, down = g[sw == "up"], g[sw == "down"]
    assert np.all(g[sw == "settle"] == pytest.approx(0.012))
    assert up.size > 5 and down.size > 5
    assert np.all(np.diff(up) >= 0) and np.all(np.diff(down) <= 0)
    # the rate is reset at sample ends: the turn is missed by at most a sample's change + step
    tol = 2e-3 * float(np.max(np.diff(r.t))) + 1e-2
    assert abs(math.log(up[-1] / 0.0165)) <= tol and abs(math.log(down[-1] / 0.012)) <= tol
    assert r.t[-1] >= 100.0 + 2 * math.log(0.0165 / 0.012) / 2e-3
    lp = r.loop
    assert set(lp["sweep"]) == {"up", "down"} and len(lp["T"]) == len(lp["gamma_dot"])
    # too fast a ramp for the theory to jump: NaN jumps there (the engines then mostly not either)
    assert "gamma_dot_fold_up" in r.theory and math.isnan(r.theory["gamma_dot_jump_up"])


def test_ramp_jumps_on_a_made_up_loop():
    g = np.r_[np.linspace(0.012, 0.0165, 50), np.linspace(0.0165, 0.012, 50)]
    sw = np.repeat(["up", "down"], 50)
    T = np.where(sw == "up", np.where(g > 0.015, 0.6, 0.1), np.where(g < 0.0135, 0.1, 0.6))
    loop = control.block_loop(np.arange(100.0), g, T, np.ones(100), sw, window=1e-6)
    up, down = control.ramp_jumps(loop, 0.277)
    assert 0.0149 < up < 0.0152 and 0.0133 < down < 0.0136


@pytest.mark.slow
def test_dsmc_stress_control_is_unbiased_on_the_lower_branch():
    gd = 0.0125
    T0 = float(theory.temperatures_at(E1, E2, gd, PHI)[0])
    a = dsmc.run_shear(E1, E2, gd, n_particles=4000, collisions_per_particle=600, T_init=T0,
                       seed=1)
    b = dsmc.run_stress(E1, E2, -a.P_xy, n_particles=4000, collisions_per_particle=600,
                        T_init=T0, gamma_dot_init=gd, seed=2)
    # sigma_0's own error carried to gamma_dot along Grad's slope d ln gd / d ln sigma
    h = 1e-5
    s0 = theory.steady_state(E1, E2, a.T * math.exp(-h), PHI)
    s1 = theory.steady_state(E1, E2, a.T * math.exp(h), PHI)
    k = (math.log(s1.gamma_dot / s0.gamma_dot)) / (math.log(s1.P_xy / s0.P_xy))
    err = math.hypot(b.gamma_dot_err, gd * abs(k) * a.P_xy_err / abs(a.P_xy))
    assert abs(b.gamma_dot - gd) < 4 * err
    assert abs(b.T - a.T) < 4 * math.hypot(a.T_err, b.T_err) + a.T * a.P_xy_err / abs(a.P_xy)


# ---------------------------------------------------------------------------- workflow config
def _config():
    import copy
    from pathlib import Path

    import yaml
    root = Path(__file__).resolve().parents[1]
    with open(root / "config" / "config.yaml") as fh:
        return copy.deepcopy(yaml.safe_load(fh)), root / "config" / "schema.yaml"


def test_md_fig2_stress_config():
    from granshear import config as gcfg
    cfg, schema = _config()
    assert gcfg.config_errors(cfg, schema) == []
    jobs = gcfg.stress_jobs(cfg)
    assert [j["sigma"] for j in jobs] == [gcfg.fmt(s) for s in sorted(cfg["md"]["fig2"]["stress"])]
    assert all(j["e1"] == "0.8" and j["e2"] == "0.99" and j["engine"] == "edmd" for j in jobs)
    # the default stresses lie on all three of Grad's branches
    folds = sorted(f.T for f in __import__("granshear.sshape").sshape.fold_points(0.8, 0.99))
    Ts = [float(control.stress_state(0.8, 0.99, float(j["sigma"])).T) for j in jobs]
    assert min(Ts) < folds[0] and max(Ts) > folds[1] and any(folds[0] < T < folds[1] for T in Ts)
    assert gcfg.stress_settings(cfg)["collisions_per_particle"] == \
        cfg["md"]["fig2"]["stress_collisions_per_particle"]
    cfg["md"]["fig2"]["stress"] = {"start": 1e-3, "stop": 2e-3, "num": 3}
    assert gcfg.config_errors(cfg, schema) == [] and len(gcfg.stress_jobs(cfg)) == 3
    for empty in ([], None):
        cfg["md"]["fig2"]["stress"] = empty
        if empty is None:
            del cfg["md"]["fig2"]["stress"]
        assert gcfg.stress_jobs(cfg) == []
    cfg["md"]["fig2"]["stress"] = [1e-3, -1e-3]
    msg = "\n".join(gcfg.config_errors(cfg, schema))
    assert "md.fig2.stress" in msg and "> 0" in msg
    cfg["md"]["fig2"]["stress"] = [1e-3]
    cfg["md"]["fig2"]["stress_collisions_per_particle"] = 0
    assert "md.fig2.stress_collisions_per_particle" in "\n".join(gcfg.config_errors(cfg, schema))
    cfg, schema = _config()
    cfg["md"]["fig1"]["stress"] = [1e-3]
    assert "md.fig1.stress" in "\n".join(gcfg.config_errors(cfg, schema))
    cfg, _ = _config()
    cfg["simulate"] = False
    assert gcfg.stress_jobs(cfg) == []
