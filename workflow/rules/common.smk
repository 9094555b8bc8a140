# Shared definitions: wildcard patterns, job lists from the config, source files as inputs.
import importlib.util
from pathlib import Path

from granshear.config import (curve_sets, fmt, grid, md_enabled, md_engines, md_jobs, md_settings,
                              scurve_ramp_jobs, scurve_ramp_rates, stress_jobs, stress_settings)


wildcard_constraints:
    e1=r"[0-9.e+-]+",
    e2=r"[0-9.e+-]+",
    gamma_dot=r"[0-9.e+-]+",
    sigma=r"[0-9.e+-]+",
    branch=r"lower|upper|unique",
    engine=r"edmd|dsmc",
    seed=r"[0-9]+",
    fig=r"fig[12]|compare",


# The package sources a result depends on. Listing them as inputs makes Snakemake rerun the
# theory when theory.py/sshape.py/restitution.py change (the default rerun-triggers only cover a
# rule's own code, not the library it calls). Theory reruns take seconds, so this is always on.
PKG_DIR = Path(importlib.util.find_spec("granshear").origin).parent


def pkg_sources(*names):
    """Paths of granshear modules (files or packages) that exist; missing ones are skipped."""
    out = []
    for name in names:
        p = PKG_DIR / name
        if p.is_dir():
            out.extend(sorted(str(f) for f in p.rglob("*.py")))
        elif p.with_suffix(".py").exists():
            out.append(str(p.with_suffix(".py")))
    return out


THEORY_SOURCES = pkg_sources("theory", "sshape", "restitution")
PLOT_SOURCES = pkg_sources("plotting")  # figures are redrawn when the shared style changes
ENGINE_SOURCES = {"edmd": pkg_sources("edmd", "restitution", "stats", "simresult"),
                  "dsmc": pkg_sources("dsmc", "restitution", "stats", "simresult")}

PHI = float(config["phi"])
THEORY = config["theory"]


def flow_curve_path(e1, e2):
    return f"results/theory/flow_curve/e1_{e1}_e2_{e2}.csv"


def folds_path(e1, e2):
    return f"results/theory/folds/e1_{e1}_e2_{e2}.csv"


def md_result_path(fig, job):
    return ("results/md/{fig}/{engine}/e1_{e1}_e2_{e2}/gd_{gamma_dot}_{branch}_s{seed}.json"
            .format(fig=fig, **job))


def md_table_path(fig):
    return f"results/tables/md_{fig}.csv"


def md_cfg(wildcards):
    """The simulation settings of the figure (and engine) a run_md job belongs to."""
    return md_settings(config, wildcards.fig, wildcards.engine)


def md_input(fig):
    """The joined simulation table of a figure, if the config lists simulation points for it."""
    return [md_table_path(fig)] if md_enabled(config, fig) else []


def stress_result_path(job):
    return "results/md/fig2_stress/{engine}/e1_{e1}_e2_{e2}/sigma_{sigma}_s{seed}.json".format(**job)


STRESS_TABLE = "results/tables/md_fig2_stress.csv"


def stress_input():
    """Fig. 2's stress-controlled table, if the config lists stresses (md.fig2.stress)."""
    return [STRESS_TABLE] if stress_jobs(config) else []


FIG_RESOURCES = dict(mem_mb=1000, runtime=5)
