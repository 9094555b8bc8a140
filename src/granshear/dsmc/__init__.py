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
than twice the physical relaxation time of T at fixed γ̇ (Grad's slowest eigenvalue at the
run's T, scaled to the measured ζ: :func:`granshear.stats.relaxation_floor`; long near the folds
of the S-shape, where T relaxes slowly), and for
T and ΔT also σ √(2τ/n) (:func:`granshear.stats.mean_sem`, shared with the EDMD; for T also
where blocking converges). The stresses
η, P_xy, P_yy − P_zz follow T slowly under fast noise: their error is that of their regression on
T plus the residual's (:func:`granshear.stats.mean_sem_following`). Runs whose steady part spans fewer than 50 integrated
autocorrelation times of T are flagged ``short_run`` (their error bars are too small by up to
~2x). Runs flagged ``not_steady`` drifted (MSER optimum in the second half, or a drift z > 4).

Measured accuracy (benchmarks/bench_dsmc.py)
---------------------------------------------
Strang splitting at the default dt_factor = 0.1: time-step error ≈ 0.03 % (T*) and 0.07 % (η*)
at e = 0.8, ≈ 0.1 % on the upper branch of (0.8, 0.99); Lie splitting: −3.5 % in η* at 0.1.
Finite-N bias ≈ −1.2/N (relative) in T*. Speed 3–5·10⁶ collisions/s on one core.

Layout (the same shape as :mod:`granshear.edmd`)
-------------------------------------------------
- :mod:`.kernels`      numba kernels: xoshiro256**, initial velocities, streaming, the steps
- :mod:`.system`       :class:`System`: state, set-up, chunked driver; :func:`simulate`, :class:`DSMCTrace`
- :mod:`.shear`        :func:`run_shear` (steady shear -> ShearRunResult) and its analysis;
  :func:`run_stress` (imposed stress) and :func:`run_ramp` (shear-rate ramp), :mod:`granshear.control`
- :mod:`.cooling`      :func:`run_cooling` (homogeneous cooling, Haff's law) -> :class:`CoolingResult`
- :mod:`.timestep`     :func:`extrapolate_dt`, :func:`dt_scan`: the time-step error and Δt → 0
- :mod:`.theory_refs`  Grad's theory and Maxwellian references in the DSMC's conventions
The sampling loop, the error-target stop rule and the result's common parts are
:mod:`granshear.drive`'s, shared with the EDMD.
"""
from .cooling import CoolingResult, run_cooling
from .shear import analyse_shear, run_ramp, run_shear, run_stress
from .system import PHI_MAX, STREAMING_MODES, DSMCTrace, System, simulate
from .theory_refs import (collision_frequency_maxwell, grad_state, grad_temperatures, haff_T,
                          number_density, zeta_theory)
from .timestep import DtExtrapolation, dt_scan, extrapolate_dt

__all__ = ["run_shear", "run_stress", "run_ramp", "analyse_shear", "run_cooling", "CoolingResult",
           "simulate", "System", "DSMCTrace", "STREAMING_MODES", "PHI_MAX", "haff_T", "zeta_theory",
           "collision_frequency_maxwell", "grad_state", "grad_temperatures", "number_density",
           "extrapolate_dt", "dt_scan", "DtExtrapolation"]
