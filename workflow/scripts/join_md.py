"""Join one figure's simulation results into a table, one row per run (rule join_md)."""
import json

import pandas as pd

from granshear.config import job_logging
from granshear.io import provenance, write_table
from granshear.simresult import table_row

# the measured quantities tabulated, with their errors (columns: granshear.simresult.TABLE_COLUMNS)
FIELDS = ("T", "T_err", "dT", "dT_err", "eta", "eta_err", "P_xy", "P_xy_err", "P_yy_minus_P_zz",
          "P_yy_minus_P_zz_err", "collision_frequency", "collision_frequency_err",
          "fraction_above", "fraction_above_err", "zeta", "zeta_err")

log = job_logging(snakemake.log[0])
rows = []
for path in snakemake.input:
    with open(path) as fh:
        d = json.load(fh)
    p, r = d["params"], d["result"]
    row = table_row(r, FIELDS, engine=r["engine"], e1=r["e1"], e2=r["e2"], phi=r["phi"],
                    gamma_dot_star=r["gamma_dot"], branch=p["branch"], seed=r["seed"],
                    n_particles=r["n_particles"],
                    collisions_per_particle=p["collisions_per_particle"],
                    T_init_star=r["T_init"], T_init_rule=p["T_init_rule"])
    row["result_file"] = path
    rows.append(row)
df = pd.DataFrame(rows)
log.info("%d runs", len(df))
write_table(snakemake.output[0], df, provenance({"inputs": list(snakemake.input)}))
