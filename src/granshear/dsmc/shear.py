"""One steady-shear DSMC run: :func:`run_shear` -> :class:`granshear.simresult.ShearRunResult`,
and its analysis (:func:`analyse_shear`). The sampling loop, the stop rule and the result's
common parts are :mod:`granshear.drive`'s; this module says what a DSMC sample holds and how the
samples become steady averages with error bars (see :mod:`granshear.dsmc` for the rules)."""
from __future__ import annotations

import math

import numpy as np

import time

from granshear import checkpoint as ckpt
from granshear import drive
from granshear import theory as _th
from granshear.restitution import check_positive
from granshear.stats import (collision_rates, drift_check, integrated_autocorrelation_time,
                             relaxation_floor, steady_means, steady_start)

from .system import PHI_MAX, DSMCTrace, build, check_common
from .theory_refs import (collision_frequency_maxwell, grad_state, number_density,
                          zeta_theory)


# ============================================================================ analysis
def analyse_shear(tr: DSMCTrace, gamma_dot: float) -> dict:
    """Steady-state averages of a shear trace (transient by MSER on T, η and ΔT)."""
    flags: list[str] = []
    T = tr.T
    dT = (tr.P[:, 0] - tr.P[:, 1]) / tr.n
    pxy = tr.P[:, 3]
    eta = -pxy / gamma_dot
    pyz = tr.P[:, 1] - tr.P[:, 2]
    i0, steady = steady_start((("T", T), ("eta", eta), ("dT", dT)), flags)
    sl = slice(i0, None)
    # physical relaxation time of T at fixed γ̇ (Grad's slowest eigenvalue at this T, scaled to the
    # measured ζ; long near the folds of an S-shape): a floor for the autocorrelation time
    zeta_m = float(tr.e_loss[sl].sum() / (1.5 * tr.n_particles * tr.T_dt[sl].sum())) \
        if tr.T_dt[sl].sum() > 0 else math.nan
    dt_sample = float(np.mean(tr.dt[sl]))
    tau_floor, tau_relax, s_slope = relaxation_floor(tr.params["e1"], tr.params["e2"],
                                                     float(np.mean(T[sl])), zeta_m, dt_sample,
                                                     phi=tr.params["phi"], chi=tr.params["chi"])
    res = {}
    # T and ΔT: σ √(2τ/n) with the relaxation floor when blocking finds no plateau. The stresses
    # follow T slowly under fast noise, and blocking can settle on a plateau of the fast part
    # alone: at (0.8, 0.99), γ̇* = 0.0142, upper branch (N = 10^4, 2000 collisions/particle,
    # 8 seeds) η's seed spread was 3.0x its error bar that way. Their error is the regression on
    # T plus the residual's (stats.mean_sem_following), as in the EDMD.
    res.update(steady_means(
        ((name, x[sl]) for name, x in (("dT", dT), ("eta", eta), ("P_xy", pxy),
                                       ("P_yy_minus_P_zz", pyz), ("a2", tr.a2))),
        T[sl], flags, tau_floor, slow=("dT",), following=("eta", "P_xy", "P_yy_minus_P_zz")))
    tau_T, _ = integrated_autocorrelation_time(T[sl])
    tau_T = max(tau_T, tau_floor)
    coll_per_sample = float(np.mean(tr.n_coll)) / tr.n_particles
    res["tau_int_T"] = tau_T * coll_per_sample  # in collisions per particle
    res["tau_relax_T"] = tau_relax / dt_sample * coll_per_sample if dt_sample > 0 else math.nan
    res["s_slope"] = s_slope
    res["n_tau_T"] = T[sl].size / tau_T
    if res["n_tau_T"] < 50:
        flags.append(f"short_run:steady_part={res['n_tau_T']:.0f}_tau_int(T)<50")
    dz, no_drift = drift_check(T[sl], flags)
    if dz is not None:
        res["drift_z_T"] = dz
    steady = steady and no_drift
    res.update(collision_rates(tr.n_coll[sl], tr.n_above[sl], tr.e_loss[sl],
                               1.5 * tr.n_particles * tr.T_dt[sl], tr.dt[sl], tr.n_particles,
                               flags, tau_floor))
    res["i0"] = i0
    res["tau_floor_samples"] = tau_floor
    res["steady"] = steady and T[sl].size >= 32
    res["t_transient"] = float(tr.t[i0 - 1]) if i0 > 0 else 0.0
    res["n_collisions_steady"] = int(tr.n_coll[sl].sum())
    res["acceptance"] = float(tr.n_coll.sum() / max(tr.n_cand.sum(), 1))
    res["flags"] = flags
    return res


def _decimated_series(tr: DSMCTrace, gamma_dot: float, n_max: int = 256) -> dict:
    """Time series of T*, η*, ΔT* block-averaged to at most ``n_max`` points (JSON-friendly, for
    plots of the transient); t is the end of each block, cpp the collisions per particle done."""
    k = len(tr.t)
    m = max(1, int(math.ceil(k / n_max)))
    nb = k // m
    if nb == 0:
        return {}
    sl = slice(0, nb * m)

    def blk(x):
        return np.asarray(x[sl], dtype=float).reshape(nb, m).mean(axis=1).tolist()

    cpp = np.cumsum(tr.n_coll) / tr.n_particles
    return {"t": tr.t[m - 1:nb * m:m].tolist(), "cpp": cpp[m - 1:nb * m:m].tolist(),
            "T": blk(tr.T), "eta": blk(-tr.P[:, 3] / gamma_dot),
            "dT": blk((tr.P[:, 0] - tr.P[:, 1]) / tr.n), "samples_per_point": m}



# ============================================================================ the engine's part
class ShearRun:
    """A DSMC shear run as a :mod:`granshear.drive` engine: one ``advance`` is one kernel chunk
    (``System.chunk`` collisions: 5 % of those so far, at least 20 N, at most 2·10^5; many
    samples)."""

    name = "dsmc"
    min_samples = 1            # the analysis copes with any non-empty trace
    # with rel_error: no stop before 80 relaxation times of T (the analysis flags short_run below
    # 50 tau_int(T) as well). At e = 0.8, gamma_dot* = 0.02, 1 %, 64 seeds, every run stops at the
    # first check the minimum allows, with deviation / bar for T, eta 1.16/1.03 at 50 and
    # 1.01/0.95 at 80 (1.5x the samples): the first ~100 relaxation times after the detected
    # transient still relax by ~0.2 % (benchmarks/bench_stop_rule.py, bench_bar_pieces.py)
    min_steady_tau = 80.0

    def __init__(self, sysm, law, gamma_dot, phi, seed, T_init, T_grad, init_P, init, flags,
                 keep_trace):
        self.sys, self.law, self.gamma_dot, self.phi = sysm, law, gamma_dot, phi
        self.seed, self.T_init, self.T_grad = seed, T_init, T_grad
        self.init = init if init_P is not None else "maxwell"
        self.flags, self.keep_trace = flags, keep_trace
        self.n_particles, self.budget = sysm.n_particles, sysm.budget

    @property
    def n_collisions(self) -> int:
        return self.sys.n_collisions

    @property
    def n_samples(self) -> int:
        return self.sys.k

    def advance(self):
        if not self.sys.done:
            self.sys.advance()
        return drive.BUDGET if self.sys.done else None

    def finish(self) -> None:
        self.sys.finish()

    # ------------------------------------------------------------------ checkpoints
    _NOT_STATE = ("sys", "law")
    _SYS_NOT_STATE = ("law", "prog", "t0")

    def state(self) -> dict:
        """The run's whole state: the System's velocities, RNG state, clocks, accumulators and
        sample table (every array and number it holds), and the run's flags."""
        return {"run": ckpt.capture(self, skip=self._NOT_STATE),
                "system": ckpt.capture(self.sys, skip=self._SYS_NOT_STATE),
                "wall_elapsed": time.perf_counter() - self.sys.t0}

    def restore(self, state: dict) -> None:
        """Continue from ``state`` (of a run with the same arguments)."""
        ckpt.apply(self, state["run"], skip=self._NOT_STATE)
        ckpt.apply(self.sys, state["system"], skip=self._SYS_NOT_STATE)
        self.sys.t0 = self.sys.prog.t0 = time.perf_counter() - state["wall_elapsed"]

    def analyse(self, flags: list) -> dict:
        a = analyse_shear(self.sys.trace(), self.gamma_dot)
        flags += a["flags"]
        return a

    def result(self, a: dict):
        tr = self.sys.trace()
        law, gamma_dot, phi = self.law, self.gamma_dot, self.phi
        flags = self.flags
        if not a["steady"]:
            flags.append("not_steady")
        res = drive.new_result("dsmc", law, gamma_dot, phi, tr.n_particles, self.seed, self.T_init)
        drive.copy_means(res, a)
        res.P_xy_kinetic = a["P_xy"]
        res.P_xy_collisional = 0.0
        res.n_collisions = tr.n_collisions
        res.n_collisions_steady = a["n_collisions_steady"]
        res.wall_seconds = tr.wall_seconds
        res.t_total = float(tr.t[-1])
        res.t_transient = a["t_transient"]
        res.steady = bool(a["steady"])
        res.homogeneous = True  # by construction: the DSMC has no positions
        res.flags = flags
        n = tr.n
        chi = tr.params["chi"]
        ex = dict(tr.params)
        ex.update(
            n_density=n, a2=a["a2"], a2_err=a["a2_err"], n_steps=tr.n_steps, n_samples=len(tr.t),
            i_transient=a["i0"], acceptance=a["acceptance"],
            collisions_per_second=tr.n_collisions / max(tr.wall_seconds, 1e-12),
            drift_z_T=a.get("drift_z_T", math.nan), init=self.init,
            tau_int_T=a["tau_int_T"], tau_relax_T=a["tau_relax_T"], s_slope=a["s_slope"],
            n_tau_T=a["n_tau_T"],
            # Maxwellian references at the measured T
            fraction_above_maxwell=math.exp(-1.0 / (4.0 * a["T"])),
            collision_frequency_maxwell=float(collision_frequency_maxwell(a["T"], phi, chi)),
            zeta_theory_at_T=float(zeta_theory(law.e1, law.e2, a["T"], phi, chi)),
            # steady energy balance: ζ T = −(2/3n) γ̇ P_xy  (exact in the steady state)
            zeta_balance=float(-2.0 * gamma_dot * a["P_xy"] / (3.0 * n * a["T"])),
        )
        ex["dt_step_mean"] = float(tr.t[-1] / max(tr.n_steps, 1))
        ex["series"] = _decimated_series(tr, gamma_dot)
        if self.T_grad is not None:
            ex["T_grad"] = self.T_grad
        try:
            ex["grad"], ratios = drive.grad_comparison(law.e1, law.e2, gamma_dot, phi, a)
            ex.update(ratios)
        except (RuntimeError, ValueError, FloatingPointError) as exc:
            ex["theory_error"] = repr(exc)
        if self.keep_trace:
            ex["trace"] = tr
        res.extra = ex
        return res


# ============================================================================ public: shear
_ALLOWED_EXTRA = ("dt_factor", "chi", "streaming", "sample_every", "init", "log_every",
                  "keep_trace")


def initial_stress(law, T_init, phi, init, flags):
    """The initial velocity covariance P/n: Grad's steady stress tensor at T_init for
    ``init="grad"`` (the imposed γ̇'s own when T_init is on the curve), else None (isotropic)."""
    if init != "grad" or law.is_elastic:
        return None
    try:
        g = grad_state(law.e1, law.e2, T_init, phi)
        pxy = g.P_xy / number_density(phi)
        init_P = np.array([[T_init + 2 * g.dT / 3, pxy, 0.0],
                           [pxy, T_init - g.dT / 3, 0.0],
                           [0.0, 0.0, T_init - g.dT / 3]])
        np.linalg.cholesky(init_P)
        return init_P
    except (RuntimeError, np.linalg.LinAlgError, ValueError):
        flags.append("init:maxwell(grad_unavailable)")
        return None


def run_options(e1, e2, n_particles, collisions_per_particle, phi, seed, extra):
    """The checked arguments and options every DSMC run shares: (law, n_particles, cpp, phi, seed,
    dt_factor, chi, sample_every, streaming, init, log_every)."""
    dt_factor = extra.get("dt_factor", 0.1)
    chi = extra.get("chi", 1.0)
    streaming = extra.get("streaming", "strang")
    init = extra.get("init", "grad")
    law, n_particles, cpp, phi, seed, dt_factor, chi, sample_every, _ = check_common(
        e1, e2, n_particles, collisions_per_particle, phi, seed, dt_factor, chi, streaming,
        extra.get("sample_every", None))
    if init not in ("grad", "maxwell"):
        raise ValueError(f"init must be 'grad' or 'maxwell', got {init!r}")
    log_every = check_positive("log_every", extra.get("log_every", 10.0))
    return (law, n_particles, cpp, phi, seed, dt_factor, chi, sample_every, streaming, init,
            log_every)


def run_shear(e1, e2, gamma_dot, *, n_particles, collisions_per_particle, phi=0.01, T_init=None,
              seed=0, rel_error=None, checkpoint=None, checkpoint_every=ckpt.DEFAULT_EVERY,
              **extra):
    """DSMC of the steady uniform shear flow of the dilute (Boltzmann) gas with the step law.

    Parameters (reduced units, see :mod:`granshear`)
    ----------
    e1, e2 : restitution below / above v_c, each in (0, 1]
    gamma_dot : shear rate > 0
    n_particles : simulated particles (>= 2); statistical error ∝ 1/√(N·collisions)
    collisions_per_particle : budget n_particles*collisions_per_particle pair collisions for the
        whole run, transient included (the run stops exactly at the budget); the cap when
        ``rel_error`` is set
    phi : volume fraction, n = 6φ/π
    T_init : initial temperature; None → Grad's steady T at this γ̇ if unique, else ValueError
    seed : non-negative integer; same seed → same result bit for bit
    rel_error : None (run to the budget) or a number in (0, 1): stop once the relative one-sigma
        errors of T* and η* are both at or below it (:class:`granshear.drive.ErrorTarget`,
        checked between kernel chunks); flag ``error_target_not_reached`` if the cap comes first
    checkpoint, checkpoint_every : write the whole state to the file ``checkpoint`` every
        ``checkpoint_every`` seconds (default 300), between chunks, and resume from it, as in
        :func:`granshear.edmd.run_shear` (see :mod:`granshear.checkpoint`)
    extra keywords:
        dt_factor (0.1): Δt = dt_factor / ν_coll(T), in (0, 2]
        chi (1.0): Enskog factor multiplying the collision rate
        streaming ("strang"): "strang" | "lie" | "exact" (see :mod:`granshear.dsmc`)
        sample_every (auto): steps per sample
        init ("grad"): initial velocities Gaussian with Grad's stress at T_init (anisotropic,
            shortens the transient) or "maxwell" (isotropic)
        log_every (10.0): seconds between progress log lines
        keep_trace (False): put the raw :class:`DSMCTrace` in ``result.extra["trace"]``
    """
    drive.check_keywords(extra, _ALLOWED_EXTRA, "dsmc.run_shear")
    rel_error = drive.check_rel_error(rel_error)
    (law, n_particles, cpp, phi, seed, dt_factor, chi, sample_every, streaming, init,
     log_every) = run_options(e1, e2, n_particles, collisions_per_particle, phi, seed, extra)
    gamma_dot = drive.check_range("gamma_dot", gamma_dot, 0.0, 1e6)
    if law.is_elastic and T_init is None:
        raise ValueError("T_init is required for an elastic gas (e1 = e2 = 1): it heats up "
                         "forever under shear and has no steady temperature")
    flags: list[str] = []
    T_grad = None
    if T_init is None:
        T_init = T_grad = _th.unique_temperature(law.e1, law.e2, gamma_dot, phi)
    T_init = check_positive("T_init", T_init)
    init_P = initial_stress(law, T_init, phi, init, flags)
    cp = ckpt.open_run(checkpoint, checkpoint_every, dict(
        engine="dsmc", function="run_shear", e1=law.e1, e2=law.e2, gamma_dot=gamma_dot,
        n_particles=n_particles, collisions_per_particle=cpp, phi=phi, T_init=T_init, seed=seed,
        rel_error=rel_error, dt_factor=dt_factor, chi=chi, streaming=streaming,
        sample_every=sample_every, init=init, keep_trace=bool(extra.get("keep_trace", False))))
    sysm = build(law.e1, law.e2, gamma_dot, n_particles=n_particles, collisions_per_particle=cpp,
                 phi=phi, T_init=T_init, seed=seed, dt_factor=dt_factor, chi=chi,
                 streaming=streaming, sample_every=sample_every, init_P=init_P,
                 log_every=log_every)
    run = ShearRun(sysm, law, gamma_dot, phi, seed, T_init, T_grad, init_P, init, flags,
                   extra.get("keep_trace", False))
    return drive.run(run, rel_error, checkpoint=cp)


# ============================================================================ controlled runs
class ControlledRun(ShearRun):
    """A DSMC :class:`ShearRun` whose shear rate a :mod:`granshear.control` object changes between
    kernel chunks (the kernel reads the rate at every call); the chunks are cut to the
    controller's interval (``control.chunk_time``), and the rate of every sample is recorded."""

    _NOT_STATE = ShearRun._NOT_STATE + ("control",)   # the controller saves itself

    def __init__(self, *args, control=None, **kw):
        super().__init__(*args, **kw)
        self.control = control
        self.gd = np.zeros(self.sys.out.shape[1])

    def advance(self):
        sysm = self.sys
        if sysm.done:
            return drive.BUDGET
        T = sysm.T
        dt = self.control.chunk_time(T, self.gamma_dot)
        sysm.chunk = max(1, int(0.5 * sysm.n_particles * sysm.nu_pref * math.sqrt(T) * dt))
        k0, g = sysm.k, self.gamma_dot
        sysm.advance()
        if sysm.k > self.gd.size:
            self.gd = np.concatenate([self.gd, np.zeros(sysm.out.shape[1] - self.gd.size)])
        self.gd[k0:sysm.k] = g
        return drive.BUDGET if sysm.done else None

    @property
    def time(self) -> float:
        return float(self.sys.fst[0])

    def samples_since(self, i: int):
        from .kernels import C_DT, C_PXX, C_PXY, C_PYY, C_PZZ
        o = self.sys.out[:, i:self.sys.k]
        T = (o[C_PXX] + o[C_PYY] + o[C_PZZ]) / 3.0
        return o[C_DT].copy(), -self.sys.n * o[C_PXY], T

    def set_shear_rate(self, gamma_dot: float) -> None:
        self.gamma_dot = float(gamma_dot)
        self.sys.gamma_dot = float(gamma_dot)

    def gd_series(self):
        return self.gd[:self.sys.k].copy()

    def analyse(self, flags: list) -> dict:
        from granshear.control import gamma_dot_stats
        tr = self.sys.trace()
        gd = self.gd_series()
        a = analyse_shear(tr, gd)
        gamma_dot_stats(a, gd, tr.T, a["flags"])
        flags += a["flags"]
        return a

    def result(self, a: dict):
        gd = self.gd_series()
        self.gamma_dot = float(a["gamma_dot"])       # the references at the mean rate
        g_now = self.sys.gamma_dot
        res = super().result(a)
        self.sys.gamma_dot = g_now
        res.extra["series"] = _decimated_series(self.sys.trace(), gd)
        res.extra["gamma_dot_init"] = res.extra.pop("gamma_dot", None)
        return res


def _setup(who, e1, e2, gamma_dot, n_particles, collisions_per_particle, phi, T_init, seed,
           extra):
    """Checked arguments and a built DSMC System for a controlled run (as :func:`run_shear`)."""
    (law, n_particles, cpp, phi, seed, dt_factor, chi, sample_every, streaming, init,
     log_every) = run_options(e1, e2, n_particles, collisions_per_particle, phi, seed, extra)
    flags: list[str] = []
    init_P = initial_stress(law, T_init, phi, init, flags)
    sysm = build(law.e1, law.e2, gamma_dot, n_particles=n_particles, collisions_per_particle=cpp,
                 phi=phi, T_init=T_init, seed=seed, dt_factor=dt_factor, chi=chi,
                 streaming=streaming, sample_every=sample_every, init_P=init_P,
                 log_every=log_every, progress_desc=f"dsmc {who} e=({law.e1:g},{law.e2:g}) "
                                                    f"N={n_particles}")
    return law, sysm, init_P, init, flags, chi


def run_stress(e1, e2, sigma, *, n_particles, collisions_per_particle, phi=0.01, T_init=None,
               seed=0, rel_error=None, checkpoint=None, checkpoint_every=ckpt.DEFAULT_EVERY,
               **extra):
    """DSMC at an imposed shear stress: the shear rate follows the feedback of
    :class:`granshear.control.StressController` (updated between kernel chunks cut to its
    interval) so that −P_xy* holds at ``sigma``.

    Arguments as :func:`run_shear` with ``sigma`` (the target −P_xy*, in (0, 1e6]) in place of
    gamma_dot; T_init None -> Grad's T at stress sigma; the run starts at gamma_dot_init (None ->
    Grad's steady rate at T_init, on T_init's branch). Further keywords: tau_nu (the
    controller's time constant in units of 1/ν, default 2), gamma_dot_init, and run_shear's.
    Returns a :class:`granshear.control.StressRunResult` (see :func:`granshear.edmd.run_stress`).
    """
    from granshear import control
    from granshear.restitution import StepRestitution
    drive.check_keywords(extra, _ALLOWED_EXTRA + ("tau_nu", "gamma_dot_init"), "dsmc.run_stress")
    rel_error = drive.check_rel_error(rel_error)
    law = StepRestitution(e1, e2)
    phi_c = drive.check_range("phi", phi, 0.0, PHI_MAX, hi_open=True)
    T_init, gd0, _ = control.stress_start(law, sigma, phi_c, T_init,
                                          extra.pop("gamma_dot_init", None))
    ctrl = control.StressController(sigma, law.e1, law.e2, phi_c,
                                    tau_nu=extra.pop("tau_nu", 2.0))
    cp = ckpt.open_run(checkpoint, checkpoint_every, dict(
        engine="dsmc", function="run_stress", e1=law.e1, e2=law.e2, sigma=ctrl.sigma,
        tau_nu=ctrl.tau_nu, gamma_dot_init=gd0, n_particles=n_particles,
        collisions_per_particle=collisions_per_particle, phi=phi_c, T_init=T_init, seed=seed,
        rel_error=rel_error,
        options={k: v for k, v in extra.items() if k not in ("log_every", "progress_desc")}))
    law, sysm, init_P, init, flags, chi = _setup("stress", e1, e2, gd0, n_particles,
                                                 collisions_per_particle, phi, T_init, seed, extra)
    run = ControlledRun(sysm, law, gd0, phi_c, seed, T_init, None, init_P, init, flags,
                        extra.get("keep_trace", False), control=ctrl)
    res = drive.run(run, rel_error, ctrl, checkpoint=cp)
    a = run.analyse([])
    return control.as_stress_result(res, a, ctrl, run.gd_series(), phi_c, chi)


def run_ramp(e1, e2, rate, *, gamma_dot_min, gamma_dot_max, n_particles, kind="log",
             t_settle=1000.0, step=1e-3, collisions_per_particle=None, phi=0.01, T_init=None,
             seed=0, **extra):
    """DSMC under a shear-rate ramp up and back down (arguments and result as
    :func:`granshear.edmd.run_ramp`; keywords run_shear's and ``window``)."""
    from granshear import control
    drive.check_keywords(extra, _ALLOWED_EXTRA + ("window",), "dsmc.run_ramp")
    window = drive.check_range("window", extra.pop("window", 0.005), 0.0, 1.0)
    phi_c = drive.check_range("phi", phi, 0.0, PHI_MAX, hi_open=True)
    from granshear.restitution import StepRestitution
    law0 = StepRestitution(e1, e2)
    e1c, e2c = law0.e1, law0.e2
    proto, T_init, T_jump = control.ramp_start(e1c, e2c, rate, kind, gamma_dot_min,
                                               gamma_dot_max, phi_c, T_init, t_settle, step)
    if collisions_per_particle is None:
        collisions_per_particle = control.ramp_cap(e1c, e2c, proto, phi_c,
                                                   extra.get("chi", 1.0))
    gd0 = proto.gamma_dot_at(0.0)
    law, sysm, init_P, init, flags, chi = _setup("ramp", e1, e2, gd0, n_particles,
                                                 collisions_per_particle, phi, T_init, seed, extra)
    run = ControlledRun(sysm, law, gd0, phi_c, seed, T_init, None, init_P, init, flags, False,
                        control=proto)
    sampling = drive.sample(run, None, proto)
    tr = sysm.trace()
    gd = run.gd_series()
    if sampling.stop != control.RAMP_COMPLETE:
        flags.append(f"stopped:{sampling.stop}")
    return control.make_ramp_result(
        "dsmc", law.e1, law.e2, proto, sysm.n_particles, seed, tr.t, tr.dt, gd, tr.T,
        -tr.P[:, 3] / gd,
        T_jump, phi_c, tr.n_collisions, tr.wall_seconds, flags,
        dict(T_init=T_init, collisions_per_particle_cap=float(collisions_per_particle)), window)
