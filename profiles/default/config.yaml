# Workflow profile used automatically by `snakemake` run from the repository root
# (Snakemake looks for profiles/default in the working directory and beside the Snakefile; disable
# with `--workflow-profile none`). Command-line options override these.
cores: 2                  # the reference machine; `-j N` on the command line overrides
keep-going: true          # one failed simulation does not stop the independent ones
rerun-incomplete: true    # a job killed mid-run is redone (its outputs are atomic anyway)
retries: 0                # runs are seeded and deterministic: a retry would fail the same way
printshellcmds: true
show-failed-logs: true    # print a failed job's log (results/logs/...) in the terminal
default-resources:
  mem_mb: 1000
  runtime: 30             # minutes
