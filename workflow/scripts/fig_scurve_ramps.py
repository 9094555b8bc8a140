"""Shear-rate ramps up and down through the bistable window (rule scurve_ramps).

Outputs (each with its .meta.json provenance):
* jumps: one row per (ramp rate, sweep): the shear rate at which T* crossed the jump threshold
         (granshear.dynamics.ramp), the fold it converges to, the delay |ln(gamma_dot_jump /
         gamma_dot_fold)|, and whether the jump happened within the sweep (``completed``).
         ``source`` is 'theory'; simulation tables of the same columns can be overlaid.
* loops: the states of the ramps listed under scurve.ramp.loops (t*, gamma_dot*, T*, eta*, ...).
"""
import numpy as np
import pandas as pd

from granshear import dynamics
from granshear.config import job_logging
from granshear.io import provenance, write_table

log = job_logging(snakemake.log[0])
p = dict(snakemake.params)
e1, e2, phi, kind = float(p["e1"]), float(p["e2"]), float(p["phi"]), str(p["kind"])
rates = sorted({float(r) for r in p["rates"]} | {float(r) for r in p["loops"]}, reverse=True)
loops = {float(r) for r in p["loops"]}

rows, loop_frames = [], []
for i, r in enumerate(rates):
    R = dynamics.ramp(e1, e2, r, gamma_dot_min=p["gamma_dot_min"],
                      gamma_dot_max=p["gamma_dot_max"], kind=kind, n_out=int(p["n_out"]),
                      phi=phi)
    for sweep, g, fold in (("up", R.gamma_dot_jump_up, R.gamma_dot_fold_up),
                           ("down", R.gamma_dot_jump_down, R.gamma_dot_fold_down)):
        rows.append({"source": "theory", "e1": e1, "e2": e2, "phi": phi, "kind": kind,
                     "rate": r, "sweep": sweep, "gamma_dot_jump_star": g,
                     "gamma_dot_fold_star": fold, "delay": abs(np.log(g / fold)),
                     "T_threshold_star": R.T_jump, "completed": bool(np.isfinite(g))})
    log.info("ramp %d/%d, rate %g (%s): jumps up at %.6g (fold %.6g), down at %.6g (fold %.6g)",
             i + 1, len(rates), r, kind, R.gamma_dot_jump_up, R.gamma_dot_fold_up,
             R.gamma_dot_jump_down, R.gamma_dot_fold_down)
    if r in loops:
        f = R.loop.to_frame()
        f.insert(0, "sweep", R.sweep)
        f.insert(0, "rate", r)
        f.insert(0, "kind", kind)
        loop_frames.append(f)

meta = provenance(p)
write_table(snakemake.output.jumps, pd.DataFrame(rows), meta)
cols = ["kind", "rate", "sweep", "t_star", "gamma_dot_star", "T_star", "dT_star", "P_xy_star",
        "eta_star"]
write_table(snakemake.output.loops,
            pd.concat(loop_frames, ignore_index=True) if loop_frames else pd.DataFrame(columns=cols),
            meta)
