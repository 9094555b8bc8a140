"""Finite-size bias of T* and eta* against N: the measurement behind ``drive.min_particles``.

    taskset -c 0 .venv/bin/python benchmarks/bench_finite_size.py            # ~5 min, one core
    taskset -c 0 .venv/bin/python benchmarks/bench_finite_size.py --quick    # ~1 min

At e = 0.8 (constant), gamma_dot* = 0.02, phi = 0.01, started at Grad's T: for each N, several
seeds run to a requested error (``rel_error``), and the seed mean of T* and eta* is compared with
the largest N's. The bias model is dT/T = -c/N; the table prints c = -N (T_N/T_ref - 1) with its
error, which ``granshear.drive.FINITE_SIZE_C`` must bound (the rule keeps c/N at most a third of
the requested error). Writes benchmarks/out/finite_size[_quick].json.
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from granshear import drive, dsmc, edmd  # noqa: E402
from granshear.io import provenance, write_json  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"
E, GD = 0.8, 0.02


def measure(engine, run, N, seeds, rel_error, cap):
    vals = []
    t0 = time.process_time()
    for s in seeds:
        r = run(E, E, GD, n_particles=N, collisions_per_particle=cap, seed=s, rel_error=rel_error)
        vals.append((r.T, r.T_err, r.eta, r.eta_err))
    a = np.array(vals)
    k = len(seeds)
    row = dict(engine=engine, N=N, seeds=list(seeds), cpu_seconds=time.process_time() - t0)
    for j, q in ((0, "T"), (2, "eta")):
        m = float(a[:, j].mean())
        # error of the seed mean: the larger of the seed spread's and the reported bars'
        e = max(float(a[:, j].std(ddof=1)) / np.sqrt(k), float(np.sqrt(np.sum(a[:, j + 1] ** 2))) / k)
        row[q] = dict(mean=m, err=e, values=a[:, j].tolist())
    print(f"{engine} N={N:6d}: T* = {row['T']['mean']:.5f} +- {row['T']['err']:.5f}, "
          f"eta* = {row['eta']['mean']:.5f} +- {row['eta']['err']:.5f} "
          f"({row['cpu_seconds']:.0f} CPU s)", flush=True)
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    if args.quick:
        plan = {"edmd": ([250, 1000, 4000], range(3), 0.01), "dsmc": ([100, 300, 3000], range(3), 0.01)}
    else:
        plan = {"edmd": ([250, 500, 1000, 4000], range(6), 0.004),
                "dsmc": ([100, 300, 1000, 10000], range(6), 0.004)}
    runs = {"edmd": edmd.run_shear, "dsmc": dsmc.run_shear}
    out = dict(provenance(dict(e=E, gamma_dot=GD, phi=0.01, plan={k: (v[0], list(v[1]), v[2])
                                                                     for k, v in plan.items()})),
               rows=[], fits={})
    for engine, (Ns, seeds, rel) in plan.items():
        rows = [measure(engine, runs[engine], N, seeds, rel, cap=20000) for N in Ns]
        ref = rows[-1]
        print(f"\n{engine}: reference N = {ref['N']}; model dT/T = -c/N")
        print("| N | T*/T_ref - 1 | c = -N (T*/T_ref - 1) | eta*/eta_ref - 1 | min_particles(rel_error) "
              "for which c/N <= rel_error/3 |")
        print("|---|---|---|---|---|")
        cs = []
        for r in rows[:-1]:
            for q in ("T", "eta"):
                d = r[q]["mean"] / ref[q]["mean"] - 1.0
                de = abs(r[q]["mean"] / ref[q]["mean"]) * np.hypot(r[q]["err"] / r[q]["mean"],
                                                                    ref[q]["err"] / ref[q]["mean"])
                r[q]["rel_dev"], r[q]["rel_dev_err"] = d, de
            c, ce = -r["N"] * r["T"]["rel_dev"], r["N"] * r["T"]["rel_dev_err"]
            r["c"], r["c_err"] = c, ce
            cs.append((c, ce))
            print(f"| {r['N']} | {r['T']['rel_dev']:+.4f} +- {r['T']['rel_dev_err']:.4f} | "
                  f"{c:.2f} +- {ce:.2f} | {r['eta']['rel_dev']:+.4f} +- {r['eta']['rel_dev_err']:.4f} | |")
        c_rule = drive.FINITE_SIZE_C[engine]
        print(f"rule: c = {c_rule} (drive.FINITE_SIZE_C); min_particles at 5 %, 1 %, 0.3 %: "
              f"{[drive.min_particles(engine, x) for x in (0.05, 0.01, 0.003)]}\n")
        out["fits"][engine] = dict(c_rule=c_rule, c_measured=cs)
        out["rows"].extend(rows)
    OUT.mkdir(exist_ok=True)
    write_json(OUT / ("finite_size_quick.json" if args.quick else "finite_size.json"), out)


if __name__ == "__main__":
    main()
