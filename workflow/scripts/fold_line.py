"""Fold points for e1 on a grid at fixed e2: the line of Fig. 3 (rule fold_line)."""
import pandas as pd

from granshear import sshape
from granshear.config import job_logging
from granshear.io import provenance, write_table

log = job_logging(snakemake.log[0])
e2 = float(snakemake.wildcards.e2)
phi = float(snakemake.params.phi)
rows = []
for e1 in snakemake.params.e1_values:
    for i, f in enumerate(sshape.fold_points(e1, e2, phi=phi)):
        rows.append({"e1": e1, "e2": e2, "phi": phi, "fold": i, "kind": f.kind, "T_star": f.T,
                     "gamma_dot_star": f.gamma_dot, "eta_star": f.eta, "dT_star": f.dT})
df = pd.DataFrame(rows, columns=["e1", "e2", "phi", "fold", "kind", "T_star", "gamma_dot_star",
                                 "eta_star", "dT_star"])
log.info("e2=%g: %d fold points over %d values of e1", e2, len(df), len(snakemake.params.e1_values))
write_table(snakemake.output[0], df,
            provenance({"e2": e2, "phi": phi, "e1_values": list(snakemake.params.e1_values)}))
