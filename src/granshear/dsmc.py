"""Direct simulation Monte Carlo (DSMC) of the homogeneous uniform shear flow: the Boltzmann
equation of the paper, Eq. (Boltzmann), solved stochastically (units m = d = v_c = 1, see
:mod:`granshear`).

Model
-----
N simulated particles carry peculiar velocities V only (the state is spatially homogeneous). They
represent a gas of number density n = 6φ/π, i.e. a volume V = N/n; the pair collision rate is
the hard-sphere Boltzmann rate χ n d² ∫dk̂ Θ(V12·k̂)(V12·k̂) = χ π d² |V12| per pair per volume
(χ = 1: Boltzmann; an Enskog factor χ > 1 only scales the rate, no collisional transfer).

One time step Δt = ``dt_factor`` / ν_coll(T), ν_coll = 4 χ n √(π T) (collisions per particle per
unit time of a Maxwellian at the current T), so a step carries ≈ N·dt_factor/2 collisions whatever
T does during the transient. Three ways of combining free flight and collisions (``streaming``):

``"strang"`` (default)
    half a step of free flight, the collisions of a step, half a step of free flight (Strang
    splitting: time-step error O(Δt²)).
``"lie"``
    a whole step of free flight, then the collisions (first-order splitting, O(Δt)).
``"exact"``
    each collision candidate has its own time inside the step and the two particles are streamed
    to it exactly just before they are tested (lazy streaming with per-particle clocks), then all
    are brought to the end of the step. No splitting at all: Δt only sets the sampling.

Free flight is the exact solution of ∂f/∂t − γ̇ V_y ∂f/∂V_x = 0: V_x → V_x − γ̇ τ V_y.

Collisions: Bird's time counter with a majorant. Each candidate pair (i, j) is drawn uniformly,
"costs" the time 1/R with R = χ π n (N−1) g_max / 2, and is accepted with probability
|V_ij| / g_max. g_max = 2 max_i |V_i| (an exact bound: |V_i − V_j| <= |V_i| + |V_j|) is
recomputed in every step's pass over the particles and raised on the fly after every collision
(and, for ``"exact"``, includes the growth of |V| by streaming within the step), so the
acceptance probability never exceeds 1 and there is no majorant bias. The collision vector k̂ of
an accepted pair is drawn with density ∝ Θ(V_ij·k̂)(V_ij·k̂) (cosine law about V_ij, sampled
exactly as k̂ = (ĝ + w)/|ĝ + w| with w uniform on the unit sphere); together with the acceptance
|V_ij|/g_max this is the Boltzmann collision rule Θ(V12·k̂)(V12·k̂) d² dk̂. The restitution is
e(v_n) of :mod:`granshear.restitution` (``e_step`` with ``StepRestitution.params``) at
v_n = V_ij·k̂, and V_i −= (1+e)/2 v_n k̂, V_j += (1+e)/2 v_n k̂, which conserves momentum to
rounding.

Random numbers: xoshiro256** in the kernels, seeded from ``numpy.random.SeedSequence(seed)``
(the whole run, including the initial velocities, is drawn from it), so a seed gives the same
result bit for bit (on the same machine / compiler; the kernels are compiled with numba's default
``fastmath=False``).

Observables
-----------
Sampled at the end of every ``sample_every`` steps: P_αβ = n <V_α V_β> (kinetic only — this is
the dilute Boltzmann limit; P_xy_collisional = 0), T = P_aa/3n, ΔT = (P_xx − P_yy)/n,
η = −P_xy/γ̇, P_yy − P_zz, <V^4> (→ a2), and over each sampling interval the collisions, those
with v_n > v_c, the energy dissipated and the simulated time, from which the collision frequency
per particle, the fraction above v_c and the measured cooling rate ζ = (energy lost per unit
time)/(N · 3T/2) follow.

Steady state and error bars
---------------------------
The transient ends at the latest MSER-5 truncation point (:func:`granshear.stats.detect_transient`)
of T, η and ΔT; averages are over the rest. Errors: Flyvbjerg–Petersen blocking
(:func:`granshear.stats.blocking_sem`); when it has no plateau (flag ``error_not_converged``),
the larger of it and block averages (:func:`granshear.stats.block_average`) with blocks longer
than twice the physical relaxation time of T at fixed γ̇, 1/(2 s ζ) with s = d ln γ̇ / d ln T
(s = 1/2 at constant e; small near the folds of the S-shape, where T relaxes slowly), and for
T and ΔT also σ √(2τ/n) (:func:`granshear.stats.mean_sem`, shared with the EDMD). The stresses
η, P_xy, P_yy − P_zz follow T slowly under fast noise: their error is that of their regression on
T plus the residual's (:func:`granshear.stats.mean_sem_following`). Runs whose steady part spans fewer than 50 integrated
autocorrelation times of T are flagged ``short_run`` (their error bars are too small by up to
~2x). Runs flagged ``not_steady`` drifted (MSER optimum in the second half, or a drift z > 4).

Measured accuracy (benchmarks/bench_dsmc.py; numbers in the final report of the engine)
-------------------------------------------------------------------------------------------
Strang splitting at the default dt_factor = 0.1: time-step error ≈ 0.03 % (T*) and 0.07 % (η*)
at e = 0.8, ≈ 0.1 % on the upper branch of (0.8, 0.99); Lie splitting: −3.5 % in η* at 0.1.
Finite-N bias ≈ −1.2/N (relative) in T*. Speed 3–5·10⁶ collisions/s on one core.

Public API
----------
:func:`run_shear`      steady uniform shear flow → :class:`granshear.simresult.ShearRunResult`
:func:`run_cooling`    homogeneous cooling (γ̇ = 0) → :class:`CoolingResult` (Haff's law)
:func:`simulate`       the raw engine: time series of one run (:class:`DSMCTrace`)
:func:`haff_T`         Haff's law T0/(1 + ζ0 t/2)²
:func:`zeta_theory`    ζ(T) of the step law for a Maxwellian (the theory's ζ)
:func:`extrapolate_dt` weighted fit of results at several dt_factor and the value at Δt → 0
:func:`dt_scan`        run_shear at several dt_factor + extrapolation
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
from numba import njit

from . import theory as _th
from .progress import Progress
from .restitution import StepRestitution, check_positive, e_step
from .simresult import ShearRunResult
from .stats import (drift_z, integrated_autocorrelation_time, ratio_sem, relaxation_floor,
                    steady_means, steady_start)

STREAMING_MODES = {"lie": 0, "strang": 1, "exact": 2}
PHI_MAX = math.pi / (3.0 * math.sqrt(2.0))  # close packing; the Boltzmann limit wants φ ≪ 1
SQRT_PI = math.sqrt(math.pi)

# columns of the sample table written by the kernel
C_T, C_DT, C_PXX, C_PYY, C_PZZ, C_PXY, C_NCOLL, C_NABOVE, C_ELOSS, C_NCAND, C_M4, C_TDT = range(12)
N_COLS = 12


# ============================================================================ random numbers
@njit(cache=True, inline="always")
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@njit(cache=True)
def _next_u64(s):
    """xoshiro256** (Blackman & Vigna): next 64-bit output, state ``s`` (uint64[4]) updated."""
    s0 = s[0]
    s1 = s[1]
    s2 = s[2]
    s3 = s[3]
    result = _rotl(s1 * np.uint64(5), 7) * np.uint64(9)
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    s[0] = s0
    s[1] = s1
    s[2] = s2
    s[3] = s3
    return result


@njit(cache=True)
def _uniform(s):
    """Uniform double in [0, 1) with 53 random bits."""
    return np.float64(_next_u64(s) >> np.uint64(11)) * 1.1102230246251565e-16


@njit(cache=True)
def _normal_pair(s):
    """Two independent standard normals (Box–Muller)."""
    u1 = 1.0 - _uniform(s)  # (0, 1]
    u2 = _uniform(s)
    r = math.sqrt(-2.0 * math.log(u1))
    return r * math.cos(2.0 * math.pi * u2), r * math.sin(2.0 * math.pi * u2)


@njit(cache=True)
def _unit_vector(s):
    """Uniform on the unit sphere (Marsaglia 1972)."""
    while True:
        a = 2.0 * _uniform(s) - 1.0
        b = 2.0 * _uniform(s) - 1.0
        q = a * a + b * b
        if q < 1.0:
            break
    f = 2.0 * math.sqrt(1.0 - q)
    return a * f, b * f, 1.0 - 2.0 * q


def _seed_state(seed: int, stream: int = 0) -> np.ndarray:
    st = np.random.SeedSequence([int(seed), int(stream)]).generate_state(4, dtype=np.uint64)
    if not st.any():  # the all-zero state is the one forbidden state of xoshiro
        st[0] = np.uint64(1)
    return st


# ============================================================================ kernels
@njit(cache=True)
def _init_velocities(s, n_particles, chol):
    """Gaussian velocities with covariance L L^T (``chol`` lower-triangular 3x3), zero mean."""
    V = np.empty((n_particles, 3))
    z = np.empty(3)
    for i in range(n_particles):
        z[0], z[1] = _normal_pair(s)
        z[2], _ = _normal_pair(s)
        for a in range(3):
            acc = 0.0
            for b in range(a + 1):
                acc += chol[a, b] * z[b]
            V[i, a] = acc
    for a in range(3):
        m = 0.0
        for i in range(n_particles):
            m += V[i, a]
        m /= n_particles
        for i in range(n_particles):
            V[i, a] -= m
    return V


@njit(cache=True)
def _stream_all(V, tl, tau, gd, bound_tau, lazy, mom):
    """One pass over the particles: exact free flight V_x −= γ̇ τ_i V_y with τ_i = ``tau`` (or
    ``tau − tl[i]`` and then tl[i] = 0 when ``lazy``), the moments of the streamed velocities into
    ``mom`` (<Vx>, <Vy>, <Vz>, central <VxVx>, <VyVy>, <VzVz>, <VxVy>, <V^4>; the mean is zero
    but for rounding, so <V^4> is taken about 0), and the return value
    max_i [(|V_x| + γ̇ bound_tau |V_y|)² + V_y² + V_z²], the squared speed bound over the next
    ``bound_tau`` of streaming."""
    n = V.shape[0]
    vmax2 = 0.0
    gb = abs(gd) * bound_tau
    sx = 0.0
    sy = 0.0
    sz = 0.0
    sxx = 0.0
    syy = 0.0
    szz = 0.0
    sxy = 0.0
    s4 = 0.0
    for i in range(n):
        vy = V[i, 1]
        vz = V[i, 2]
        if lazy:
            vx = V[i, 0] - gd * (tau - tl[i]) * vy
            tl[i] = 0.0
        else:
            vx = V[i, 0] - gd * tau * vy
        V[i, 0] = vx
        b = abs(vx) + gb * abs(vy)
        b2 = b * b + vy * vy + vz * vz
        if b2 > vmax2:
            vmax2 = b2
        sx += vx
        sy += vy
        sz += vz
        sxx += vx * vx
        syy += vy * vy
        szz += vz * vz
        sxy += vx * vy
        v2 = vx * vx + vy * vy + vz * vz
        s4 += v2 * v2
    mx = sx / n
    my = sy / n
    mz = sz / n
    mom[0] = mx
    mom[1] = my
    mom[2] = mz
    mom[3] = sxx / n - mx * mx
    mom[4] = syy / n - my * my
    mom[5] = szz / n - mz * mz
    mom[6] = sxy / n - mx * my
    mom[7] = s4 / n
    return vmax2


@njit(cache=True)
def _advance(V, tl, s, law, gd, rate_pref, nu_pref, dt_factor, mode, coll_stop, coll_chunk,
             sample_every, fst, ist, out, k_out):
    """Run steps until ``coll_chunk`` collisions (return at a step end) or ``coll_stop`` (stop at
    that very collision; the last step is shortened to it), or until ``out`` is full.

    fst (float64[8]): t, tau (time counter of the next candidate within the step), T (current),
        acc_dt, acc_eloss, acc_Tdt, vmax2 (majorant², used between calls), unused
    ist (int64[8]): n_coll, n_steps, acc_ncoll, acc_nabove, acc_ncand, acc_steps, done, unused
    out (float64[N_COLS, cap]): samples; k_out the next free column. Returns the new k_out.
    """
    e1 = law[0]
    e2 = law[1]
    vc = law[2]
    n = V.shape[0]
    cap = out.shape[1]
    mom = np.empty(8)
    t = fst[0]
    tau = fst[1]
    T = fst[2]
    while ist[6] == 0 and ist[0] < coll_chunk and k_out < cap:
        dt = dt_factor / (nu_pref * math.sqrt(T))
        T_start = T
        # --- free flight before the collisions (and the majorant for them)
        if mode == 0:
            vmax2 = _stream_all(V, tl, dt, gd, 0.0, False, mom)
        elif mode == 1:
            vmax2 = _stream_all(V, tl, 0.5 * dt, gd, 0.0, False, mom)
        else:  # particles are synchronised at the step start (tl = 0)
            vmax2 = _stream_all(V, tl, 0.0, gd, dt, False, mom)
        gmax = 2.0 * math.sqrt(vmax2)
        gmax2 = gmax * gmax
        # --- collisions: Bird's time counter, tau runs over [0, dt)
        ncoll = 0
        nabove = 0
        ncand = 0
        eloss = 0.0
        t_cut = -1.0
        while tau < dt:
            i = int(_uniform(s) * n)
            j = int(_uniform(s) * (n - 1))
            if j >= i:
                j += 1
            ncand += 1
            tau_c = tau
            tau += 1.0 / (rate_pref * gmax)
            if mode == 2:  # lazy exact streaming of the two candidates to the candidate time
                V[i, 0] -= gd * (tau_c - tl[i]) * V[i, 1]
                tl[i] = tau_c
                V[j, 0] -= gd * (tau_c - tl[j]) * V[j, 1]
                tl[j] = tau_c
            gx = V[i, 0] - V[j, 0]
            gy = V[i, 1] - V[j, 1]
            gz = V[i, 2] - V[j, 2]
            g2 = gx * gx + gy * gy + gz * gz
            u = _uniform(s)
            if u * u * gmax2 >= g2:
                continue
            # accepted: k with density ∝ (ĝ·k)Θ(ĝ·k)
            g = math.sqrt(g2)
            while True:
                wx, wy, wz = _unit_vector(s)
                kx = gx / g + wx
                ky = gy / g + wy
                kz = gz / g + wz
                kk = kx * kx + ky * ky + kz * kz
                if kk > 1e-24:
                    break
            kn = 1.0 / math.sqrt(kk)
            kx *= kn
            ky *= kn
            kz *= kn
            vn = gx * kx + gy * ky + gz * kz
            if vn < 0.0:  # only by rounding, for w ≈ −ĝ
                vn = 0.0
            e = e_step(vn, e1, e2, vc)
            a = 0.5 * (1.0 + e) * vn
            V[i, 0] -= a * kx
            V[i, 1] -= a * ky
            V[i, 2] -= a * kz
            V[j, 0] += a * kx
            V[j, 1] += a * ky
            V[j, 2] += a * kz
            ncoll += 1
            if vn > vc:
                nabove += 1
            eloss += 0.25 * (1.0 - e * e) * vn * vn
            # raise the majorant if a post-collisional speed exceeds it
            gb = abs(gd) * dt if mode == 2 else 0.0
            for p in (i, j):
                b = abs(V[p, 0]) + gb * abs(V[p, 1])
                b2 = b * b + V[p, 1] * V[p, 1] + V[p, 2] * V[p, 2]
                if b2 > vmax2:
                    vmax2 = b2
                    gmax = 2.0 * math.sqrt(vmax2)
                    gmax2 = gmax * gmax
            if ist[0] + ncoll >= coll_stop:
                t_cut = tau  # the step ends with the time this collision's candidate consumed
                break
        if t_cut >= 0.0:
            dt_eff = t_cut
            tau = 0.0
            ist[6] = 1
        else:
            dt_eff = dt
            tau -= dt
        # --- free flight after the collisions: the total streaming of the step is dt_eff
        if mode == 0:
            _stream_all(V, tl, dt_eff - dt, gd, 0.0, False, mom)
        elif mode == 1:
            _stream_all(V, tl, dt_eff - 0.5 * dt, gd, 0.0, False, mom)
        else:
            _stream_all(V, tl, dt_eff, gd, 0.0, True, mom)
        T = (mom[3] + mom[4] + mom[5]) / 3.0
        t += dt_eff
        ist[0] += ncoll
        ist[1] += 1
        ist[2] += ncoll
        ist[3] += nabove
        ist[4] += ncand
        ist[5] += 1
        fst[3] += dt_eff
        fst[4] += eloss
        fst[5] += 0.5 * (T_start + T) * dt_eff
        if ist[5] >= sample_every or ist[6] == 1:
            out[C_T, k_out] = t
            out[C_DT, k_out] = fst[3]
            out[C_PXX, k_out] = mom[3]
            out[C_PYY, k_out] = mom[4]
            out[C_PZZ, k_out] = mom[5]
            out[C_PXY, k_out] = mom[6]
            out[C_NCOLL, k_out] = ist[2]
            out[C_NABOVE, k_out] = ist[3]
            out[C_ELOSS, k_out] = fst[4]
            out[C_NCAND, k_out] = ist[4]
            out[C_M4, k_out] = mom[7]
            out[C_TDT, k_out] = fst[5]
            k_out += 1
            ist[2] = 0
            ist[3] = 0
            ist[4] = 0
            ist[5] = 0
            fst[3] = 0.0
            fst[4] = 0.0
            fst[5] = 0.0
    fst[0] = t
    fst[1] = tau
    fst[2] = T
    return k_out


# ============================================================================ theory helpers
# Everything Grad's theory says lives in granshear.theory; these names are kept as thin aliases
# for the benchmarks and tests that compare the DSMC with it.
number_density = _th.number_density


def collision_frequency_maxwell(T, phi=0.01, chi=1.0):
    """Collisions per particle per unit time of a Maxwellian gas: 4 χ n √(π T)."""
    return _th.collision_frequency(T, phi, chi)


def zeta_theory(e1, e2, T, phi=0.01, chi=1.0, v_c=1.0):
    """ζ(T) of the step law for a Maxwellian gas (:func:`granshear.theory.zeta`)."""
    return _th.zeta(e1, e2, T, phi, v_c, chi)


def haff_T(t, T0, zeta0):
    """Haff's law for constant e: T(t) = T0 / (1 + ζ0 t / 2)², ζ0 = ζ(T0)."""
    return T0 / (1.0 + 0.5 * zeta0 * np.asarray(t, dtype=float)) ** 2


def grad_state(e1, e2, T, phi=0.01):
    """Grad's steady state at one temperature T, as floats."""
    st = _th.steady_state(e1, e2, float(T), phi=phi)
    return SimpleNamespace(**{k: float(np.asarray(getattr(st, k))) for k in
                              ("T", "gamma_dot", "dT", "P_xy", "eta", "zeta", "nu")})


def grad_temperatures(e1, e2, gamma_dot, phi=0.01) -> np.ndarray:
    """All Grad temperatures with γ̇(T) = gamma_dot (:func:`granshear.theory.temperatures_at`)."""
    return np.asarray(_th.temperatures_at(e1, e2, gamma_dot, phi=phi), dtype=float)


# ============================================================================ validation
def _check_int(name, value, lo, hi=None):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        try:
            fv = float(value)
        except (TypeError, ValueError):
            fv = math.nan
        if not (math.isfinite(fv) and fv == int(fv)):
            rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
            raise ValueError(f"{name} must be an integer {rng}, got {value!r}")
        value = int(fv)
    value = int(value)
    if value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{name} must be an integer {rng}, got {value!r}")
    return value


def _check_range(name, value, lo, hi, lo_open=True, hi_open=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise ValueError(f"{name} must be in {lb}{lo}, {hi}{rb}, got {value!r}")
    return v


def _check_common(e1, e2, n_particles, collisions_per_particle, phi, seed, dt_factor, chi,
                  streaming, sample_every):
    law = StepRestitution(e1, e2)  # raises ValueError naming e1 / e2 and (0, 1]
    n_particles = _check_int("n_particles", n_particles, 2, 10**9)
    cpp = _check_range("collisions_per_particle", collisions_per_particle, 0.0, 1e9)
    phi = _check_range("phi", phi, 0.0, PHI_MAX, hi_open=True)
    seed = _check_int("seed", seed, 0, 2**63 - 1)
    dt_factor = _check_range("dt_factor", dt_factor, 0.0, 2.0)
    chi = _check_range("chi", chi, 0.0, 1e3)
    if streaming not in STREAMING_MODES:
        raise ValueError(f"streaming must be one of {sorted(STREAMING_MODES)}, got {streaming!r}")
    if sample_every is not None:
        sample_every = _check_int("sample_every", sample_every, 1)
    budget = int(round(n_particles * cpp))
    if budget < 1:
        raise ValueError(f"n_particles*collisions_per_particle must be >= 1 collision, got "
                         f"{n_particles}*{collisions_per_particle}")
    return law, n_particles, cpp, phi, seed, dt_factor, chi, sample_every, budget


# ============================================================================ the engine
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


def simulate(e1, e2, gamma_dot, *, n_particles, collisions_per_particle, phi=0.01, T_init=1.0,
             seed=0, dt_factor=0.1, chi=1.0, streaming="strang", sample_every=None,
             init_P=None, progress_desc=None, log_every=10.0) -> DSMCTrace:
    """Run the DSMC for n_particles*collisions_per_particle collisions and return the raw trace.

    ``init_P``: optional initial pressure tensor per density (3x3, P/n), default isotropic T_init.
    ``gamma_dot`` = 0 is homogeneous cooling. Inputs are validated (ValueError).
    """
    law, n_particles, cpp, phi, seed, dt_factor, chi, sample_every, budget = _check_common(
        e1, e2, n_particles, collisions_per_particle, phi, seed, dt_factor, chi, streaming,
        sample_every)
    gamma_dot = _check_range("gamma_dot", gamma_dot, 0.0, 1e6, lo_open=False)
    T_init = check_positive("T_init", T_init)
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
    s = _seed_state(seed)
    t0 = time.perf_counter()
    V = _init_velocities(s, n_particles, chol)
    # exact initial temperature T_init (the Gaussian draw is rescaled)
    T_drawn = float(np.mean(np.sum(V * V, axis=1)) / 3.0)
    V *= math.sqrt(T_init / T_drawn)
    P0 = n * (V.T @ V) / n_particles
    M4_0 = float(np.mean(np.sum(V * V, axis=1) ** 2))
    tl = np.zeros(n_particles)
    out = np.zeros((N_COLS, cap))
    fst = np.zeros(8)
    ist = np.zeros(8, dtype=np.int64)
    fst[2] = float(np.trace(P0) / (3 * n))
    rate_pref = chi * math.pi * n * (n_particles - 1) / 2.0
    nu_pref = 4.0 * chi * n * SQRT_PI
    mode = STREAMING_MODES[streaming]
    desc = progress_desc or f"dsmc e=({law.e1:g},{law.e2:g}) gd={gamma_dot:g} N={n_particles}"
    prog = Progress(budget, desc, unit="coll", log_every=log_every)
    chunk = max(200_000, 20 * n_particles)
    k = 0
    while ist[6] == 0:
        if k >= out.shape[1]:
            out = np.concatenate([out, np.zeros((N_COLS, out.shape[1]))], axis=1)
        k = _advance(V, tl, s, law.params, float(gamma_dot), rate_pref, nu_pref, dt_factor, mode,
                     budget, min(budget, int(ist[0]) + chunk), sample_every, fst, ist, out, k)
        prog.update(int(ist[0]), T=float(fst[2]), t=float(fst[0]))
        if not np.isfinite(fst[2]) or fst[2] <= 0:
            raise FloatingPointError(f"DSMC temperature became {fst[2]} (bug)")
    wall = time.perf_counter() - t0
    prog.close(T=float(fst[2]), t=float(fst[0]))
    o = out[:, :k]
    P = n * o[[C_PXX, C_PYY, C_PZZ, C_PXY]].T
    params = dict(e1=law.e1, e2=law.e2, gamma_dot=float(gamma_dot), n_particles=n_particles,
                  collisions_per_particle=cpp, phi=phi, T_init=T_init, seed=seed,
                  dt_factor=dt_factor, chi=chi, streaming=streaming, sample_every=sample_every,
                  rng="xoshiro256** seeded by numpy SeedSequence([seed, 0])")
    return DSMCTrace(t=o[C_T].copy(), dt=o[C_DT].copy(), P=P, n_coll=o[C_NCOLL].copy(),
                     n_above=o[C_NABOVE].copy(), e_loss=o[C_ELOSS].copy(),
                     n_cand=o[C_NCAND].copy(), M4=o[C_M4].copy(), T_dt=o[C_TDT].copy(),
                     n_particles=n_particles, n=n, T0=float(np.trace(P0) / (3 * n)), P0=P0,
                     n_collisions=int(ist[0]), n_steps=int(ist[1]), wall_seconds=wall,
                     V_final=V, M4_0=M4_0, params=params)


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
    # physical relaxation time of T at fixed γ̇: 1/(2 s ζ), s = d ln γ̇/d ln T (1/2 for constant e,
    # small near the folds of an S-shape): a floor for the autocorrelation time in the errors
    zeta_m = float(tr.e_loss[sl].sum() / (1.5 * tr.n_particles * tr.T_dt[sl].sum())) \
        if tr.T_dt[sl].sum() > 0 else math.nan
    dt_sample = float(np.mean(tr.dt[sl]))
    tau_floor, tau_relax, s_slope = relaxation_floor(tr.params["e1"], tr.params["e2"],
                                                     float(np.mean(T[sl])), zeta_m, dt_sample)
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
    if T[sl].size >= 20:
        dz = drift_z(T[sl])
        res["drift_z_T"] = dz
        if dz > 4.0:
            steady = False
            flags.append(f"drift:T(z={dz:.1f})")
    res["collision_frequency"], res["collision_frequency_err"] = ratio_sem(
        2.0 * tr.n_coll[sl] / tr.n_particles, tr.dt[sl], flags, "collision_frequency")
    res["fraction_above"], res["fraction_above_err"] = ratio_sem(
        tr.n_above[sl], tr.n_coll[sl], flags, "fraction_above", tau_floor)
    res["zeta"], res["zeta_err"] = ratio_sem(
        tr.e_loss[sl], 1.5 * tr.n_particles * tr.T_dt[sl], flags, "zeta", tau_floor)
    res["i0"] = i0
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


# ============================================================================ public: shear
_ALLOWED_EXTRA = ("dt_factor", "chi", "streaming", "sample_every", "init", "log_every",
                  "keep_trace")


def run_shear(e1, e2, gamma_dot, *, n_particles, collisions_per_particle, phi=0.01, T_init=None,
              seed=0, **extra) -> ShearRunResult:
    """DSMC of the steady uniform shear flow of the dilute (Boltzmann) gas with the step law.

    Parameters (reduced units, see :mod:`granshear`)
    ----------
    e1, e2 : restitution below / above v_c, each in (0, 1]
    gamma_dot : shear rate > 0
    n_particles : simulated particles (>= 2); statistical error ∝ 1/√(N·collisions)
    collisions_per_particle : budget n_particles*collisions_per_particle pair collisions for the
        whole run, transient included (the run stops exactly at the budget)
    phi : volume fraction, n = 6φ/π
    T_init : initial temperature; None → Grad's steady T at this γ̇ if unique, else ValueError
    seed : non-negative integer; same seed → same result bit for bit
    extra keywords:
        dt_factor (0.1): Δt = dt_factor / ν_coll(T), in (0, 2]
        chi (1.0): Enskog factor multiplying the collision rate
        streaming ("strang"): "strang" | "lie" | "exact" (see module docstring)
        sample_every (auto): steps per sample
        init ("grad"): initial velocities Gaussian with Grad's stress at T_init (anisotropic,
            shortens the transient) or "maxwell" (isotropic)
        log_every (10.0): seconds between progress log lines
        keep_trace (False): put the raw :class:`DSMCTrace` in ``result.extra["trace"]``
    """
    bad = sorted(set(extra) - set(_ALLOWED_EXTRA))
    if bad:
        raise ValueError(f"unknown keyword(s) {bad} for dsmc.run_shear; allowed: "
                         f"{list(_ALLOWED_EXTRA)}")
    dt_factor = extra.get("dt_factor", 0.1)
    chi = extra.get("chi", 1.0)
    streaming = extra.get("streaming", "strang")
    sample_every = extra.get("sample_every", None)
    init = extra.get("init", "grad")
    log_every = extra.get("log_every", 10.0)
    law, n_particles, cpp, phi, seed, dt_factor, chi, sample_every, budget = _check_common(
        e1, e2, n_particles, collisions_per_particle, phi, seed, dt_factor, chi, streaming,
        sample_every)
    gamma_dot = _check_range("gamma_dot", gamma_dot, 0.0, 1e6)
    if init not in ("grad", "maxwell"):
        raise ValueError(f"init must be 'grad' or 'maxwell', got {init!r}")
    log_every = check_positive("log_every", log_every)
    if law.is_elastic and T_init is None:
        raise ValueError("T_init is required for an elastic gas (e1 = e2 = 1): it heats up "
                         "forever under shear and has no steady temperature")
    flags: list[str] = []
    T_grad = None
    if T_init is None:
        T_init = T_grad = _th.unique_temperature(law.e1, law.e2, gamma_dot, phi)
    T_init = check_positive("T_init", T_init)
    init_P = None
    if init == "grad" and not law.is_elastic:
        try:
            g = grad_state(law.e1, law.e2, T_init, phi)
            # Grad's steady stress tensor at T_init (the imposed γ̇'s own when T_init is on the curve)
            pxy = g.P_xy / number_density(phi)
            init_P = np.array([[T_init + 2 * g.dT / 3, pxy, 0.0],
                               [pxy, T_init - g.dT / 3, 0.0],
                               [0.0, 0.0, T_init - g.dT / 3]])
            np.linalg.cholesky(init_P)
        except (RuntimeError, np.linalg.LinAlgError, ValueError):
            init_P = None
            flags.append("init:maxwell(grad_unavailable)")
    tr = simulate(law.e1, law.e2, gamma_dot, n_particles=n_particles, collisions_per_particle=cpp,
                  phi=phi, T_init=T_init, seed=seed, dt_factor=dt_factor, chi=chi,
                  streaming=streaming, sample_every=sample_every, init_P=init_P,
                  log_every=log_every)
    a = analyse_shear(tr, gamma_dot)
    flags += a["flags"]
    if not a["steady"]:
        flags.append("not_steady")
    res = ShearRunResult(engine="dsmc", e1=law.e1, e2=law.e2, gamma_dot=gamma_dot, phi=phi,
                         n_particles=n_particles, seed=seed, T_init=T_init)
    for k in ("T", "T_err", "dT", "dT_err", "eta", "eta_err", "P_xy", "P_xy_err",
              "P_yy_minus_P_zz", "P_yy_minus_P_zz_err", "collision_frequency",
              "collision_frequency_err", "fraction_above", "fraction_above_err", "zeta",
              "zeta_err"):
        setattr(res, k, a[k])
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
    ex = dict(tr.params)
    ex.update(
        n_density=n, a2=a["a2"], a2_err=a["a2_err"], n_steps=tr.n_steps, n_samples=len(tr.t),
        i_transient=a["i0"], acceptance=a["acceptance"],
        collisions_per_second=tr.n_collisions / max(tr.wall_seconds, 1e-12),
        drift_z_T=a.get("drift_z_T", math.nan), init=init if init_P is not None else "maxwell",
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
    if T_grad is not None:
        ex["T_grad"] = T_grad
    try:
        roots = grad_temperatures(law.e1, law.e2, gamma_dot, phi)
        Tg = float(roots[np.argmin(np.abs(np.log(roots / a["T"])))])
        g = grad_state(law.e1, law.e2, Tg, phi)
        ex["grad"] = dict(T=g.T, dT=g.dT, eta=g.eta, P_xy=g.P_xy, zeta=g.zeta, nu=g.nu,
                          branch_index=int(np.argmin(np.abs(np.log(roots / a["T"])))),
                          n_branches=int(roots.size), all_T=[float(r) for r in roots])
        ex["ratio_T"] = a["T"] / g.T
        ex["ratio_T_err"] = a["T_err"] / g.T
        ex["ratio_eta"] = a["eta"] / g.eta
        ex["ratio_eta_err"] = a["eta_err"] / g.eta
        ex["ratio_dT"] = a["dT"] / g.dT
        ex["ratio_dT_err"] = a["dT_err"] / g.dT
    except (RuntimeError, ValueError, FloatingPointError):
        pass
    if extra.get("keep_trace", False):
        ex["trace"] = tr
    res.extra = ex
    return res


# ============================================================================ public: cooling
@dataclass
class CoolingResult:
    e1: float
    e2: float
    n_particles: int
    seed: int
    T0: float
    t: np.ndarray            # sample times (first entry t = 0)
    T: np.ndarray            # T(t)
    a2: np.ndarray
    zeta: np.ndarray         # measured ζ per interval (entry k: interval ending at t[k], k>=1)
    T_mid: np.ndarray        # mean T of that interval (∫T dt / Δt)
    fraction_above: np.ndarray
    collision_frequency: np.ndarray
    momentum: np.ndarray     # Σ V / (N √T0) at the end (zero but for rounding)
    n_collisions: int
    wall_seconds: float
    V_final: np.ndarray = None
    params: dict = field(default_factory=dict)

    def haff(self, zeta0=None):
        """Haff's law through (0, T0) with ζ0 = ζ(T0) of the theory (Maxwellian) by default."""
        if zeta0 is None:
            zeta0 = float(zeta_theory(self.e1, self.e2, self.T0, self.params["phi"],
                                      self.params["chi"]))
        return haff_T(self.t, self.T0, zeta0)


def run_cooling(e1, e2, *, n_particles, collisions_per_particle, T0=1.0, phi=0.01, seed=0,
                dt_factor=0.1, chi=1.0, streaming="strang", sample_every=None,
                init_P=None) -> CoolingResult:
    """Homogeneous cooling state (γ̇ = 0) from a Maxwellian (or Gaussian ``init_P``) at T0."""
    tr = simulate(e1, e2, 0.0, n_particles=n_particles,
                  collisions_per_particle=collisions_per_particle, phi=phi, T_init=T0, seed=seed,
                  dt_factor=dt_factor, chi=chi, streaming=streaming, sample_every=sample_every,
                  init_P=init_P, progress_desc=f"dsmc-hcs e=({e1:g},{e2:g}) N={n_particles}")
    T = np.concatenate([[tr.T0], tr.T])
    t = np.concatenate([[0.0], tr.t])
    a2_0 = tr.M4_0 / (15.0 * tr.T0**2) - 1.0
    with np.errstate(invalid="ignore", divide="ignore"):
        fa = np.where(tr.n_coll > 0, tr.n_above / np.maximum(tr.n_coll, 1), np.nan)
    return CoolingResult(e1=float(e1), e2=float(e2), n_particles=tr.n_particles, seed=int(seed),
                         T0=tr.T0, t=t, T=T, a2=np.concatenate([[a2_0], tr.a2]),
                         zeta=tr.zeta_series, T_mid=tr.T_dt / tr.dt, fraction_above=fa,
                         collision_frequency=tr.collision_frequency_series,
                         momentum=tr.V_final.sum(axis=0) / (tr.n_particles * math.sqrt(tr.T0)),
                         n_collisions=tr.n_collisions, wall_seconds=tr.wall_seconds,
                         V_final=tr.V_final, params=tr.params)


# ============================================================================ Δt extrapolation
@dataclass(frozen=True)
class DtExtrapolation:
    value: float        # extrapolated to Δt → 0
    err: float          # its standard error (from the fit)
    slope: float        # coefficient of dt_factor**order
    slope_err: float
    order: int
    chi2_per_dof: float
    dt_factors: tuple
    values: tuple
    errors: tuple
    terms: tuple = ()   # ((power, coefficient), ...) of all fitted Δt terms

    def relative_error_at(self, dt_factor):
        """Relative systematic time-step error at ``dt_factor`` from the fit."""
        terms = self.terms or ((self.order, self.slope),)
        return sum(c * dt_factor**p for p, c in terms) / self.value


def extrapolate_dt(dt_factors, values, errors, order=2, extra_orders=()) -> DtExtrapolation:
    """Weighted least-squares fit values = a + b·f**order (+ Σ c_k f**k for k in
    ``extra_orders``), f = dt_factor; a is the Δt → 0 limit.

    order = 2 for Strang splitting, 1 for Lie splitting (whose T* bends: there use
    extra_orders=(2,) with >= 4 points). Needs more points than fitted parameters (or equal).
    """
    f = np.asarray(dt_factors, dtype=float)
    y = np.asarray(values, dtype=float)
    s = np.asarray(errors, dtype=float)
    if not (f.shape == y.shape == s.shape) or f.ndim != 1 or f.size < 2:
        raise ValueError("extrapolate_dt needs >= 2 points of equal-length 1-D arrays")
    if np.any(~np.isfinite(s) | (s <= 0)):
        raise ValueError("errors must be finite and > 0")
    order = _check_int("order", order, 1, 4)
    powers = [order] + [_check_int("extra_orders", k, 1, 6) for k in extra_orders]
    if len(set(powers)) != len(powers):
        raise ValueError(f"extra_orders must differ from order and each other, got {powers}")
    if f.size < 1 + len(powers):
        raise ValueError(f"need >= {1 + len(powers)} points for powers {powers}, got {f.size}")
    A = np.stack([np.ones_like(f)] + [f**p for p in powers], axis=1) / s[:, None]
    b = y / s
    coef, *_ = np.linalg.lstsq(A, b, rcond=None)
    cov = np.linalg.inv(A.T @ A)
    resid = b - A @ coef
    dof = f.size - A.shape[1]
    chi2 = float(resid @ resid / dof) if dof > 0 else math.nan
    return DtExtrapolation(value=float(coef[0]), err=float(math.sqrt(cov[0, 0])),
                           slope=float(coef[1]), slope_err=float(math.sqrt(cov[1, 1])),
                           order=order, chi2_per_dof=chi2, dt_factors=tuple(f.tolist()),
                           values=tuple(y.tolist()), errors=tuple(s.tolist()),
                           terms=tuple((p, float(c)) for p, c in zip(powers, coef[1:])))


def dt_scan(e1, e2, gamma_dot, dt_factors, *, n_particles, collisions_per_particle,
            streaming="strang", seeds=(0,), quantities=("T", "eta", "dT"), **kw) -> dict:
    """run_shear at each dt_factor (and each seed), then :func:`extrapolate_dt` per quantity.

    Returns {"runs": [...ShearRunResult], "fits": {q: DtExtrapolation}}.
    """
    order = 1 if streaming == "lie" else 2
    extra = (2,) if streaming == "lie" and len(dt_factors) >= 4 else ()
    runs, per_dt = [], {q: ([], []) for q in quantities}
    for f in dt_factors:
        rs = [run_shear(e1, e2, gamma_dot, n_particles=n_particles,
                        collisions_per_particle=collisions_per_particle, seed=sd, dt_factor=f,
                        streaming=streaming, **kw) for sd in seeds]
        runs += rs
        for q in quantities:
            vals = np.array([getattr(r, q) for r in rs])
            errs = np.array([getattr(r, q + "_err") for r in rs])
            per_dt[q][0].append(vals.mean())
            per_dt[q][1].append(math.sqrt(np.sum(errs**2)) / len(rs))
    fits = {}
    if streaming != "exact":
        fits = {q: extrapolate_dt(dt_factors, per_dt[q][0], per_dt[q][1], order=order,
                                  extra_orders=extra)
                for q in quantities}
    return {"runs": runs, "fits": fits, "per_dt": per_dt}
