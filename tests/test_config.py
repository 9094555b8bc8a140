"""The workflow configuration: schema checks with readable messages, grids, job lists, MD starts."""
import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from granshear import config as gcfg

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "config" / "schema.yaml"


def load(name):
    with open(ROOT / "config" / name) as fh:
        return yaml.safe_load(fh)


def merged(base, over):
    """Snakemake's merge of --configfile over the configfile directive: dicts merge, rest replaces."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merged(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


@pytest.fixture
def cfg():
    return load("config.yaml")


def test_shipped_configs_are_valid():
    base = load("config.yaml")
    assert gcfg.config_errors(base, SCHEMA) == []
    assert gcfg.config_errors(merged(base, load("ci.yaml")), SCHEMA) == []
    assert gcfg.config_errors(load("ci.yaml"), SCHEMA) == []  # ci.yaml is complete on its own


@pytest.mark.parametrize("path,value,key,allowed", [
    (("phi",), 0.5, "phi", "0 < phi <= 0.3"),
    (("phi",), 0.0, "phi", "0 < phi <= 0.3"),
    (("phi",), "dilute", "phi", "0 < phi <= 0.3"),
    (("fig1", "sets", 0, "e1"), 1.2, "fig1.sets[0].e1", "0 < e <= 1"),
    (("fig1", "sets", 1, "e2"), 0.0, "fig1.sets[1].e2", "0 < e <= 1"),
    (("fig2", "e2"), -0.1, "fig2.e2", "0 < e <= 1"),
    (("fig3", "e2"), 1.5, "fig3.e2", "0 < e <= 1"),
    (("md", "fig1", "n_particles"), 1, "md.fig1.n_particles", ">= 2"),
    (("md", "fig1", "n_particles"), 10.5, "md.fig1.n_particles", ">= 2"),
    (("md", "fig2", "engine"), "lammps", "md.fig2.engine", "'edmd'"),
    (("md", "fig2", "sets", 0, "gamma_dot", 2), -0.01, "md.fig2.sets[0].gamma_dot[2]", "> 0"),
    (("md", "fig2", "sets", 0, "gamma_dot", 0), 0.0, "md.fig2.sets[0].gamma_dot[0]", "> 0"),
    (("md", "fig2", "sets", 0, "branches"), ["lower", "middle"], "md.fig2.sets[0].branches[1]",
     "'lower', 'upper', 'unique'"),
    (("md", "fig2", "collisions_per_particle"), 0, "md.fig2.collisions_per_particle", "> 0"),
    (("md", "fig2", "seeds"), [-1], "md.fig2.seeds[0]", ">= 0"),
    (("theory", "n_T"), 3, "theory.n_T", "[10, 100000]"),
    (("simulate",), "maybe", "simulate", "true or false"),
])
def test_bad_value_names_key_and_range(cfg, path, value, key, allowed):
    d = cfg
    for p in path[:-1]:
        d = d[p]
    d[path[-1]] = value
    errs = gcfg.config_errors(cfg, SCHEMA)
    assert errs, f"{key}={value!r} was accepted"
    msg = "\n".join(errs)
    assert f"'{key}'" in msg, msg
    assert allowed in msg, msg
    with pytest.raises(gcfg.ConfigError, match="invalid configuration"):
        gcfg.check_config(cfg, SCHEMA)


def test_bad_grid_and_typo_and_elastic_law(cfg):
    cfg["fig4"]["e1"] = {"start": 0.5, "stop": 1.3, "num": 5}
    cfg["fig3"]["e1"] = {"start": 0.5, "stop": 0.9}            # num missing
    cfg["fig1"]["sets"][0] = {"e1": 1.0, "e2": 1.0}            # elastic: no steady state
    cfg["md"]["fig1"]["n_particle"] = 100                      # typo
    msg = "\n".join(gcfg.config_errors(cfg, SCHEMA))
    assert "'fig4.e1'" in msg and "0 < e <= 1" in msg
    assert "'fig3.e1'" in msg
    assert "'fig1.sets[0]'" in msg and "not both 1" in msg
    assert "'md.fig1'" in msg and "n_particle" in msg and "n_particles" in msg


def test_T_range_order(cfg):
    cfg["theory"]["T_min"], cfg["theory"]["T_max"] = 10.0, 1.0
    msg = "\n".join(gcfg.config_errors(cfg, SCHEMA))
    assert "T_min" in msg and "T_max" in msg


def test_cli_booleans():
    assert gcfg.coerce_cli_values({"simulate": "false"}) == {"simulate": False}
    assert gcfg.coerce_cli_values({"simulate": "True"}) == {"simulate": True}
    assert gcfg.coerce_cli_values({"simulate": "maybe"}) == {"simulate": "maybe"}


def test_fmt_and_grid():
    assert gcfg.fmt(0.8) == "0.8"
    assert gcfg.fmt(1e-5) == "1e-05"
    assert gcfg.fmt(0.5 + 3 * 0.025) == "0.575"
    assert float(gcfg.fmt(0.0137)) == 0.0137
    with pytest.raises(ValueError):
        gcfg.fmt(math.nan)
    g = gcfg.grid({"start": 0.5, "stop": 0.98, "num": 17})
    assert len(g) == 17 and g[0] == 0.5 and g[-1] == 0.98 and 0.53 in g
    assert gcfg.grid([0.9, 0.8, 0.9]) == [0.8, 0.9]
    lg = gcfg.grid({"start": 1e-3, "stop": 1e-1, "num": 3, "spacing": "log"})
    assert lg == [0.001, 0.01, 0.1]


def test_md_jobs(cfg):
    jobs = gcfg.md_jobs(cfg, "fig2")
    md = cfg["md"]["fig2"]
    two = md["sets"][0]
    one = md["sets"][1]
    assert len(jobs) == (2 * len(two["gamma_dot"]) + len(one["gamma_dot"])) * len(md["seeds"])
    assert {j["branch"] for j in jobs} == {"lower", "upper", "unique"}
    assert all(j["engine"] == "edmd" for j in jobs)
    cfg["md"]["fig2"]["engine"] = "dsmc"
    assert all(j["engine"] == "dsmc" for j in gcfg.md_jobs(cfg, "fig2"))
    cfg["simulate"] = False
    assert gcfg.md_jobs(cfg, "fig2") == [] and not gcfg.md_enabled(cfg, "fig1")


def test_start_temperature_branches():
    from granshear import sshape, theory
    e1, e2 = 0.8, 0.99
    lo, hi = sshape.bistable_window(e1, e2)
    g = 0.5 * (lo + hi)  # inside the window: three roots
    roots = theory.temperatures_at(e1, e2, g)
    assert len(roots) == 3
    assert gcfg.start_temperature(e1, e2, g, "lower")[0] == pytest.approx(roots[0])
    assert gcfg.start_temperature(e1, e2, g, "upper")[0] == pytest.approx(roots[-1])
    T_mid, rule = gcfg.start_temperature(e1, e2, g, "unique")
    assert T_mid == pytest.approx(roots[1]) and "unstable" in rule
    # just above the window only the upper branch exists; the 'lower' start continues the lower
    # branch from the e1 Bagnold temperature, below the single root
    g2 = 1.1 * hi
    (root,) = theory.temperatures_at(e1, e2, g2)
    T_lo, _ = gcfg.start_temperature(e1, e2, g2, "lower")
    T_up, _ = gcfg.start_temperature(e1, e2, g2, "upper")
    assert T_lo < root and T_lo == pytest.approx(float(theory.bagnold(e1, np.array([g2])).T[0]))
    assert T_up >= root
    # far from the window, 'unique' is the single root
    (r,) = theory.temperatures_at(e1, e2, 0.004)
    assert gcfg.start_temperature(e1, e2, 0.004, "unique")[0] == pytest.approx(r)
    with pytest.raises(ValueError):
        gcfg.start_temperature(e1, e2, 0.004, "middle")


def test_source_digest_changes_with_any_source_file(tmp_path):
    """The workflow's numba cache directory is named by this digest: an edit of any module (not
    only of the kernel's own file, which is all numba checks) must give a fresh cache."""
    (tmp_path / "edmd").mkdir()
    (tmp_path / "edmd" / "kernels.py").write_text("x = 1\n")
    (tmp_path / "edmd" / "calendar.py").write_text("y = 2\n")
    d0 = gcfg.source_digest(tmp_path)
    assert d0 == gcfg.source_digest(tmp_path) and len(d0) == 12
    (tmp_path / "edmd" / "calendar.py").write_text("y = 3\n")
    assert gcfg.source_digest(tmp_path) != d0
    (tmp_path / "edmd" / "calendar.py").write_text("y = 2\n")
    assert gcfg.source_digest(tmp_path) == d0
    (tmp_path / "edmd" / "calendar.py").rename(tmp_path / "edmd" / "queue.py")
    assert gcfg.source_digest(tmp_path) != d0          # a renamed module counts too
    assert gcfg.source_digest() != d0                  # the package itself


# ------------------------------------------------------------------ N chosen from the accuracy
def test_min_particles_rule():
    from granshear.drive import FINITE_SIZE_C, min_particles
    # c / N <= rel_error / 3 at the returned N, and not at N - 1
    for engine in ("edmd", "dsmc"):
        for rel in (0.05, 0.01, 0.003, 0.001):
            n = min_particles(engine, rel)
            assert FINITE_SIZE_C[engine] / n <= rel / 3 * (1 + 1e-12)
            assert FINITE_SIZE_C[engine] / (n - 1) > rel / 3
    assert [min_particles("edmd", r) for r in (0.05, 0.01, 0.003)] == [300, 1500, 5000]
    with pytest.raises(ValueError, match="rel_error"):
        min_particles("edmd", 0.0)
    with pytest.raises(ValueError, match="engine"):
        min_particles("lammps", 0.01)


def test_n_particles_checked_against_rel_error(cfg):
    cfg["md"]["fig1"].update(rel_error=0.01, n_particles=1000)
    errs = gcfg.config_errors(cfg, SCHEMA)
    assert any("md.fig1.n_particles" in e and ">= 1500" in e for e in errs), errs
    cfg["md"]["fig1"]["n_particles"] = 1500
    assert gcfg.config_errors(cfg, SCHEMA) == []
    cfg["md"]["fig1"]["n_particles"] = "auto"
    assert gcfg.config_errors(cfg, SCHEMA) == []
    assert gcfg.md_settings(cfg, "fig1", "edmd")["n_particles"] == 1500
    cfg["md"]["fig1"]["rel_error"] = None
    errs = gcfg.config_errors(cfg, SCHEMA)
    assert any("md.fig1.n_particles" in e and "needs md.fig1.rel_error" in e for e in errs), errs
    cfg["md"]["fig1"]["n_particles"] = "many"
    errs = gcfg.config_errors(cfg, SCHEMA)
    assert any("md.fig1.n_particles" in e and "'auto'" in e for e in errs), errs


def test_compare_engine_sizes_use_their_own_engine_rule(cfg):
    cfg["md"]["compare"]["rel_error"] = 0.01
    cfg["md"]["compare"]["engines"]["dsmc"]["n_particles"] = 400     # >= 390 (DSMC)
    cfg["md"]["compare"]["engines"]["edmd"]["n_particles"] = 400     # < 1500 (EDMD)
    errs = gcfg.config_errors(cfg, SCHEMA)
    assert [e for e in errs if "n_particles" in e] and all(
        "md.compare.engines.edmd.n_particles" in e for e in errs if "n_particles" in e), errs


def test_presets_are_valid_and_defined_by_accuracy(cfg):
    for name, rel in (("draft", 0.05), ("precise", 0.003)):
        with open(ROOT / "config" / "presets" / f"{name}.yaml") as fh:
            m = merged(cfg, yaml.safe_load(fh))
        assert gcfg.config_errors(m, SCHEMA) == []
        for fig in ("fig1", "fig2", "compare"):
            assert m["md"][fig]["rel_error"] == rel
    for fig in ("fig1", "fig2", "compare"):
        assert cfg["md"][fig]["rel_error"] == 0.01
