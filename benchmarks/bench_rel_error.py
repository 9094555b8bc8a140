"""Runs that stop at a requested error (run_shear(..., rel_error=...)): are their bars honest and
their means unbiased, and what do they cost against today's fixed-length settings?

    taskset -c 1 nice .venv/bin/python benchmarks/bench_rel_error.py                  # all cases
    taskset -c 1 nice .venv/bin/python benchmarks/bench_rel_error.py --cases edmd:easy:0.01
    taskset -c 1 nice .venv/bin/python benchmarks/bench_rel_error.py --quick          # smoke test
    ... --cases edmd:easy:0.01 --min-steady-tau 50     # another minimum (rel_error_tau50.json)

A case is engine:point:rel_error[:N]. Points (N = 2000 unless given, phi = 0.01):
  easy  e = 0.8 (constant), gamma_dot* = 0.02, started at Grad's T (Fig. 1's setting:
        3000 collisions per particle, fixed)
  hard  (e1, e2) = (0.80, 0.99), gamma_dot* = 0.0138, started on the upper branch, next to its
        fold, where T relaxes slowly (Fig. 2's setting: 12000 collisions per particle, fixed)
For each case:
  sequential  seeds 0..k-1 with rel_error (cap --cap-factor x the fixed setting); per run the
              collisions used, the errors at the stop, whether the target was reached
  reference   --ref-seeds long fixed-length runs (seeds 1000...) of --ref-factor x the sequential
              runs' median length
  fixed       --fixed-seeds runs (seeds 2000...) at today's fixed setting: their error bars
The reference mean is the error-weighted mean of all fixed-length runs (reference and fixed) that
reached a steady state.
Reported: seed spread / requested error for T* and eta* (1 = the bars mean what they say; its
relative uncertainty for k seeds is ~1/sqrt(2(k-1))), seed spread / mean reported error, the
seed mean against the reference in combined standard errors, the mean reported error at the stop
over the request (sequential stopping stops when the estimate happens to be low: this ratio sits
below 1 by the estimate's scatter), and the collisions per particle the target took against the
fixed setting at the same accuracy (the fixed runs' error scaled by 1/sqrt(collisions) to the
request: n_fixed (err_fixed / rel_error)^2).
Appends to benchmarks/out/rel_error[_quick].json (one entry per case; rerunning a case replaces it).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from granshear import dsmc, edmd  # noqa: E402
from granshear.config import start_temperature  # noqa: E402
from granshear.io import provenance, write_json  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"
N = 2000
POINTS = {
    "easy": dict(e1=0.8, e2=0.8, gamma_dot=0.02, branch="unique", fixed_cpp=3000),
    "hard": dict(e1=0.8, e2=0.99, gamma_dot=0.0138, branch="upper", fixed_cpp=12000),
}
ENGINES = {"edmd": edmd.run_shear, "dsmc": dsmc.run_shear}


def one(engine, p, seed, cpp, rel_error=None):
    T0, _ = start_temperature(p["e1"], p["e2"], p["gamma_dot"], p["branch"])
    t = time.process_time()
    r = ENGINES[engine](p["e1"], p["e2"], p["gamma_dot"], n_particles=p["N"],
                        collisions_per_particle=cpp, T_init=T0, seed=seed, rel_error=rel_error)
    row = dict(seed=seed, T=r.T, T_err=r.T_err, eta=r.eta, eta_err=r.eta_err,
               cpp_used=r.n_collisions / r.n_particles, cpu_seconds=time.process_time() - t,
               steady=r.steady, flags=[f for f in r.flags if not f.startswith("error_not_conv")])
    if rel_error is not None:
        row.update(reached=r.extra["error_target_reached"], n_checks=r.extra["n_error_checks"])
    return row


def stats_of(rows, q):
    x = np.array([r[q] for r in rows])
    e = np.array([r[q + "_err"] for r in rows])
    return x, e


def case(engine, point, rel_error, n_particles, k, cap_factor, ref_factor, n_ref, n_fixed,
         quick):
    p = dict(POINTS[point], N=500 if quick else n_particles)
    cap = cap_factor * p["fixed_cpp"]
    t0 = time.time()
    seq = []
    for s in range(k):
        seq.append(one(engine, p, s, cap, rel_error))
        r = seq[-1]
        print(f"  {engine} {point} rel={rel_error:g} seed {s}: cpp {r['cpp_used']:8.0f} "
              f"T {r['T']:.5f}±{r['T_err'] / r['T']:.2%} eta {r['eta']:.5f}±"
              f"{r['eta_err'] / r['eta']:.2%} reached={r['reached']} checks={r['n_checks']} "
              f"({r['cpu_seconds']:.0f} s)", flush=True)
    cpp_med = float(np.median([r["cpp_used"] for r in seq]))
    ref_cpp = ref_factor * cpp_med
    ref = [one(engine, p, 1000 + s, ref_cpp) for s in range(n_ref)]
    fixed = [one(engine, p, 2000 + s, p["fixed_cpp"]) for s in range(n_fixed)]
    out = dict(engine=engine, point=point, rel_error=rel_error, N=p["N"], params=p,
               cap_cpp=cap, n_seeds=k, n_reached=int(sum(r["reached"] for r in seq)),
               cpp_used=[r["cpp_used"] for r in seq], cpp_median=cpp_med,
               cpp_mean=float(np.mean([r["cpp_used"] for r in seq])), ref_cpp=ref_cpp,
               sequential=seq, reference=ref, fixed=fixed)
    summarise(out)
    out["wall_seconds"] = time.time() - t0
    return out


def summarise(c):
    """The per-quantity statistics of a case from its runs (stored rows): recomputed on every
    call, so a change of the analysis applies to stored cases too."""
    seq, p, rel_error = c["sequential"], c["params"], c["rel_error"]
    # every fixed-length run that settled is an unbiased reference (a run still drifting, e.g.
    # caught in a late jump between branches, has no steady mean to compare with)
    pool = [r for r in c["reference"] + c["fixed"] if r["steady"]]
    c["n_ref_not_steady"] = len(c["reference"]) + len(c["fixed"]) - len(pool)
    for q in ("T", "eta"):
        x, e = stats_of(seq, q)
        mean, spread = float(x.mean()), float(x.std(ddof=1))
        rx, re_ = stats_of(pool, q)
        w = 1.0 / re_ ** 2
        ref_mean = float(np.sum(w * rx) / np.sum(w))
        ref_err = float(1.0 / math.sqrt(np.sum(w)))
        ref_chi2 = float(np.sum(w * (rx - ref_mean) ** 2) / max(len(rx) - 1, 1))
        seq_err = spread / math.sqrt(len(x))
        fx, fe = stats_of(c["fixed"], q) if c["fixed"] else (np.array([]), np.array([]))
        fixed_rel = float(np.mean(fe / np.abs(fx))) if c["fixed"] else math.nan
        c[q] = dict(
            mean=mean, seed_spread=spread, spread_over_request=spread / (rel_error * abs(mean)),
            ratio_uncertainty=1.0 / math.sqrt(2.0 * (len(x) - 1)),
            spread_over_reported=spread / float(np.mean(e)),
            reported_over_request=float(np.mean(e / np.abs(x))) / rel_error,
            ref_mean=ref_mean, ref_err=ref_err, ref_chi2_per_dof=ref_chi2, n_ref_runs=len(rx),
            seq_mean_err=seq_err, bias_rel=(mean - ref_mean) / ref_mean,
            bias_rel_err=math.hypot(seq_err, ref_err) / ref_mean,
            bias_z=(mean - ref_mean) / math.hypot(seq_err, ref_err),
            fixed_rel_err=fixed_rel,
            cpp_fixed_at_request=p["fixed_cpp"] * (fixed_rel / rel_error) ** 2 if c["fixed"]
            else math.nan)
    return c


def table(cases):
    hdr = (f"{'engine':6} {'point:N':10} {'rel':>6} {'reach':>5} {'cpp med':>8} {'cpp fixed@req':>13} "
           f"{'sprd/req T':>10} {'eta':>5} {'±':>4} {'sprd/bar T':>10} {'eta':>5} {'bar/req T':>9} "
           f"{'eta':>5} {'bias T z':>8} {'eta z':>6} {'bias T %':>8} {'eta %':>6}")
    print(hdr)
    for c in cases:
        T, h = c["T"], c["eta"]
        need = max(T["cpp_fixed_at_request"], h["cpp_fixed_at_request"])
        print(f"{c['engine']:6} {c['point'] + ':' + str(c['N']):10} {c['rel_error']:6.4f} {c['n_reached']:2d}/{c['n_seeds']:<2d} "
              f"{c['cpp_median']:8.0f} {need:13.0f} {T['spread_over_request']:10.2f} "
              f"{h['spread_over_request']:5.2f} {T['ratio_uncertainty']:4.2f} "
              f"{T['spread_over_reported']:10.2f} {h['spread_over_reported']:5.2f} "
              f"{T['reported_over_request']:9.2f} {h['reported_over_request']:5.2f} "
              f"{T['bias_z']:8.2f} {h['bias_z']:6.2f} {100 * T['bias_rel']:8.2f} "
              f"{100 * h['bias_rel']:6.2f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="edmd:easy:0.01,edmd:hard:0.02,edmd:easy:0.02",
                    help="comma-separated engine:point:rel_error")
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--cap-factor", type=float, default=8.0,
                    help="cap = this x the fixed setting's collisions per particle")
    ap.add_argument("--ref-factor", type=float, default=8.0)
    ap.add_argument("--ref-seeds", type=int, default=2)
    ap.add_argument("--fixed-seeds", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="N = 500, 3 seeds, short: a smoke test")
    ap.add_argument("--table-only", action="store_true", help="print the stored table")
    ap.add_argument("--min-steady-tau", type=float, default=None,
                    help="both engines' minimum in relaxation times of T (a comparison of the "
                         "rule; default: each engine's own); results go to rel_error_tau<X>.json")
    a = ap.parse_args()
    path = OUT / ("rel_error_quick.json" if a.quick else "rel_error.json")
    if a.min_steady_tau is not None:
        from granshear.dsmc.shear import ShearRun as DSMCRun
        from granshear.edmd.shear import ShearRun as EDMDRun
        EDMDRun.min_steady_tau = DSMCRun.min_steady_tau = a.min_steady_tau
        path = OUT / f"rel_error_tau{a.min_steady_tau:g}.json"
    store = json.loads(path.read_text()) if path.exists() else {"cases": {}}
    if a.table_only:
        for c in store["cases"].values():
            summarise(c)
        write_json(path, store)
    else:
        for spec in a.cases.split(","):
            engine, point, rel, *n = spec.split(":")
            k = 3 if a.quick else a.seeds
            c = case(engine, point, float(rel), int(n[0]) if n else N, k, 1.0 if a.quick else a.cap_factor,
                     2.0 if a.quick else a.ref_factor, 1 if a.quick else a.ref_seeds,
                     1 if a.quick else a.fixed_seeds, a.quick)
            c["command"] = " ".join([".venv/bin/python", "benchmarks/bench_rel_error.py"]
                                    + sys.argv[1:])
            c["provenance"] = provenance({"case": spec, "seeds": k, "cap_factor": a.cap_factor,
                                          "min_steady_tau": a.min_steady_tau,
                                          "ref_factor": a.ref_factor, "ref_seeds": a.ref_seeds,
                                          "fixed_seeds": a.fixed_seeds, "quick": a.quick})
            # re-read before writing: another process may have stored other cases meanwhile
            store = json.loads(path.read_text()) if path.exists() else {"cases": {}}
            store["cases"][spec] = c
            store["description"] = __doc__
            write_json(path, store)
            table([c])
    print()
    table(list(store["cases"].values()))


if __name__ == "__main__":
    main()
