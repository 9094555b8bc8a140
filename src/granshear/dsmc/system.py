"""The DSMC state and its driver: :class:`System` (like :class:`granshear.edmd.System`).

A System holds N peculiar velocities, the random-number state, the clocks and the sample table
that :func:`granshear.dsmc.kernels.advance` fills; :meth:`System.advance` runs the kernel by
chunks of collisions (the trajectory does not depend on the chunking: the kernel keeps its state
between calls and returns only at step ends) and :meth:`System.trace` returns the samples so far
as a :class:`DSMCTrace`. :func:`simulate` is a whole run to its collision budget.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from granshear.drive import budget_of, check_int, check_range
from granshear.progress import Progress
from granshear.restitution import StepRestitution, check_positive

from . import kernels as K
from .theory_refs import number_density

PHI_MAX = math.pi / (3.0 * math.sqrt(2.0))  # close packing; the Boltzmann limit wants φ ≪ 1
SQRT_PI = math.sqrt(math.pi)
STREAMING_MODES = K.STREAMING_MODES


# ============================================================================ validation
def check_common(e1, e2, n_particles, collisions_per_particle, phi, seed, dt_factor, chi,
                 streaming, sample_every):
    """The arguments every DSMC run takes, checked (ValueError naming the argument)."""
    law = StepRestitution(e1, e2)  # raises ValueError naming e1 / e2 and (0, 1]
    n_particles = check_int("n_particles", n_particles, 2, 10**9)
    cpp = check_range("collisions_per_particle", collisions_per_particle, 0.0, 1e9)
    phi = check_range("phi", phi, 0.0, PHI_MAX, hi_open=True)
    seed = check_int("seed", seed, 0, 2**63 - 1)
    dt_factor = check_range("dt_factor", dt_factor, 0.0, 2.0)
    chi = check_range("chi", chi, 0.0, 1e3)
    if streaming not in STREAMING_MODES:
        raise ValueError(f"streaming must be one of {sorted(STREAMING_MODES)}, got {streaming!r}")
    if sample_every is not None:
        sample_every = check_int("sample_every", sample_every, 1)
    budget = budget_of(n_particles, cpp)
    return law, n_particles, cpp, phi, seed, dt_factor, chi, sample_every, budget


# ============================================================================ the trace
@dataclass
class DSMCTrace:
    """Raw time series of one run (one entry per sampling interval, the state at its end)."""

    t: np.ndarray          # time at the end of the interval
    dt: np.ndarray         # length of the interval
    P: np.ndarray          # (k, 4): P_xx, P_yy, P_zz, P_xy  (= n <V_a V_b>)
    n_coll: np.ndarray     # collisions in the interval
    n_above: np.ndarray    # ... with v_n > v_c
    e_loss: np.ndarray     # energy dissipated in the interval (sum over collisions)
    n_cand: np.ndarray     # collision candidates
    M4: np.ndarray         # <V^4> at the end of the interval
    T_dt: np.ndarray       # ∫ T dt over the interval (trapezoid per step)
    n_particles: int
    n: float               # number density
    T0: float
    P0: np.ndarray
    n_collisions: int
    n_steps: int
    wall_seconds: float
    V_final: np.ndarray = None   # (N, 3) peculiar velocities at the end
    M4_0: float = math.nan       # <V^4> at t = 0
    params: dict = field(default_factory=dict)

    @property
    def T(self):
        return (self.P[:, 0] + self.P[:, 1] + self.P[:, 2]) / (3.0 * self.n)

    @property
    def a2(self):
        """Kurtosis excess of the speed distribution: <V^4> / (15 T²) − 1 (T here per mass)."""
        return self.M4 / (15.0 * (self.T) ** 2) - 1.0

    @property
    def zeta_series(self):
        return self.e_loss / (1.5 * self.n_particles * self.T_dt)

    @property
    def collision_frequency_series(self):
        return 2.0 * self.n_coll / (self.n_particles * self.dt)


# ============================================================================ the state
class System:
    """N DSMC particles at shear rate ``gamma_dot``, their RNG, clocks and sample table.

    Arguments as :func:`simulate` (validated there); ``budget`` is the collision count at which
    the run ends (the last step is cut at that very collision).
    """

    def __init__(self, law, gamma_dot, *, n_particles, cpp, budget, phi, T_init, seed, dt_factor,
                 chi, streaming, sample_every, init_P=None, progress_desc=None, log_every=10.0):
        n = number_density(phi)
        if init_P is None:
            C = np.eye(3) * T_init
        else:
            C = np.asarray(init_P, dtype=float)
            if C.shape != (3, 3) or not np.allclose(C, C.T):
                raise ValueError("init_P must be a symmetric 3x3 matrix (P/n)")
            C = C * (T_init / (np.trace(C) / 3.0))
        try:
            chol = np.linalg.cholesky(C)
        except np.linalg.LinAlgError:
            raise ValueError("init_P must be positive definite") from None
        steps_est = 2.0 * cpp / dt_factor + 16
        if sample_every is None:
            sample_every = max(1, int(math.ceil(steps_est / 200_000)))
        cap = int(steps_est / sample_every * 1.25) + 64
        self.law, self.gamma_dot, self.n, self.n_particles = law, float(gamma_dot), n, n_particles
        self.budget, self.sample_every = budget, sample_every
        self.dt_factor, self.mode = dt_factor, STREAMING_MODES[streaming]
        self.s = K.seed_state(seed)
        self.t0 = time.perf_counter()
        V = K.init_velocities(self.s, n_particles, chol)
        # exact initial temperature T_init (the Gaussian draw is rescaled)
        T_drawn = float(np.mean(np.sum(V * V, axis=1)) / 3.0)
        V *= math.sqrt(T_init / T_drawn)
        self.V = V
        self.P0 = n * (V.T @ V) / n_particles
        self.M4_0 = float(np.mean(np.sum(V * V, axis=1) ** 2))
        self.T0 = float(np.trace(self.P0) / (3 * n))
        self.tl = np.zeros(n_particles)
        self.out = np.zeros((K.N_COLS, cap))
        self.fst = np.zeros(8)
        self.ist = np.zeros(8, dtype=np.int64)
        self.fst[2] = self.T0
        self.rate_pref = chi * math.pi * n * (n_particles - 1) / 2.0
        self.nu_pref = 4.0 * chi * n * SQRT_PI
        desc = progress_desc or (f"dsmc e=({law.e1:g},{law.e2:g}) gd={gamma_dot:g} "
                                 f"N={n_particles}")
        self.prog = Progress(budget, desc, unit="coll", log_every=log_every)
        # collisions per kernel call: the granularity of progress lines and of the error target's
        # checks (not of the trajectory: the kernel returns at step ends and resumes seamlessly);
        # 5 % of the collisions so far (the checks come every 15 %), at least 20 N, at most 2e5
        self.chunk_min, self.chunk_max = 20 * n_particles, 200_000
        self.chunk_fixed = 0          # > 0: every chunk this long (controlled runs set it)
        self.k = 0
        self.wall_seconds = math.nan
        self.params = dict(e1=law.e1, e2=law.e2, gamma_dot=float(gamma_dot),
                           n_particles=n_particles, collisions_per_particle=cpp, phi=phi,
                           T_init=T_init, seed=seed, dt_factor=dt_factor, chi=chi,
                           streaming=streaming, sample_every=sample_every,
                           rng="xoshiro256** seeded by numpy SeedSequence([seed, 0])")

    @property
    def done(self) -> bool:
        """True once the collision budget is reached."""
        return bool(self.ist[6])

    @property
    def n_collisions(self) -> int:
        return int(self.ist[0])

    @property
    def T(self) -> float:
        """The current temperature."""
        return float(self.fst[2])

    @property
    def chunk(self) -> int:
        """Collisions of the next :meth:`advance`: 5 % of those so far (within [chunk_min,
        chunk_max]), or ``chunk_fixed`` when a controller cuts the chunks to its interval."""
        if self.chunk_fixed > 0:
            return self.chunk_fixed
        return max(self.chunk_min, min(self.chunk_max, int(self.ist[0]) // 20))

    @chunk.setter
    def chunk(self, n: int) -> None:
        self.chunk_fixed = max(1, int(n))

    def advance(self) -> None:
        """One chunk of ~``self.chunk`` collisions (to a step end), or to the budget."""
        if self.k >= self.out.shape[1]:
            self.out = np.concatenate([self.out, np.zeros((K.N_COLS, self.out.shape[1]))], axis=1)
        ist, fst = self.ist, self.fst
        self.k = K.advance(self.V, self.tl, self.s, self.law.params, self.gamma_dot,
                           self.rate_pref, self.nu_pref, self.dt_factor, self.mode, self.budget,
                           min(self.budget, int(ist[0]) + self.chunk), self.sample_every, fst,
                           ist, self.out, self.k)
        self.prog.update(int(ist[0]), T=float(fst[2]), t=float(fst[0]))
        if not np.isfinite(fst[2]) or fst[2] <= 0:
            raise FloatingPointError(f"DSMC temperature became {fst[2]} (bug)")

    def finish(self) -> None:
        """Stop the clock and close the progress log."""
        self.wall_seconds = time.perf_counter() - self.t0
        self.prog.close(T=float(self.fst[2]), t=float(self.fst[0]))

    def trace(self) -> DSMCTrace:
        """The samples so far (copies) with the run's bookkeeping."""
        o = self.out[:, :self.k]
        P = self.n * o[[K.C_PXX, K.C_PYY, K.C_PZZ, K.C_PXY]].T
        return DSMCTrace(t=o[K.C_T].copy(), dt=o[K.C_DT].copy(), P=P, n_coll=o[K.C_NCOLL].copy(),
                         n_above=o[K.C_NABOVE].copy(), e_loss=o[K.C_ELOSS].copy(),
                         n_cand=o[K.C_NCAND].copy(), M4=o[K.C_M4].copy(),
                         T_dt=o[K.C_TDT].copy(), n_particles=self.n_particles, n=self.n,
                         T0=self.T0, P0=self.P0, n_collisions=int(self.ist[0]),
                         n_steps=int(self.ist[1]), wall_seconds=self.wall_seconds,
                         V_final=self.V, M4_0=self.M4_0, params=self.params)


def build(e1, e2, gamma_dot, *, n_particles, collisions_per_particle, phi=0.01, T_init=1.0,
          seed=0, dt_factor=0.1, chi=1.0, streaming="strang", sample_every=None, init_P=None,
          progress_desc=None, log_every=10.0) -> System:
    """A validated :class:`System` (arguments as :func:`simulate`), ready to advance."""
    law, n_particles, cpp, phi, seed, dt_factor, chi, sample_every, budget = check_common(
        e1, e2, n_particles, collisions_per_particle, phi, seed, dt_factor, chi, streaming,
        sample_every)
    gamma_dot = check_range("gamma_dot", gamma_dot, 0.0, 1e6, lo_open=False)
    T_init = check_positive("T_init", T_init)
    return System(law, gamma_dot, n_particles=n_particles, cpp=cpp, budget=budget, phi=phi,
                  T_init=T_init, seed=seed, dt_factor=dt_factor, chi=chi, streaming=streaming,
                  sample_every=sample_every, init_P=init_P, progress_desc=progress_desc,
                  log_every=log_every)


def simulate(e1, e2, gamma_dot, *, n_particles, collisions_per_particle, phi=0.01, T_init=1.0,
             seed=0, dt_factor=0.1, chi=1.0, streaming="strang", sample_every=None,
             init_P=None, progress_desc=None, log_every=10.0) -> DSMCTrace:
    """Run the DSMC for n_particles*collisions_per_particle collisions and return the raw trace.

    ``init_P``: optional initial pressure tensor per density (3x3, P/n), default isotropic T_init.
    ``gamma_dot`` = 0 is homogeneous cooling. Inputs are validated (ValueError).
    """
    sysm = build(e1, e2, gamma_dot, n_particles=n_particles,
                 collisions_per_particle=collisions_per_particle, phi=phi, T_init=T_init,
                 seed=seed, dt_factor=dt_factor, chi=chi, streaming=streaming,
                 sample_every=sample_every, init_P=init_P, progress_desc=progress_desc,
                 log_every=log_every)
    while not sysm.done:
        sysm.advance()
    sysm.finish()
    return sysm.trace()
