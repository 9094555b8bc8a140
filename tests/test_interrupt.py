"""Interrupting `snakemake -j2` while jobs run, then rerunning it, gives the uninterrupted results.

Three runs of a small config (config/ci.yaml's grids but one Fig. 3 curve, the Fig. 1 and Fig. 2
simulations, no engine comparison) in temporary copies of the workflow, each with the default
workflow profile (what `snakemake -j2` from the repository root uses: keep-going,
rerun-incomplete):

- a reference run, uninterrupted;
- a run stopped with SIGINT to the Snakemake process alone (`kill -INT PID`) while a
  simulation runs, then `snakemake -j2` again;
- a run whose whole process group (Snakemake and its running jobs) is SIGKILLed while a simulation
  runs, then `snakemake --unlock` (a killed Snakemake leaves its lock) and `snakemake -j2` again.

Right after each interruption every result file present must equal the reference's (no partial or
stale JSON/CSV at a result path); anything unfinished may only be a `.NAME.part-*` temporary of
granshear.io's atomic writes. After the rerun every result equals the reference's field by field,
timing and provenance-time fields excluded (see tests/results_compare.py).
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest
import yaml

from results_compare import (SNAKEMAKE, compare_results, copy_workflow, numba_cache_dir,
                             result_files, run)

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not Path(SNAKEMAKE).exists(), reason="snakemake not in the venv")]

# config/ci.yaml with fewer theory curves, no engine comparison, no stress-controlled and no
# finite-density runs: 5 EDMD runs (one warm-up), the theory jobs, the figures
SMALL = {"md": {"compare": {"sets": []}, "fig2": {"stress": []}}, "fig3": {"e1": [0.85]},
         "density": {"md": {"sets": []}}}
RUN_TIMEOUT = 1800  # a guard against a hang only: a run takes ~1 min on an idle 2-core machine


def args_for(workdir: Path) -> list[str]:
    (workdir / "small.yaml").write_text(yaml.safe_dump(SMALL))
    return ["-j2", "--configfile", "config/ci.yaml", "small.yaml",
            "--config", f"numba_cache_dir={numba_cache_dir()}"]


def env():
    return {**os.environ, "MPLBACKEND": "Agg", "PYTHONUNBUFFERED": "1"}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    wd = copy_workflow(tmp_path_factory.mktemp("reference"))
    r = run([SNAKEMAKE, *args_for(wd)], cwd=wd, timeout=RUN_TIMEOUT, env=env(),
            log=wd / "snakemake.out")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert len(md_results(result_files(wd / "results"))) == 5
    return wd / "results"


def md_results(files) -> list[str]:
    """The simulation results among result files (not the JIT warm-up flags)."""
    return sorted(f for f in files if f.startswith("md/fig") and f.endswith(".json"))


class JobWatcher:
    """Reads Snakemake's output as it runs and tracks which jobs have started and finished."""

    START = re.compile(r"^\s*(?:local)?rule (\w+):")
    JOBID = re.compile(r"^\s*jobid: (\d+)")
    DONE = re.compile(r"Finished jobid: (\d+)")

    def __init__(self, proc: subprocess.Popen, log: Path):
        self.proc, self.log = proc, log
        self.started: dict[int, str] = {}
        self.finished: set[int] = set()
        self.lines: list[str] = []
        self._rule = None
        self._lock = threading.Lock()
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()

    def _read(self):
        with open(self.log, "w") as out:
            for line in self.proc.stdout:
                out.write(line)
                with self._lock:
                    self.lines.append(line)
                    if m := self.START.match(line):
                        self._rule = m.group(1)
                    elif (m := self.JOBID.match(line)) and self._rule:
                        self.started[int(m.group(1))] = self._rule
                        self._rule = None
                    elif m := self.DONE.search(line):
                        self.finished.add(int(m.group(1)))

    def running(self, rule: str) -> list[int]:
        with self._lock:
            return [j for j, r in self.started.items() if r == rule and j not in self.finished]

    def finished_of(self, rule: str) -> list[int]:
        with self._lock:
            return [j for j in self.finished if self.started.get(j) == rule]

    def wait_for(self, cond, timeout: float):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            if cond():
                return True
            if self.proc.poll() is not None:
                return False
            time.sleep(0.05)
        return False

    def join(self):
        self._t.join(timeout=30)


def group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False


def interrupt_then_rerun(wd: Path, reference: Path, how: str) -> str:
    args = args_for(wd)
    proc = subprocess.Popen([SNAKEMAKE, *args], cwd=wd, env=env(), text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True)  # its own process group, as in a terminal
    watch = JobWatcher(proc, wd / "interrupted.out")
    # the moment: a simulation job running (for the KILL case: after one has finished, so that
    # some results are on disk and others in flight)
    if how == "INT":
        ok = watch.wait_for(lambda: watch.running("run_md"), RUN_TIMEOUT)
    else:
        ok = watch.wait_for(lambda: watch.running("run_md") and watch.finished_of("run_md"),
                            RUN_TIMEOUT)
    assert ok, "no simulation job was seen running:\n" + "".join(watch.lines[-40:])
    running = watch.running("run_md")
    time.sleep(0.5)  # inside the job's script, not at its very start
    presses = 0
    if how == "INT":
        # Snakemake (9.27) can drop a Ctrl-C: its log handler (ColorizingTextHandler.emit)
        # catches KeyboardInterrupt and passes, so an interrupt that lands while it writes a log
        # line is lost and the run goes on. A user presses Ctrl-C again; so does this test, up
        # to three times, 10 s apart, while no "Terminating processes" line has appeared
        while presses < 3:
            proc.send_signal(signal.SIGINT)
            presses += 1
            if watch.wait_for(lambda: any("Terminating processes on user request" in x
                                          for x in watch.lines), 10.0):
                break
            if proc.poll() is not None:
                break
    else:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=120)
    watch.join()
    # Snakemake stops its running jobs on SIGINT; after a SIGKILL of the group nothing survives.
    # Wait until no process of the group is left before looking at the files.
    t0 = time.monotonic()
    while group_alive(proc.pid) and time.monotonic() - t0 < 60:
        time.sleep(0.1)
    assert not group_alive(proc.pid), f"processes of the stopped run still alive after SIGINT"
    if how == "INT":
        assert proc.returncode != 0, "".join(watch.lines[-40:])

    # right after the interruption: every result on disk is a finished one
    results = wd / "results"
    problems = compare_results(reference, results, only_in_other_ok=True)
    assert problems == [], problems
    have = result_files(results)
    done = md_results(have)
    assert len(done) < 5, f"the interruption came too late to test anything: {done}"
    leftovers = [p for p in results.rglob(".*") if p.is_file()]
    for p in leftovers:
        assert re.fullmatch(r"\..+\.part-.+", p.name), f"unexpected file {p}"

    # rerun as a user would
    r = run([SNAKEMAKE, *args], cwd=wd, timeout=RUN_TIMEOUT, env=env(), log=wd / "rerun.out")
    if how == "KILL" and r.returncode != 0 and "cannot be locked" in r.stdout + r.stderr:
        u = run([SNAKEMAKE, "--unlock", *args], cwd=wd, timeout=120, env=env())
        assert u.returncode == 0, u.stdout + u.stderr
        r = run([SNAKEMAKE, *args], cwd=wd, timeout=RUN_TIMEOUT, env=env(), log=wd / "rerun.out")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    problems = compare_results(reference, results)
    assert problems == [], problems
    # the jobs that were running at the interruption were redone
    assert "run_md" in r.stdout + r.stderr
    return f"{how}: {len(running)} simulation(s) running, {len(done)} of 5 done, " \
           f"{len(leftovers)} unfinished temporaries left" + \
           (f", {presses} SIGINT(s) sent" if how == "INT" else "")


@pytest.mark.parametrize("how", ["INT", "KILL"])
def test_interrupted_run_resumes_to_identical_results(tmp_path, reference, how):
    wd = copy_workflow(tmp_path / "wd")
    summary = interrupt_then_rerun(wd, reference, how)
    print(summary)
