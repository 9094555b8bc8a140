"""Join Fig. 2's stress-controlled results into one table, one row per run (rule join_stress).

Columns as results/tables/md_fig2.csv's, plus sigma_star (imposed), gamma_dot_err (of the
controlled rate's steady mean) and branch: Grad's branch of the state at that stress ('lower',
'middle', 'upper' by its temperature against the fold temperatures; 'unique' without folds).
The scurve figure reads sigma_star, gamma_dot_star, gamma_dot_err (and T_star) from it."""
import json

import pandas as pd

from granshear import sshape
from granshear.config import job_logging
from granshear.io import provenance, write_table
from granshear.simresult import table_row

log = job_logging(snakemake.log[0])
FIELDS = ("T", "T_err", "eta", "eta_err", "P_xy", "P_xy_err", "dT", "dT_err", "gamma_dot_err")
rows = []
for path in snakemake.input:
    with open(path) as fh:
        d = json.load(fh)
    p, r = d["params"], d["result"]
    folds = sorted(f.T for f in sshape.fold_points(r["e1"], r["e2"], r["phi"]))
    T0 = p["T_init"]
    branch = ("unique" if len(folds) != 2 else
              "lower" if T0 < folds[0] else "upper" if T0 > folds[1] else "middle")
    row = table_row(r, FIELDS, engine=r["engine"], e1=r["e1"], e2=r["e2"], phi=r["phi"],
                    sigma_star=p["sigma"], gamma_dot_star=r["gamma_dot"], branch=branch,
                    seed=r["seed"], n_particles=r["n_particles"],
                    collisions_per_particle=p["collisions_per_particle"], T_init_star=T0)
    row["result_file"] = path
    rows.append(row)
df = pd.DataFrame(rows)
log.info("%d stress-controlled runs", len(df))
write_table(snakemake.output[0], df, provenance({"inputs": list(snakemake.input)}))
