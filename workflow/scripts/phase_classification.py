"""Grid classification of the (e1, e2) plane for Fig. 4 (rule phase_classification)."""
import numpy as np
import pandas as pd

from granshear import sshape
from granshear.config import job_logging
from granshear.io import provenance, write_table

log = job_logging(snakemake.log[0])
phi = float(snakemake.params.phi)
e1 = np.asarray(snakemake.params.e1_values, dtype=float)
e2 = np.asarray(snakemake.params.e2_values, dtype=float)
n = np.asarray(sshape.classify(e1, e2, phi=phi), dtype=int)  # n[i, j] for e1[i], e2[j]
E1, E2 = np.meshgrid(e1, e2, indexing="ij")
df = pd.DataFrame({"e1": E1.ravel(), "e2": E2.ravel(), "phi": phi, "n_folds": n.ravel(),
                   "s_shape": n.ravel() >= 2})
log.info("%d x %d grid: S-shape at %d points", len(e1), len(e2), int(df["s_shape"].sum()))
write_table(snakemake.output[0], df,
            provenance({"phi": phi, "e1_values": e1.tolist(), "e2_values": e2.tolist()}))
