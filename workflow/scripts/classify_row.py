"""Number of folds of gamma_dot*(T*) for one e1 and the e2 grid of Fig. 4 (rule classify_row)."""
import numpy as np
import pandas as pd

from granshear import sshape
from granshear.config import job_logging
from granshear.io import provenance, write_table

log = job_logging(snakemake.log[0])
e1 = float(snakemake.wildcards.e1)
phi = float(snakemake.params.phi)
e2 = np.asarray(snakemake.params.e2_values, dtype=float)
n = np.asarray(sshape.classify([e1], e2, phi=phi)).reshape(-1)
df = pd.DataFrame({"e1": e1, "e2": e2, "phi": phi, "n_folds": n.astype(int),
                   "s_shape": n >= 2})
log.info("e1=%g: S-shape at %d of %d values of e2", e1, int((n >= 2).sum()), len(e2))
write_table(snakemake.output[0], df, provenance({"e1": e1, "phi": phi, "e2_values": e2.tolist()}))
