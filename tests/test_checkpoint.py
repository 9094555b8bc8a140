"""Checkpoint and resume (granshear.checkpoint): a run interrupted after k samples and resumed
gives the uninterrupted run's result bit for bit (wall-clock fields aside), for both engines; a
checkpoint of other arguments or sources is refused before any work; a crash while writing leaves
the previous checkpoint valid; a finished run removes its checkpoint. Slow: a run killed with
SIGKILL after its first checkpoint and started again, per engine, in subprocesses."""
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from granshear import checkpoint as ckpt
from granshear import drive
from granshear.dsmc import run_shear as dsmc_run
from granshear.edmd import run_shear as edmd_run
from granshear.edmd.system import System

EDMD = dict(e1=0.8, e2=0.99, gamma_dot=0.02, n_particles=108, collisions_per_particle=12,
            T_init=0.5, seed=3)
EDMD_TARGET = dict(EDMD, collisions_per_particle=60, rel_error=0.03)
DSMC = dict(e1=0.8, e2=0.99, gamma_dot=0.02, n_particles=300, collisions_per_particle=1500,
            T_init=0.5, seed=5)
ENGINES = {"edmd": (edmd_run, EDMD), "dsmc": (dsmc_run, DSMC)}


def drop_wall_clock(d: dict) -> dict:
    """A result dict without its wall-clock fields (wall_seconds, extra.collisions_per_second)."""
    d.pop("wall_seconds")
    d["extra"].pop("collisions_per_second")
    return d


def flat(res) -> dict:
    """The result as plain JSON values (what the workflow writes), wall-clock fields removed."""
    return drop_wall_clock(json.loads(json.dumps(res.to_dict(), default=lambda o: o.tolist())))


def assert_same(a: dict, b: dict) -> None:
    """Field by field, exactly (NaN equals NaN): names the first differing field."""
    def walk(x, y, where):
        if isinstance(x, dict):
            assert isinstance(y, dict) and set(x) == set(y), (where, set(x) ^ set(y))
            for k in x:
                walk(x[k], y[k], f"{where}.{k}")
        elif isinstance(x, list):
            assert isinstance(y, list) and len(x) == len(y), where
            for i, (u, v) in enumerate(zip(x, y)):
                walk(u, v, f"{where}[{i}]")
        elif isinstance(x, float) and isinstance(y, float) and math.isnan(x):
            assert math.isnan(y), where
        else:
            assert x == y, (where, x, y)
    walk(a, b, "result")


class Interrupted(Exception):
    """A crash of the run right after its k-th checkpoint (stands for a kill)."""


def interrupt_after(monkeypatch, k):
    """The run saves its checkpoint after its k-th step of the sample loop (k samples for the
    EDMD, k kernel chunks for the DSMC) and dies right after it."""
    calls = {"n": 0}

    def tick(self, parts):
        calls["n"] += 1
        if calls["n"] == k:
            self.save(parts)
            raise Interrupted
    monkeypatch.setattr(ckpt.Checkpoint, "tick", tick)
    return calls


def saved_samples(path) -> int:
    return ckpt.read_header(path)["progress"]["n_samples"]


# ----------------------------------------------------------------------------- resume = uninterrupted
@pytest.mark.parametrize("engine, kw, k", [("edmd", EDMD, 7), ("edmd", EDMD_TARGET, 170),
                                           ("dsmc", DSMC, 2)])
def test_interrupted_and_resumed_run_gives_the_same_result(tmp_path, monkeypatch, engine, kw, k):
    run = ENGINES[engine][0]
    ref = run(**kw)
    path = tmp_path / "run.ckpt"
    calls = interrupt_after(monkeypatch, k)
    with pytest.raises(Interrupted):
        run(**kw, checkpoint=path, checkpoint_every=0)
    assert path.exists() and calls["n"] == k
    n_saved = saved_samples(path)
    assert 0 < n_saved < ref.to_dict()["extra"]["n_samples"]   # really mid-run
    if engine == "edmd":
        assert n_saved == k
    monkeypatch.undo()
    res = run(**kw, checkpoint=path, checkpoint_every=0)
    assert not path.exists(), "a finished run removes its checkpoint"
    assert not list(tmp_path.iterdir()), "no temporary file left"
    assert_same(flat(ref), flat(res))
    if "rel_error" in kw:       # the error target's state came back too (its checks continued)
        assert res.extra["n_error_checks"] == ref.extra["n_error_checks"] > 1


def test_error_target_state_is_saved_and_restored(tmp_path, monkeypatch):
    """The target's next check is part of the checkpoint: resumed with it reset, the run would
    check at other sample counts (and count its checks from zero)."""
    path = tmp_path / "run.ckpt"
    interrupt_after(monkeypatch, 170)
    with pytest.raises(Interrupted):
        edmd_run(**EDMD_TARGET, checkpoint=path, checkpoint_every=0)
    _, state = ckpt.read(path)
    assert set(state) == {"engine", "target"}
    assert state["target"]["n_checks"] >= 1
    assert state["target"]["next_check"] > state["engine"]["run"]["attrs"]["n_samples"] > 0


def test_several_interruptions(tmp_path, monkeypatch):
    """Killed three times at different points: still the uninterrupted result."""
    kw = dict(DSMC, collisions_per_particle=3000)       # five kernel chunks
    ref = dsmc_run(**kw)
    path = tmp_path / "run.ckpt"
    seen = []
    for k in (1, 2, 1):
        interrupt_after(monkeypatch, k)
        with pytest.raises(Interrupted):
            dsmc_run(**kw, checkpoint=path, checkpoint_every=0)
        monkeypatch.undo()
        seen.append(saved_samples(path))
    assert 0 < seen[0] < seen[1] < seen[2] < ref.extra["n_samples"]
    res = dsmc_run(**kw, checkpoint=path, checkpoint_every=0)
    assert_same(flat(ref), flat(res))
    assert not path.exists()


@pytest.mark.parametrize("engine", ["edmd", "dsmc"])
def test_finished_run_removes_its_checkpoint_and_is_unchanged(tmp_path, engine):
    run, kw = ENGINES[engine]
    path = tmp_path / "sub" / "run.ckpt"
    res = run(**kw, checkpoint=path, checkpoint_every=0)
    assert not path.exists() and not list(path.parent.iterdir())
    assert_same(flat(run(**kw)), flat(res))


def test_checkpoint_interval(tmp_path, monkeypatch):
    saves = []
    real = ckpt.Checkpoint.save
    monkeypatch.setattr(ckpt.Checkpoint, "save", lambda self, parts: (saves.append(1),
                                                                      real(self, parts)))
    edmd_run(**EDMD, checkpoint=tmp_path / "c", checkpoint_every=3600)
    assert saves == []                                  # not due within the run
    res = edmd_run(**EDMD, checkpoint=tmp_path / "c", checkpoint_every=0)
    # after every sample (the budget ends inside the next one, which the EDMD drops)
    assert len(saves) == res.extra["n_samples"]


# ----------------------------------------------------------------------------- the System itself
def test_restored_system_continues_bit_for_bit():
    """Every array and number of an EDMD System captured mid-run and applied to a fresh System
    (same arguments) continues the trajectory identically: the kernel keeps no other state."""
    kw = dict(n_particles=256, phi=0.02, gamma_dot=0.05, e1=0.8, e2=0.95, T_init=0.3, seed=7)
    a = System(**kw)
    a.run(n_collisions=1000)
    arrays = {}
    tree = ckpt._encode(ckpt.capture(a, skip=("law",)), arrays, "s")
    st = ckpt._decode(json.loads(json.dumps(tree)), {k: v.copy() for k, v in arrays.items()})
    assert {"pos", "vel", "tloc"} <= set(st["aliases"])          # views, restored via R
    for name in ("R", "cells", "link", "tcol", "pcol", "ccol", "tcell", "count", "key", "cqi",
                 "cqf", "ci", "lastt", "rapid", "fp", "ip", "acc"):
        assert name in st["attrs"], name
    b = System(**kw)
    ckpt.apply(b, st, skip=("law",))
    assert np.shares_memory(b.pos, b.R)
    for s in (a, b):
        s.run(n_collisions=2000)
    for name, v in vars(a).items():
        if isinstance(v, np.ndarray):
            assert np.array_equal(v, vars(b)[name], equal_nan=True), name
        elif name != "law":
            assert v == vars(b)[name], name
    assert b.check_calendar()


def test_capture_refuses_an_unknown_object(tmp_path):
    class Thing:
        pass

    class Engine:
        def __init__(self):
            self.x = np.arange(3)
            self.thing = Thing()

        def state(self):
            return ckpt.capture(self)

        def restore(self, st):
            ckpt.apply(self, st)
    cp = ckpt.Checkpoint(tmp_path / "c", 0, {"engine": "test"})
    with pytest.raises(TypeError, match=r"thing of type Thing"):
        cp.save({"engine": Engine()})
    assert not (tmp_path / "c").exists()


def test_loop_part_without_state_is_refused(tmp_path):
    """A loop object (a future controller, say) that cannot be saved stops the save loudly."""
    class Controller:
        pass
    cp = ckpt.Checkpoint(tmp_path / "c", 0, {"engine": "test"})
    with pytest.raises(TypeError, match=r"\['controller'\] have no state\(\)/restore\(\)"):
        cp.save({"engine": drive.ErrorTarget(0.1), "target": None, "controller": Controller()})
    assert not (tmp_path / "c").exists()


def test_encoding_round_trips_types():
    st = {"f": 0.1, "nan": math.nan, "inf": -math.inf, "i": 2 ** 70, "b": True, "s": "x",
          "n": None, "t": (1, "a"), "l": [1.5, [2]], "np64": np.float64(1 / 3),
          "i64": np.int64(-5), "u": np.array([1, 2], np.uint64), "z": np.zeros((2, 0))}
    arrays = {}
    tree = ckpt._encode(st, arrays, "s")
    back = ckpt._decode(json.loads(json.dumps(tree)), arrays)
    for k, v in st.items():
        w = back[k]
        assert type(w) is type(v), k
        if isinstance(v, np.ndarray):
            assert w.dtype == v.dtype and np.array_equal(w, v)
        elif isinstance(v, float) and math.isnan(v):
            assert math.isnan(w)
        else:
            assert w == v, k


# ----------------------------------------------------------------------------- refusal
def _interrupted_checkpoint(tmp_path, monkeypatch, run, kw):
    path = tmp_path / "run.ckpt"
    interrupt_after(monkeypatch, 1)
    with pytest.raises(Interrupted):
        run(**kw, checkpoint=path, checkpoint_every=0)
    monkeypatch.undo()
    return path


@pytest.mark.parametrize("engine, change, named", [
    ("edmd", {"seed": 4}, "run.seed: 3 in the checkpoint, 4 in this run"),
    ("edmd", {"collisions_per_particle": 13}, "run.collisions_per_particle"),
    ("edmd", {"rel_error": 0.1}, "run.rel_error: None in the checkpoint, 0.1 in this run"),
    ("edmd", {"sample_dt": 0.7}, "run.options.sample_dt"),
    ("dsmc", {"gamma_dot": 0.021}, "run.gamma_dot"),
    ("dsmc", {"streaming": "lie"}, "run.streaming"),
])
def test_checkpoint_of_other_arguments_is_refused(tmp_path, monkeypatch, engine, change, named):
    run, kw = ENGINES[engine]
    path = _interrupted_checkpoint(tmp_path, monkeypatch, run, kw)
    before = path.read_bytes()
    with pytest.raises(ckpt.CheckpointMismatch, match="another run") as err:
        run(**dict(kw, **change), checkpoint=path)
    assert named in str(err.value) and str(path) in str(err.value)
    assert path.read_bytes() == before        # left as it was
    # the logging options are no part of the run: resumed
    run(**kw, checkpoint=path, log_every=1.0)
    assert not path.exists()


def test_checkpoint_of_the_other_engine_is_refused(tmp_path, monkeypatch):
    path = _interrupted_checkpoint(tmp_path, monkeypatch, edmd_run, EDMD)
    with pytest.raises(ckpt.CheckpointMismatch, match=r"run.engine: 'edmd' in the checkpoint, "
                                                      r"'dsmc' in this run"):
        dsmc_run(**DSMC, checkpoint=path)


def test_checkpoint_of_other_sources_is_refused(tmp_path, monkeypatch):
    path = _interrupted_checkpoint(tmp_path, monkeypatch, edmd_run, EDMD)
    monkeypatch.setattr("granshear.config.source_digest", lambda *a, **k: "0123456789ab")
    with pytest.raises(ckpt.CheckpointMismatch, match=r"source_digest: '[0-9a-f]{12}' in the "
                                                      r"checkpoint, '0123456789ab' in this run"):
        edmd_run(**EDMD, checkpoint=path)


def test_mismatch_is_found_before_any_work(tmp_path, monkeypatch):
    path = _interrupted_checkpoint(tmp_path, monkeypatch, edmd_run, EDMD)
    import granshear.edmd.shear as shear

    def boom(*a, **k):
        raise AssertionError("engine built despite the mismatch")
    monkeypatch.setattr(shear, "ShearRun", boom)
    with pytest.raises(ckpt.CheckpointMismatch):
        edmd_run(**dict(EDMD, seed=9), checkpoint=path)


@pytest.mark.parametrize("content", [b"", b"not a zip at all", b"PK\x03\x04garbage"])
def test_unreadable_checkpoint_is_refused(tmp_path, content):
    path = tmp_path / "run.ckpt"
    path.write_bytes(content)
    with pytest.raises(ckpt.CheckpointError, match="run.ckpt"):
        edmd_run(**EDMD, checkpoint=path)


def test_damaged_member_is_detected(tmp_path, monkeypatch):
    """A flipped byte inside an array member fails the zip's CRC check on resuming."""
    path = _interrupted_checkpoint(tmp_path, monkeypatch, edmd_run, EDMD)
    raw = bytearray(path.read_bytes())
    i = raw.find(b"\x93NUMPY") + 200           # inside the first array's data
    raw[i] ^= 0xFF
    path.write_bytes(bytes(raw))
    with pytest.raises(ckpt.CheckpointError, match="damaged|unreadable"):
        edmd_run(**EDMD, checkpoint=path)


@pytest.mark.parametrize("bad", [-1, math.nan, "often", 1e8])
def test_bad_checkpoint_every_is_named(tmp_path, bad):
    for run, kw in ENGINES.values():
        with pytest.raises(ValueError, match=r"checkpoint_every must be in \[0, 1e\+07\]"):
            run(**kw, checkpoint=tmp_path / "c", checkpoint_every=bad)


def test_bad_checkpoint_path_is_named():
    with pytest.raises(ValueError, match="checkpoint must be a file path or None"):
        edmd_run(**EDMD, checkpoint=3)


# ----------------------------------------------------------------------------- atomicity
def test_crash_while_writing_leaves_the_previous_checkpoint(tmp_path, monkeypatch):
    """The second save dies half-way through writing (after part of the file went to disk):
    the first checkpoint is still there, intact, and the run resumed from it gives the
    uninterrupted result."""
    ref = flat(edmd_run(**EDMD))
    path = tmp_path / "run.ckpt"
    real_savez = np.savez
    calls = {"n": 0}

    def savez(fh, **arrays):
        calls["n"] += 1
        if calls["n"] == 2:
            fh.write(b"PK\x03\x04 half a checkpoint")
            fh.flush()
            raise Interrupted
        real_savez(fh, **arrays)
    monkeypatch.setattr(np, "savez", savez)
    with pytest.raises(Interrupted):
        edmd_run(**EDMD, checkpoint=path, checkpoint_every=0)
    monkeypatch.undo()
    assert saved_samples(path) == 1
    assert not list(tmp_path.glob(".*.part-*"))       # the writer cleaned up after itself
    assert_same(ref, flat(edmd_run(**EDMD, checkpoint=path)))


def test_leftover_temporary_file_of_a_killed_writer_is_removed(tmp_path, monkeypatch):
    path = _interrupted_checkpoint(tmp_path, monkeypatch, edmd_run, EDMD)
    stray = tmp_path / f".{path.name}.part-abc123.npz"
    stray.write_bytes(b"PK\x03\x04 torn")
    other = tmp_path / ".other.json.part-xyz.json"
    other.write_bytes(b"{")
    edmd_run(**EDMD, checkpoint=path)
    assert not stray.exists() and not path.exists()
    assert other.exists()                                # not this checkpoint's: left alone


# ----------------------------------------------------------------------------- kill -9
CHILD = """
import json, sys
from granshear.{engine} import run_shear
from granshear.io import write_json
kw = json.loads(sys.argv[1])
res = run_shear(**kw, checkpoint=sys.argv[2], checkpoint_every=float(sys.argv[3]))
write_json(sys.argv[4], res.to_dict())
"""


def _child(engine, kw, path, every, out):
    code = CHILD.format(engine=engine)
    return subprocess.Popen([sys.executable, "-c", code, json.dumps(kw), str(path), str(every),
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)


@pytest.mark.slow
@pytest.mark.parametrize("engine, kw", [
    ("edmd", dict(EDMD, n_particles=500, collisions_per_particle=3000)),
    ("dsmc", dict(DSMC, n_particles=2000, collisions_per_particle=10000)),
])
def test_sigkill_after_first_checkpoint_then_resume(tmp_path, engine, kw):
    """A real process, killed with SIGKILL once its first checkpoint is on disk, started again:
    the result file equals an uninterrupted run's, field by field (wall clock aside)."""
    path = tmp_path / "run.ckpt"
    p = _child(engine, kw, path, 1.0, tmp_path / "a.json")
    t0 = time.monotonic()
    while not path.exists():
        assert p.poll() is None, p.communicate()
        assert time.monotonic() - t0 < 120, "no checkpoint after 120 s"
        time.sleep(0.05)
    time.sleep(0.3)                      # somewhere after it, possibly inside the next write
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    assert p.returncode == -signal.SIGKILL and not (tmp_path / "a.json").exists()
    assert saved_samples(path) > 0
    q = _child(engine, kw, path, 1.0, tmp_path / "a.json")
    out, err = q.communicate(timeout=600)
    assert q.returncode == 0, err.decode()
    assert not path.exists() and not list(tmp_path.glob(".*.part-*"))
    a = drop_wall_clock(json.loads((tmp_path / "a.json").read_text()))
    b = flat(ENGINES[engine][0](**kw))       # uninterrupted, in this process
    assert_same(b, a)
    assert b["n_collisions"] == kw["n_particles"] * kw["collisions_per_particle"]


# ----------------------------------------------------------------------------- SIGTERM
def sigterm_at_tick(monkeypatch, k):
    """SIGTERM (a real signal, to this process) arrives during the k-th step of the sample loop,
    just before that step's checkpoint tick."""
    calls = {"n": 0}
    real = ckpt.Checkpoint.tick

    def tick(self, parts):
        calls["n"] += 1
        if calls["n"] == k:
            signal.raise_signal(signal.SIGTERM)
        real(self, parts)
    monkeypatch.setattr(ckpt.Checkpoint, "tick", tick)
    return calls


@pytest.mark.parametrize("engine, k", [("edmd", 5), ("dsmc", 2)])
def test_sigterm_saves_the_checkpoint_and_stops(tmp_path, monkeypatch, engine, k):
    """SIGTERM (what SLURM sends before SIGKILL at a time limit) during a run with a checkpoint:
    the step is completed, the state saved although no save is due (checkpoint_every = 1 h), the
    run stops with Stopped (exit status 143) and its handler is gone; resumed, the run gives the
    uninterrupted result."""
    run, kw = ENGINES[engine]
    ref = run(**kw)
    path = tmp_path / "run.ckpt"
    before = signal.getsignal(signal.SIGTERM)
    calls = sigterm_at_tick(monkeypatch, k)
    with pytest.raises(ckpt.Stopped) as stop:
        run(**kw, checkpoint=path, checkpoint_every=3600)
    assert calls["n"] == k and stop.value.code == 128 + signal.SIGTERM
    assert "stopped by SIGTERM" in str(stop.value) and str(path) in str(stop.value)
    assert signal.getsignal(signal.SIGTERM) is before
    n_saved = saved_samples(path)
    assert 0 < n_saved < ref.to_dict()["extra"]["n_samples"]
    if engine == "edmd":
        assert n_saved == k
    monkeypatch.undo()
    res = run(**kw, checkpoint=path, checkpoint_every=3600)
    assert not path.exists() and not list(tmp_path.iterdir())
    assert_same(flat(ref), flat(res))


def test_sigterm_in_the_last_step_lets_the_run_finish(tmp_path, monkeypatch, caplog):
    """Nothing is left to save after the loop's last step: the run finishes with the
    uninterrupted result and says so."""
    from granshear.edmd.shear import ShearRun
    real = ShearRun.advance

    def advance(self):
        stop = real(self)
        if stop is not None:
            signal.raise_signal(signal.SIGTERM)
        return stop
    monkeypatch.setattr(ShearRun, "advance", advance)
    before = signal.getsignal(signal.SIGTERM)
    with caplog.at_level("WARNING", logger="granshear"):
        res = edmd_run(**EDMD, checkpoint=tmp_path / "run.ckpt", checkpoint_every=3600)
    assert "SIGTERM received in the run's last step: the run finishes" in caplog.text
    assert signal.getsignal(signal.SIGTERM) is before
    assert not list(tmp_path.iterdir())
    monkeypatch.undo()
    assert_same(flat(edmd_run(**EDMD)), flat(res))


def test_sigterm_to_a_real_process_leaves_its_checkpoint(tmp_path):
    """A process running a simulation with a checkpoint, sent SIGTERM mid-run with no save due:
    it exits with status 143 (not killed by the signal) within seconds, writes no result, leaves
    a checkpoint saved after the signal, and started again ends with the uninterrupted result."""
    kw = dict(EDMD, n_particles=256, collisions_per_particle=4000, log_every=0.05)
    path, out, err = tmp_path / "run.ckpt", tmp_path / "a.json", tmp_path / "child.err"
    code = "import logging; logging.basicConfig(level=logging.INFO)\n" + CHILD.format(engine="edmd")
    with open(err, "w") as fh:
        p = subprocess.Popen([sys.executable, "-c", code, json.dumps(kw), str(path), "3600",
                              str(out)], stderr=fh)
    t0 = time.monotonic()
    while "coll" not in err.read_text():          # the first progress line: the loop runs
        assert p.poll() is None, err.read_text()
        assert time.monotonic() - t0 < 120, "no progress line after 120 s"
        time.sleep(0.02)
    t_signal = time.time()
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=30) == 128 + signal.SIGTERM, err.read_text()
    assert "stopped by SIGTERM: state saved to" in err.read_text()
    assert not out.exists()
    assert ckpt.read_header(path)["progress"]["saved_unix"] >= t_signal
    q = subprocess.run([sys.executable, "-c", code, json.dumps(kw), str(path), "3600", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert q.returncode == 0, q.stderr
    assert "resumed from checkpoint" in q.stderr and not path.exists()
    kw.pop("log_every")
    assert_same(flat(edmd_run(**kw)), drop_wall_clock(json.loads(out.read_text())))


# ----------------------------------------------------------------------------- the workflow
ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("value, ok", [(300, True), (0, True), (0.5, True), (None, True),
                                       (-1, False), (2e7, False), ("5 min", False)])
def test_config_checkpoint_every_key(value, ok):
    import yaml

    from granshear import config as gcfg
    with open(ROOT / "config" / "config.yaml") as fh:
        cfg = yaml.safe_load(fh)
    cfg["md"]["checkpoint_every_s"] = value
    msg = "\n".join(gcfg.config_errors(cfg, ROOT / "config" / "schema.yaml"))
    if ok:
        assert msg == ""
    else:
        assert "'md.checkpoint_every_s'" in msg and "0 <= checkpoint_every_s <= 1e7" in msg, msg


def _descendants(pid: int) -> list[int]:
    """Every live process below ``pid`` (from /proc)."""
    parent = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parent[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                pass
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        todo += kids
    return out


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


@pytest.mark.slow
def test_workflow_job_killed_mid_run_resumes_to_the_uninterrupted_result(tmp_path):
    """snakemake runs one simulation; its run_md process is killed with SIGKILL after its first
    checkpoint; a second snakemake call resumes it (the job's log says so) and the result file
    equals, field by field, that of an uninterrupted workflow run (wall clock, the script's
    temporary path and the creation time aside). No checkpoint or temporary file is left."""
    import shutil

    import yaml
    snakemake = Path(sys.executable).with_name("snakemake")
    if not snakemake.exists():
        pytest.skip("snakemake not in the venv")
    cfg = {"md": {"checkpoint_every_s": 1.0,
                  "fig1": {"engine": "dsmc", "n_particles": 2000, "collisions_per_particle": 20000,
                           "rel_error": None,      # a fixed-length run: long enough to be killed
                           "sets": [{"e1": 0.99, "e2": 0.8, "branches": ["unique"],
                                     "gamma_dot": [0.01]}]}},
           "numba_cache_dir": str(tmp_path / "numba")}
    target = "results/md/fig1/dsmc/e1_0.99_e2_0.8/gd_0.01_unique_s0.json"
    dirs = {}
    for name in ("ref", "killed"):
        d = dirs[name] = tmp_path / name
        d.mkdir()
        shutil.copy(ROOT / "Snakefile", d / "Snakefile")
        shutil.copytree(ROOT / "workflow", d / "workflow")
        shutil.copytree(ROOT / "config", d / "config")
        (d / "tiny.yaml").write_text(yaml.safe_dump(cfg))
    cmd = [str(snakemake), "--nolock", "--workflow-profile", "none", "-c1", "--configfile",
           "config/ci.yaml", "tiny.yaml", "--", target]

    r = subprocess.run(cmd, cwd=dirs["ref"], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr

    d = dirs["killed"]
    ck = d / (target + ckpt.SUFFIX)
    p = subprocess.Popen(cmd, cwd=d, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         text=True)
    t0 = time.monotonic()
    while not ck.exists():
        assert p.poll() is None, p.communicate()[0]
        assert time.monotonic() - t0 < 600, "no checkpoint after 600 s"
        time.sleep(0.05)
    jobs = [q for q in _descendants(p.pid) if "run_md" in _cmdline(q)]
    assert jobs, [(_cmdline(q)) for q in _descendants(p.pid)]
    for q in jobs:
        os.kill(q, signal.SIGKILL)
    out = p.communicate(timeout=120)[0]
    assert p.returncode != 0, out                     # snakemake saw the job die
    assert not (d / target).exists() and ck.exists()
    assert saved_samples(ck) > 0

    r = subprocess.run(cmd, cwd=d, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    log_text = (d / "results/logs/md/fig1/dsmc/e1_0.99_e2_0.8/gd_0.01_unique_s0.log").read_text()
    assert "resumed from checkpoint" in log_text, log_text
    assert not ck.exists()
    assert not list(d.glob("results/**/.*.part-*")), "unfinished temporary files left"

    a, b = (json.loads((x / target).read_text()) for x in (dirs["ref"], d))
    for doc in (a, b):
        drop_wall_clock(doc["result"])
        doc["provenance"].pop("argv")            # the job script's temporary file name
        doc["provenance"].pop("created_utc")
    assert_same(a, b)
    assert a["result"]["n_collisions"] == 2000 * 20000


# ----------------------------------------------------------------------------- stress-controlled runs
SIG_MID = 1.236e-3       # the middle branch of (0.80, 0.99) at phi = 0.01 (Grad T* ~ 0.25)
STRESS = {"edmd": dict(e1=0.8, e2=0.99, sigma=SIG_MID, n_particles=250,
                       collisions_per_particle=30, seed=4),
          "dsmc": dict(e1=0.8, e2=0.99, sigma=SIG_MID, n_particles=500,
                       collisions_per_particle=200, seed=2)}


@pytest.mark.parametrize("engine, k", [("edmd", 9), ("dsmc", 5)])
def test_interrupted_stress_run_resumes_to_the_same_result(tmp_path, monkeypatch, engine, k):
    """run_stress: the engine, its System (rebuilt at every rate change in the EDMD) and the
    controller's state come back, so the resumed run's shear-rate history and result are the
    uninterrupted run's."""
    import importlib
    run = importlib.import_module(f"granshear.{engine}").run_stress
    kw = STRESS[engine]
    ref = run(**kw)
    path = tmp_path / "stress.ckpt"
    interrupt_after(monkeypatch, k)
    with pytest.raises(Interrupted):
        run(**kw, checkpoint=path, checkpoint_every=0)
    assert path.exists()
    assert 0 < saved_samples(path) < ref.to_dict()["extra"]["n_samples"]
    monkeypatch.undo()
    res = run(**kw, checkpoint=path, checkpoint_every=0)
    assert not path.exists()
    a, b = flat(ref), flat(res)
    for d in (a, b):                      # wall-clock: the EDMD's time spent rebuilding
        for f in ("rebuild_seconds", "rebuild_fraction"):
            d["extra"].pop(f, None)
    assert_same(a, b)
    assert res.extra["control"]["n_updates"] == ref.extra["control"]["n_updates"] > 0


def test_stress_checkpoint_of_another_sigma_is_refused(tmp_path, monkeypatch):
    from granshear.dsmc import run_stress
    kw = STRESS["dsmc"]
    path = tmp_path / "stress.ckpt"
    interrupt_after(monkeypatch, 2)
    with pytest.raises(Interrupted):
        run_stress(**kw, checkpoint=path, checkpoint_every=0)
    monkeypatch.undo()
    with pytest.raises(ckpt.CheckpointMismatch, match="sigma"):
        run_stress(**dict(kw, sigma=1.1 * SIG_MID), checkpoint=path, checkpoint_every=0)
