# Simulations (event-driven MD or DSMC) overlaid on Figs. 1 and 2.
#
# One job per (figure, engine, e1, e2, gamma_dot*, branch, seed), writing a JSON result with its
# provenance; join_md gathers a figure's results into one CSV table (one row per run).
#
# Numba JIT cache: every job uses the one cache directory config["numba_cache_dir"] (exported as
# NUMBA_CACHE_DIR by the Snakefile). warmup_numba compiles an engine's kernels once with a tiny
# run before any real run starts, so parallel jobs load the compiled code instead of each spending
# the JIT time (numba writes cache files by atomic rename, so a race is wasteful, not corrupting).
# The real runs depend on the warm-up flag through ancient(): recompiling after an engine edit
# (the warm-up reruns when the engine's sources change) does not by itself rerun the simulations;
# force those with `snakemake -j2 -R run_md` after changing the physics of an engine.
#
# Checkpoints: a run_md job writes its simulation's whole state to <result>.ckpt (beside the
# result, e.g. results/md/fig1/edmd/e1_0.99_e2_0.8/gd_0.01_unique_s0.json.ckpt) every
# md.checkpoint_every_s seconds (granshear.checkpoint). The file is not an output: when a job is
# killed (kill -9, a cluster's time limit, an interrupted snakemake), Snakemake's incomplete-output
# handling (rerun-incomplete in the profile) deletes only the declared result, the checkpoint
# stays, and the rerun job continues from it to the result the uninterrupted run gives; no rule
# matches *.ckpt, so it is never taken for a result. The finished job removes it. A checkpoint
# left by other settings or another version of the package is discarded with a warning in the
# job's log (never continued).


rule warmup_numba:
    """Compile an engine's numba kernels into the shared cache with a tiny run."""
    input:
        lambda wc: ENGINE_SOURCES[wc.engine],
    output:
        "results/md/warmup/{engine}.done",
    params:
        phi=PHI,
        n_particles=config["md"]["warmup"]["n_particles"],
        collisions_per_particle=config["md"]["warmup"]["collisions_per_particle"],
        cache_dir=config["numba_cache_dir"],
    log:
        "results/logs/md/warmup_{engine}.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=30,
    script:
        "../scripts/warmup_numba.py"


rule run_md:
    """One simulation of uniform shear at gamma_dot*, started on a theoretical branch."""
    input:
        warm=ancient("results/md/warmup/{engine}.done"),
    output:
        "results/md/{fig}/{engine}/e1_{e1}_e2_{e2}/gd_{gamma_dot}_{branch}_s{seed}.json",
    params:
        phi=PHI,
        n_particles=lambda wc: md_cfg(wc)["n_particles"],
        collisions_per_particle=lambda wc: md_cfg(wc)["collisions_per_particle"],
        rel_error=lambda wc: md_cfg(wc).get("rel_error"),
    log:
        "results/logs/md/{fig}/{engine}/e1_{e1}_e2_{e2}/gd_{gamma_dot}_{branch}_s{seed}.log",
    threads: 1
    resources:
        mem_mb=lambda wc: md_cfg(wc)["mem_mb"],
        runtime=lambda wc, attempt: md_cfg(wc)["runtime_min"] * attempt,
    script:
        "../scripts/run_md.py"


rule join_md:
    """All simulations of one figure in one table (one row per run)."""
    input:
        lambda wc: [md_result_path(wc.fig, job) for job in md_jobs(config, wc.fig)],
    output:
        "results/tables/md_{fig}.csv",
    log:
        "results/logs/md/join_{fig}.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/join_md.py"


rule run_stress_md:
    """One stress-controlled simulation (md.fig2.stress): the shear rate follows a feedback that
    holds -P_xy* at sigma*, from Grad's state at that stress (granshear.control)."""
    input:
        warm=ancient("results/md/warmup/{engine}.done"),
    output:
        "results/md/fig2_stress/{engine}/e1_{e1}_e2_{e2}/sigma_{sigma}_s{seed}.json",
    params:
        phi=PHI,
        n_particles=lambda wc: stress_settings(config)["n_particles"],
        collisions_per_particle=lambda wc: stress_settings(config)["collisions_per_particle"],
        rel_error=lambda wc: stress_settings(config).get("rel_error"),
    log:
        "results/logs/md/fig2_stress/{engine}/e1_{e1}_e2_{e2}/sigma_{sigma}_s{seed}.log",
    threads: 1
    resources:
        mem_mb=lambda wc: stress_settings(config)["mem_mb"],
        runtime=lambda wc, attempt: stress_settings(config)["runtime_min"] * attempt,
    script:
        "../scripts/run_stress.py"


rule join_stress:
    """Fig. 2's stress-controlled runs in one table (one row per run)."""
    input:
        lambda wc: [stress_result_path(job) for job in stress_jobs(config)],
    output:
        STRESS_TABLE,
    log:
        "results/logs/md/join_fig2_stress.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/join_stress.py"
