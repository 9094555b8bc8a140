"""The bistable window of one law against phi: gamma_dot* of the two folds, Enskog–Grad and dilute
(rule enskog_window). NaN (columns *_critical) where the S-shape is gone."""
import math

import pandas as pd

from granshear import enskog, sshape
from granshear.config import job_logging
from granshear.io import provenance, write_table
from granshear.progress import Progress

log = job_logging(snakemake.log[0])
e1, e2 = float(snakemake.wildcards.e1), float(snakemake.wildcards.e2)
phis = [float(p) for p in snakemake.params.phi_values]
prog = Progress(len(phis), f"enskog window ({e1:g}, {e2:g})", unit="phi")
rows = []
for k, phi in enumerate(phis):
    w = enskog.bistable_window(e1, e2, phi=phi)
    d = sshape.bistable_window(e1, e2, phi)
    rows.append({"e1": e1, "e2": e2, "phi": phi, "chi": enskog.chi(phi),
                 "gamma_dot_down_critical": w[0] if w else math.nan,
                 "gamma_dot_up_critical": w[1] if w else math.nan,
                 "gamma_dot_down_dilute_critical": d[0] if d else math.nan,
                 "gamma_dot_up_dilute_critical": d[1] if d else math.nan})
    prog.update(k + 1, phi=phi)
prog.close()
df = pd.DataFrame(rows)
log.info("window found at %d of %d phi", int(df["gamma_dot_up_critical"].notna().sum()), len(df))
write_table(snakemake.output[0], df, provenance({"e1": e1, "e2": e2, "phi_values": phis,
                                                  "theory": "granshear.enskog.bistable_window"}))
