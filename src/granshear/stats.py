"""Statistics of simulation time series: steady-state detection and block-average error bars.

Used by every engine (MD and DSMC), so their error bars mean the same thing: one standard error of
the time average over the steady part of the run.

- :func:`detect_transient` — MSER-5 truncation (White, Simulation 69, 323 (1997)): the start of the
  steady part is the truncation point that minimises the marginal standard error of what is left.
  A run whose optimum lies in the second half of the series never settled and is flagged.
- :func:`block_average` — mean and standard error from ``n_blocks`` contiguous blocks; with
  :func:`blocking_sem`, the Flyvbjerg–Petersen blocking analysis that checks the blocks are long enough.
"""
from __future__ import annotations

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
