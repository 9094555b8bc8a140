"""The Snakemake workflow: the DAG resolves, bad configs stop it at once, a tiny run makes figures.

The fast tests are dry runs (seconds). The end-to-end test (`-m slow`, ~1 min on 2 cores) runs the
CI configuration with tiny DSMC runs in a temporary copy of the workflow, checks every figure and
table is written with provenance, and that extending a grid reruns only the new jobs. In CI
(.ci/run sets GRANSHEAR_LOCAL_RESULTS=results) it checks the pipeline run CI has just made of
config/ci.yaml instead (EDMD for Figs. 1-2, both engines in the comparison), by dry runs in that
work tree, rather than running the same grid a second time.
"""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from granshear import config as gcfg
from results_compare import numba_cache_dir

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))
FIGURES = [f"results/figures/fig{n}.{ext}" for n in (1, 2, 3, 4) for ext in ("pdf", "png")]

pytestmark = pytest.mark.skipif(not Path(SNAKEMAKE).exists(), reason="snakemake not in the venv")


def snakemake(*args, cwd, timeout=600):
    cmd = [SNAKEMAKE, "--nolock", "--workflow-profile", "none", *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)


def job_counts(output: str) -> dict:
    """The 'Job stats' table of a dry run as {rule: count}."""
    counts = {}
    m = re.search(r"Job stats:\n(.*?)\n\n", output + "\n\n", re.S)
    assert m, output
    for line in m.group(1).splitlines()[2:]:
        parts = line.split()
        if len(parts) == 2 and parts[1].isdigit() and parts[0] != "total":
            counts[parts[0]] = int(parts[1])
    return counts


@pytest.fixture
def workdir(tmp_path):
    """A copy of the workflow and configs, so runs never touch the repository's results/."""
    shutil.copy(ROOT / "Snakefile", tmp_path / "Snakefile")
    shutil.copytree(ROOT / "workflow", tmp_path / "workflow")
    shutil.copytree(ROOT / "config", tmp_path / "config")
    return tmp_path


def load(name):
    with open(ROOT / "config" / name) as fh:
        return yaml.safe_load(fh)


@pytest.mark.parametrize("extra", [[], ["--configfile", "config/ci.yaml"]])
def test_dry_run_resolves(workdir, extra):
    r = snakemake("-n", "-c2", *extra, cwd=workdir)
    assert r.returncode == 0, r.stdout + r.stderr
    counts = job_counts(r.stdout)
    cfg = load("config.yaml") if not extra else load("ci.yaml")
    n_md = sum(len(gcfg.md_jobs(cfg, f)) for f in gcfg.MD_FIGURES)
    assert counts.get("run_md", 0) == n_md
    assert counts.get("warmup_numba", 0) == len(gcfg.md_engines(cfg))
    sets = {*gcfg.curve_sets(cfg, "fig1"), *gcfg.curve_sets(cfg, "fig2"), *gcfg.curve_sets(cfg, "fig3")}
    assert counts["theory_curve"] == len(sets)
    for rule in ("fig1", "fig2", "fig3", "fig4", "phase_classification", "phase_boundary",
                 "fold_line", "all"):
        assert counts[rule] == 1, (rule, counts)


def test_theory_only_schedules_no_simulation(workdir):
    r = snakemake("-n", "-c2", "--config", "simulate=false", cwd=workdir)
    assert r.returncode == 0, r.stdout + r.stderr
    counts = job_counts(r.stdout)
    assert "run_md" not in counts and "warmup_numba" not in counts and "join_md" not in counts


@pytest.mark.parametrize("bad,key,allowed", [
    ({"phi": 0.5}, "phi", "0 < phi <= 0.3"),
    ({"md": {"fig2": {"n_particles": 1}}}, "md.fig2.n_particles", ">= 2"),
    ({"fig1": {"sets": [{"e1": 1.3, "e2": 0.8}]}}, "fig1.sets[0].e1", "0 < e <= 1"),
])
def test_bad_config_stops_with_key_and_range(workdir, bad, key, allowed):
    (workdir / "bad.yaml").write_text(yaml.safe_dump(bad))
    r = snakemake("-n", "-c1", "--configfile", "bad.yaml", cwd=workdir, timeout=120)
    out = r.stdout + r.stderr
    assert r.returncode != 0, out
    assert f"config key '{key}'" in out, out
    assert allowed in out, out
    assert "Job stats" not in out  # stopped before building the DAG


def test_lint_only_environment_advice(workdir):
    r = snakemake("--lint", cwd=workdir, timeout=120)
    titles = [l.strip() for l in r.stdout.splitlines() if l.startswith("    * ")]
    other = [t for t in titles if "conda environment or container" not in t]
    assert other == [], r.stdout


@pytest.mark.slow
def test_end_to_end_tiny(workdir, tmp_path):
    given = os.environ.get("GRANSHEAR_LOCAL_RESULTS")
    if given:
        # CI (.ci/run): the pipeline's own run of config/ci.yaml, made just before in the work
        # tree holding ``given``; its rerun decisions are checked there by dry runs only
        workdir = Path(given).resolve().parent
        assert (workdir / "Snakefile").is_file(), f"GRANSHEAR_LOCAL_RESULTS={given}: no work tree"
        configs, extra = ["config/ci.yaml"], []
    else:
        # the CI grids with tiny DSMC runs (the MD engine has its own tests), with the kernel
        # cache of the other workflow tests (keyed by the package's sources)
        (workdir / "tiny.yaml").write_text(yaml.safe_dump(
            {"md": {"fig1": {"engine": "dsmc"}, "fig2": {"engine": "dsmc"}}}))
        configs = ["config/ci.yaml", "tiny.yaml"]
        extra = ["--config", f"numba_cache_dir={numba_cache_dir()}"]
        r = snakemake("-c2", "--configfile", *configs, *extra, cwd=workdir, timeout=900)
        assert r.returncode == 0, r.stdout + r.stderr
    for f in FIGURES:
        p = workdir / f
        assert p.exists() and p.stat().st_size > 1000, f
    for n in (1, 2, 3, 4):
        meta = yaml.safe_load((workdir / f"results/figures/fig{n}.meta.json").read_text())
        assert meta["params"]["rule"] == f"fig{n}" and meta["params"]["inputs"], meta
    for t in ("results/tables/md_fig1.csv", "results/tables/md_fig2.csv",
              "results/tables/fig4_classification.csv", "results/tables/fig4_boundary.csv"):
        assert (workdir / t).exists() and (workdir / (t + ".meta.json")).exists(), t
    assert not list(workdir.glob("results/**/.*.part-*")), "unfinished temporary files left"

    # branch labels of the S-shaped flow curve follow the sign of d gamma_dot / dT
    import numpy as np
    import pandas as pd
    c = pd.read_csv(workdir / "results/theory/flow_curve/e1_0.8_e2_0.99.csv").sort_values("T_star")
    assert list(dict.fromkeys(c["branch"])) == ["lower", "unstable", "upper"]
    for b, g in c.groupby("branch"):
        d = np.diff(g["gamma_dot_star"].to_numpy())
        assert (d < 0).all() if b == "unstable" else (d > 0).all(), b
    assert set(pd.read_csv(workdir / "results/tables/md_fig2.csv")["branch"]) == {
        "lower", "upper", "unique"}

    # nothing to do on a second run (but the JIT warm-up, if someone edited the engine meanwhile:
    # it depends on the engine's sources, and reruns alone without rerunning the simulations)
    r = snakemake("-n", "-c2", "--configfile", *configs, *extra, cwd=workdir)
    assert r.returncode == 0, r.stdout + r.stderr
    if "Nothing to be done" not in r.stdout + r.stderr:
        assert set(job_counts(r.stdout)) == {"warmup_numba"}, r.stdout

    # extending the Fig. 3 sweep by one e1 reruns that curve and Fig. 3 only
    ci = load("ci.yaml")
    more = tmp_path / "more.yaml"
    more.write_text(yaml.safe_dump({"fig3": {"e1": ci["fig3"]["e1"] + [0.6]}}))
    r = snakemake("-n", "-c2", "--configfile", *configs, str(more), *extra, cwd=workdir)
    assert r.returncode == 0, r.stdout + r.stderr
    counts = job_counts(r.stdout)
    counts.pop("warmup_numba", None)
    assert counts == {"theory_curve": 1, "fig3": 1, "all": 1}


@pytest.mark.parametrize("preset", sorted(p.name for p in (ROOT / "config" / "presets").glob("*.yaml")))
def test_presets_validate_and_resolve(workdir, preset):
    """Every preset, merged over the default config, passes the schema and gives a DAG whose
    simulations use the preset's engine and sizes."""
    r = snakemake("-n", "-c2", "--configfile", f"config/presets/{preset}", cwd=workdir)
    assert r.returncode == 0, r.stdout + r.stderr
    from snakemake.utils import update_config

    cfg = load("config.yaml")
    update_config(cfg, load(f"presets/{preset}"))
    counts = job_counts(r.stdout)
    assert counts.get("run_md", 0) == sum(len(gcfg.md_jobs(cfg, f)) for f in gcfg.MD_FIGURES)
    for fig in ("fig1", "fig2"):
        assert {j["engine"] for j in gcfg.md_jobs(cfg, fig)} == {cfg["md"][fig]["engine"]}
