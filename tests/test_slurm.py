"""The SLURM profile on a real SLURM (`pytest -m slurm`; `.ci/slurm-up` brings one up here).

- The CI grid (config/ci.yaml) runs through `--workflow-profile workflow/profiles/slurm` with the
  partition given on the command line (`--default-resources slurm_partition=...`; the profile file
  names none). Every non-local job goes through sbatch: the jobs Snakemake ran outside its own
  process, the jobs it submitted and the jobs SLURM recorded for the run (job-completion log) are
  the same number as the config implies, all COMPLETED in that partition, and the tables behind the
  figures equal a local run's (tests/results_compare.py says which timing fields are skipped).
- A simulation whose first attempt outlives its SLURM time limit (runtime_min = 1 minute) is
  killed by SLURM (TIMEOUT) and resubmitted once with twice the time, as the profile promises
  (run_md asks runtime_min * attempt minutes), and the second attempt completes.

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
import subprocess
import time
from datetime import datetime
from pathlib import Path

import pytest
import yaml

from granshear import config as gcfg
from results_compare import (ROOT, SNAKEMAKE, compare_results, copy_workflow, numba_cache_dir,
                             result_files, run)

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
pytestmark = [pytest.mark.slurm, pytest.mark.skipif(_REASON is not None, reason=_REASON or "")]


def slurm_config() -> dict:
    out = subprocess.run(["scontrol", "show", "config"], capture_output=True, text=True,
                         timeout=20, check=True).stdout
    return dict(re.findall(r"^(\w+)\s+=\s+(.*?)\s*$", out, re.M))


@pytest.fixture(scope="module")
def jobcomp() -> Path:
    cfg = slurm_config()
    if cfg.get("JobCompType") != "jobcomp/filetxt":
        pytest.skip("needs SLURM's job-completion log (JobCompType=jobcomp/filetxt, as "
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

# slurmctld enforces time limits in its background loop every 30 s, so with a 1-minute limit a
# job is killed 60-90 s after it starts. The simulation below is sized (from a timed local run of
# the same point) to take ~105 s in its SLURM job: surely over 90 s (killed on attempt 1), surely
# under 120 s (done on attempt 2 with 2 minutes).
TARGET_S = 105.0
POINT = dict(fig="fig1", engine="edmd", e1="0.99", e2="0.8", gamma_dot="0.01", branch="unique",
             seed="7")
N_PARTICLES = 256


def _time_run(cpp: float) -> float:
    """Wall time of the test point's simulation at ``cpp`` collisions per particle, run here
    (same kernels cache as the workflow's jobs)."""
    code = ("import time, granshear.edmd as m; t=time.perf_counter();"
            f"m.run_shear(0.99, 0.8, 0.01, n_particles={N_PARTICLES}, "
            f"collisions_per_particle={cpp}, phi=0.01, seed=7);"
            "print(time.perf_counter()-t)")
    cache = str(Path(numba_cache_dir()) / gcfg.source_digest())
    r = subprocess.run([str(Path(SNAKEMAKE).with_name("python")), "-c", code],
                       capture_output=True, text=True, timeout=300,
                       env={**env(), "NUMBA_CACHE_DIR": cache})
    assert r.returncode == 0, r.stderr
    return float(r.stdout.split()[-1])


def md_job_overhead(wd: Path, out: str, recs: list[dict]) -> float:
    """The fixed cost of a run_md SLURM job (job step, Snakemake start, imports, loading cached
    kernels): median over the CI-grid run's simulations of SLURM run time minus the simulation's
    own wall time."""
    seconds = {r["JobId"]: _seconds(r) for r in recs}
    extra = []
    for jobid, wc in re.findall(r"submitted with SLURM jobid (\d+) \(log: \S*/rule_run_md/(\S+)/",
                                out):
        fig, engine, e1, e2, gd, branch, seed = wc.split("_")
        res = (wd / f"results/md/{fig}/{engine}/e1_{e1}_e2_{e2}/gd_{gd}_{branch}_s{seed}.json")
        extra.append(seconds[jobid] - json.loads(res.read_text())["result"]["wall_seconds"])
    assert extra, "no run_md job found in the CI-grid run's output"
    return max(0.0, sorted(extra)[len(extra) // 2])


def test_time_limit_kill_is_retried_with_twice_the_time(slurm_run, jobcomp):
    wd, _, recs, _ = slurm_run
    overhead_s = md_job_overhead(wd, (wd / "snakemake.out").read_text(), recs)
    # simulation time per collision per particle at this size, from two short local runs
    a, b = 1000.0, 3000.0
    ta, tb = _time_run(a), _time_run(b)
    slope = (tb - ta) / (b - a)
    cpp = round((TARGET_S - overhead_s - (ta - slope * a)) / slope, -2)
    assert slope > 0 and cpp >= 100, ("a SLURM job's fixed cost leaves no time for a simulation "
                                      "to fill", ta, tb, overhead_s)

    # Sized from local timings; should the SLURM job still come out shorter than its first
    # limit (not killed) or longer than twice it, the size is corrected from the SLURM run time
    # just seen and the point is run again under a new seed (new result file), at most three
    # times in all (a shared VM's speed can change several-fold within minutes). Whatever the
    # size, the retry must have asked for 2 minutes.
    seeds = ("7", "8", "9")
    for attempt_set, seed in enumerate(seeds):
        last = attempt_set == len(seeds) - 1
        point = {**POINT, "seed": seed}
        (wd / "timeout.yaml").write_text(yaml.safe_dump({"md": {"fig1": {
            "n_particles": N_PARTICLES, "collisions_per_particle": float(cpp),
            "runtime_min": 1}}}))
        target = ("results/md/{fig}/{engine}/e1_{e1}_e2_{e2}/gd_{gamma_dot}_{branch}_s{seed}.json"
                  .format(**point))
        t0 = time.monotonic()
        # (the target first: --configfile would take it for one more config file)
        r = run([SNAKEMAKE, target, *slurm_args(), "--configfile", "config/ci.yaml",
                 "timeout.yaml"], cwd=wd, timeout=RUN_TIMEOUT, env=env(),
                log=wd / f"timeout_{seed}.out")
        out = r.stdout + r.stderr
        info = (f"cpp={cpp:g} (local {ta:.1f} s at {a:g}, {tb:.1f} s at {b:g}; job overhead "
                f"{overhead_s:.1f} s), run {time.monotonic() - t0:.0f} s")
        s = run_summary(out)
        assert s["run_id"] and s["submitted"], info + "\n" + out[-5000:]
        md = sorted(wait_for_records(jobcomp, s["run_id"], len(s["submitted"])),
                    key=lambda x: int(x["JobId"]))
        assert [x["JobId"] for x in md] == sorted(s["submitted"], key=int), (info, md)
        first = md[0]
        assert first["TimeLimit"] == "1", (info, first)
        if first["JobState"] == "COMPLETED" and not last:
            # too short, not killed: resize from this very job (its simulation's own wall time
            # and the rest of its SLURM run time), measured under the conditions of the retry
            sim_s = json.loads((wd / target).read_text())["result"]["wall_seconds"]
            cpp = round(cpp * (TARGET_S - (_seconds(first) - sim_s)) / sim_s, -2)
            continue
        assert first["JobState"] == "TIMEOUT", (info, first)
        assert len(md) == 2, (info, md)
        second = md[1]
        assert second["TimeLimit"] == "2", (info, second)  # runtime_min * attempt
        if second["JobState"] == "TIMEOUT" and not last:
            cpp = round(cpp * 0.75, -2)  # too long even for 2 minutes
            continue
        assert second["JobState"] == "COMPLETED", (info, second)
        assert r.returncode == 0, info + "\n" + out[-5000:]
        d = json.loads((wd / target).read_text())
        assert d["params"]["collisions_per_particle"] == cpp
        assert d["result"]["seed"] == int(seed)
        print(f"time-limit retry: {info}; attempt 1 TIMEOUT after {_seconds(first):.0f} s of "
              f"its 1 min, attempt 2 COMPLETED in {_seconds(second):.0f} s of its 2 min")
        break


def _seconds(rec) -> float:
    return (datetime.fromisoformat(rec["EndTime"])
            - datetime.fromisoformat(rec["StartTime"])).total_seconds()
