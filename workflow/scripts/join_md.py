"""Join one figure's simulation results into a table, one row per run (rule join_md)."""
import json

import pandas as pd

from granshear.config import job_logging
from granshear.io import provenance, write_table

# result field -> column (reduced units, named with _star; see src/granshear/__init__.py)
COLUMNS = {"T": "T_star", "T_err": "T_star_err", "dT": "dT_star", "dT_err": "dT_star_err",
           "eta": "eta_star", "eta_err": "eta_star_err", "P_xy": "P_xy_star",
           "P_xy_err": "P_xy_star_err", "P_yy_minus_P_zz": "P_yy_minus_P_zz_star",
           "P_yy_minus_P_zz_err": "P_yy_minus_P_zz_star_err",
           "collision_frequency": "collision_frequency_star",
           "collision_frequency_err": "collision_frequency_star_err",
           "fraction_above": "fraction_above", "fraction_above_err": "fraction_above_err",
           "zeta": "zeta_star", "zeta_err": "zeta_star_err"}

log = job_logging(snakemake.log[0])
rows = []
for path in snakemake.input:
    with open(path) as fh:
        d = json.load(fh)
    p, r = d["params"], d["result"]
    row = {"engine": r["engine"], "e1": r["e1"], "e2": r["e2"], "phi": r["phi"],
           "gamma_dot_star": r["gamma_dot"], "branch": p["branch"], "seed": r["seed"],
           "n_particles": r["n_particles"], "collisions_per_particle": p["collisions_per_particle"],
           "T_init_star": r["T_init"], "T_init_rule": p["T_init_rule"]}
    row.update({col: r.get(key) for key, col in COLUMNS.items()})
    row.update({"steady": r["steady"], "homogeneous": r["homogeneous"],
                "flags": ";".join(r.get("flags") or []), "n_collisions": r["n_collisions"],
                "wall_seconds": r["wall_seconds"], "result_file": path})
    rows.append(row)
df = pd.DataFrame(rows)
log.info("%d runs", len(df))
write_table(snakemake.output[0], df, provenance({"inputs": list(snakemake.input)}))
