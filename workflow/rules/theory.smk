# Grad's theory: flow curves, fold points, fold line, phase diagram. One flow-curve job per (e1, e2)
# set (shared by Figs. 1-3), so adding a curve to the config runs only that curve.


rule theory_curve:
    """Flow curve T*, gamma_dot*, dT*, eta*, ... on a log grid of T* (branch-labelled, with both
    Bagnold asymptotes as columns) and its fold points, for one restitution law (e1, e2)."""
    input:
        THEORY_SOURCES,
    output:
        curve="results/theory/flow_curve/e1_{e1}_e2_{e2}.csv",
        folds="results/theory/folds/e1_{e1}_e2_{e2}.csv",
    params:
        phi=PHI,
        T_min=THEORY["T_min"],
        T_max=THEORY["T_max"],
        n_T=THEORY["n_T"],
    log:
        "results/logs/theory/curve_e1_{e1}_e2_{e2}.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/theory_curve.py"


rule fold_line:
    """Fold points (where d eta*/d gamma_dot* diverges) for e1 on a fine grid at fixed e2 (Fig. 3)."""
    input:
        THEORY_SOURCES,
    output:
        "results/theory/fold_line/e2_{e2}.csv",
    params:
        phi=PHI,
        e1_values=grid(config["fig3"].get("fold_line_e1", config["fig3"]["e1"])),
    log:
        "results/logs/theory/fold_line_e2_{e2}.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=10,
    script:
        "../scripts/fold_line.py"


# The phase diagram is one job per table, not one per grid point: the whole (e1, e2) grid takes
# ~0.02 s per e1 row and the boundary ~4 ms per e1, while a Snakemake script job costs ~2 s of
# start-up, so per-point jobs made the theory part ~5x slower for no gain in rerun time.


rule phase_classification:
    """Number of folds of gamma_dot*(T*) (0: single-valued eta*, 2: S-shape) on the Fig. 4 grid."""
    input:
        THEORY_SOURCES,
    output:
        "results/tables/fig4_classification.csv",
    params:
        phi=PHI,
        e1_values=grid(config["fig4"]["e1"]),
        e2_values=grid(config["fig4"]["e2"]),
    log:
        "results/logs/theory/phase_classification.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=10,
    script:
        "../scripts/phase_classification.py"


rule phase_boundary:
    """The root-found boundary e2_c(e1) of the S-shape region (Fig. 4)."""
    input:
        THEORY_SOURCES,
    output:
        "results/tables/fig4_boundary.csv",
    params:
        phi=PHI,
        e1_values=grid(config["fig4"]["boundary_e1"]),
    log:
        "results/logs/theory/phase_boundary.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=10,
    script:
        "../scripts/phase_boundary.py"
