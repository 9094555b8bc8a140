"""Are the reported error bars honest? Seed spread against the mean reported error, both engines.

    taskset -c 1 .venv/bin/python benchmarks/bench_error_bars.py           # ~4 min, one core
    taskset -c 1 .venv/bin/python benchmarks/bench_error_bars.py --quick   # ~1 min, fewer seeds

For each state point, independent runs (seeds 0..n-1) from the same start; "honesty" = standard
deviation of the run means over seeds (ddof=1) / mean of the reported one-standard-error bars, for
T* and eta*. 1 means honest; with n seeds the ratio itself is uncertain by ~1/sqrt(2(n-1)) (25 % at
8 seeds, 35 % at 5). The hard cases are next to the folds of the S-shape of (0.80, 0.99), where T
relaxes slowly (s = d ln gamma_dot / d ln T -> 0) and runs span few relaxation times.

Points: EDMD at gamma_dot* = 0.0138 on the upper branch (the Fig. 2 point next to the upper fold;
N = 2000, 4000 collisions per particle); DSMC at (0.80, 0.99), gamma_dot* = 0.0142, lower and upper
branch, and at constant e = 0.8, gamma_dot* = 0.02 (N = 10^4, 2000 collisions per particle).
Writes benchmarks/out/error_bars[_quick].json.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from granshear import dsmc, edmd, theory  # noqa: E402
from granshear.io import provenance, write_json  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"


def start_T(e1, e2, gd, branch):
    roots = theory.temperatures_at(e1, e2, gd)
    return float(max(roots) if branch == "upper" else min(roots))


def honesty(engine, run, e1, e2, gd, branch, n_seeds, **kw):
    T0 = start_T(e1, e2, gd, branch)
    rows = []
    t0 = time.process_time()
    for seed in range(n_seeds):
        r = run(e1, e2, gd, T_init=T0, seed=seed, **kw)
        rows.append((r.T, r.T_err, r.eta, r.eta_err, "error_not_converged:T" in r.flags))
    a = np.array([x[:4] for x in rows])
    out = dict(engine=engine, e1=e1, e2=e2, gamma_dot=gd, branch=branch, T_init=T0,
               n_seeds=n_seeds, settings=kw, cpu_seconds=time.process_time() - t0,
               n_T_not_converged=int(sum(x[4] for x in rows)))
    for j, name in ((0, "T"), (2, "eta")):
        spread = float(np.std(a[:, j], ddof=1))
        err = float(np.mean(a[:, j + 1]))
        out[name] = dict(mean=float(np.mean(a[:, j])), seed_spread=spread,
                         reported_err_mean=err, honesty=spread / err,
                         values=a[:, j].tolist(), errors=a[:, j + 1].tolist())
    print(f"{engine:5} ({e1}, {e2}) gd*={gd:<7} {branch:6} seeds={n_seeds:2} | "
          f"T: spread {out['T']['seed_spread']:.2e} err {out['T']['reported_err_mean']:.2e} "
          f"honesty {out['T']['honesty']:.2f} | eta: spread {out['eta']['seed_spread']:.2e} "
          f"err {out['eta']['reported_err_mean']:.2e} honesty {out['eta']['honesty']:.2f} "
          f"({out['cpu_seconds']:.0f} s)", flush=True)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 seeds, shorter runs")
    args = ap.parse_args()
    q = args.quick
    md = dict(n_particles=2000, collisions_per_particle=1000 if q else 4000)
    ds = dict(n_particles=10_000, collisions_per_particle=500 if q else 2000)
    n_md, n_ds = (3, 3) if q else (5, 8)
    rows = [honesty("edmd", edmd.run_shear, 0.8, 0.99, 0.0138, "upper", n_md, **md)]
    for e1, e2, gd, br in ((0.8, 0.99, 0.0142, "upper"), (0.8, 0.99, 0.0142, "lower"),
                           (0.8, 0.8, 0.02, "unique")):
        rows.append(honesty("dsmc", dsmc.run_shear, e1, e2, gd, br, n_ds, **ds))
    cmd = " ".join([".venv/bin/python", "benchmarks/bench_error_bars.py"] + sys.argv[1:])
    path = OUT / ("error_bars_quick.json" if q else "error_bars.json")
    write_json(path, dict(command=cmd, description=__doc__, points=rows,
                          provenance=provenance({"quick": q, "edmd": md, "dsmc": ds})))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
