"""The S-shape boundary e2_c(e1) for Fig. 4 (rule phase_boundary)."""

from granshear import sshape
from granshear.config import job_logging
from granshear.io import provenance, write_table

log = job_logging(snakemake.log[0])
phi = float(snakemake.params.phi)
e1 = list(snakemake.params.e1_values)
df = sshape.phase_boundary(e1, phi=phi)
df.insert(1, "phi", phi)
log.info("boundary found at %d of %d values of e1", int(df["e2_critical"].notna().sum()), len(e1))
write_table(snakemake.output[0], df, provenance({"phi": phi, "e1_values": e1}))
