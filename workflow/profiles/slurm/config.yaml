# The same pipeline on a SLURM cluster (snakemake-executor-plugin-slurm, in the venv):
#
#   snakemake --workflow-profile workflow/profiles/slurm            # paper grids
#   snakemake --workflow-profile workflow/profiles/slurm -n         # dry run: what would be submitted
#
# Edit slurm_partition (and slurm_account if your cluster needs one) below first. The venv must be
# visible on the compute nodes (same path), since every job runs `python` from it.
executor: slurm
jobs: 100                 # at most this many SLURM jobs queued or running at once
latency-wait: 60          # shared file systems can be slow to show a finished job's files
keep-going: true
rerun-incomplete: true
retries: 1                # a job killed for time/memory is resubmitted once; run_md asks for
                          # runtime_min * attempt minutes, so the retry gets twice the time
printshellcmds: true
show-failed-logs: true

default-resources:
  slurm_partition: "CHANGE_ME"   # your partition (sinfo -s); see also slurm_account
  # slurm_account: "CHANGE_ME"   # uncomment if your cluster requires an account
  runtime: 15                    # minutes
  mem_mb: 1000
  cpus_per_task: 1

# Per-rule requests. The simulations' time and memory come from config.yaml (md.<fig>.runtime_min,
# md.<fig>.mem_mb); override here for your machine, e.g. run_md: {runtime: 240}.
set-resources:
  warmup_numba:
    runtime: 30
    mem_mb: 1000
  theory_curve:
    runtime: 5
    mem_mb: 500
  fold_line:
    runtime: 10
    mem_mb: 500
  phase_classification:
    runtime: 10
    mem_mb: 500
  phase_boundary:
    runtime: 10
    mem_mb: 500

# The theory jobs take seconds each: submit them together as one SLURM job instead of ~20.
groups:
  theory_curve: theory
  fold_line: theory
  phase_classification: theory
  phase_boundary: theory
group-components:
  theory: 100
