"""The shared run driver (granshear.drive): the error-target stop rule on a synthetic engine, the
argument checks, and rel_error on both real engines (small, fast runs)."""
import math

import numpy as np
import pytest

from granshear import drive, dsmc, edmd
from granshear.simresult import ShearRunResult
from granshear.stats import mean_sem


class AR1Engine:
    """A fake engine: T and eta are AR(1) series about known means (correlation time ~ tau
    samples), analysed with the project's error rule; one sample per advance."""

    name = "fake"
    min_samples = 10
    min_steady_tau = 50.0
    gamma_dot = 0.1

    def __init__(self, sigma=0.05, tau=5.0, budget=10**6, seed=0, N=100):
        self.rng = np.random.default_rng(seed)
        self.a = math.exp(-1.0 / tau)
        self.sigma, self.tau = sigma, tau
        self.n_particles, self.budget = N, budget
        self.n_collisions = 0
        self.x = np.zeros(2)
        self.samples = []
        self.flags = []
        self.finished = False
        self.analyses = 0

    @property
    def n_samples(self):
        return len(self.samples)

    def advance(self):
        if self.n_collisions >= self.budget:
            return drive.BUDGET
        self.x = self.a * self.x + math.sqrt(1 - self.a ** 2) * self.rng.standard_normal(2)
        self.samples.append(self.x.copy())
        self.n_collisions += self.n_particles
        return None

    def finish(self):
        self.finished = True

    def analyse(self, flags):
        self.analyses += 1
        s = np.array(self.samples)
        T, eta = 1.0 + self.sigma * s[:, 0], 2.0 + 2.0 * self.sigma * s[:, 1]
        out = dict(i0=0, steady=True, tau_floor_samples=self.tau)
        out["T"], out["T_err"] = mean_sem(T, flags, "T", self.tau, slow=True)
        out["eta"], out["eta_err"] = mean_sem(eta, flags, "eta", self.tau, slow=True)
        return out

    def result(self, an):
        res = ShearRunResult(engine="fake", e1=0.8, e2=0.8, gamma_dot=0.1, phi=0.01,
                             n_particles=self.n_particles, seed=0, T_init=1.0)
        res.n_collisions = self.n_collisions
        drive.copy_means(res, an, ("T", "T_err", "eta", "eta_err"))
        res.flags = self.flags
        return res


# ----------------------------------------------------------------------------- the stop rule
def test_error_target_stops_when_both_errors_meet_it():
    eng = AR1Engine(sigma=0.05, tau=5.0)
    res = drive.run(eng, rel_error=0.005)
    ex = res.extra
    assert eng.finished and ex["error_target_reached"]
    assert drive.NOT_REACHED not in res.flags
    assert ex["rel_error_T"] <= 0.005 and ex["rel_error_eta"] <= 0.005
    # sigma sqrt(2 tau / n) = 0.005 at n ~ 1000 samples: it stops near there, not at the cap
    assert 300 < eng.n_samples < 5000
    assert ex["collisions_per_particle_used"] == eng.n_samples
    # checks at geometrically growing sample counts: O(log n) analyses, not one per sample
    assert ex["n_error_checks"] == eng.analyses - 1
    assert ex["n_error_checks"] < 4 * math.log(eng.n_samples / 128) / math.log(1.15) + 4


def test_error_target_harder_point_runs_longer():
    easy = AR1Engine(sigma=0.05, tau=5.0, seed=1)
    hard = AR1Engine(sigma=0.05, tau=40.0, seed=1)
    drive.run(easy, rel_error=0.01)
    drive.run(hard, rel_error=0.01)
    assert hard.n_samples > 3 * easy.n_samples


def test_error_target_cap_is_flagged():
    eng = AR1Engine(sigma=0.05, tau=5.0, budget=300 * 100)
    res = drive.run(eng, rel_error=1e-4)
    assert eng.n_samples == 300
    assert drive.NOT_REACHED in res.flags and not res.extra["error_target_reached"]
    assert res.extra["rel_error_T"] > 1e-4


def test_error_target_needs_steady_and_enough_relaxation_times():
    t = drive.ErrorTarget(0.01)
    good = dict(T=1.0, T_err=0.001, eta=2.0, eta_err=0.001, i0=0, steady=True,
                tau_floor_samples=10.0)
    assert not t.met({**good, "steady": False}, 10_000)
    assert not t.met(good, 450)                 # 450 steady samples < 50 tau = 500
    assert not t.met({**good, "i0": 9_900}, 10_000)
    assert not t.met({**good, "eta_err": 0.03}, 10_000)
    assert not t.met({**good, "eta_err": math.nan}, 10_000)
    assert not t.met(good, 10_000, ["short_run:steady_part=40_tau_int(T)<50"])
    assert t.met(good, 10_000)
    assert drive.ErrorTarget(0.01, ("T",)).met({**good, "eta": math.nan}, 10_000)
    # the next check is 15 % further on
    assert not t.due(11_000) and t.due(11_500)


def test_minimum_length_is_the_engines():
    """drive.run takes min_steady_tau from the engine: EDMD 30 relaxation times, DSMC 80. With a
    target met at once (tiny noise) the minimum alone sets the stop."""
    from granshear.dsmc.shear import ShearRun as DSMCRun
    from granshear.edmd.shear import ShearRun as EDMDRun
    assert EDMDRun.min_steady_tau == 30.0 and DSMCRun.min_steady_tau == 80.0
    stops = {}
    for m in (20.0, 50.0):
        eng = AR1Engine(sigma=1e-5, tau=20.0, seed=2)
        eng.min_steady_tau = m
        assert drive.run(eng, rel_error=0.01).extra["error_target_reached"]
        stops[m] = eng.n_samples
    assert 20 * 20 <= stops[20.0] < 1.2 * 20 * 20
    assert 50 * 20 <= stops[50.0] < 1.2 * 50 * 20


def test_fixed_length_run_never_analyses_during_the_loop():
    eng = AR1Engine(budget=500 * 100)
    res = drive.run(eng, rel_error=None)
    assert eng.n_samples == 500 and eng.analyses == 1
    assert "rel_error" not in res.extra and drive.NOT_REACHED not in res.flags


@pytest.mark.parametrize("bad", [0, 0.0, 1, 1.5, -0.01, float("nan"), float("inf"), "x", True])
def test_bad_rel_error_names_the_argument(bad):
    with pytest.raises(ValueError, match=r"rel_error must be in \(0, 1\)"):
        drive.check_rel_error(bad)
    for run in (edmd.run_shear, dsmc.run_shear):
        with pytest.raises(ValueError, match="rel_error"):
            run(0.8, 0.8, 0.02, n_particles=300, collisions_per_particle=10, rel_error=bad)


# ----------------------------------------------------------------------------- real engines
def test_edmd_rel_error_run_is_the_fixed_run_cut_where_it_stopped():
    """The stop rule only reads the samples: the run is the fixed-length run of the same seed,
    ended after the sample at which the target was met (same samples, same averages)."""
    kw = dict(n_particles=300, seed=3)
    r = edmd.run_shear(0.8, 0.8, 0.02, collisions_per_particle=2000, rel_error=0.02, **kw)
    assert r.extra["error_target_reached"], r.flags
    assert r.extra["rel_error_T"] <= 0.02 and r.extra["rel_error_eta"] <= 0.02
    assert r.n_collisions < 2000 * 300
    # a budget of one collision more: the fixed run completes the same last sample and drops the
    # next (the sample its budget ends inside)
    f = edmd.run_shear(0.8, 0.8, 0.02, collisions_per_particle=(r.n_collisions + 1) / 300, **kw)
    assert f.extra["n_samples"] == r.extra["n_samples"]
    for q in ("T", "T_err", "eta", "eta_err", "dT", "dT_err", "zeta"):
        assert getattr(f, q) == getattr(r, q), q


def test_dsmc_rel_error_easy_point_stops_before_hard_point():
    """e = 0.8 at gamma_dot* = 0.02 meets 2 % quickly; next to the upper fold of (0.8, 0.99),
    where T relaxes slowly, the same target takes far longer (here: hits the cap)."""
    from granshear.config import start_temperature
    cap = 3000
    easy = dsmc.run_shear(0.8, 0.8, 0.02, n_particles=500, collisions_per_particle=cap, seed=1,
                          rel_error=0.02)
    T_up, _ = start_temperature(0.8, 0.99, 0.0138, "upper")
    hard = dsmc.run_shear(0.8, 0.99, 0.0138, n_particles=500, collisions_per_particle=cap,
                          seed=1, T_init=T_up, rel_error=0.02)
    assert easy.extra["error_target_reached"], easy.flags
    assert easy.extra["rel_error_T"] <= 0.02 and easy.extra["rel_error_eta"] <= 0.02
    assert easy.n_collisions < 0.5 * hard.n_collisions
    if not hard.extra["error_target_reached"]:
        assert drive.NOT_REACHED in hard.flags and hard.n_collisions == cap * 500
    assert easy.extra["n_error_checks"] >= 1


def test_rel_error_none_is_the_fixed_length_run():
    for run in (edmd.run_shear, dsmc.run_shear):
        a = run(0.8, 0.8, 0.02, n_particles=300, collisions_per_particle=40, seed=2)
        b = run(0.8, 0.8, 0.02, n_particles=300, collisions_per_particle=40, seed=2,
                rel_error=None)
        assert (a.T, a.T_err, a.eta, a.n_collisions) == (b.T, b.T_err, b.eta, b.n_collisions)
        assert a.n_collisions == 300 * 40 and "rel_error" not in b.extra


# ----------------------------------------------------------------------------- the config key
@pytest.mark.parametrize("fig", ["fig1", "fig2", "compare"])
def test_config_rel_error_key(fig):
    import copy
    from pathlib import Path

    import yaml

    from granshear import config as gcfg
    root = Path(__file__).resolve().parents[1]
    schema = root / "config" / "schema.yaml"
    with open(root / "config" / "config.yaml") as fh:
        base = yaml.safe_load(fh)
    for ok in (0.01, 0.5, None):
        cfg = copy.deepcopy(base)
        cfg["md"][fig]["rel_error"] = ok
        assert gcfg.config_errors(cfg, schema) == []
        engine = gcfg.fig_engines(cfg["md"][fig])[0]
        assert gcfg.md_settings(cfg, fig, engine)["rel_error"] == ok
    for bad in (0, 1, 1.5, -0.1, "1%", [0.01]):
        cfg = copy.deepcopy(base)
        cfg["md"][fig]["rel_error"] = bad
        msg = "\n".join(gcfg.config_errors(cfg, schema))
        assert f"'md.{fig}.rel_error'" in msg and "0 < rel_error < 1" in msg, (bad, msg)


@pytest.mark.slow
def test_workflow_passes_rel_error_and_caps_the_run(tmp_path):
    """md.fig1.rel_error reaches run_shear through run_md; collisions_per_particle is the cap."""
    import json
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    import yaml
    root = Path(__file__).resolve().parents[1]
    snakemake = Path(sys.executable).with_name("snakemake")
    if not snakemake.exists():
        pytest.skip("snakemake not in the venv")
    shutil.copy2(root / "Snakefile", tmp_path / "Snakefile")
    shutil.copytree(root / "workflow", tmp_path / "workflow")
    shutil.copytree(root / "config", tmp_path / "config")
    (tmp_path / "rel.yaml").write_text(yaml.safe_dump({"md": {"fig1": {
        "engine": "dsmc", "n_particles": 500, "collisions_per_particle": 400,
        "rel_error": 0.05}}}))
    cmd = [str(snakemake), "results/tables/md_fig1.csv", "--nolock", "--workflow-profile", "none",
           "-c1", "--configfile", "config/ci.yaml", "rel.yaml"]
    r = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    files = sorted((tmp_path / "results/md/fig1/dsmc").rglob("*.json"))
    assert len(files) == 2
    for f in files:
        d = json.loads(f.read_text())
        assert d["params"]["rel_error"] == 0.05 and d["params"]["collisions_per_particle"] == 400
        ex = d["result"]["extra"]
        assert ex["rel_error"] == 0.05 and ex["n_error_checks"] >= 1
        assert d["result"]["n_collisions"] <= 400 * 500
        if ex["error_target_reached"]:
            assert ex["rel_error_T"] <= 0.05 and ex["rel_error_eta"] <= 0.05
        else:
            assert "error_target_not_reached" in d["result"]["flags"]
