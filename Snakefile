# granshear: regenerate the four figures of Kikuchi, Kobayashi & Takada (arXiv:2603.19605).
#
#   snakemake -j2                              # all figures, config/config.yaml
#   snakemake -j2 --configfile config/ci.yaml  # same rules, reduced grids (CI)
#   snakemake -j2 --config simulate=false      # theory curves only
#   snakemake --report results/report.html     # the figures with captions and provenance, one file
#
# Run from the repository root: Snakemake takes this file and applies the workflow profile in
# profiles/default/ beside it (2 cores, keep-going, rerun-incomplete). Rules, scripts and report
# captions are under workflow/ (workflow/README.md says which rule and script make each figure).
#
# Data flow: config -> workflow/rules/theory.smk | md.smk -> tidy CSV tables -> figures.smk.
import os
from pathlib import Path

from snakemake.utils import min_version, validate

from granshear import config as gcfg

min_version("9.0")


configfile: "config/config.yaml"


gcfg.coerce_cli_values(config)  # --config simulate=false gives the string 'false'
# Readable messages first (each bad key with its allowed range), then Snakemake's own validation,
# which also fills in the schema's defaults.
SCHEMA = Path(workflow.basedir) / "config" / "schema.yaml"
gcfg.check_config(config, SCHEMA)
validate(config, SCHEMA)

# One numba JIT cache shared by all jobs (see workflow/rules/md.smk, rule warmup_numba), in a subdirectory
# named by a hash of the package's sources: numba keys a cached kernel on its own file only, so a
# kernel that inlines code from another module (run_events inlines the calendar queue) would
# otherwise be loaded stale, as wrong machine code, after an edit of that module.
os.environ.update(NUMBA_CACHE_DIR=str(Path(config["numba_cache_dir"]).resolve()
                                      / gcfg.source_digest()))


include: "workflow/rules/common.smk"
include: "workflow/rules/theory.smk"
include: "workflow/rules/md.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/scurve.smk"
include: "workflow/rules/overlays.smk"
include: "workflow/rules/density.smk"


# Cheap joins and plots run in the main Snakemake process, not as cluster jobs.
localrules:
    all,
    join_md,
    join_stress,
    join_ramp,
    fig1,
    fig2,
    fig3,
    fig4,
    fig_compare,
    fig_scurve,
    join_md_density,
    fig5,
    fig_density,


rule all:
    input:
        expand("results/figures/fig{n}.{ext}", n=[1, 2, 3, 4], ext=["pdf", "png"]),
        # the supplementary engine comparison, when the config lists points for it
        expand("results/figures/compare.{ext}", ext=["pdf", "png"])
        if md_enabled(config, "compare") else [],
        # the supplementary S-curve figure (theory: stability, ramps), when the config has scurve
        scurve_targets(),
        # the finite-density supplement (Enskog theory and EDMD), when the config has 'density'
        expand("results/figures/{f}.{ext}", f=["fig5", "fig_density"], ext=["pdf", "png"])
        if density_enabled(config) else [],
    default_target: True
