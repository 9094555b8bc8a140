"""The Enskog–Grad S-shape boundary e2_c(e1) at one phi, with the dilute one (rule enskog_boundary)."""
from granshear import enskog, sshape
from granshear.config import job_logging
from granshear.io import provenance, write_table
from granshear.progress import Progress

log = job_logging(snakemake.log[0])
phi = float(snakemake.wildcards.phi)
e1 = [float(x) for x in snakemake.params.e1_values]
prog = Progress(len(e1), f"enskog boundary phi={phi:g}", unit="e1")
rows = []
for k, a in enumerate(e1):
    rows.append(enskog.critical_e2(a, phi=phi))
    prog.update(k + 1, e1=a, e2_c=rows[-1])
prog.close()
df = sshape.phase_boundary(e1)  # dilute: independent of phi (NOTES.md item 3)
df = df.rename(columns={"e2_critical": "e2_dilute_critical"})
df.insert(1, "phi", phi)
df.insert(2, "e2_critical", rows)
log.info("phi=%g: boundary at %d of %d values of e1", phi, int(df["e2_critical"].notna().sum()),
         len(e1))
write_table(snakemake.output[0], df, provenance({"phi": phi, "e1_values": e1,
                                                  "theory": "granshear.enskog.critical_e2"}))
