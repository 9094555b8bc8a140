"""Simulated shear-rate ramps through the bistable window: the jump statistics over seeds and the
fold extrapolation (granshear.control), the end of a ramp, the scurve.md config keys and jobs,
and the workflow scripts run_ramp.py / join_ramp.py."""
import json
import math
import runpy
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import yaml

from granshear import config as gcfg
from granshear import control, dynamics, sshape

ROOT = Path(__file__).resolve().parents[1]
E1, E2, PHI = 0.80, 0.99, 0.01


# ----------------------------------------------------------------------------- jumps over seeds
def test_jump_statistics_over_seeds_leaves_out_missing_jumps():
    st = control.jump_statistics([0.0150, 0.0152, math.nan, 0.0154])
    assert st["n"] == 3 and st["n_missing"] == 1
    assert st["mean"] == pytest.approx(0.0152, rel=1e-12)
    assert st["sd"] == pytest.approx(0.0002, rel=1e-9)
    assert st["sem"] == pytest.approx(0.0002 / math.sqrt(3), rel=1e-9)
    one = control.jump_statistics([0.015, math.nan])
    assert one["mean"] == 0.015 and math.isnan(one["sem"]) and one["n_missing"] == 1
    none = control.jump_statistics([math.nan])
    assert none["n"] == 0 and math.isnan(none["mean"])


def test_extrapolate_fold_recovers_the_fold_of_exact_data():
    rates = np.array([3e-6, 1e-6, 3e-7])
    fold, c = 0.01450, 9.0
    g = fold * np.exp(c * rates ** (2 / 3))
    f = control.extrapolate_fold(rates, g)
    assert f["gamma_dot_fold"] == pytest.approx(fold, rel=1e-12)
    assert f["c"] == pytest.approx(c, rel=1e-9)
    assert f["gamma_dot_fold_err"] < 1e-12 and f["n_rates"] == 3
    # a down sweep: the delay has the other sign
    f = control.extrapolate_fold(rates, fold * np.exp(-c * rates ** (2 / 3)))
    assert f["gamma_dot_fold"] == pytest.approx(fold, rel=1e-12) and f["c"] < 0


def test_extrapolate_fold_error_bar_covers_the_fold_as_often_as_it_should():
    """Noisy jumps with their standard errors: the fold lies within one error bar of the fit in
    about 68 % of 400 trials (the bar is neither too small nor hugely too large)."""
    rng = np.random.default_rng(3)
    rates = np.array([1e-5, 3e-6, 1e-6, 3e-7])
    fold, c = 0.0145, 8.0
    err = fold * np.array([4e-4, 3e-4, 3e-4, 2e-4])
    inside, pulls = 0, []
    for _ in range(400):
        g = fold * np.exp(c * rates ** (2 / 3)) + rng.normal(0.0, err)
        f = control.extrapolate_fold(rates, g, err)
        pull = (f["gamma_dot_fold"] - fold) / f["gamma_dot_fold_err"]
        pulls.append(pull)
        inside += abs(pull) < 1
    assert 0.60 < inside / 400 < 0.85, inside
    assert abs(np.mean(pulls)) < 0.2


def test_extrapolate_fold_recovers_grads_fold_from_the_theorys_own_slow_ramps():
    """The extrapolation law is the theory's: its jumps at 1e-7, 3e-8, 1e-8 (delays 0.3-0.07 %)
    extrapolate to Grad's folds within 2e-4 relative."""
    rates = [1e-7, 3e-8, 1e-8]
    rs = [dynamics.ramp(E1, E2, r, gamma_dot_min=0.013, gamma_dot_max=0.0156, n_out=11, phi=PHI)
          for r in rates]
    fps = sshape.fold_points(E1, E2, PHI)
    for sweep, fold in (("up", fps[0].gamma_dot), ("down", fps[1].gamma_dot)):
        g = [getattr(r, f"gamma_dot_jump_{sweep}") for r in rs]
        naive = abs(g[-1] / fold - 1)
        f = control.extrapolate_fold(rates, g)
        assert abs(f["gamma_dot_fold"] / fold - 1) < 2e-4
        assert abs(f["gamma_dot_fold"] / fold - 1) < 0.5 * naive   # better than the slowest jump


@pytest.mark.parametrize("rates, g, err, msg", [
    ([1e-5], [0.015], None, "got 1"),
    ([1e-5, 1e-6], [0.015, math.nan], None, "got 1"),
    ([1e-5, 1e-6], [0.015, 0.0149], [1e-5, 0.0], "got 1"),
    ([1e-5, 1e-6], [0.015], None, "one length"),
])
def test_extrapolate_fold_refuses_too_few_rates(rates, g, err, msg):
    with pytest.raises(ValueError, match=msg):
        control.extrapolate_fold(rates, g, err)


# ----------------------------------------------------------------------------- the ramp's end
@pytest.mark.parametrize("short, flagged", [(0.5, False), (1.5, True)])
def test_a_ramp_is_complete_when_its_samples_reach_the_end_within_one_sample(short, flagged):
    """The DSMC's clock ends the ramp during a sample that is never recorded: a trace that stops
    less than one sample before the end is complete; one that stops more than that short is not."""
    proto = control.RampProtocol("log", 1e-3, 0.012, 0.0165, t_settle=10.0, step=1e-2)
    dt = 2.0
    t_last = proto.t_end - short * dt
    t = t_last - dt * np.arange(int(t_last / dt))[::-1]
    gd = np.array([proto.gamma_dot_at(x - dt) for x in t])
    T = np.full(t.size, 0.1)
    r = control.make_ramp_result("dsmc", E1, E2, proto, 100, 0, t, np.full(t.size, dt), gd, T,
                                 np.full(t.size, 0.05), 0.277, PHI, 10, 1.0, [], {})
    assert ("ramp_incomplete" in r.flags) is flagged


# ----------------------------------------------------------------------------- config
def _cfg():
    return yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


def _errors(cfg):
    return "\n".join(gcfg.config_errors(cfg, ROOT / "config" / "schema.yaml"))


def test_default_and_ci_configs_list_the_ramp_jobs():
    cfg = _cfg()
    assert _errors(cfg) == ""
    jobs = gcfg.scurve_ramp_jobs(cfg)
    md = cfg["scurve"]["md"]
    n = sum(len(v["rates"]) for v in md["engines"].values()) * len(md["seeds"])
    assert len(jobs) == n and n > 0
    assert {j["engine"] for j in jobs} == set(md["engines"])
    assert all(j["e1"] == "0.8" and j["e2"] == "0.99" for j in jobs)
    assert gcfg.scurve_ramp_rates(cfg) == sorted(
        {float(r) for v in md["engines"].values() for r in v["rates"]}, reverse=True)
    assert gcfg.scurve_ramp_jobs(dict(cfg, simulate=False)) == []
    del cfg["scurve"]["md"]
    assert gcfg.scurve_ramp_jobs(cfg) == [] and _errors(cfg) == ""


@pytest.mark.parametrize("change, key, allowed", [
    ({"engines": {"lammps": {"n_particles": 100, "rates": [1e-5]}}}, "scurve.md.engines",
     "['dsmc', 'edmd']"),
    ({"engines": {}}, "scurve.md.engines", "a mapping of engine (edmd, dsmc)"),
    ({"engines": {"dsmc": {"n_particles": 1, "rates": [1e-5]}}},
     "scurve.md.engines.dsmc.n_particles", "an integer in [2, 10^7]"),
    ({"engines": {"dsmc": {"n_particles": 100, "rates": []}}}, "scurve.md.engines.dsmc.rates",
     "a non-empty list of distinct ramp rates"),
    ({"engines": {"dsmc": {"n_particles": 100, "rates": [-1e-5]}}},
     "scurve.md.engines.dsmc.rates[0]", "a number > 0"),
    ({"engines": {"dsmc": {"n_particles": 100}}}, "scurve.md.engines.dsmc", "'rates' is a "
     "required property"),
    ({"engines": {"edmd": {"n_particles": 100, "rates": [1e-5, 1e-10]}}},
     "scurve.md.engines.edmd.rates", "allowed: rates >= "),
    ({"seeds": [-1]}, "scurve.md.seeds[0]", "an integer >= 0"),
    ({"t_settle": -5}, "scurve.md.t_settle", "a number >= 0"),
    ({"walltime": 5}, "scurve.md", "allowed keys are"),
])
def test_scurve_md_keys_are_checked_with_key_and_range(change, key, allowed):
    cfg = _cfg()
    cfg["scurve"]["md"].update(change)
    msg = _errors(cfg)
    assert f"config key '{key}'" in msg and allowed in msg, msg


def test_the_ramp_cost_bound_names_the_slowest_allowed_rate():
    cfg = _cfg()
    cfg["scurve"]["md"]["engines"] = {"dsmc": {"n_particles": 100, "rates": [1e-9]}}
    msg = _errors(cfg)
    r_min = float(msg.split("allowed: rates >= ")[1].split()[0])
    cfg["scurve"]["md"]["engines"]["dsmc"]["rates"] = [1.05 * r_min]
    assert _errors(cfg) == ""
    cfg["scurve"]["md"]["engines"]["dsmc"]["rates"] = [0.95 * r_min]
    assert "allowed: rates >=" in _errors(cfg)
    # theory only: the ramps are not run, so their cost is not checked
    cfg["scurve"]["md"]["engines"]["dsmc"]["rates"] = [1e-9]
    assert _errors(dict(cfg, simulate=False)) == ""


# ----------------------------------------------------------------------------- workflow scripts
class _Named(list):
    def __init__(self, **kw):
        super().__init__(v for vs in kw.values() for v in (vs if isinstance(vs, list) else [vs]))
        self.__dict__.update(kw)


def _script(name, tmp_path, **smk):
    ns = SimpleNamespace(log=[str(tmp_path / f"{name}.log")], rule=name[:-3], **smk)
    runpy.run_path(str(ROOT / "workflow" / "scripts" / name), init_globals={"snakemake": ns})


def test_run_ramp_and_join_ramp_scripts_write_the_documented_tables(tmp_path):
    """A tiny fast DSMC ramp (N = 200, rate 1e-4: no jump back within the sweep) through the two
    scripts: the JSON has the loop, the jumps, the theory's and provenance; the tables have the
    columns the figure reads, one jump row per sweep, and the loop without the settling part."""
    out = tmp_path / "rate_1e-04_s3.json"
    params = SimpleNamespace(phi=PHI, kind="log", gamma_dot_min=0.012, gamma_dot_max=0.0165,
                             n_particles=200, t_settle=200.0, window=0.005)
    _script("run_ramp.py", tmp_path, wildcards=SimpleNamespace(engine="dsmc", e1="0.8",
                                                               e2="0.99", rate="1e-04", seed="3"),
            params=params, output=[str(out)])
    d = json.loads(out.read_text())
    r = d["result"]
    assert d["provenance"]["seed"] == 3 and d["params"]["n_particles"] == 200
    assert r["engine"] == "dsmc" and r["rate"] == 1e-4 and r["seed"] == 3
    assert set(r["loop"]) >= {"t", "gamma_dot", "T", "eta", "sweep", "n"}
    assert set(r["loop"]["sweep"]) == {"up", "down"}
    assert r["T_jump"] == pytest.approx(0.27699, rel=1e-4)
    assert "gamma_dot_jump_up" in r["theory"]
    _script("join_ramp.py", tmp_path, input=[str(out)],
            output=_Named(jumps=str(tmp_path / "j.csv"), loops=str(tmp_path / "l.csv")))
    j = pd.read_csv(tmp_path / "j.csv")
    lo = pd.read_csv(tmp_path / "l.csv")
    assert list(j["sweep"]) == ["up", "down"] and set(j["source"]) == {"dsmc"}
    for col in ("rate", "gamma_dot_jump_star", "gamma_dot_fold_star", "delay", "completed",
                "seed", "kind", "e1", "e2"):
        assert col in j
    fps = sshape.fold_points(E1, E2, PHI)
    assert j["gamma_dot_fold_star"].tolist() == pytest.approx([fps[0].gamma_dot,
                                                              fps[1].gamma_dot], rel=1e-9)
    ok = j[j["completed"]]
    assert np.allclose(ok["delay"], np.abs(np.log(ok["gamma_dot_jump_star"]
                                                  / ok["gamma_dot_fold_star"])))
    for col in ("engine", "rate", "seed", "n_particles", "sweep", "gamma_dot_star", "T_star",
                "eta_star"):
        assert col in lo
    assert len(lo) == len(r["loop"]["T"]) and lo["gamma_dot_star"].min() >= 0.012 * (1 - 1e-3)
    assert (tmp_path / "j.csv.meta.json").exists() and (tmp_path / "l.csv.meta.json").exists()
