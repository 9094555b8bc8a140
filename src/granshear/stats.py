"""Statistics of simulation time series: steady-state detection and block-average error bars.

Used by every engine (MD and DSMC), so their error bars mean the same thing: one standard error of
the time average over the steady part of the run.

- :func:`detect_transient` — MSER-5 truncation (White, Simulation 69, 323 (1997)): the start of the
  steady part is the truncation point that minimises the marginal standard error of what is left.
  A run whose optimum lies in the second half of the series never settled and is flagged.
- :func:`block_average` — mean and standard error from ``n_blocks`` contiguous blocks; with
  :func:`blocking_sem`, the Flyvbjerg–Petersen blocking analysis that checks the blocks are long enough.
- :func:`mean_sem` / :func:`ratio_sem` — the error bar every engine reports: blocking when it
  converges, otherwise the larger of it, long blocks and (for observables that follow T) the
  autocorrelation-time estimate with the physical relaxation time of T as a floor; for T itself
  (:func:`steady_means`) that estimate is a lower bound of the bar always.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BlockEstimate:
    mean: float
    sem: float
    n_blocks: int


def block_average(x, n_blocks: int = 20) -> BlockEstimate:
    """Mean of ``x`` and its standard error from ``n_blocks`` contiguous, equal blocks.

    Samples beyond the last full block are dropped from the error estimate but not from the mean.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"block_average expects a 1-D series, got shape {x.shape}")
    if n_blocks < 2:
        raise ValueError(f"n_blocks must be >= 2, got {n_blocks}")
    if x.size < n_blocks:
        raise ValueError(f"need at least n_blocks={n_blocks} samples, got {x.size}")
    m = x.size // n_blocks
    means = x[: m * n_blocks].reshape(n_blocks, m).mean(axis=1)
    sem = float(np.std(means, ddof=1) / np.sqrt(n_blocks))
    return BlockEstimate(float(np.mean(x)), sem, n_blocks)


def blocking_sem(x) -> tuple[float, bool]:
    """Flyvbjerg–Petersen blocking: (standard error, converged).

    The series is halved repeatedly by averaging neighbours; the error estimate grows until the
    blocks are longer than the correlation time and then plateaus. ``converged`` is False when no
    plateau was reached before fewer than 16 blocks were left (then the largest estimate is
    returned, which is a lower bound).
    """
    x = np.asarray(x, dtype=float)
    sems, errs = [], []
    while x.size >= 16:
        n = x.size
        s = np.std(x, ddof=1) / np.sqrt(n)
        sems.append(s)
        errs.append(s / np.sqrt(2.0 * (n - 1)))
        x = 0.5 * (x[: 2 * (n // 2) : 2] + x[1 : 2 * (n // 2) : 2])
    if not sems:
        raise ValueError("blocking_sem needs at least 16 samples")
    # plateau: the first level whose next two levels agree with it within their own uncertainty
    # (the estimate at level j has a relative error of 1/sqrt(2(n_j - 1)))
    for k in range(len(sems) - 2):
        if all(abs(sems[j] - sems[k]) < 2.0 * errs[j] for j in (k + 1, k + 2)) \
                and sems[k + 1] > 0.0:
            return float(max(sems[k], sems[k + 1])), True
    return float(max(sems)), False


def detect_transient(x, batch: int = 5) -> tuple[int, bool]:
    """MSER-``batch`` truncation point of the series ``x``: (index where the steady part starts, steady).

    ``steady`` is False when the optimal truncation falls beyond half the series (the series is
    still drifting), or when the series is too short to judge (< 10 batches).
    """
    x = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(x)):
        raise ValueError("detect_transient: series contains NaN or inf")
    nb = x.size // batch
    if nb < 10:
        return 0, False
    b = x[: nb * batch].reshape(nb, batch).mean(axis=1)
    # mser(d) = var(b[d:]) / (nb - d), computed for all d with suffix sums
    rev = b[::-1]
    s1 = np.cumsum(rev)[::-1]
    s2 = np.cumsum(rev * rev)[::-1]
    k = nb - np.arange(nb)  # number of batches kept
    var = s2 / k - (s1 / k) ** 2
    mser = var / k
    dmax = nb // 2
    d = int(np.argmin(mser[: dmax + 1]))
    return d * batch, d < dmax


def steady_start(named_series, flags: list) -> tuple[int, bool]:
    """Start of the steady part shared by several series of one run: the latest MSER truncation
    point of any of them, and whether all settled. ``named_series`` is ``[(name, x), ...]``; a
    ``not_steady:<name>`` entry is appended to ``flags`` for each series that never settled."""
    starts, steady = [], True
    for name, x in named_series:
        i0, ok = detect_transient(x)
        starts.append(i0)
        if not ok:
            steady = False
            flags.append(f"not_steady:{name}")
    return max(starts), steady


def drift_z(x) -> float:
    """|mean(first half) − mean(second half)| in units of its standard error (blocking estimate).

    Large values (> 3) mean the series is not stationary.
    """
    x = np.asarray(x, dtype=float)
    h = x.size // 2
    a, b = x[:h], x[h : 2 * h]
    sa = block_average(a, 10).sem if a.size >= 10 else np.inf
    sb = block_average(b, 10).sem if b.size >= 10 else np.inf
    s = float(np.hypot(sa, sb))
    return float(abs(a.mean() - b.mean()) / s) if s > 0 else (0.0 if a.mean() == b.mean() else np.inf)


def integrated_autocorrelation_time(x, c: float = 5.0) -> tuple[float, bool]:
    """Integrated autocorrelation time τ_int (in samples) of ``x`` with Sokal's automatic window
    (the smallest M with M >= c τ_int(M)); returns (τ_int, window_found)."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    n = x.size
    if n < 8 or not np.any(x):
        return 0.5, False
    m = 1 << int(math.ceil(math.log2(2 * n)))
    fx = np.fft.rfft(x, m)
    acf = np.fft.irfft(fx * np.conj(fx), m)[:n]
    acf /= acf[0]
    tau = 2.0 * np.cumsum(acf) - 1.0  # τ(M) = 1 + 2 Σ_{k=1..M} ρ_k, as 2 τ_int
    tau_int = 0.5 * tau
    M = np.arange(n)
    ok = np.nonzero(M >= c * tau_int)[0]
    if ok.size == 0:
        return float(max(tau_int[-1], 0.5)), False
    return float(max(tau_int[ok[0]], 0.5)), True


def _relaxation_bound(x, tau_floor: float) -> float:
    """σ √(2 τ / n) with τ = max(Sokal's τ_int, ``tau_floor``), τ at most the series' length: a run
    shorter than its relaxation time (at a fold of the S-shape, where it diverges) has no
    independent samples, bar ~ its spread."""
    tau = min(max(integrated_autocorrelation_time(x)[0], tau_floor), float(x.size))
    return float(np.std(x, ddof=1) * math.sqrt(2.0 * tau / x.size))


def mean_sem(x, flags: list, name: str, tau_floor: float = 0.5,
             slow: bool = False, bound_always: bool = False) -> tuple[float, float]:
    """Mean and one standard error of a steady series; the error rule of every engine.

    Flyvbjerg–Petersen blocking (:func:`blocking_sem`) when it reaches a plateau. Otherwise
    (flagged ``error_not_converged:<name>``) the larger of it and a block average whose blocks are
    at least 2 ``tau_floor`` samples long (4 to 20 blocks), ``tau_floor`` being the physical
    relaxation time of T in samples: blocking without a plateau underestimates the error of short
    runs (steady part < ~50 relaxation times) by up to ~3x; long blocks do not (their estimate is
    itself uncertain by ~1/√(2(n_blocks−1))). For ``slow`` observables (T and those that follow
    it: ΔT, η, P_xy) also σ √(2 τ / n) with τ = max(Sokal's τ_int, tau_floor), which stays
    conservative when the steady part spans only a few relaxation times (near the folds of an
    S-shape, where the relaxation of T is slowest; τ at most the number of samples, so the bar
    stays finite where τ diverges); for series dominated by fast noise it overestimates. Fewer
    than 32 samples: flagged ``too_few_samples:<name>``, the error from even blocks (4 samples
    at least, else NaN).

    ``bound_always`` (with ``slow``): the bound applies also where blocking reaches a plateau —
    for a series whose fluctuations are the slow mode itself (T: the kinetic energy changes only
    through dissipation and shear work), where the bound is the physical error and a plateau on a
    short series (a few samples per relaxation time, ~100 relaxation times) is found too early:
    there blocking alone gives mean bar² ~0.75-0.85 of the variance of the mean
    (tests/test_stats_io.py).
    """
    x = np.asarray(x, dtype=float)
    if x.size < 32:
        flags.append(f"too_few_samples:{name}")
        if x.size >= 4:
            return float(np.mean(x)), float(block_average(x, min(x.size, 20) // 2 * 2).sem)
        return (float(np.mean(x)) if x.size else math.nan), math.nan
    sem, ok = blocking_sem(x)
    if not ok:
        nb = int(min(20, max(4, x.size // max(2.0 * tau_floor, 1.0))))
        sem = max(sem, block_average(x, nb).sem)
        flags.append(f"error_not_converged:{name}")
    if slow and (bound_always or not ok):
        sem = max(sem, _relaxation_bound(x, tau_floor))
    return float(np.mean(x)), float(sem)


def mean_sem_following(x, y, y_err: float, flags: list, name: str,
                       tau_floor: float = 0.5) -> tuple[float, float]:
    """Mean and standard error of a series x whose slow fluctuations follow another series y of
    known error ``y_err`` (e.g. the shear stress, which follows the temperature near the folds of
    an S-shape, on top of the collisional virial's fast noise).

    x = a + b y + r by least squares over the samples; err² = (b y_err)² + sem(r)², with sem(r)
    by :func:`mean_sem` (long blocks). Neither alternative is honest for such a series when the
    run spans only a few relaxation times: long blocks alone miss part of the slow mode, and
    σ √(2τ/n) counts the fast noise as slow (measured: tests/test_stats_io.py and
    benchmarks/bench_trade_md.py). Falls back to :func:`mean_sem` when y does not vary or y_err
    is not finite.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape:
        raise ValueError(f"mean_sem_following: x and y differ in shape, {x.shape} vs {y.shape}")
    vy = float(np.var(y)) if y.size else 0.0
    if x.size < 32 or not vy > 0.0 or not math.isfinite(y_err):
        return mean_sem(x, flags, name, tau_floor)
    b = float(np.mean((x - x.mean()) * (y - y.mean())) / vy)
    _, sr = mean_sem(x - b * y, flags, name, tau_floor)
    return float(np.mean(x)), float(math.hypot(b * y_err, sr))


def steady_means(named_series, T, flags: list, tau_floor: float, slow=(),
                 following=()) -> dict:
    """Means and errors of T and of each ``(name, x)`` of ``named_series`` (steady parts, same
    samples): ``res[name]``, ``res[name + "_err"]``. T by :func:`mean_sem` with the relaxation
    bound (slow); a name in ``following`` (a stress, whose slow part follows T) by
    :func:`mean_sem_following` on T; any other by :func:`mean_sem`, with the bound if in ``slow``.
    Which observables are which is the engine's choice (what its samples are)."""
    res = {}
    res["T"], res["T_err"] = mean_sem(T, flags, "T", tau_floor, slow=True, bound_always=True)
    for name, x in named_series:
        if name in following:
            res[name], res[name + "_err"] = mean_sem_following(x, T, res["T_err"], flags, name,
                                                               tau_floor)
        else:
            res[name], res[name + "_err"] = mean_sem(x, flags, name, tau_floor,
                                                     slow=name in slow)
    return res


def ratio_sem(num, den, flags: list, name: str, tau_floor: float = 0.5) -> tuple[float, float]:
    """Ratio of sums Σnum/Σden (e.g. a rate: events over time), with the :func:`mean_sem` error
    of the per-sample ratio series (samples with den > 0)."""
    num = np.asarray(num, dtype=float)
    den = np.asarray(den, dtype=float)
    r = float(num.sum() / den.sum()) if den.sum() > 0 else math.nan
    good = den > 0
    _, err = mean_sem(num[good] / den[good], flags, name, tau_floor)
    return r, err


def drift_check(T, flags: list, zmax: float = 4.0) -> tuple:
    """(drift z of the steady series T or None if it has < 20 samples, passes): a z above
    ``zmax`` means T still drifts (flagged ``drift:T(z=...)``)."""
    if T.size < 20:
        return None, True
    dz = drift_z(T)
    if dz > zmax:
        flags.append(f"drift:T(z={dz:.1f})")
        return dz, False
    return dz, True


def collision_rates(n_coll, n_above, e_lost, heat, dt, N: int, flags: list,
                    tau_floor: float) -> dict:
    """The collision statistics of the steady samples, with errors (:func:`ratio_sem`):
    collision_frequency (collisions per particle per unit time, 2 n_coll / (N dt)),
    fraction_above (of the collisions, those above v_c) and zeta (energy lost / heat), with
    ``heat`` = 1.5 N ∫T dt over each sample."""
    res = {}
    res["collision_frequency"], res["collision_frequency_err"] = ratio_sem(
        2.0 * n_coll / N, dt, flags, "collision_frequency")
    res["fraction_above"], res["fraction_above_err"] = ratio_sem(
        n_above, n_coll, flags, "fraction_above", tau_floor)
    res["zeta"], res["zeta_err"] = ratio_sem(e_lost, heat, flags, "zeta", tau_floor)
    return res


def relaxation_floor(e1: float, e2: float, T: float, zeta: float, dt_sample: float, *,
                     phi: float = 0.01, chi: float = 1.0) -> tuple:
    """(tau_floor in samples, tau_relax, s) for :func:`mean_sem`: the relaxation time of T at
    fixed shear rate and its slope s = d ln γ̇ / d ln T on Grad's curve at this T.

    τ is the slowest eigenvalue of Grad's moment equations at this T
    (:func:`granshear.theory.relaxation_time`, rate control, with the run's ``phi`` and ``chi``),
    scaled by ζ_theory(T) / ζ (``zeta``: the measured cooling rate; τ ∝ 1/ζ at a fixed state).
    Measured in DSMC and EDMD at (0.80, 0.99) near both folds and at constant e = 0.8
    (benchmarks/bench_relaxation.py), the integrated autocorrelation time of T is 0.81–1.05 of
    this τ, while the energy-balance estimate 1/(2 s ζ) is 0.75–0.96 of it on the lower branch
    and at constant e (error bars up to ~13 % too small where the floor sets them). Where the
    eigenvalue is not a finite positive time (a fold, an unstable state, elastic) the floor is
    1/(2 s ζ) with s floored at 0.05. Elastic or undefined s: 1/2.
    """
    from granshear import theory        # lazy: stats stays importable without the theory
    s = 0.5
    tau = math.nan
    if not (e1 == e2 == 1.0) and T > 0:
        try:
            s = float(theory.dlog_gamma_dot_dlog_T(e1, e2, float(T)))
            if zeta > 0:
                with np.errstate(all="ignore"):
                    tau = (float(theory.relaxation_time(e1, e2, float(T), phi=phi, chi=chi))
                           * float(theory.zeta(e1, e2, float(T), phi, chi=chi)) / zeta)
        except (ValueError, FloatingPointError):
            pass
    if math.isnan(s):
        s = 0.5
    s = max(s, 0.05)
    if not (math.isfinite(tau) and tau > 0):
        tau = 1.0 / (2.0 * s * zeta) if zeta > 0 else 0.0
    floor = max(0.5, tau / dt_sample) if dt_sample > 0 else 0.5
    return floor, tau, s
