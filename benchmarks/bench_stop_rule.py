"""How honest are the bars of runs stopped by the error target, as a function of its minimum length?

Fixed-length runs at e = 0.8, gamma_dot* = 0.02 (phi = 0.01, N = 2000, started at Grad's T) keep
their whole per-sample series; the error target (granshear.drive.ErrorTarget, the class the
engines use, checked at the same sample counts) is then replayed on their prefixes for each
minimum length (in relaxation times of T). A stopped run is exactly the fixed-length run of the
same seed cut at its stop (README), so the replay gives the stopped runs of every minimum from
one set of runs. Per minimum: the median stop, and over the seeds the rms deviation of the
stopped means from the reference (the mean of the full-length runs) over the request and over
the rms reported bar ("dev/bar": 1 = honest bars), for all runs and split by whether the stop
came at the first check the minimum allows or later.

    taskset -c 1 nice .venv/bin/python benchmarks/bench_stop_rule.py --engine edmd --cpp 600 --min-tau 20 30 40 50
    taskset -c 1 nice .venv/bin/python benchmarks/bench_stop_rule.py --engine dsmc --cpp 1200 --min-tau 50 80 120

The full length must exceed every stop (runs that reach it are counted and reported, not used
as stops). Writes benchmarks/out/stop_rule_<engine>.json.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from granshear import drive, dsmc, edmd  # noqa: E402
from granshear.config import start_temperature  # noqa: E402
from granshear.dsmc.shear import analyse_shear  # noqa: E402
from granshear.dsmc.system import DSMCTrace  # noqa: E402
from granshear.edmd.shear import analyse as edmd_analyse  # noqa: E402
from granshear.io import provenance, write_json  # noqa: E402
from granshear.progress import Progress  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"
E, GAMMA_DOT = 0.8, 0.02


def prefix_trace(tr: DSMCTrace, n: int) -> DSMCTrace:
    """The DSMC trace of the first ``n`` samples."""
    ns = tr.dt.shape[0]
    kw = {}
    for f in dataclasses.fields(DSMCTrace):
        v = getattr(tr, f.name)
        if isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == ns:
            v = v[:n]
        kw[f.name] = v
    return DSMCTrace(**kw)


def kept_run(engine: str, seed: int, cpp: float, n_particles: int):
    """One fixed-length run; returns (n_samples, analyse(n, flags) of its first n samples,
    collisions per particle done by the end of each sample)."""
    T0, _ = start_temperature(E, E, GAMMA_DOT, "unique")
    kw = dict(n_particles=n_particles, collisions_per_particle=cpp, T_init=T0, seed=seed)
    if engine == "edmd":
        r = edmd.run_shear(E, E, GAMMA_DOT, keep_series=True, **kw)
        s = {k: np.asarray(v) for k, v in r.extra["series"].items()}
        V = r.n_particles * math.pi / (6.0 * r.phi)

        def analyse(n, flags):
            return edmd_analyse({k: v[:n] for k, v in s.items()}, r.n_particles, V, GAMMA_DOT,
                                flags, E, E)
        return s["T"].shape[0], analyse, np.cumsum(s["n_coll"]) / r.n_particles
    r = dsmc.run_shear(E, E, GAMMA_DOT, keep_trace=True, **kw)
    tr = r.extra["trace"]

    def analyse(n, flags):
        a = analyse_shear(prefix_trace(tr, n), GAMMA_DOT)
        flags += a["flags"]
        return a
    return tr.dt.shape[0], analyse, np.cumsum(tr.n_coll) / r.n_particles


def replay(ns: int, analyse, cpp, rel_error: float, min_tau: float) -> dict:
    """The error target's checks on the prefixes: where it stops and what it reports there."""
    t = drive.ErrorTarget(rel_error, ("T", "eta"), min_steady_tau=min_tau)
    n_allowed = 0            # checks at which the minimum length allowed a stop
    first_bars = None        # (T, eta) relative bars at the first of them
    for n in range(1, ns + 1):
        if not t.due(n):
            continue
        flags: list[str] = []
        a = analyse(n, flags)
        n_allowed += t.long_enough(a, n, flags)
        if n_allowed == 1 and first_bars is None:
            first_bars = (drive.relative_error(a, "T"), drive.relative_error(a, "eta"))
        if t.met(a, n, flags):
            return dict(stopped=True, n=n, cpp=float(cpp[n - 1]), first=n_allowed == 1,
                        first_bars=first_bars,
                        T=a["T"], eta=a["eta"],
                        rT=drive.relative_error(a, "T"), reta=drive.relative_error(a, "eta"))
    return dict(stopped=False, n=ns)


def summarise(stops: list[dict], ref: dict, rel_error: float) -> dict:
    out = dict(n_runs=len(stops), median_stop_samples=float(np.median([s["n"] for s in stops])),
               median_stop_cpp=float(np.median([s["cpp"] for s in stops])))
    for q in ("T", "eta"):
        m = np.array([s[q] for s in stops])
        b = np.array([s["r" + q] for s in stops])
        dev = float(np.sqrt(np.mean((m / ref[q] - 1.0) ** 2)))
        out[q] = dict(dev_over_request=dev / rel_error, dev_over_bar=dev / float(np.sqrt(np.mean(b ** 2))),
                      bias=float(m.mean() / ref[q] - 1.0))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--engine", choices=("edmd", "dsmc"), required=True)
    ap.add_argument("--seeds", type=int, default=64)
    ap.add_argument("--cpp", type=float, required=True, help="full length, collisions per particle")
    ap.add_argument("--rel-error", type=float, default=0.01)
    ap.add_argument("--min-tau", type=float, nargs="+", required=True,
                    help="minimum lengths to replay, relaxation times of T")
    ap.add_argument("--n-particles", type=int, default=2000)
    a = ap.parse_args()
    drive.check_rel_error(a.rel_error)
    drive.check_int("--seeds", a.seeds, 2)
    for m in a.min_tau:
        drive.check_range("--min-tau", m, 0.0, 1e4)
    runs, ref = {m: [] for m in a.min_tau}, {"T": [], "eta": []}
    bar = Progress(a.seeds, desc=f"{a.engine} runs", unit="run")
    for seed in range(a.seeds):
        ns, analyse, cpp = kept_run(a.engine, seed, a.cpp, a.n_particles)
        full = analyse(ns, [])
        ref["T"].append(full["T"])
        ref["eta"].append(full["eta"])
        for m in a.min_tau:
            runs[m].append(replay(ns, analyse, cpp, a.rel_error, m))
        bar.update(seed + 1, T=full["T"])
    bar.close()
    ref = {q: float(np.mean(v)) for q, v in ref.items()}
    rows = []
    unc = 1.0 / math.sqrt(2 * (a.seeds - 1))
    print(f"\n{a.engine}, e = {E}, gamma_dot* = {GAMMA_DOT}, N = {a.n_particles}, request "
          f"{a.rel_error:g}, {a.seeds} seeds of {a.cpp:g} collisions/particle; dev = rms deviation "
          f"from the full runs' mean (ratios +-{unc:.2f})")
    print("| min (relaxation times) | stops | median stop: samples, collisions/particle | dev/request T*, eta | "
          "dev/bar T*, eta (all) | first allowed check: runs, dev/bar | later: runs, dev/bar | "
          "bars' relative scatter at the first allowed check T*, eta |")
    print("|---|---|---|---|---|---|---|---|")
    for m in a.min_tau:
        stops = [s for s in runs[m] if s["stopped"]]
        if len(stops) < 2:
            print(f"| {m:g} | {len(stops)}/{len(runs[m])} | (too few stops: lengthen --cpp) |")
            rows.append(dict(min_tau=m, n_not_stopped=len(runs[m]) - len(stops)))
            continue
        row = dict(min_tau=m, n_not_stopped=len(runs[m]) - len(stops), all=summarise(stops, ref, a.rel_error))
        cells = []
        for g, sel in (("first", [s for s in stops if s["first"]]),
                       ("later", [s for s in stops if not s["first"]])):
            row[g] = summarise(sel, ref, a.rel_error) if len(sel) >= 2 else dict(n_runs=len(sel))
            cells.append(f"{len(sel)}, " + (f"{row[g]['T']['dev_over_bar']:.2f} / {row[g]['eta']['dev_over_bar']:.2f}"
                                             if len(sel) >= 2 else "-"))
        fb = np.array([s["first_bars"] for s in stops if s["first_bars"] is not None])
        row["bar_scatter_at_first_allowed_check"] = (fb.std(axis=0, ddof=1) / fb.mean(axis=0)).tolist()
        al = row["all"]
        print(f"| {m:g} | {len(stops)}/{len(runs[m])} | {al['median_stop_samples']:.0f}, {al['median_stop_cpp']:.0f} | "
              f"{al['T']['dev_over_request']:.2f} / {al['eta']['dev_over_request']:.2f} | "
              f"{al['T']['dev_over_bar']:.2f} / {al['eta']['dev_over_bar']:.2f} | {cells[0]} | {cells[1]} | "
              f"{row['bar_scatter_at_first_allowed_check'][0]:.2f} / {row['bar_scatter_at_first_allowed_check'][1]:.2f} |")
        rows.append(row)
    write_json(OUT / f"stop_rule_{a.engine}.json",
               dict(rows=rows, reference=ref, ratio_uncertainty=unc,
                    provenance=provenance(vars(a), list(range(a.seeds)))))


if __name__ == "__main__":
    main()
