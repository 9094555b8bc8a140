"""Concatenate per-job CSV tables: each named input list goes to the output of the same name."""
import pandas as pd

from granshear.config import job_logging
from granshear.io import provenance, write_table

log = job_logging(snakemake.log[0])
for name, path in snakemake.output.items():
    files = list(snakemake.input[name])
    df = pd.concat([pd.read_csv(f) for f in files], ignore_index=True)
    log.info("%s: %d rows from %d tables", path, len(df), len(files))
    write_table(path, df, provenance({"inputs": files}))
