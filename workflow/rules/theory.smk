# Grad's theory: flow curves, fold points, fold line, phase diagram. One job per (e1, e2) set or
# per grid row/point, so that extending a grid in the config runs only the new points.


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


rule classify_row:
    """Number of folds of gamma_dot*(T*) for one e1 and every e2 of the Fig. 4 grid."""
    input:
        THEORY_SOURCES,
    output:
        "results/theory/phase/classify/e1_{e1}.csv",
    params:
        phi=PHI,
        e2_values=grid(config["fig4"]["e2"]),
    log:
        "results/logs/theory/classify_e1_{e1}.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=10,
    script:
        "../scripts/classify_row.py"


rule boundary_point:
    """The critical e2 above which the S-shape exists, for one e1 (root-found)."""
    input:
        THEORY_SOURCES,
    output:
        "results/theory/phase/boundary/e1_{e1}.csv",
    params:
        phi=PHI,
    log:
        "results/logs/theory/boundary_e1_{e1}.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=10,
    script:
        "../scripts/boundary_point.py"


rule phase_tables:
    """Join the Fig. 4 rows and points into one classification and one boundary table."""
    input:
        classify=expand(
            "results/theory/phase/classify/e1_{e1}.csv", e1=[fmt(v) for v in grid(config["fig4"]["e1"])]
        ),
        boundary=expand(
            "results/theory/phase/boundary/e1_{e1}.csv",
            e1=[fmt(v) for v in grid(config["fig4"]["boundary_e1"])],
        ),
    output:
        classify="results/tables/fig4_classification.csv",
        boundary="results/tables/fig4_boundary.csv",
    log:
        "results/logs/theory/phase_tables.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/join_tables.py"
