"""Theory, DSMC and MD at the same state points: the ratios that separate Grad's error from density.

At a point (e1, e2, γ̇*) every simulation is compared with Grad's steady state on the branch it
ended on (the root of γ̇(T) = γ̇ nearest its measured T, so a run that jumped branches is compared
with the branch it is on, and the table says which). Three theory columns are given:

- ``*_grad``: the paper's dilute theory (χ = 1);
- ``*_grad_chi``: the same with every collision rate scaled by the Carnahan–Starling χ(φ) (the
  leading finite-density effect on a dilute MD: at fixed γ̇, T, ΔT and η all scale as 1/χ² for
  constant e);
- the ratios sim / Grad, with one-standard-error bars from the simulation alone.

DSMC/Grad measures Grad's approximation (the DSMC solves the Boltzmann equation); MD/DSMC measures
what finite density (and any inhomogeneity) adds.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from . import theory as th

QUANTITIES = ("T_star", "eta_star", "dT_star")
_THEORY_FIELD = {"T_star": "T", "eta_star": "eta", "dT_star": "dT"}


def grad_on_branch(e1, e2, gamma_dot, T_measured, phi=0.01, chi=1.0):
    """Grad's steady state at γ̇ on the branch nearest ``T_measured``: (state, branch index, n roots)."""
    roots = th.temperatures_at(e1, e2, gamma_dot, phi=phi, chi=chi)
    k = int(np.argmin(np.abs(np.log(roots / T_measured)))) if np.isfinite(T_measured) else 0
    return th.steady_state(e1, e2, roots[k], phi, chi=chi), k, len(roots)


def ratios_to_theory(md: pd.DataFrame, phi=0.01) -> pd.DataFrame:
    """One row per simulation run of ``md`` (a joined simulation table) with Grad's values and the
    ratios sim/Grad for T*, η*, ΔT*; plus sim/DSMC where a DSMC run of the same point exists."""
    chi = th.chi_carnahan_starling(phi)
    rows = []
    for _, r in md.iterrows():
        g, k, nroots = grad_on_branch(r.e1, r.e2, r.gamma_dot_star, r.T_star, phi)
        gc, _, _ = grad_on_branch(r.e1, r.e2, r.gamma_dot_star, r.T_star, phi, chi)
        row = {"engine": r.engine, "e1": r.e1, "e2": r.e2, "gamma_dot_star": r.gamma_dot_star,
               "branch": r.branch, "seed": r.seed, "theory_branch": ["lower", "unstable", "upper"][k]
               if nroots == 3 else "unique", "steady": r.steady, "homogeneous": r.homogeneous,
               "n_particles": r.n_particles, "collisions_per_particle": r.collisions_per_particle}
        for q in QUANTITIES:
            f = _THEORY_FIELD[q]
            tv, tc = float(np.asarray(getattr(g, f))), float(np.asarray(getattr(gc, f)))
            row[f"{q}"] = r[q]
            row[f"{q}_err"] = r[f"{q}_err"]
            row[f"{q}_grad"] = tv
            row[f"{q}_grad_chi"] = tc
            row[f"{q}_ratio"] = r[q] / tv
            row[f"{q}_ratio_err"] = r[f"{q}_err"] / tv
            row[f"{q}_grad_chi_ratio"] = tc / tv
        rows.append(row)
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    # sim / DSMC at the same (point, start branch, seed-averaged DSMC)
    key = ["e1", "e2", "gamma_dot_star", "branch"]
    ds = out[out.engine == "dsmc"].groupby(key)[[f"{q}" for q in QUANTITIES]].mean()
    for q in QUANTITIES:
        ref = out.join(ds[[q]].rename(columns={q: "_ref"}), on=key)["_ref"]
        out[f"{q}_over_dsmc"] = out[q] / ref
    return out
