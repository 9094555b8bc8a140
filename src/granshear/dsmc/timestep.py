"""The time-step error of the DSMC: :func:`extrapolate_dt` (fit of results at several dt_factor
to Δt → 0) and :func:`dt_scan` (run_shear at each dt_factor, then the fit)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granshear.drive import check_int

from .shear import run_shear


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
    order = check_int("order", order, 1, 4)
    powers = [order] + [check_int("extra_orders", k, 1, 6) for k in extra_orders]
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
