# The whole S-curve in time-dependent Grad theory (supplementary figure results/figures/scurve.*):
# branch stability under rate and stress control, the relaxation time of T near the folds, and
# hysteresis loops under shear-rate ramps up and down through the bistable window. Theory only;
# the jobs take seconds.
#
# Simulation overlays: a rule that produces stress-controlled or ramped simulation tables adds
# their paths to SCURVE_OVERLAYS (in a rule file included after this one); the figure reads them
# at DAG time (input functions), and draws nothing for an empty list. Their columns are described
# in workflow/scripts/fig_scurve.py.

SCURVE = config.get("scurve")
SCURVE_SOURCES = THEORY_SOURCES + pkg_sources("dynamics", "stats")
SCURVE_OVERLAYS = {"stress": [], "ramp_jumps": [], "ramp_loops": []}


def scurve_targets():
    if not SCURVE:
        return []
    return expand("results/figures/scurve.{ext}", ext=["pdf", "png"])


def scurve_law():
    return f"e1_{fmt(SCURVE['e1'])}_e2_{fmt(SCURVE['e2'])}"


if SCURVE:

    rule scurve_stability:
        """Eigenvalues of the linearised moment equations along the flow curve under rate and
        stress control, the branch x control stability summary, and the relaxation time of T near
        the folds against the error rule's floor (granshear.stats.relaxation_floor)."""
        input:
            SCURVE_SOURCES,
        output:
            curve=f"results/theory/scurve/{scurve_law()}_stability.csv",
            summary="results/tables/scurve_branch_stability.csv",
            relax="results/tables/scurve_relaxation_times.csv",
        params:
            e1=SCURVE["e1"],
            e2=SCURVE["e2"],
            phi=PHI,
            T_min=THEORY["T_min"],
            T_max=THEORY["T_max"],
            n_T=THEORY["n_T"],
        log:
            "results/logs/theory/scurve_stability.log",
        threads: 1
        resources:
            mem_mb=500,
            runtime=5,
        script:
            "../scripts/fig_scurve_stability.py"

    rule scurve_ramps:
        """Shear-rate ramps up and down through the bistable window at each configured rate:
        the jump shear rates (table) and the loops drawn in the figure."""
        input:
            SCURVE_SOURCES,
        output:
            jumps="results/tables/ramp_jumps.csv",
            loops=f"results/theory/scurve/{scurve_law()}_ramp_loops.csv",
        params:
            e1=SCURVE["e1"],
            e2=SCURVE["e2"],
            phi=PHI,
            kind=SCURVE["ramp"].get("kind", "log"),
            gamma_dot_min=SCURVE["ramp"]["gamma_dot_min"],
            gamma_dot_max=SCURVE["ramp"]["gamma_dot_max"],
            rates=SCURVE["ramp"]["rates"],
            # the theory's loop also at every simulated ramp's rate (scurve.md), drawn with it
            loops=sorted(set(SCURVE["ramp"].get("loops", [])) | set(scurve_ramp_rates(config))),
            n_out=SCURVE["ramp"].get("n_out", 2001),
        log:
            "results/logs/theory/scurve_ramps.log",
        threads: 1
        resources:
            mem_mb=500,
            runtime=10,
        script:
            "../scripts/fig_scurve_ramps.py"

    rule fig_scurve:
        """Supplementary figure: the flow curve in the (gamma_dot*, sigma*) plane with branch
        stability, the relaxation time of T, the ramp loops and the jump delays."""
        input:
            PLOT_SOURCES,
            stability=rules.scurve_stability.output.curve,
            jumps=rules.scurve_ramps.output.jumps,
            loops=rules.scurve_ramps.output.loops,
            stress=lambda wc: SCURVE_OVERLAYS["stress"],
            md_jumps=lambda wc: SCURVE_OVERLAYS["ramp_jumps"],
            md_loops=lambda wc: SCURVE_OVERLAYS["ramp_loops"],
        output:
            pdf="results/figures/scurve.pdf",
            png=report("results/figures/scurve.png", caption="../report/scurve.rst",
                       category="Figures"),
            meta="results/figures/scurve.meta.json",
        log:
            "results/logs/figures/scurve.log",
        threads: 1
        resources:
            **FIG_RESOURCES,
        script:
            "../scripts/fig_scurve.py"
