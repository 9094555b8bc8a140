"""EDMD speed: collisions per second on one core, scaling in N, cell-size scan, compile/cache time.

    .venv/bin/python benchmarks/bench_edmd.py            # full (a few minutes)
    .venv/bin/python benchmarks/bench_edmd.py --quick    # smaller counts

Prints a table and writes benchmarks/out/edmd_speed.json (machine info, load, command). The
absolute rates drift with this VM (see docs/edmd.md): compare versions with ab_edmd.py and codes
with bench_vs_smallenburg.py; the fractions (run_shear's sampling around the kernel) and counts
(events and crossings per collision) are what this script's figures are good for.
The process is pinned to one CPU and BLAS threads are off, so the number is one core's.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")


OUT = Path(__file__).resolve().parent / "out" / "edmd_speed.json"

COMPILE_SNIPPET = """
import time; t0 = time.perf_counter()
from granshear.edmd import System
s = System(200, gamma_dot=0.1, e1=0.8, e2=0.99, T_init=1.0, seed=0)
s.run(n_collisions=2000)
print(time.perf_counter() - t0)
"""


def compile_times() -> dict:
    """Wall time of import + first small run in fresh processes: empty numba cache, then warm."""
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        out = []
        for _ in range(2):
            r = subprocess.run([sys.executable, "-c", COMPILE_SNIPPET], env=env,
                               capture_output=True, text=True, check=True)
            out.append(float(r.stdout.strip().splitlines()[-1]))
    return {"cold_cache_s": out[0], "warm_cache_s": out[1]}


def measure(N, gamma_dot, e1, e2, T, cell_size=None, n_coll=None, seed=1):
    from granshear.edmd import System
    from granshear.edmd import kernels as K
    s = System(N, gamma_dot=gamma_dot, e1=e1, e2=e2, T_init=T, seed=seed, cell_size=cell_size)
    s.run(n_collisions=2 * N)                       # warm-up (and compile, first time)
    s.read_acc()
    M = n_coll or max(200_000, 10 * N)
    # this VM's speed scatters by up to +-30 % between repetitions (memory latency shared with
    # other tenants): three back-to-back repetitions, the median is the figure, the best is kept
    reps = []
    for _ in range(3):
        t0 = time.perf_counter()
        s.run(n_collisions=M)
        reps.append(time.perf_counter() - t0)
    dt = sorted(reps)[1]
    M3 = 3 * M
    a = s.acc
    nev = a[K.A_NCOLL] + a[K.A_NCROSS] + a[K.A_NINVALID] + a[K.A_NSHIFT]
    return dict(N=N, gamma_dot=gamma_dot, e1=e1, e2=e2, T_init=T, cell_size_target=cell_size,
                cell_side=s.ell, n_cells_per_side=s.nc, collisions=M, seconds=dt,
                seconds_repetitions=reps, collisions_per_s=M / dt,
                collisions_per_s_best=M / min(reps), events_per_collision=nev / a[K.A_NCOLL],
                crossings_per_collision=a[K.A_NCROSS] / a[K.A_NCOLL],
                ns_per_event=sum(reps) / nev * 1e9, T_end=s.temperature(),
                collisions_timed=M3)


def sampling_overhead(N=10_976, n_samples=60, seed=1):
    """run_shear's own cost around the kernel, as a fraction of the kernel's time in the same run:
    per sample (its default length, 0.5 / nu: ~N/4 collisions) the sync + read_acc and the
    y-profile, at the paper's strongly sheared state ((0.80, 0.99), gamma_dot* = 0.0142, Grad's
    lower-branch T)."""
    from granshear import theory
    from granshear.edmd import System
    from granshear.edmd import kernels as K
    from granshear.edmd.system import enskog_collision_frequency
    gd = 0.0142
    T = float(min(theory.temperatures_at(0.8, 0.99, gd)))
    s = System(N, gamma_dot=gd, e1=0.8, e2=0.99, T_init=T, seed=seed)
    s.run(n_collisions=4 * N)
    dt = 0.5 / enskog_collision_frequency(T, s.phi)
    pc, pv = np.zeros(16), np.zeros(16)
    K.y_profile(s.pos, s.vel, gd, s.L, 16, pc, pv)           # compiled / loaded outside the timing
    ta = ts = tp = 0.0
    n0 = s.n_collisions
    for _ in range(n_samples):
        t0 = time.perf_counter()
        s.advance(dt, 2 ** 40)
        t1 = time.perf_counter()
        s.sync(dt)
        s.read_acc()
        t2 = time.perf_counter()
        K.y_profile(s.pos, s.vel, gd, s.L, 16, pc, pv)
        t3 = time.perf_counter()
        ta, ts, tp = ta + t1 - t0, ts + t2 - t1, tp + t3 - t2
    return dict(N=N, gamma_dot=gd, T_init=T, collisions_per_sample=(s.n_collisions - n0) / n_samples,
                sync_fraction_of_kernel=ts / ta, y_profile_fraction_of_kernel=tp / ta)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[-1]})
    except (AttributeError, OSError):
        pass
    from granshear import theory
    from granshear.io import timing_record, write_json

    load0 = os.getloadavg()
    e1, e2, T = 0.8, 0.99, 1.0
    gd = float(theory.steady_state(e1, e2, T).gamma_dot)    # a Grad state point (upper branch)
    scale = 0.3 if args.quick else 1.0
    rows = {"compile": compile_times()}
    rows["sampling"] = sampling_overhead()
    q = rows["sampling"]
    print(f"run_shear sampling around the kernel (lower branch gd* = 0.0142, N = {q['N']}, "
          f"{q['collisions_per_sample']:.0f} collisions per sample): sync + read_acc "
          f"{100 * q['sync_fraction_of_kernel']:.2f} %, y-profile "
          f"{100 * q['y_profile_fraction_of_kernel']:.2f} % of the kernel's time")
    print(f"numba compile: cold cache {rows['compile']['cold_cache_s']:.1f} s, warm cache "
          f"{rows['compile']['warm_cache_s']:.1f} s (import + N=200 run, fresh processes)")
    print(f"{'case':<34}{'N':>8}{'cell':>7}{'coll/s':>11}{'best':>11}{'ev/coll':>9}{'ns/ev':>8}")

    def show(tag, r):
        print(f"{tag:<34}{r['N']:>8}{r['cell_side']:>7.2f}{r['collisions_per_s']:>11.3e}"
              f"{r['collisions_per_s_best']:>11.3e}"
              f"{r['events_per_collision']:>9.2f}{r['ns_per_event']:>8.0f}", flush=True)

    main_runs = []
    r = measure(10_000, gd, e1, e2, T, n_coll=int(1_000_000 * scale))
    show(f"sheared ({e1},{e2}) T={T} gd={gd:.4f}", r)
    main_runs.append(r)
    r = measure(10_000, 0.0, 1.0, 1.0, 1.0, n_coll=int(1_000_000 * scale))
    show("elastic, unsheared (ANCHORS case)", r)
    main_runs.append(r)
    rows["main"] = main_runs
    scaling = []
    for N in (1_000, 10_000, 100_000):
        r = measure(N, gd, e1, e2, T, n_coll=int(max(300_000, 5 * N) * scale))
        show("scaling, sheared", r)
        scaling.append(r)
    rows["scaling"] = scaling
    scan = []
    for cs in (1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0):
        r = measure(10_000, gd, e1, e2, T, cell_size=cs, n_coll=int(400_000 * scale))
        show(f"cell scan, target {cs} d", r)
        scan.append(r)
    rows["cell_scan"] = scan
    best = max(scan, key=lambda q: q["collisions_per_s"])
    print(f"best cell side: {best['cell_side']:.2f} d ({best['collisions_per_s']:.3e} coll/s)")
    info = dict(timing_record(load0), best_cell_side=best["cell_side"], **rows)
    write_json(OUT, info)
    print(f"load average start {load0[0]:.2f}, end {info['machine']['loadavg_end'][0]:.2f}; "
          f"wrote {OUT}")


if __name__ == "__main__":
    main()
