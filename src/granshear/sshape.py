"""S-shaped flow curves: fold points, the bistable window, the three branches, the phase boundary.

The steady state is parametric in T (NOTES.md item 3): γ̇(T) is single valued, η(γ̇) is multivalued
where dγ̇/dT < 0. With s(T) = d ln γ̇ / d ln T (closed form in :mod:`granshear.theory`), fold points
are the roots of s. s → 1/2 in both Bagnold limits and depends on T only through x = v_c²/4T, so it
is independent of φ: φ rescales γ̇ (∝ n) but moves no fold in T, and leaves the phase boundary in
(e1, e2) unchanged. The φ argument is kept (and validated) so that γ̇* and η* of the folds are those
of the requested density.

Fold temperatures are root-found, not read off a plot grid, by :func:`granshear.theory.fold_log_T`
(a log-T scan, Brent on every sign change of s, and bounded minimisation of s between scan points,
so close pairs of folds are found down to the cusp); it lives in the theory because
:func:`granshear.theory.temperatures_at` inverts γ̇(T) between the folds. This module builds on it.
The phase boundary is where the minimum of s over T is zero (the two folds merge in a cusp); it is
found by Brent's method on e2 at fixed e1.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import optimize

from .theory import (MIN_PROBE, N_SCAN, SCAN_LOG_T, XTOL_LOG_T, SteadyState, check_pair,  # noqa: F401
                     check_phi, dlog_gamma_dot_dlog_T, fold_log_T, fold_temperatures,
                     refine_slope_minimum, steady_state)


@dataclass(frozen=True)
class Fold:
    """A fold point of γ̇(T): where dγ̇/dT = 0. ``kind`` is 'max' (γ̇ local maximum, the lower
    branch ends: jump up) or 'min' (γ̇ local minimum, the upper branch ends: jump down)."""

    T: float
    gamma_dot: float
    eta: float
    dT: float
    kind: str


def fold_points(e1, e2, phi=0.01, v_c=1.0, n_scan=N_SCAN) -> list[Fold]:
    """Fold points ordered by T, each with (T*, γ̇*, η*, ΔT*); empty when there is no S-shape."""
    T = np.array(fold_temperatures(e1, e2, phi, v_c, n_scan))
    if not T.size:
        return []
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
    return refine_slope_minimum(e1, e2, u, s, i, v_c)[1]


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
