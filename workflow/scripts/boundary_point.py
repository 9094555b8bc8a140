"""The critical e2 of the S-shape boundary for one e1 (rule boundary_point)."""
import math

import pandas as pd

from granshear import sshape
from granshear.config import job_logging
from granshear.io import provenance, write_table

log = job_logging(snakemake.log[0])
e1 = float(snakemake.wildcards.e1)
phi = float(snakemake.params.phi)
e2c = sshape.critical_e2(e1, phi=phi)
e2c = math.nan if e2c is None else float(e2c)
log.info("e1=%g: e2_critical=%s", e1, e2c)
write_table(snakemake.output[0], pd.DataFrame({"e1": [e1], "phi": [phi], "e2_critical": [e2c]}),
            provenance({"e1": e1, "phi": phi}))
