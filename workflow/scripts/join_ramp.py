"""Join the simulated ramps of scurve.md into two tables (rule join_ramp).

* jumps: one row per (run, sweep), the columns of results/tables/ramp_jumps.csv (source = the
  engine; gamma_dot_fold_star and delay against Grad's fold) plus seed and n_particles;
* loops: the block-averaged loops, one row per block: engine, e1, e2, kind, rate, seed,
  n_particles, sweep, t_star, gamma_dot_star, T_star, eta_star, n_samples (samples in the block).
"""
import json
import math

import pandas as pd

from granshear.config import job_logging
from granshear.io import provenance, write_table

log = job_logging(snakemake.log[0])
jump_rows, loop_frames = [], []
for path in snakemake.input:
    with open(path) as fh:
        d = json.load(fh)
    p, r = d["params"], d["result"]
    th = r["theory"]
    for sweep in ("up", "down"):
        g = r[f"gamma_dot_jump_{sweep}"]
        g = math.nan if g is None else float(g)
        fold = float(th.get(f"gamma_dot_fold_{sweep}", math.nan))
        jump_rows.append({"source": r["engine"], "e1": r["e1"], "e2": r["e2"], "phi": p["phi"],
                          "kind": r["kind"], "rate": r["rate"], "sweep": sweep,
                          "gamma_dot_jump_star": g, "gamma_dot_fold_star": fold,
                          "delay": abs(math.log(g / fold)) if g > 0 and fold > 0 else math.nan,
                          "T_threshold_star": r["T_jump"], "completed": bool(math.isfinite(g)),
                          "theory_gamma_dot_jump_star": th.get(f"gamma_dot_jump_{sweep}"),
                          "seed": r["seed"], "n_particles": r["n_particles"],
                          "flags": ";".join(r.get("flags") or []), "result_file": path})
    lp = r["loop"]
    f = pd.DataFrame({"sweep": lp["sweep"], "t_star": lp["t"], "gamma_dot_star": lp["gamma_dot"],
                      "T_star": lp["T"], "eta_star": lp["eta"], "n_samples": lp["n"]})
    for i, (k, v) in enumerate((("engine", r["engine"]), ("e1", r["e1"]), ("e2", r["e2"]),
                                ("kind", r["kind"]), ("rate", r["rate"]), ("seed", r["seed"]),
                                ("n_particles", r["n_particles"]))):
        f.insert(i, k, v)
    loop_frames.append(f)
jumps = pd.DataFrame(jump_rows)
loops = pd.concat(loop_frames, ignore_index=True)
log.info("%d ramps, %d loop blocks", len(snakemake.input), len(loops))
meta = provenance({"inputs": list(snakemake.input)})
write_table(snakemake.output.jumps, jumps, meta)
write_table(snakemake.output.loops, loops, meta)
