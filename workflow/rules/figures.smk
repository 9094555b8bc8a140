# The four figures, each from its own script and only the tables it shows. Simulation tables are
# inputs only when the config lists simulation points for that figure (and simulate is true).


rule fig1:
    """Fig. 1: T*, dT*, eta* vs gamma_dot* for each (e1, e2) set, with Bagnold asymptotes."""
    input:
        PLOT_SOURCES,
        curves=[flow_curve_path(e1, e2) for e1, e2 in curve_sets(config, "fig1")],
        md=md_input("fig1"),
    output:
        pdf="results/figures/fig1.pdf",
        png=report("results/figures/fig1.png", caption="../report/fig1.rst", category="Figures"),
        meta="results/figures/fig1.meta.json",
    log:
        "results/logs/figures/fig1.log",
    threads: 1
    resources:
        **FIG_RESOURCES,
    script:
        "../scripts/fig1.py"


rule fig2:
    """Fig. 2: the S-shaped eta*(gamma_dot*) with its branches and folds."""
    input:
        PLOT_SOURCES,
        curve=[flow_curve_path(e1, e2) for e1, e2 in curve_sets(config, "fig2")],
        folds=[folds_path(e1, e2) for e1, e2 in curve_sets(config, "fig2")],
        md=md_input("fig2"),
        stress=stress_input(),
    output:
        pdf="results/figures/fig2.pdf",
        png=report("results/figures/fig2.png", caption="../report/fig2.rst", category="Figures"),
        meta="results/figures/fig2.meta.json",
    log:
        "results/logs/figures/fig2.log",
    threads: 1
    resources:
        **FIG_RESOURCES,
    script:
        "../scripts/fig2.py"


rule fig3:
    """Fig. 3: eta*(gamma_dot*, e1) at fixed e2 in 3D, with the line of fold points."""
    input:
        PLOT_SOURCES,
        curves=[flow_curve_path(e1, e2) for e1, e2 in curve_sets(config, "fig3")],
        fold_line=f"results/theory/fold_line/e2_{fmt(config['fig3']['e2'])}.csv",
    output:
        pdf="results/figures/fig3.pdf",
        png=report("results/figures/fig3.png", caption="../report/fig3.rst", category="Figures"),
        meta="results/figures/fig3.meta.json",
    log:
        "results/logs/figures/fig3.log",
    threads: 1
    resources:
        **FIG_RESOURCES,
    script:
        "../scripts/fig3.py"


rule fig4:
    """Fig. 4: phase diagram in (e1, e2): grid classification (shaded) and root-found boundary."""
    input:
        PLOT_SOURCES,
        classify="results/tables/fig4_classification.csv",
        boundary="results/tables/fig4_boundary.csv",
    params:
        # the laws of Figs. 1 and 2, marked in the diagram
        marks=[(s["e1"], s["e2"], f"1{chr(97 + i)}") for i, s in enumerate(config["fig1"]["sets"])]
        + [(config["fig2"]["e1"], config["fig2"]["e2"], "2")],
        fig3_e2=config["fig3"]["e2"],
    output:
        pdf="results/figures/fig4.pdf",
        png=report("results/figures/fig4.png", caption="../report/fig4.rst", category="Figures"),
        meta="results/figures/fig4.meta.json",
    log:
        "results/logs/figures/fig4.log",
    threads: 1
    resources:
        **FIG_RESOURCES,
    script:
        "../scripts/fig4.py"


rule fig_compare:
    """Supplementary: theory vs DSMC vs MD at the same state points, and the table of ratios."""
    input:
        PLOT_SOURCES,
        pkg_sources("compare", "theory"),
        md=md_table_path("compare"),
    params:
        phi=PHI,
    output:
        pdf="results/figures/compare.pdf",
        png=report("results/figures/compare.png", caption="../report/compare.rst",
                   category="Figures"),
        meta="results/figures/compare.meta.json",
        table="results/tables/compare_ratios.csv",
    log:
        "results/logs/figures/compare.log",
    threads: 1
    resources:
        **FIG_RESOURCES,
    script:
        "../scripts/fig_compare.py"
