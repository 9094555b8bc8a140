"""S-shaped flow curves: fold points, the bistable window, the three branches, the phase boundary.

The steady state is parametric in T (NOTES.md item 3): γ̇(T) is single valued, η(γ̇) is multivalued
where dγ̇/dT < 0. With s(T) = d ln γ̇ / d ln T (closed form in :mod:`granshear.theory`), fold points
are the roots of s. s → 1/2 in both Bagnold limits and depends on T only through x = v_c²/4T, so it
is independent of φ: φ rescales γ̇ (∝ n) but moves no fold in T, and leaves the phase boundary in
(e1, e2) unchanged. The φ argument is kept (and validated) so that γ̇* and η* of the folds are those
of the requested density.

How the folds are found (not by sign changes on a plot grid alone):
1. s is evaluated on a log-T scan grid (``n_scan`` points over T ∈ [1e-4, 1e4]); every sign change
   is refined by Brent's method to ``xtol`` in ln T;
2. every local minimum of s on the scan grid with s < ``MIN_PROBE`` is refined by bounded Brent
   minimisation, and if the refined minimum is negative its two roots are bracketed by the minimum
   and the neighbouring grid points, and refined. This finds pairs of folds closer together than
   the scan spacing, down to the cusp.
The phase boundary is where the minimum of s over T is zero (the two folds merge in a cusp); it is
found by Brent's method on e2 at fixed e1.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import optimize

from .theory import SteadyState, check_pair, check_phi, dlog_gamma_dot_dlog_T, steady_state

SCAN_LOG_T = (np.log(1e-4), np.log(1e4))
N_SCAN = 161
MIN_PROBE = 0.3  # s minima below this on the scan grid are refined (s = 1/2 far from the step)
XTOL_LOG_T = 1e-13


@dataclass(frozen=True)
class Fold:
    """A fold point of γ̇(T): where dγ̇/dT = 0. ``kind`` is 'max' (γ̇ local maximum, the lower
    branch ends: jump up) or 'min' (γ̇ local minimum, the upper branch ends: jump down)."""

    T: float
    gamma_dot: float
    eta: float
    dT: float
    kind: str


def _s(e1, e2, u, v_c):
    return float(dlog_gamma_dot_dlog_T(e1, e2, np.exp(u), v_c))


def _min_s_near(e1, e2, u, s, i, v_c):
    """Refine the local minimum of s around scan index i: (u_min, s_min)."""
    lo, hi = u[max(i - 1, 0)], u[min(i + 1, len(u) - 1)]
    res = optimize.minimize_scalar(lambda v: _s(e1, e2, v, v_c), bounds=(lo, hi),
                                   method="bounded", options={"xatol": 1e-12})
    if res.fun < s[i]:
        return float(res.x), float(res.fun)
    return float(u[i]), float(s[i])


def fold_log_T(e1, e2, v_c=1.0, n_scan=N_SCAN, xtol=XTOL_LOG_T) -> list[float]:
    """ln T of every fold point, sorted. Empty when γ̇(T) is monotonic."""
    e1, e2 = check_pair(e1, e2)
    if e1 == e2:
        return []  # constant e: s ≡ 1/2 exactly
    u = np.linspace(*SCAN_LOG_T, int(n_scan))
    s = dlog_gamma_dot_dlog_T(e1, e2, np.exp(u), v_c)
    f = lambda v: _s(e1, e2, v, v_c)  # noqa: E731
    roots = []
    for i in np.nonzero(np.sign(s[:-1]) * np.sign(s[1:]) < 0)[0]:
        roots.append(optimize.brentq(f, u[i], u[i + 1], xtol=xtol, rtol=1e-15))
    # pairs of roots hidden between two scan points: refine each interior local minimum
    interior = np.nonzero((s[1:-1] <= s[:-2]) & (s[1:-1] <= s[2:]) & (s[1:-1] < MIN_PROBE))[0] + 1
    for i in interior:
        if s[i] < 0 or (s[i - 1] < 0) or (s[i + 1] < 0):
            continue  # roots around it already bracketed by sign changes
        um, sm = _min_s_near(e1, e2, u, s, i, v_c)
        if sm < 0:
            roots.append(optimize.brentq(f, u[i - 1], um, xtol=xtol, rtol=1e-15))
            roots.append(optimize.brentq(f, um, u[i + 1], xtol=xtol, rtol=1e-15))
    # the high-T end: with e2 = 1, γ̇ → 0 as T → ∞ (s → −1/2) and the scan may end negative
    return sorted(roots)


def fold_points(e1, e2, phi=0.01, v_c=1.0, n_scan=N_SCAN) -> list[Fold]:
    """Fold points ordered by T, each with (T*, γ̇*, η*, ΔT*); empty when there is no S-shape."""
    check_phi(phi)
    lt = fold_log_T(e1, e2, v_c, n_scan)
    if not lt:
        return []
    T = np.exp(np.array(lt))
    st = steady_state(e1, e2, T, phi, v_c)
    # kind from the sign of s just below the fold
    below = dlog_gamma_dot_dlog_T(e1, e2, T * np.exp(-1e-6), v_c)
    return [Fold(T=float(st.T[k]), gamma_dot=float(st.gamma_dot[k]), eta=float(st.eta[k]),
                 dT=float(st.dT[k]), kind="max" if below[k] > 0 else "min")
            for k in range(len(T))]


def bistable_window(e1, e2, phi=0.01, v_c=1.0):
    """(γ̇*_down, γ̇*_up): the shear rates between which two stable branches coexist, or None.

    γ̇*_up is the local maximum of γ̇(T) (end of the lower branch: jump up), γ̇*_down the local
    minimum (end of the upper branch: jump down).
    """
    fps = fold_points(e1, e2, phi, v_c)
    ups = [f for f in fps if f.kind == "max"]
    downs = [f for f in fps if f.kind == "min"]
    if not ups or not downs:
        return None
    return (downs[0].gamma_dot, ups[0].gamma_dot)


def branches(e1, e2, phi=0.01, n=400, T_min=1e-3, T_max=1e2, v_c=1.0) -> dict[str, SteadyState]:
    """The flow curve split at the folds into 'lower' (stable, low T), 'unstable' (dγ̇/dT < 0) and
    'upper' (stable, high T). Without an S-shape only 'lower' is returned (the whole curve).

    Each branch is sampled on ``n`` log-spaced temperatures and includes its end folds exactly.
    """
    fps = fold_points(e1, e2, phi, v_c)
    if len(fps) < 2:
        T = np.geomspace(T_min, T_max, int(n))
        return {"lower": steady_state(e1, e2, T, phi, v_c)}
    t1, t2 = fps[0].T, fps[1].T
    edges = {"lower": (min(T_min, t1 / 10), t1), "unstable": (t1, t2),
             "upper": (t2, max(T_max, t2 * 10))}
    return {k: steady_state(e1, e2, np.geomspace(a, b, int(n)), phi, v_c)
            for k, (a, b) in edges.items()}


# ----------------------------------------------------------------------------- phase boundary
def min_slope(e1, e2, v_c=1.0, n_scan=N_SCAN) -> float:
    """min over T of s = d ln γ̇/d ln T. Negative ⇔ S-shape; zero on the phase boundary."""
    e1, e2 = check_pair(e1, e2)
    if e1 == e2:
        return 0.5
    u = np.linspace(*SCAN_LOG_T, int(n_scan))
    s = dlog_gamma_dot_dlog_T(e1, e2, np.exp(u), v_c)
    i = int(np.argmin(s))
    if i == 0 or i == len(u) - 1:
        return float(s[i])
    return _min_s_near(e1, e2, u, s, i, v_c)[1]


def critical_e2(e1, phi=0.01, v_c=1.0, xtol=1e-12):
    """The e2 on the phase boundary for this e1: S-shapes exist for e2 above it (up to 1).

    Returns None where no boundary exists (e1 = 1: no S-shape for any e2 <= 1). Found by Brent's
    method on min_T s(T; e1, e2) = 0, to ``xtol`` in e2.
    """
    from .restitution import check_e

    e1 = check_e("e1", e1)
    check_phi(phi)
    if e1 == 1.0:
        return None
    h = lambda e2: min_slope(e1, e2, v_c)  # noqa: E731
    if h(1.0) >= 0.0:
        return None
    return float(optimize.brentq(h, e1, 1.0, xtol=xtol, rtol=1e-15))


def phase_boundary(e1_values, phi=0.01, v_c=1.0) -> pd.DataFrame:
    """The boundary curve e2_c(e1) on the given e1 values (NaN where none)."""
    e1v = np.atleast_1d(np.asarray(e1_values, dtype=float))
    e2c = [critical_e2(e1, phi, v_c) for e1 in e1v]
    return pd.DataFrame({"e1": e1v, "e2_critical": [np.nan if c is None else c for c in e2c]})


def classify(e1_values, e2_values, phi=0.01, v_c=1.0) -> np.ndarray:
    """Number of fold points at every (e1, e2) of a grid: n_folds[i, j] for e1_values[i],
    e2_values[j]. 0: single-valued η(γ̇); 2: S-shape; 1: only at e2 = 1 (γ̇ has a maximum and no
    steady state exists above it); -1 at e1 = e2 = 1 (elastic: no steady state)."""
    check_phi(phi)
    e1v = np.atleast_1d(np.asarray(e1_values, dtype=float))
    e2v = np.atleast_1d(np.asarray(e2_values, dtype=float))
    out = np.zeros((e1v.size, e2v.size), dtype=int)
    for i, a in enumerate(e1v):
        for j, b in enumerate(e2v):
            if a == 1.0 and b == 1.0:
                out[i, j] = -1  # elastic: no steady state at all
                continue
            out[i, j] = len(fold_log_T(a, b, v_c))
    return out
