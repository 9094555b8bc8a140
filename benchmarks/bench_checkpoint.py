"""Cost of a checkpoint (granshear.checkpoint) against the simulation it interrupts.

Each case runs ``run_shear`` with ``checkpoint_every=0`` (a checkpoint after every step of the
sample loop: one EDMD sample of ~N/4 collisions, one DSMC kernel chunk of max(2x10^5, 20 N)
collisions), so steps and saves alternate in one process on one core; the reference is the
run's own step time next to each save. Reports per case the median save time (temporary file,
fsync, rename, directory fsync), the median time of a step, their ratio, the file size, and the
overhead at the default interval of 300 s (median save time / 300 s), and the time of a resume
(reading the file and restoring the state) against a step. The runs are stopped after STEPS
steps (default 12) by the benchmark; the budgets are the default config's so the tables have
their full size (DSMC: the sample table is allocated for the whole budget).

    taskset -c 1 .venv/bin/python benchmarks/bench_checkpoint.py      # ~1 min

Writes benchmarks/out/bench_checkpoint.json (with the machine and load as io.timing_record).
"""
from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

from granshear import checkpoint as ckpt
from granshear.io import timing_record, write_json

OUT = Path(__file__).resolve().parent / "out" / "bench_checkpoint.json"
STEPS = int(os.environ.get("STEPS", 12))
CASES = [  # engine, N, collisions per particle (the budget sizes the tables, not the run)
    ("edmd", 2000, 3000), ("edmd", 10_000, 3000), ("dsmc", 2000, 2000), ("dsmc", 10_000, 2000)]


class Stop(Exception):
    pass


def measure(engine, N, cpp, directory):
    import importlib
    run_shear = importlib.import_module(f"granshear.{engine}").run_shear
    path = Path(directory) / f"{engine}_{N}.ckpt"
    saves, steps, resumes = [], [], []
    real_tick, real_resume = ckpt.Checkpoint.tick, ckpt.Checkpoint.resume
    mark = {"t": None, "n": 0}

    def tick(self, parts):
        now = time.perf_counter()
        if mark["t"] is not None:
            steps.append(now - mark["t"])
        real_tick(self, parts)
        saves.append(time.perf_counter() - now)
        mark["n"] += 1
        if mark["n"] >= STEPS:
            raise Stop
        mark["t"] = time.perf_counter()

    def resume(self, parts):
        t = time.perf_counter()
        done = real_resume(self, parts)
        if done:
            resumes.append(time.perf_counter() - t)
            raise Stop
        return done

    ckpt.Checkpoint.tick, ckpt.Checkpoint.resume = tick, resume
    kw = dict(n_particles=N, collisions_per_particle=cpp, T_init=0.5, seed=1, checkpoint=path,
              checkpoint_every=0)
    try:
        try:
            run_shear(0.8, 0.99, 0.02, **kw)
        except Stop:
            pass
        size = path.stat().st_size
        for _ in range(3):
            try:
                run_shear(0.8, 0.99, 0.02, **kw)
            except Stop:
                pass
    finally:
        ckpt.Checkpoint.tick, ckpt.Checkpoint.resume = real_tick, real_resume
        path.unlink(missing_ok=True)
    save, step = statistics.median(saves), statistics.median(steps)
    return dict(engine=engine, n_particles=N, collisions_per_particle=cpp, n_saves=len(saves),
                save_s=save, step_s=step, save_over_step=save / step, bytes=size,
                overhead_at_300s=save / 300.0, resume_s=statistics.median(resumes),
                resume_over_step=statistics.median(resumes) / step)


def main():
    load = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory(dir=Path(__file__).resolve().parent) as d:
        for case in CASES:
            measure(*case, d)                 # compile / warm the caches once
            rows.append(measure(*case, d))
    print(f"{'engine':6} {'N':>6} {'file MB':>8} {'save ms':>8} {'step ms':>8} "
          f"{'save/step':>9} {'resume/step':>11} {'overhead@300s':>13}")
    for r in rows:
        print(f"{r['engine']:6} {r['n_particles']:6d} {r['bytes'] / 1e6:8.2f} "
              f"{1e3 * r['save_s']:8.2f} {1e3 * r['step_s']:8.2f} {r['save_over_step']:9.3f} "
              f"{r['resume_over_step']:11.3f} {r['overhead_at_300s']:13.2e}")
    write_json(OUT, dict(timing_record(load), steps=STEPS, rows=rows))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
