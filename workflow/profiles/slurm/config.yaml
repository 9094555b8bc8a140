# The same pipeline on a SLURM cluster (snakemake-executor-plugin-slurm, in the venv):
#
#   snakemake --workflow-profile workflow/profiles/slurm                         # paper grids
#   snakemake --workflow-profile workflow/profiles/slurm -n                      # dry run
#   snakemake --workflow-profile workflow/profiles/slurm \
#             --default-resources slurm_partition=NAME [slurm_account=ACCOUNT]   # choose a partition
#
# Without slurm_partition the jobs go to the cluster's default partition (marked * in `sinfo`).
# A command-line --default-resources replaces the block below as a whole; every rule sets its own
# runtime and mem_mb (workflow/rules/*.smk, the simulations' from config.yaml), so nothing else is
# lost. The venv and the working directory must be visible at the same paths on the compute nodes.
#
# Job states are read with `sacct` (the plugin's default), which needs SLURM accounting (slurmdbd).
# On a cluster without it add `--slurm-status-command squeue` (needs MinJobAge >= 120 s in
# slurm.conf, so that squeue still lists a finished job at the next status check). `.ci/slurm-up`
# brings up a one-node SLURM on this machine to try the profile (see the README).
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
  # slurm_partition: "NAME"      # or on the command line, see above
  # slurm_account: "ACCOUNT"     # if your cluster requires an account
  runtime: 15                    # minutes; only for a rule that sets none
  mem_mb: 1000
  cpus_per_task: 1

# The theory jobs take seconds each: they are submitted together as one SLURM job instead of ~20
# (group "theory"), run one after another inside it on one CPU. Snakemake sizes a group job by
# summing the CPUs and memory of members that could run in parallel unless a global resource limit
# stacks them in series; the `theory_slot` pool of 1 below is that limit (each theory job takes
# one slot). Without it the group asked one CPU per theory job (10 for config/ci.yaml, more for the
# paper grids) and could stay pending forever on a small partition. The group's time limit is the
# sum of its members' (runtime below, minutes).
resources:
  theory_slot: 1
set-resources:
  theory_curve: {theory_slot: 1, runtime: 5, mem_mb: 500}
  fold_line: {theory_slot: 1, runtime: 10, mem_mb: 500}
  phase_classification: {theory_slot: 1, runtime: 10, mem_mb: 500}
  phase_boundary: {theory_slot: 1, runtime: 10, mem_mb: 500}
  # the simulations' time and memory come from config.yaml (md.<fig>.runtime_min, mem_mb);
  # override here for your machine, e.g. run_md: {runtime: 240}
groups:
  theory_curve: theory
  fold_line: theory
  phase_classification: theory
  phase_boundary: theory
group-components:
  theory: 100
