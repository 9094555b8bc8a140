"""The SLURM profile on a real SLURM (`pytest -m slurm`; `.ci/slurm-up` brings one up here).

- The CI grid (config/ci.yaml) runs through `--workflow-profile workflow/profiles/slurm` with the
  partition given on the command line (`--default-resources slurm_partition=...`; the profile file
  names none). Every non-local job goes through sbatch: the jobs Snakemake ran outside its own
  process, the jobs it submitted and the jobs SLURM recorded for the run (job-completion log) are
  the same number as the config implies, all COMPLETED in that partition, and the tables behind the
  figures equal a local run's (tests/results_compare.py says which timing fields are skipped).
- A simulation whose first attempt outlives its SLURM time limit (runtime_min = 1 minute; the
  test pauses it to make sure) is killed by SLURM (TIMEOUT), saving its checkpoint on SLURM's
  SIGTERM, and resubmitted once with twice the time, as the profile promises (run_md asks
  runtime_min * attempt minutes); the second attempt resumes from the checkpoint, completes, and
  its result equals an uninterrupted local run's.

Needs `sinfo` to answer and the partition $SLURM_PARTITION (default `local`, as .ci/slurm-up makes
it) to exist; job records are read from the job-completion log (JobCompType=jobcomp/filetxt), so
no slurmdbd is needed; job states are polled with squeue (`--slurm-status-command squeue`).
The local reference is $GRANSHEAR_LOCAL_RESULTS if set (.ci/run points it at the results/ of its
own local pipeline run on config/ci.yaml), else a local run made here.
"""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
from datetime import datetime
from pathlib import Path

import pytest
import yaml

from granshear import config as gcfg
from results_compare import (ROOT, SNAKEMAKE, _diff_json, compare_results, copy_workflow,
                             numba_cache_dir, result_files, run)

PARTITION = os.environ.get("SLURM_PARTITION", "local")
RUN_TIMEOUT = 1800  # a guard against a hang only


def _slurm_reason() -> str | None:
    """Why the SLURM tests cannot run here (None: they can)."""
    try:
        r = subprocess.run(["sinfo", "-h", "-p", PARTITION, "-o", "%a %T"], capture_output=True,
                           text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"no SLURM reachable (sinfo: {err}); bring one up with `sudo bash .ci/slurm-up`"
    if r.returncode != 0:
        return (f"no SLURM reachable (sinfo failed: {r.stderr.strip()}); bring one up with "
                "`sudo bash .ci/slurm-up`")
    if not r.stdout.strip():
        return f"SLURM has no partition {PARTITION!r} (set $SLURM_PARTITION)"
    return None


_REASON = _slurm_reason() if Path(SNAKEMAKE).exists() else "snakemake not in the venv"
# CI (.ci/run, after .ci/slurm-up) sets GRANSHEAR_REQUIRE_SLURM=1: there a missing SLURM is a
# failure, not a skip
REQUIRED = os.environ.get("GRANSHEAR_REQUIRE_SLURM") == "1"
if _REASON is not None and REQUIRED:
    pytest.fail(f"GRANSHEAR_REQUIRE_SLURM=1 but {_REASON}", pytrace=False)
pytestmark = [pytest.mark.slurm, pytest.mark.skipif(_REASON is not None, reason=_REASON or "")]


def slurm_config() -> dict:
    out = subprocess.run(["scontrol", "show", "config"], capture_output=True, text=True,
                         timeout=20, check=True).stdout
    return dict(re.findall(r"^(\w+)\s+=\s+(.*?)\s*$", out, re.M))


@pytest.fixture(scope="module")
def jobcomp() -> Path:
    cfg = slurm_config()
    if cfg.get("JobCompType") != "jobcomp/filetxt":
        (pytest.fail if REQUIRED else pytest.skip)("needs SLURM's job-completion log (JobCompType=jobcomp/filetxt, as "
                    f".ci/slurm-up sets it), this SLURM has {cfg.get('JobCompType')}")
    return Path(cfg["JobCompLoc"])


def job_records(jobcomp: Path, run_id: str) -> list[dict]:
    """The job-completion records of one Snakemake run (SLURM job name = the run's id)."""
    recs = []
    for line in jobcomp.read_text().splitlines():
        rec = dict(kv.split("=", 1) for kv in line.split() if "=" in kv)
        if rec.get("Name") == run_id:
            recs.append(rec)
    return recs


def wait_for_records(jobcomp: Path, run_id: str, n: int, timeout=30) -> list[dict]:
    """slurmctld appends a record when a job ends; give the last one a moment."""
    t0 = time.monotonic()
    while True:
        recs = job_records(jobcomp, run_id)
        if len(recs) >= n or time.monotonic() - t0 > timeout:
            return recs
        time.sleep(0.5)


def slurm_args() -> list[str]:
    return ["--workflow-profile", "workflow/profiles/slurm",
            "--default-resources", f"slurm_partition={PARTITION}",
            # no slurmdbd here: job states from squeue (MinJobAge=300 s in .ci/slurm-up)
            "--slurm-status-command", "squeue",
            # first status check 2 s after a submission instead of 40 s (tests' time)
            "--slurm-init-seconds-before-status-checks", "2",
            "--config", f"numba_cache_dir={numba_cache_dir()}"]


def env():
    return {**os.environ, "MPLBACKEND": "Agg", "PYTHONUNBUFFERED": "1"}


def run_summary(out: str) -> dict:
    """What Snakemake's output says it did: its SLURM run id, the jobs it ran outside its own
    process (top-level `rule X:` blocks and group jobs), the local ones, and the SLURM job ids it
    submitted."""
    m = re.search(r"^SLURM run ID: (\S+)", out, re.M)
    return {
        "run_id": m.group(1) if m else None,
        "remote": re.findall(r"^rule (\w+):", out, re.M)
        + ["group:" + g for g in re.findall(r"\] Group job (\w+)", out)],
        "local": re.findall(r"^localrule (\w+):", out, re.M),
        "submitted": re.findall(r"has been submitted with SLURM jobid (\d+)", out),
    }


@pytest.fixture(scope="module")
def slurm_run(tmp_path_factory, jobcomp):
    """The CI grid through the SLURM profile (module-scoped: the tests below read it)."""
    wd = copy_workflow(tmp_path_factory.mktemp("slurm"))
    # the plan first: a dry run after the run would find nothing to do
    plan = planned_jobs(wd)
    t0 = time.monotonic()
    r = run([SNAKEMAKE, *slurm_args(), "--configfile", "config/ci.yaml"], cwd=wd,
            timeout=RUN_TIMEOUT, env=env(), log=wd / "snakemake.out")
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-5000:]
    s = run_summary(out)
    assert s["run_id"], out[-3000:]
    recs = wait_for_records(jobcomp, s["run_id"], len(s["submitted"]))
    print(f"SLURM run of config/ci.yaml: {time.monotonic() - t0:.0f} s, "
          f"{len(s['submitted'])} SLURM jobs, {len(s['local'])} local jobs")
    return wd, s, recs, plan


@pytest.fixture(scope="module")
def local_results(tmp_path_factory):
    given = os.environ.get("GRANSHEAR_LOCAL_RESULTS")
    if given:
        p = Path(given).resolve()
        assert (p / "tables" / "md_fig1.csv").is_file(), f"GRANSHEAR_LOCAL_RESULTS={given}: no run"
        return p
    wd = copy_workflow(tmp_path_factory.mktemp("local"))
    r = run([SNAKEMAKE, "-j2", "--configfile", "config/ci.yaml",
             "--config", f"numba_cache_dir={numba_cache_dir()}"], cwd=wd, timeout=RUN_TIMEOUT,
            env=env(), log=wd / "snakemake.out")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return wd / "results"


def planned_jobs(wd) -> tuple[list[str], set[str]]:
    """What the CI grid should submit, from a local dry run of the same workflow (no profile) in a
    work directory that has no results yet: every job of a rule that is not local, the members of the profile's groups as one group job
    each; and the set of local rules that run (the Snakefile's ``localrules``)."""
    r = run([SNAKEMAKE, "-n", "--workflow-profile", "none", "--configfile", "config/ci.yaml",
             "--config", f"numba_cache_dir={numba_cache_dir()}"], cwd=wd, timeout=600, env=env())
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    counts = {}
    block = out[out.index("Job stats:"):]
    for line in block.splitlines()[3:]:
        parts = line.split()
        if not parts or parts[0] == "total":
            break
        counts[parts[0]] = int(parts[1])
    # the Snakefile's localrules (joins and plots run in Snakemake's own process)
    m = re.search(r"^localrules:\n((?:[ \t]+\w+,?[ \t]*\n)+)", (wd / "Snakefile").read_text(), re.M)
    assert m, "no localrules block in the Snakefile"
    local = set(re.findall(r"\w+", m.group(1))) & set(counts)
    profile = yaml.safe_load((ROOT / "workflow" / "profiles" / "slurm" / "config.yaml").read_text())
    groups = profile.get("groups") or {}
    remote, grouped = [], set()
    for rule, n in counts.items():
        if rule in local:
            continue
        if rule in groups:
            grouped.add(groups[rule])
        else:
            remote += [rule] * n
    return sorted(remote + ["group:" + g for g in grouped]), local


def test_every_job_goes_through_sbatch(slurm_run):
    wd, s, recs, (expected, local) = slurm_run
    # one SLURM job per simulation, warm-up and theory job, one for each group (the theory jobs)
    assert "run_md" in expected and "group:theory" in expected, expected
    assert sorted(s["remote"]) == expected, s
    assert not set(s["remote"]) & local
    assert sorted(set(s["local"])) == sorted(local)
    # what Snakemake submitted is what SLURM ran, all of it completed in the partition asked for
    assert len(s["submitted"]) == len(expected) == len(set(s["submitted"]))
    assert sorted(r["JobId"] for r in recs) == sorted(s["submitted"]), recs
    assert {r["JobState"] for r in recs} == {"COMPLETED"}, recs
    assert {r["Partition"] for r in recs} == {PARTITION}, recs


def test_slurm_tables_equal_local(slurm_run, local_results):
    wd, _, _, _ = slurm_run
    slurm_results = wd / "results"
    files = result_files(slurm_results)
    assert sum(f.endswith(".csv") for f in files) >= 10, files
    assert all(f"figures/fig{n}.png" in files for n in (1, 2, 3, 4)), files
    problems = compare_results(local_results, slurm_results)
    assert problems == [], problems


# -- time limit and retry ---------------------------------------------------------------------

# A simulation of Fig. 1's first point (EDMD, N = 256) with runtime_min = 1, sized from a short
# local run to take ~SIM_S seconds here, runs through the profile. Once its loop runs (its first
# progress line) the test pauses the simulation process (SIGSTOP), standing for a node too slow
# to finish in time: so the job outlives its 1-minute limit whatever this machine's speed, and
# SLURM ends it (slurmctld checks limits every 30 s: 60-90 s after the start), with SIGCONT and
# SIGTERM first, then SIGKILL KillWait seconds later. On SIGTERM the simulation saves its state
# (granshear.checkpoint; the periodic saves are off here, md.checkpoint_every_s = 1 h, so the
# checkpoint can only come from the signal) and exits. Snakemake resubmits the job with
# runtime_min * attempt = 2 minutes; the retry resumes from the checkpoint, completes, and its
# result equals an uninterrupted local run of the same point, field by field (wall clock aside).
# The window this leaves for the machine's speed: the loop must still run when its first
# progress line comes (after 10 s of it), and the rest must fit the retry's 2 minutes with the
# job's start-up: a factor ~3 either way from the local sizing.
SIM_S = 35.0
POINT = dict(fig="fig1", engine="edmd", e1="0.99", e2="0.8", gamma_dot="0.01", branch="unique",
             seed="7")
N_PARTICLES = 256
KW = dict(n_particles=N_PARTICLES, phi=0.01, seed=7)
PROGRESS = re.compile(r"\d+/\d+ coll \(")   # granshear.progress's line: the sample loop runs


def _local_run(cpp: float, out: Path) -> dict:
    """The test point's simulation at ``cpp`` collisions per particle, run here in a subprocess
    (with the workflow's kernel cache): its result as the workflow writes it."""
    t_init = gcfg.start_temperature(0.99, 0.8, 0.01, "unique", phi=0.01)[0]
    code = ("import json, sys, granshear.edmd as m; from granshear.io import write_json;"
            "kw = json.loads(sys.argv[1]); write_json(sys.argv[2], "
            "m.run_shear(0.99, 0.8, 0.01, **kw).to_dict())")
    kw = dict(KW, collisions_per_particle=cpp, T_init=t_init, rel_error=None)
    cache = str(Path(numba_cache_dir()) / gcfg.source_digest())
    r = subprocess.run([str(Path(SNAKEMAKE).with_name("python")), "-c", code, json.dumps(kw),
                        str(out)], capture_output=True, text=True, timeout=600,
                       env={**env(), "NUMBA_CACHE_DIR": cache})
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


def _simulation_pids(wd: Path) -> list[int]:
    """The processes running the run_md script (Snakemake runs ``python .../tmpXXX.run_md.py``)
    in ``wd``: the job's simulation, not its Snakemake."""
    pids = []
    for d in Path("/proc").iterdir():
        try:
            argv = (d / "cmdline").read_bytes().split(b"\0")
            if (d.name.isdigit() and len(argv) > 1 and argv[1].endswith(b"run_md.py")
                    and Path(os.readlink(d / "cwd")) == wd):
                pids.append(int(d.name))
        except OSError:
            pass
    return pids


def _wait(cond, timeout: float, proc: subprocess.Popen, what: str):
    t0 = time.monotonic()
    while (v := cond()) in (None, False, []):
        assert proc.poll() is None, f"Snakemake ended before {what}"
        assert time.monotonic() - t0 < timeout, f"no {what} after {timeout:.0f} s"
        time.sleep(0.1)
    return v


def test_time_limit_kill_is_retried_with_twice_the_time(jobcomp, tmp_path):
    wd = copy_workflow(tmp_path / "wf").resolve()
    # size: the engine's speed here, from a short local run of the point
    sizing = _local_run(2000.0, tmp_path / "size.json")
    rate = sizing["extra"]["collisions_per_second"]
    cpp = round(SIM_S * rate / N_PARTICLES, -2)
    point = POINT
    (wd / "timeout.yaml").write_text(yaml.safe_dump({"md": {
        "checkpoint_every_s": 3600.0,
        "fig1": {"n_particles": N_PARTICLES, "collisions_per_particle": float(cpp),
                 "rel_error": None, "runtime_min": 1}}}))
    target = ("results/md/{fig}/{engine}/e1_{e1}_e2_{e2}/gd_{gamma_dot}_{branch}_s{seed}.json"
              .format(**point))
    job_log = wd / target.replace("results/md/", "results/logs/md/").replace(".json", ".log")
    ckpt = wd / (target + ".ckpt")
    # the engine's JIT warm-up here (a local job, kernels from the shared cache), so that the
    # SLURM run below has the simulation alone to submit
    r = run([SNAKEMAKE, "results/md/warmup/edmd.done", "--workflow-profile", "none", "-c1",
             "--configfile", "config/ci.yaml", "timeout.yaml",
             "--config", f"numba_cache_dir={numba_cache_dir()}"], cwd=wd, timeout=RUN_TIMEOUT,
            env=env())
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    t0 = time.monotonic()
    # (the target first: --configfile would take it for one more config file)
    with open(wd / "timeout.out", "w") as out:
        proc = subprocess.Popen([SNAKEMAKE, target, *slurm_args(), "--configfile",
                                 "config/ci.yaml", "timeout.yaml"], cwd=wd, env=env(),
                                stdout=out, stderr=subprocess.STDOUT, text=True)
    try:
        # attempt 1: pause the simulation once its sample loop runs (its first progress line)
        _wait(lambda: job_log.exists() and PROGRESS.search(job_log.read_text()), 300, proc,
              "progress line in the job's log")
        pids = _wait(lambda: _simulation_pids(wd), 30, proc, "simulation process")
        assert len(pids) == 1, pids
        t_stop = time.time()
        os.kill(pids[0], signal.SIGSTOP)
        # while it is paused: the uninterrupted reference run of the same point, here
        ref = _local_run(float(cpp), tmp_path / "ref.json")
        # SLURM's SIGTERM: the state is saved (the only way a checkpoint comes about here)
        head = _wait(lambda: _header(ckpt), 300, proc, "checkpoint after SLURM's SIGTERM")
        r_code = proc.wait(timeout=RUN_TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
    out = (wd / "timeout.out").read_text()
    info = (f"cpp={cpp:g} (local run at cpp 2000: {rate:.0f} coll/s), simulation {ref['wall_seconds']:.0f} s "
            f"locally, paused {time.time() - t_stop:.0f} s before the end, run "
            f"{time.monotonic() - t0:.0f} s")
    assert r_code == 0, info + "\n" + out[-5000:]
    s = run_summary(out)
    assert s["run_id"] and set(s["remote"]) == {"run_md"} and len(s["submitted"]) == 2, (info, s)
    md = sorted(wait_for_records(jobcomp, s["run_id"], 2), key=lambda x: int(x["JobId"]))
    assert [x["JobId"] for x in md] == sorted(s["submitted"], key=int), (info, md)
    first, second = md
    assert (first["TimeLimit"], first["JobState"]) == ("1", "TIMEOUT"), (info, first)
    assert (second["TimeLimit"], second["JobState"]) == ("2", "COMPLETED"), (info, second)
    # the checkpoint was written at SLURM's kill, after the pause, and the retry continued it
    assert head["progress"]["saved_unix"] > t_stop, (info, head)
    assert 0 < head["progress"]["n_collisions"] < N_PARTICLES * cpp, (info, head)
    log_text = job_log.read_text()
    assert "resumed from checkpoint" in log_text, info + "\n" + log_text
    assert not ckpt.exists()
    d = json.loads((wd / target).read_text())
    assert d["params"]["collisions_per_particle"] == cpp and d["result"]["seed"] == 7
    problems: list[str] = []
    _diff_json(ref, d["result"], "result", problems)
    assert problems == [], (info, problems)
    print(f"time-limit retry: {info}; attempt 1 TIMEOUT after {_seconds(first):.0f} s of its "
          f"1 min (checkpoint at SIGTERM after {head['progress']['n_collisions']} collisions), "
          f"attempt 2 resumed, COMPLETED in {_seconds(second):.0f} s of its 2 min")


def _header(path: Path) -> dict | None:
    """A checkpoint's header, None while there is none (it is written atomically)."""
    from granshear.checkpoint import CheckpointError, read_header
    try:
        return read_header(path) if path.exists() else None
    except CheckpointError:             # removed between the two calls
        return None


def _seconds(rec) -> float:
    return (datetime.fromisoformat(rec["EndTime"])
            - datetime.fromisoformat(rec["StartTime"])).total_seconds()
