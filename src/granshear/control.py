"""What a run changes between its samples: a shear-stress controller (:class:`StressController`)
and an up-and-down shear-rate ramp (:class:`RampProtocol`), for both engines through
:func:`granshear.drive.sample` (``control=``), and the analysis of a ramp's loop
(:func:`ramp_jumps`).

The engine side of the interface (both :mod:`granshear.edmd` and :mod:`granshear.dsmc` stress and
ramp runs have it): ``gamma_dot`` (the current shear rate), ``time`` (simulated time at the last
sample end), ``samples_since(i) -> (dt, sigma, T)`` (per-sample duration, shear stress −P_xy* and
T* of samples i, i+1, ...), ``set_shear_rate(gamma_dot)``.

The stress controller
---------------------
Measured: the shear stress σ_m = −P_xy* (kinetic + collisional; EDMD: exact time averages over
each sample) averaged over the samples since the last update, at least τ_c/8 of simulated time
(``interval_fraction``) and at least the engine's ``min_control_dt(T)`` if it has one (the EDMD's
rate change rebuilds its cells and calendar, ~0.2-0.3 collisions per particle of work: it asks
for ``control_every`` = 1 collision per particle (N collisions) between updates, 2/ω ≈ 1.6/ν,
so the discrete integral gain per update is ~0.8; the rebuilds' cost is measured in
benchmarks/bench_stress.py). Acted on: the Lees–Edwards shear rate, through its logarithm x = ln γ̇,

    x ← x − (Δt / τ_c) (σ_m − σ)/σ ,      |Δx| ≤ ``max_step`` per update,

a pure integral controller (no steady offset: the mean of σ_m − σ over the run is zero up to
the final x − x_0 over τ_c). The time constant is τ_c = ``tau_nu`` / ν(T), with ν(T) Grad's
stress relaxation rate of the step law at the measured T (:func:`granshear.theory.nu`).

Why this τ_c. At fixed T the shear stress relaxes to its steady value η(T) γ̇ at the rate ν
(the fast mode of :func:`granshear.theory.stability`); with the controller, a perturbation of
(ln γ̇, P_xy) at frozen T obeys λ² + ν λ + ν/τ_c = 0: damped for any τ_c > 0, critically at
τ_c = 4/ν, oscillating (and ringing in the noise) below. T relaxes much more slowly: under ideal
stress control in (0.80, 0.99) at 1/|λ0| ≈ 130–600 time units (theory.stability, control =
"stress"), against 1/ν ≈ 11–34; under rate control the middle branch grows at up to 4e-4. The
full linearisation (:func:`controlled_stability`: Grad's three moments plus ln γ̇, four
eigenvalues) decides the constant, (0.80, 0.99), leading eigenvalue against the ideal
stress control's (benchmarks/bench_stress.py prints the whole table):

    T*     branch   ideal      tau_nu=1          2                4                 16
    0.08   lower   -7.5e-3   -1.2e-2±4.7e-3i  -6.0e-3±7.2e-3i  -3.1e-3±5.5e-3i  -1.2e-3±2.8e-3i
    0.131  lower   -4.8e-3   -5.8e-3          -9.2e-3±3.4e-3i  -3.9e-3±5.0e-3i  -9.5e-4±2.8e-3i
    0.25   middle  -2.3e-3   -2.5e-3          -2.7e-3          -3.3e-3          -1.3e-3±2.4e-3i
    0.4    middle  -1.7e-3   -1.8e-3          -1.8e-3          -2.0e-3          -1.9e-3±1.9e-3i
    0.7    upper   -1.7e-3   -1.7e-3          -1.7e-3          -1.8e-3          -3.0e-3±9.9e-4i

Every branch is stable for every tau_nu (the controller stabilises the middle branch); a slow
controller (tau_nu >~ 4) couples the T mode to the controller into a slow oscillation on the
lower branch, a fast one (tau_nu <~ 1) lets the fast stress mode ring (|Im| > |Re|) and feeds
more noise into γ̇. ``tau_nu = 2`` (the default) keeps the slow mode within 25% of the ideal
one on the middle and upper branches, damps the fast pair with a damping ratio ~0.8, and is
6–100x faster than the slow mode, so on the slow time scale the controller is the theory's ideal
stress control (:func:`granshear.dynamics.integrate_stress`). The noise: σ_m of one update
interval scatters by ~1/(|P_xy/nT| √N_eff); its integral makes γ̇ fluctuate by
~√(interval/2τ_c) of that; the run's γ̇ mean and error come from the per-sample γ̇ series by the
rules of :mod:`granshear.stats`.

The ramp
--------
:class:`RampProtocol` imposes γ̇(t) of :func:`granshear.dynamics.ramp_profile` (up from
``gamma_dot_min`` to ``gamma_dot_max`` and back at d ln γ̇/dt or dγ̇/dt = ``rate``) after a settling
time at ``gamma_dot_min``, as a staircase: the engine's rate is reset whenever the profile has
moved by ``step`` in ln γ̇ (1e-3 by default: 50x finer than the jump delays of the slowest ramps
in the theory's table), and the run ends when the ramp does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from granshear import theory
from granshear.drive import check_range

RAMP_COMPLETE = "ramp_complete"


# ============================================================================ theory of the loop
def stress_state(e1, e2, sigma, phi=0.01, chi=1.0):
    """Grad's steady state whose shear stress −P_xy* is ``sigma`` (unique: σ(T) grows with T for
    every law checked by :func:`granshear.theory.stability`'s scan); ValueError out of range."""
    from scipy import optimize

    sigma = check_range("sigma", sigma, 0.0, 1e6)

    def f(u):
        return math.log(-float(theory.steady_state(e1, e2, math.exp(u), phi, chi=chi).P_xy) /
                        sigma)

    lo, hi = math.log(1e-8), math.log(1e8)
    if not (f(lo) < 0.0 < f(hi)):
        raise ValueError(f"sigma={sigma!r} is outside the stresses of the steady states of "
                         f"(e1, e2) = ({e1}, {e2}) with 1e-8 < T* < 1e8")
    u = optimize.brentq(f, lo, hi, xtol=1e-14, rtol=1e-14)
    return theory.steady_state(e1, e2, math.exp(u), phi, chi=chi)


def controlled_stability(e1, e2, T, tau_nu, phi=0.01, chi=1.0):
    """Eigenvalues (units v_c/d, sorted by decreasing real part) of Grad's moment equations with
    the shear rate driven by :class:`StressController`'s law dx/dt = −(ν/tau_nu)(σ_m − σ)/σ,
    x = ln γ̇, σ_m = −P_xy, linearised about the steady state of temperature T (any branch).
    State (T, ΔT, P_xy, ln γ̇); ν of the steady state (the controller's ν(T) dependence drops
    out of the linearisation: it multiplies σ_m − σ = 0)."""
    ss = theory.steady_state(e1, e2, float(T), phi, chi=chi)
    T, dT, pxy, gd = float(ss.T), float(ss.dT), float(ss.P_xy), float(ss.gamma_dot)
    J3 = theory.moment_jacobian(e1, e2, T, dT, pxy, gd, control="rate", phi=phi, chi=chi)
    # the right-hand side is linear in gamma_dot: its derivative is exact as a difference
    d1 = np.asarray(theory.moment_rhs(e1, e2, T, dT, pxy, 1.0, phi, chi=chi), dtype=float)
    d0 = np.asarray(theory.moment_rhs(e1, e2, T, dT, pxy, 0.0, phi, chi=chi), dtype=float)
    J = np.zeros((4, 4))
    J[:3, :3] = np.asarray(J3, dtype=float).reshape(3, 3)
    J[:3, 3] = (d1 - d0) * gd                     # d/d ln gamma_dot
    J[3, 2] = -(float(ss.nu) / tau_nu) / pxy      # -(nu/tau)(-dP_xy)/sigma, sigma = -P_xy
    lam = np.linalg.eigvals(J)
    return lam[np.argsort(-lam.real, kind="stable")]


# ============================================================================ the stress controller
class LoopState:
    """state()/restore() of a loop object for checkpoints (granshear.checkpoint): every field."""

    def state(self) -> dict:
        from granshear.checkpoint import capture
        return capture(self)

    def restore(self, state: dict) -> None:
        from granshear.checkpoint import apply
        apply(self, state)


@dataclass
class StressController(LoopState):
    """Integral feedback of ln γ̇ on the measured shear stress (module docstring).

    ``sigma``: the target −P_xy*; ``tau_nu``: τ_c ν (default 2, module docstring); ``max_step``: the largest change of ln γ̇ per update; ``e1, e2, phi``: the law
    whose ν(T) sets τ_c. ``history`` collects (time, gamma_dot, sigma_measured) per update.
    """

    sigma: float
    e1: float
    e2: float
    phi: float = 0.01
    tau_nu: float = 2.0
    max_step: float = 0.05
    interval_fraction: float = 0.125
    i_next: int = 0
    acc_t: float = 0.0
    acc_s: float = 0.0
    acc_T: float = 0.0
    n_updates: int = 0
    history: list = field(default_factory=list)

    def __post_init__(self):
        self.sigma = check_range("sigma", self.sigma, 0.0, 1e6)
        self.tau_nu = check_range("tau_nu", self.tau_nu, 0.0, 1e4)
        self.max_step = check_range("max_step", self.max_step, 0.0, 1.0)

    def tau_c(self, T: float) -> float:
        return self.tau_nu / float(theory.nu(self.e1, self.e2, max(T, 1e-12), self.phi))

    def interval(self, T: float) -> float:
        """Simulated time between two updates at temperature T."""
        return self.interval_fraction * self.tau_c(T)

    def chunk_time(self, T: float, gamma_dot: float) -> float:
        """How far an engine that advances by chunks (the DSMC) should go between updates."""
        return self.interval(T)

    def update(self, engine):
        dt, s, T = engine.samples_since(self.i_next)
        self.i_next += len(dt)
        self.acc_t += float(np.sum(dt))
        self.acc_s += float(np.sum(s * dt))
        self.acc_T += float(np.sum(T * dt))
        if self.acc_t <= 0.0:
            return None
        Tm = self.acc_T / self.acc_t
        wait = self.interval(Tm)
        if hasattr(engine, "min_control_dt"):       # an engine whose rate change costs
            wait = max(wait, engine.min_control_dt(Tm))
        if self.acc_t < wait * (1.0 - 1e-9):
            return None
        sm = self.acc_s / self.acc_t
        dx = -(self.acc_t / self.tau_c(Tm)) * (sm - self.sigma) / self.sigma
        dx = max(-self.max_step, min(self.max_step, dx))
        engine.set_shear_rate(engine.gamma_dot * math.exp(dx))
        self.history.append((float(engine.time), float(engine.gamma_dot), sm))
        self.n_updates += 1
        self.acc_t = self.acc_s = self.acc_T = 0.0
        return None

    def info(self) -> dict:
        return dict(controller="integral on ln gamma_dot", sigma=self.sigma, tau_nu=self.tau_nu,
                    max_step=self.max_step, interval_fraction=self.interval_fraction,
                    n_updates=self.n_updates)


# ============================================================================ the ramp
@dataclass
class RampProtocol(LoopState):
    """γ̇(t) of :func:`granshear.dynamics.ramp_profile` after ``t_settle`` at ``gamma_dot_min``,
    applied whenever it has moved by ``step`` in ln γ̇; ends the run when the ramp is over."""

    kind: str
    rate: float
    gamma_dot_min: float
    gamma_dot_max: float
    t_settle: float = 0.0
    step: float = 1e-3
    n_updates: int = 0

    def __post_init__(self):
        from granshear.dynamics import ramp_profile
        self.t_settle = check_range("t_settle", self.t_settle, 0.0, 1e12, lo_open=False)
        self.step = check_range("step", self.step, 0.0, 1.0)
        self.profile, self.t_turn, self.t_ramp = ramp_profile(self.kind, self.rate,
                                                              self.gamma_dot_min,
                                                              self.gamma_dot_max)

    @property
    def t_end(self) -> float:
        return self.t_settle + self.t_ramp

    def gamma_dot_at(self, t: float) -> float:
        return float(self.profile(min(max(t - self.t_settle, 0.0), self.t_ramp)))

    def sweep_at(self, t):
        """'settle', 'up' or 'down' at each time of ``t``."""
        t = np.asarray(t, dtype=float) - self.t_settle
        return np.where(t < 0.0, "settle", np.where(t <= self.t_turn, "up", "down"))

    def chunk_time(self, T: float, gamma_dot: float) -> float:
        """The time in which the profile moves by ``step`` (the DSMC's chunks)."""
        return self.step / self.rate * (gamma_dot if self.kind == "linear" else 1.0)

    def update(self, engine):
        t = float(engine.time)
        if t >= self.t_end:
            return RAMP_COMPLETE
        g = self.gamma_dot_at(t)
        if abs(math.log(g / engine.gamma_dot)) >= self.step:
            engine.set_shear_rate(g)
            self.n_updates += 1
        return None

    def info(self) -> dict:
        return dict(kind=self.kind, rate=self.rate, gamma_dot_min=self.gamma_dot_min,
                    gamma_dot_max=self.gamma_dot_max, t_settle=self.t_settle, step=self.step,
                    t_turn=self.t_turn + self.t_settle, t_end=self.t_end,
                    n_updates=self.n_updates)


# ============================================================================ the ramp's result
@dataclass
class RampResult:
    """A simulated up-and-down ramp: the loop per sample and the jump shear rates.

    ``t, gamma_dot, T, eta, sweep``: per sample (t its end, γ̇ the sample's, η = −P_xy/γ̇ of the
    sample, the sweep its rate was set in);
    ``loop``: the same block-averaged over windows of ``window`` in ln γ̇ (the noise-reduced loop
    the jumps are read from); ``gamma_dot_jump_up/down``: where the block-averaged T first
    crosses ``T_jump`` (the theory's: √(T_fold,max T_fold,min)) upward on the up sweep, downward on
    the down sweep (NaN: no crossing); ``theory``: :func:`granshear.dynamics.ramp` at the same
    rate and range (its jumps and folds), or its error."""

    engine: str
    e1: float
    e2: float
    kind: str
    rate: float
    n_particles: int
    seed: int
    t: np.ndarray
    gamma_dot: np.ndarray
    T: np.ndarray
    eta: np.ndarray
    sweep: np.ndarray
    loop: dict
    T_jump: float
    gamma_dot_jump_up: float
    gamma_dot_jump_down: float
    theory: dict
    n_collisions: int
    wall_seconds: float
    flags: list
    extra: dict

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        for k in ("t", "gamma_dot", "T", "eta", "sweep"):
            d[k] = np.asarray(d[k]).tolist()
        return d


def block_loop(t, gamma_dot, T, eta, sweep, window=0.005):
    """The loop block-averaged: consecutive samples of one sweep whose ln γ̇ lies within
    ``window`` of the block's first (time-weighted by the sample durations given as ``t``
    differences is not needed: samples have near-equal durations)."""
    out = {k: [] for k in ("t", "gamma_dot", "T", "eta", "sweep", "n")}
    lg = np.log(gamma_dot)
    i, n = 0, len(t)
    while i < n:
        j = i + 1
        while j < n and sweep[j] == sweep[i] and abs(lg[j] - lg[i]) < window:
            j += 1
        sl = slice(i, j)
        out["t"].append(float(np.mean(t[sl])))
        out["gamma_dot"].append(float(np.exp(np.mean(lg[sl]))))
        out["T"].append(float(np.mean(T[sl])))
        out["eta"].append(float(np.mean(eta[sl])))
        out["sweep"].append(str(sweep[i]))
        out["n"].append(j - i)
        i = j
    return out


def ramp_jumps(loop: dict, T_jump: float) -> tuple[float, float]:
    """(γ̇ at the first upward crossing of T_jump on the 'up' sweep, γ̇ at the first downward one
    on the 'down' sweep) of a block-averaged loop, linearly interpolated in ln T; NaN if none."""
    T = np.asarray(loop["T"])
    g = np.asarray(loop["gamma_dot"])
    sw = np.asarray(loop["sweep"])
    res = []
    for name, up in (("up", True), ("down", False)):
        idx = np.nonzero(sw == name)[0]
        u = np.log(T[idx] / T_jump)
        hit = np.nonzero((u[:-1] < 0) & (u[1:] >= 0) if up else (u[:-1] > 0) & (u[1:] <= 0))[0]
        if not hit.size:
            res.append(math.nan)
            continue
        a, b = idx[hit[0]], idx[hit[0] + 1]
        w = -u[hit[0]] / (u[hit[0] + 1] - u[hit[0]])
        res.append(float(math.exp((1 - w) * math.log(g[a]) + w * math.log(g[b]))))
    return res[0], res[1]


def theory_ramp(e1, e2, rate, kind, gamma_dot_min, gamma_dot_max, phi=0.01) -> dict:
    """The time-dependent theory under the same ramp: its jumps and folds (or the error)."""
    from granshear import dynamics
    try:
        r = dynamics.ramp(e1, e2, rate, gamma_dot_min=gamma_dot_min, gamma_dot_max=gamma_dot_max,
                          kind=kind, n_out=401, phi=phi)
    except (ValueError, RuntimeError) as exc:
        return {"error": repr(exc)}
    return dict(T_jump=r.T_jump, gamma_dot_jump_up=r.gamma_dot_jump_up,
                gamma_dot_jump_down=r.gamma_dot_jump_down, gamma_dot_fold_up=r.gamma_dot_fold_up,
                gamma_dot_fold_down=r.gamma_dot_fold_down)


def check_ramp_args(e1, e2, rate, kind, gamma_dot_min, gamma_dot_max, phi):
    """The ramp's T_jump (from the law's folds), after checking the law has two folds; the
    profile arguments are checked by :class:`RampProtocol`."""
    from granshear.sshape import fold_points
    fps = fold_points(e1, e2, phi)
    if len(fps) != 2:
        raise ValueError(f"run_ramp: (e1, e2) = ({e1}, {e2}) has no bistable window; a ramp "
                         f"needs an S-shaped flow curve")
    return math.sqrt(fps[0].T * fps[1].T)


# ============================================================================ stress runs' results
def _stress_result_class():
    from granshear.simresult import ShearRunResult

    @dataclass
    class StressRunResult(ShearRunResult):
        """A stress-controlled run: :class:`granshear.simresult.ShearRunResult`'s attributes
        (``gamma_dot`` the time average of the controlled shear rate over the steady part) plus
        ``gamma_dot_err`` (its one standard error: the γ̇ series follows T slowly, so by
        :func:`granshear.stats.mean_sem_following` on T) and ``sigma`` (the imposed −P_xy*)."""

        gamma_dot_err: float = math.nan
        sigma: float = math.nan

    return StressRunResult


StressRunResult = _stress_result_class()


def stress_start(law, sigma, phi, T_init, gamma_dot_init):
    """(T_init, gamma_dot_init, Grad's state at sigma) of a stress-controlled run: T_init None ->
    Grad's T at the stress sigma; gamma_dot_init None -> Grad's steady γ̇ at T_init (the run then
    starts on the branch of T_init and the controller takes it to sigma). ValueError naming the
    argument, before any work."""
    sigma = check_range("sigma", sigma, 0.0, 1e6)
    if law.is_elastic:
        raise ValueError("run_stress needs an inelastic gas: an elastic one (e1 = e2 = 1) has no "
                         "steady state at any imposed stress")
    ss = stress_state(law.e1, law.e2, sigma, phi)
    if T_init is None:
        T_init = float(ss.T)
    T_init = check_range("T_init", T_init, 0.0, 1e12)
    if gamma_dot_init is None:
        gamma_dot_init = float(theory.steady_state(law.e1, law.e2, T_init, phi).gamma_dot)
    gamma_dot_init = check_range("gamma_dot_init", gamma_dot_init, 0.0, 1e6)
    return T_init, gamma_dot_init, ss


def stress_extras(an: dict | None, ctrl: StressController, gd_series, phi, chi=1.0) -> dict:
    """The controller's record and the comparison with Grad's state at the imposed stress
    (Boltzmann, and with the collision rates scaled by ``chi``)."""
    ex = {"control": ctrl.info(), "gamma_dot_first": float(gd_series[0]) if len(gd_series)
          else math.nan, "gamma_dot_last": float(gd_series[-1]) if len(gd_series) else math.nan}
    if an is None:
        return ex
    ex["sigma_measured"] = -an["P_xy"]
    ex["sigma_measured_err"] = an["P_xy_err"]
    for tag, c in (("grad_at_sigma", 1.0), ("grad_at_sigma_chi", chi)):
        try:
            g = stress_state(ctrl.e1, ctrl.e2, ctrl.sigma, phi, chi=c)
        except (ValueError, RuntimeError) as exc:
            ex[tag] = {"error": repr(exc)}
            continue
        st = dict(chi=c, T=float(g.T), gamma_dot=float(g.gamma_dot), eta=float(g.eta),
                  dT=float(g.dT))
        for q in ("T", "gamma_dot", "eta"):
            st[f"ratio_{q}"] = an[q] / st[q]
            st[f"ratio_{q}_err"] = an[q + "_err"] / st[q]
        ex[tag] = st
    return ex


def as_stress_result(res, an: dict | None, ctrl: StressController, gd_series, phi, chi=1.0):
    """The engine's :class:`ShearRunResult` as a :class:`StressRunResult`."""
    from dataclasses import fields
    out = StressRunResult(**{f.name: getattr(res, f.name) for f in fields(res)})
    out.sigma = ctrl.sigma
    if an is not None:
        out.gamma_dot = float(an["gamma_dot"])
        out.gamma_dot_err = float(an["gamma_dot_err"])
    out.extra.update(stress_extras(an, ctrl, gd_series, phi, chi))
    return out


def gamma_dot_stats(an: dict, gd, T, flags: list) -> None:
    """The steady mean and error of the controlled shear rate into ``an`` (its slow part follows
    T: :func:`granshear.stats.mean_sem_following`, with the analysis' relaxation floor)."""
    from granshear.stats import mean_sem_following
    sl = slice(int(an["i0"]), None)
    an["gamma_dot"], an["gamma_dot_err"] = mean_sem_following(
        np.asarray(gd)[sl], np.asarray(T)[sl], an["T_err"], flags, "gamma_dot",
        an["tau_floor_samples"])


# ============================================================================ ramp runs
def ramp_start(e1, e2, rate, kind, gamma_dot_min, gamma_dot_max, phi, T_init, t_settle, step):
    """Checked ramp arguments -> (protocol, T_init, T_jump); T_init None -> Grad's lower-branch T
    at gamma_dot_min."""
    T_jump = check_ramp_args(e1, e2, rate, kind, gamma_dot_min, gamma_dot_max, phi)
    proto = RampProtocol(kind, rate, gamma_dot_min, gamma_dot_max, t_settle=t_settle, step=step)
    if T_init is None:
        T_init = float(theory.temperatures_at(e1, e2, gamma_dot_min, phi)[0])
    T_init = check_range("T_init", T_init, 0.0, 1e12)
    return proto, T_init, T_jump


def ramp_cap(e1, e2, proto: RampProtocol, phi, chi=1.0, margin=1.5) -> float:
    """A collisions-per-particle cap for a ramp: the ramp's duration times the collision frequency
    on Grad's hottest state in its range (upper branch at gamma_dot_max), times ``margin``."""
    T_hot = float(np.max(theory.temperatures_at(e1, e2, proto.gamma_dot_max, phi)))
    return margin * proto.t_end * float(theory.collision_frequency(T_hot, phi, chi))


def make_ramp_result(engine, e1, e2, proto: RampProtocol, n_particles, seed, t, dt, gd, T, eta,
                     T_jump, phi, n_collisions, wall_seconds, flags, extra, window=0.005):
    """A :class:`RampResult` from the per-sample series (``t`` at the sample ends, ``dt`` their
    durations); a sample's sweep is the protocol's at its start (when its rate was set); the loop
    without the settling part."""
    t, dt, gd, T, eta = (np.asarray(a, dtype=float) for a in (t, dt, gd, T, eta))
    sweep = proto.sweep_at(t - dt)
    on = sweep != "settle"
    loop = block_loop(t[on], gd[on], T[on], eta[on], sweep[on], window)
    up, down = ramp_jumps(loop, T_jump) if len(loop["T"]) > 1 else (math.nan, math.nan)
    # complete when the recorded samples reach the ramp's end within one sample: the DSMC's clock
    # (which ends the ramp) runs on through the part of a sample not yet recorded
    if not (t.size and t[-1] + dt[-1] >= proto.t_end * (1 - 1e-9)):
        flags = flags + ["ramp_incomplete"]
    ex = dict(extra, protocol=proto.info(), window=window, phi=phi)
    return RampResult(engine=engine, e1=e1, e2=e2, kind=proto.kind, rate=proto.rate,
                      n_particles=n_particles, seed=seed, t=t, gamma_dot=gd, T=T, eta=eta,
                      sweep=sweep, loop=loop, T_jump=T_jump, gamma_dot_jump_up=up,
                      gamma_dot_jump_down=down,
                      theory=theory_ramp(e1, e2, proto.rate, proto.kind, proto.gamma_dot_min,
                                         proto.gamma_dot_max, phi),
                      n_collisions=int(n_collisions), wall_seconds=float(wall_seconds),
                      flags=list(flags), extra=ex)


# ============================================================================ jumps over seeds
def jump_statistics(values) -> dict:
    """Mean, standard deviation and standard error over seeds of one jump shear rate (NaN
    entries, sweeps that did not jump, are counted in ``n_missing`` and left out)."""
    v = np.asarray(values, dtype=float)
    ok = v[np.isfinite(v)]
    n = int(ok.size)
    sd = float(np.std(ok, ddof=1)) if n > 1 else math.nan
    return dict(mean=float(np.mean(ok)) if n else math.nan, sd=sd,
                sem=sd / math.sqrt(n) if n > 1 else math.nan, n=n,
                n_missing=int(v.size - n))


def extrapolate_fold(rates, gamma_dot_jump, err=None, exponent=2.0 / 3.0) -> dict:
    """The quasi-static limit of jump shear rates measured at several ramp rates.

    Near a saddle-node fold a ramp at rate r overshoots by a delay ∝ r^(2/3) (the theory's
    table, :func:`granshear.dynamics.ramp`), so ln γ̇_jump = ln γ̇_fold + c r^exponent; fitted by
    weighted least squares (weights 1/err² of ln γ̇_jump when ``err`` (of γ̇_jump) is given, else
    equal). Returns the fold, its one standard error (from the fit's covariance, scaled by the
    reduced χ² when that exceeds 1, and NaN with two rates and no errors), c, and the reduced χ².
    Needs at least two rates; ValueError otherwise."""
    r = np.asarray(rates, dtype=float)
    g = np.asarray(gamma_dot_jump, dtype=float)
    if r.shape != g.shape or r.ndim != 1:
        raise ValueError("extrapolate_fold: rates and gamma_dot_jump must be 1-d of one length")
    e = np.full(r.shape, math.nan) if err is None else np.asarray(err, dtype=float)
    ok = np.isfinite(r) & np.isfinite(g) & (r > 0) & (g > 0)
    if err is not None:
        ok &= np.isfinite(e) & (e > 0)
    if ok.sum() < 2:
        raise ValueError(f"extrapolate_fold: needs jump shear rates at >= 2 ramp rates, got "
                         f"{int(ok.sum())}")
    x, y = r[ok] ** exponent, np.log(g[ok])
    w = np.ones_like(x) if err is None else (g[ok] / e[ok]) ** 2
    A = np.column_stack([np.ones_like(x), x])
    cov = np.linalg.inv(A.T @ (A * w[:, None]))
    coef = cov @ (A.T @ (w * y))
    dof = int(ok.sum()) - 2
    chi2 = float(np.sum(w * (y - A @ coef) ** 2))
    red = chi2 / dof if dof > 0 else math.nan
    if err is None:
        scale = red if dof > 0 else math.nan
    else:
        scale = max(red, 1.0) if dof > 0 else 1.0
    fold = float(math.exp(coef[0]))
    return dict(gamma_dot_fold=fold, gamma_dot_fold_err=fold * math.sqrt(cov[0, 0] * scale),
                c=float(coef[1]), reduced_chi2=red, n_rates=int(ok.sum()), exponent=exponent)
