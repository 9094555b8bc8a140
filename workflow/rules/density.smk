# Finite density: the Enskog–Grad theory (granshear.enskog) and EDMD at the set's own phi.
#
#   Fig. 5 (supplementary): (a) the S-shape boundary e2_c(e1) for every phi of density.phi, with
#           the dilute one; (b) the bistable window of density.window's law against phi.
#   fig_density: eta*(gamma_dot*) of density.flow_curve's law at 1-4 phi, Enskog, dilute and
#           dilute + chi curves, EDMD symbols (one run_md job per point, as in rules/md.smk).
#
# The simulations reuse rules/md.smk's script (run_md.py) with two parameters it reads when given:
# start_theory = "enskog" (start temperatures from the Enskog roots at the job's phi instead of the
# dilute theory at the global phi) and figure = "density" (there is no {fig} wildcard here, phi is).
from granshear.config import density_enabled, density_md_jobs

DENSITY = config.get("density") or {}
ENSKOG_SOURCES = THEORY_SOURCES + pkg_sources("enskog")


wildcard_constraints:
    phi=r"[0-9.e+-]+",


def density_md_path(job):
    return ("results/md/density/phi_{phi}/{engine}/e1_{e1}_e2_{e2}/"
            "gd_{gamma_dot}_{branch}_s{seed}.json").format(**job)


def density_md_cfg():
    md = DENSITY.get("md") or {}
    return dict(n_particles=md.get("n_particles", 1000),
                collisions_per_particle=md.get("collisions_per_particle", 3000),
                runtime_min=md.get("runtime_min", 60), mem_mb=md.get("mem_mb", 1000))


def density_curve_path(phi):
    fc = DENSITY["flow_curve"]
    return (f"results/theory/density/flow_curve/phi_{fmt(phi)}_e1_{fmt(fc['e1'])}"
            f"_e2_{fmt(fc['e2'])}.csv")


rule enskog_boundary:
    """The Enskog–Grad S-shape boundary e2_c(e1) at one phi (with the dilute one, for Fig. 5a)."""
    input:
        ENSKOG_SOURCES,
    output:
        "results/theory/density/boundary_phi_{phi}.csv",
    params:
        e1_values=grid(DENSITY["boundary_e1"]) if DENSITY else [],
    log:
        "results/logs/theory/density_boundary_phi_{phi}.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=30,
    script:
        "../scripts/fig5_boundary.py"


rule enskog_window:
    """The bistable window (gamma_dot* at the two folds) against phi, Enskog and dilute (Fig. 5b)."""
    input:
        ENSKOG_SOURCES,
    output:
        "results/theory/density/window_e1_{e1}_e2_{e2}.csv",
    params:
        phi_values=grid(DENSITY["window"]["phi"]) if DENSITY else [],
    log:
        "results/logs/theory/density_window_e1_{e1}_e2_{e2}.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=30,
    script:
        "../scripts/fig5_window.py"


rule enskog_flow_curve:
    """Enskog–Grad flow curve at one phi, with the dilute and dilute + chi curves (fig_density)."""
    input:
        ENSKOG_SOURCES,
    output:
        "results/theory/density/flow_curve/phi_{phi}_e1_{e1}_e2_{e2}.csv",
    params:
        T_min=THEORY["T_min"],
        T_max=THEORY["T_max"],
        n_T=(DENSITY.get("flow_curve") or {}).get("n_T", 200),
    log:
        "results/logs/theory/density_flow_curve_phi_{phi}_e1_{e1}_e2_{e2}.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=10,
    script:
        "../scripts/fig_density_curve.py"


rule run_md_density:
    """One EDMD run of uniform shear at the job's phi, started on an Enskog branch."""
    input:
        warm=ancient("results/md/warmup/{engine}.done"),
    output:
        "results/md/density/phi_{phi}/{engine}/e1_{e1}_e2_{e2}/gd_{gamma_dot}_{branch}_s{seed}.json",
    params:
        phi=lambda wc: float(wc.phi),
        n_particles=density_md_cfg()["n_particles"],
        collisions_per_particle=density_md_cfg()["collisions_per_particle"],
        start_theory="enskog",
        figure="density",
    log:
        "results/logs/md/density/phi_{phi}/{engine}/e1_{e1}_e2_{e2}/gd_{gamma_dot}_{branch}_s{seed}.log",
    threads: 1
    resources:
        mem_mb=density_md_cfg()["mem_mb"],
        runtime=lambda wc, attempt: density_md_cfg()["runtime_min"] * attempt,
    script:
        "../scripts/run_md.py"


rule join_md_density:
    """All fig_density simulations in one table (one row per run)."""
    input:
        [density_md_path(j) for j in density_md_jobs(config)],
    output:
        "results/tables/md_density.csv",
    log:
        "results/logs/md/join_density.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/join_md.py"


rule fig5:
    """Supplementary Fig. 5: does the S-shape survive at finite density?"""
    input:
        PLOT_SOURCES,
        boundaries=[f"results/theory/density/boundary_phi_{fmt(p)}.csv"
                    for p in DENSITY.get("phi", [])],
        window=(f"results/theory/density/window_e1_{fmt(DENSITY['window']['e1'])}"
                f"_e2_{fmt(DENSITY['window']['e2'])}.csv") if DENSITY else [],
    output:
        pdf="results/figures/fig5.pdf",
        png="results/figures/fig5.png",
        meta="results/figures/fig5.meta.json",
    log:
        "results/logs/figures/fig5.log",
    threads: 1
    resources:
        **FIG_RESOURCES,
    script:
        "../scripts/fig5.py"


rule fig_density:
    """Supplementary figure: eta*(gamma_dot*) at finite density, Enskog vs dilute, EDMD symbols."""
    input:
        PLOT_SOURCES,
        curves=[density_curve_path(p) for p in (DENSITY.get("flow_curve") or {}).get("phi", [])],
        md=["results/tables/md_density.csv"] if density_md_jobs(config) else [],
    output:
        pdf="results/figures/fig_density.pdf",
        png="results/figures/fig_density.png",
        meta="results/figures/fig_density.meta.json",
    log:
        "results/logs/figures/fig_density.log",
    threads: 1
    resources:
        **FIG_RESOURCES,
    script:
        "../scripts/fig_density.py"
