"""Jump shear rates of shear-rate ramps against the ramp rate: DSMC and EDMD against the
time-dependent Grad theory, (e1, e2) = (0.80, 0.99), phi = 0.01, log ramps (rate = d ln gamma_dot*/dt*).

    taskset -c 1 nice .venv/bin/python benchmarks/bench_ramp.py                 # ~12 CPU min
    taskset -c 1 nice .venv/bin/python benchmarks/bench_ramp.py --quick         # ~1 min: script check
    ... --cache DIR      # one JSON per run there; a rerun reuses the runs it finds (same settings)
    ... --engines dsmc   # one engine only
    ... --sizes 16000 --tag n16000   # only the plan's rows of that N, to ramp_n16000.json

Each run: ``<engine>.run_ramp`` from Grad's lower branch at gamma_dot_min (settled for t_settle =
1000), up to gamma_dot_max and back down at the same rate, the rate reset every 1e-3 in
ln gamma_dot. The jump: where T*, averaged over blocks of 0.002 in ln gamma_dot (twice the
staircase step), first crosses T_J = sqrt(T_fold,max T_fold,min) = 0.277 of Grad's theory
(upward on the up sweep, downward on the down sweep): the theory's own definition
(granshear.dynamics.ramp), midway in ln T between the branches, so the T noise of N = 10^3-10^4
particles (~2-3 %) cannot fake a crossing. Error bars: the standard error over seeds.

The slow ramps (rate <= 1e-6) sweep a narrower range, 0.0130 <-> 0.0156, which still contains
every jump (the theory under the same range is computed alongside, and the theory's jumps at the
full range are printed for comparison: the range changes them by < 1e-4 relative).

The engines' own folds are not Grad's (the DSMC's T lies ~4-11 % above Grad's on the lower
branch near the upper fold, benchmarks/bench_relaxation.py), so their jumps converge to their
own folds: estimated by extrapolating ln gamma_dot_jump = ln gamma_dot_fold + c rate^(2/3)
(control.extrapolate_fold) over the slowest rates, the same fit applied to the theory's jumps as
a check of the extrapolation against Grad's exact folds.

Output: benchmarks/out/ramp[_quick].json (timing_record header, provenance, every run's jumps and
block-averaged loop, the table, the extrapolated folds).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from granshear import control, dsmc, dynamics, edmd, theory
from granshear.io import provenance, read_json, timing_record, write_json

E1, E2, PHI = 0.80, 0.99, 0.01
CHI_MD = float(theory.chi_carnahan_starling(PHI))
OUT = Path(__file__).resolve().parent / "out"
FULL = (0.012, 0.0165)
NARROW = (0.0130, 0.0156)
WINDOW = 0.002
T_SETTLE = 1000.0
STEP = 1e-3
SLOWEST_FIT = 3  # the fold extrapolation uses the slowest this-many rates
# (engine, N, rates, number of seeds); rates above 1e-6 on FULL, the others on NARROW. DSMC at
# N = 16000 too at 1e-6: a smaller gas may jump earlier (its T fluctuations can kick it over the
# fold's shallowing barrier), which the two sizes test.
PLAN = [
    ("dsmc", 4000, (3e-5, 1e-5, 3e-6, 1e-6), 6),
    ("dsmc", 4000, (3e-7,), 6),
    ("edmd", 1000, (3e-5, 1e-5, 3e-6), 3),
    ("edmd", 1000, (1e-6,), 3),
    ("dsmc", 16000, (1e-6,), 3),
]
QUICK = [
    ("dsmc", 1000, (3e-5, 1e-5), 2),
    ("edmd", 250, (3e-5,), 2),
]
MODULES = {"dsmc": dsmc, "edmd": edmd}


def span(rate):
    return FULL if rate > 1e-6 * (1 + 1e-9) else NARROW


def theory_jumps(rate, lo, hi, chi=1.0):
    r = dynamics.ramp(E1, E2, rate, gamma_dot_min=lo, gamma_dot_max=hi, kind="log", n_out=401,
                      phi=PHI, chi=chi)
    return dict(up=float(r.gamma_dot_jump_up), down=float(r.gamma_dot_jump_down),
                fold_up=float(r.gamma_dot_fold_up), fold_down=float(r.gamma_dot_fold_down),
                T_jump=float(r.T_jump))


def one_run(engine, N, rate, seed, cache):
    lo, hi = span(rate)
    key = None
    if cache is not None:
        key = Path(cache) / f"{engine}_N{N}_r{rate:g}_s{seed}_{lo:g}_{hi:g}_w{WINDOW:g}.json"
        if key.exists():
            return read_json(key)
    c0, w0 = time.process_time(), time.time()
    r = MODULES[engine].run_ramp(E1, E2, rate, gamma_dot_min=lo, gamma_dot_max=hi,
                                 n_particles=N, kind="log", t_settle=T_SETTLE, step=STEP, phi=PHI,
                                 seed=seed, window=WINDOW)
    d = dict(engine=engine, n_particles=N, rate=rate, seed=seed, gamma_dot_min=lo,
             gamma_dot_max=hi, window=WINDOW, T_jump=r.T_jump, up=r.gamma_dot_jump_up,
             down=r.gamma_dot_jump_down, n_collisions=r.n_collisions,
             cpu_seconds=time.process_time() - c0, wall_seconds=time.time() - w0,
             flags=r.flags, loop={k: list(v) for k, v in r.loop.items()})
    if key is not None:
        write_json(key, d)
    return d


def table_rows(runs, theo):
    rows = []
    for (engine, N, rate) in sorted({(r["engine"], r["n_particles"], r["rate"]) for r in runs},
                                    key=lambda k: (k[0], -k[2])):
        rs = [r for r in runs if (r["engine"], r["n_particles"], r["rate"]) == (engine, N, rate)]
        chi = CHI_MD if engine == "edmd" else 1.0
        th = theo[(rate, chi)]
        row = dict(engine=engine, n_particles=N, rate=rate, n_seeds=len(rs),
                   gamma_dot_min=rs[0]["gamma_dot_min"], gamma_dot_max=rs[0]["gamma_dot_max"],
                   collisions_per_particle=float(np.mean([r["n_collisions"] for r in rs])) / N,
                   cpu_seconds=float(np.sum([r["cpu_seconds"] for r in rs])),
                   flags=sorted({f for r in rs for f in r["flags"]}), theory_chi=chi)
        for sweep in ("up", "down"):
            st = control.jump_statistics([r[sweep] for r in rs])
            row[sweep] = st
            row[f"theory_{sweep}"] = th[sweep]
            row[f"grad_fold_{sweep}"] = th[f"fold_{sweep}"]
            row[f"delay_{sweep}"] = (abs(math.log(st["mean"] / th[f"fold_{sweep}"]))
                                     if st["n"] else math.nan)
        rows.append(row)
    return rows


def folds(rows, theo):
    """The engines' folds extrapolated from their slowest rates, and the same fit on the
    theory's jumps at those rates (its error against Grad's exact fold calibrates the fit)."""
    out = []
    for (engine, N) in sorted({(r["engine"], r["n_particles"]) for r in rows}):
        rs = sorted([r for r in rows if (r["engine"], r["n_particles"]) == (engine, N)],
                    key=lambda r: r["rate"])[:SLOWEST_FIT]
        chi = CHI_MD if engine == "edmd" else 1.0
        for sweep in ("up", "down"):
            rates = [r["rate"] for r in rs]
            d = dict(engine=engine, n_particles=N, sweep=sweep, rates=rates)
            try:
                d["engine_fit"] = control.extrapolate_fold(
                    rates, [r[sweep]["mean"] for r in rs], [r[sweep]["sem"] for r in rs])
            except ValueError as exc:
                d["engine_fit"] = {"error": str(exc)}
            th = [theo[(q, chi)][sweep] for q in rates]
            try:
                d["theory_fit"] = control.extrapolate_fold(rates, th)
            except ValueError as exc:
                d["theory_fit"] = {"error": str(exc)}
            d["grad_fold"] = theo[(rates[0], chi)][f"fold_{sweep}"]
            d["theory_chi"] = chi
            out.append(d)
    return out


def fmt_jump(st):
    if not st["n"]:
        return "no jump"
    sem = "" if not math.isfinite(st["sem"]) else f" ± {st['sem']:.6f}"
    miss = f" ({st['n_missing']} none)" if st["n_missing"] else ""
    return f"{st['mean']:.6f}{sem}{miss}"


def fmt_delay(r, sweep):
    """Signed ln(jump / Grad's fold) in %, the engine's (± s.e.) and the theory's."""
    st, fold = r[sweep], r[f"grad_fold_{sweep}"]
    th = r[f"theory_{sweep}"]
    t = f"{100 * math.log(th / fold):+.2f}" if math.isfinite(th) else "—"
    if not st["n"]:
        return f"— / {t}"
    e = f"{100 * math.log(st['mean'] / fold):+.2f}"
    if math.isfinite(st["sem"]):
        e += f" ± {100 * st['sem'] / st['mean']:.2f}"
    return f"{e} / {t}"


def print_table(rows, fits):
    print("\n| engine, N | d ln γ̇*/dt* | range | seeds | γ̇*_jump up | theory | γ̇*_jump down | "
          "theory | ln(jump/Grad fold) up, %: engine / theory | down | coll/particle | CPU s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['engine']}, {r['n_particles']} | {r['rate']:g} | {r['gamma_dot_min']:g}-"
              f"{r['gamma_dot_max']:g} | {r['n_seeds']} | {fmt_jump(r['up'])} | "
              f"{r['theory_up']:.6f} | {fmt_jump(r['down'])} | {r['theory_down']:.6f} | "
              f"{fmt_delay(r, 'up')} | {fmt_delay(r, 'down')} | "
              f"{r['collisions_per_particle']:.0f} | {r['cpu_seconds']:.0f} |")
    print("\n| engine, N | sweep | rates fitted | engine fold (extrapolated) | reduced χ² | "
          "theory's jumps extrapolated | Grad's fold |")
    print("|---|---|---|---|---|---|---|")
    for f in fits:
        e, t = f["engine_fit"], f["theory_fit"]
        ef = (f"{e['gamma_dot_fold']:.6f} ± {e['gamma_dot_fold_err']:.6f}" if "gamma_dot_fold" in e
              else e.get("error", "—"))
        tf = f"{t['gamma_dot_fold']:.6f}" if "gamma_dot_fold" in t else "—"
        print(f"| {f['engine']}, {f['n_particles']} | {f['sweep']} | "
              f"{', '.join(f'{q:g}' for q in f['rates'])} | {ef} | "
              f"{e.get('reduced_chi2', math.nan):.2f} | {tf} | {f['grad_fold']:.6f} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small N, two fast rates (script check)")
    ap.add_argument("--engines", default="dsmc,edmd")
    ap.add_argument("--cache", default=None, help="directory of per-run JSON files (reused)")
    ap.add_argument("--min-rate", type=float, default=0.0,
                    help="leave out the ramp rates below this (a shorter benchmark)")
    ap.add_argument("--sizes", default=None,
                    help="comma-separated N: only the plan's rows of these sizes")
    ap.add_argument("--tag", default="", help="suffix of the output file (parallel parts)")
    a = ap.parse_args(argv)
    load0 = os.getloadavg()
    plan = [p for p in (QUICK if a.quick else PLAN)]
    engines = [e for e in a.engines.split(",") if e]
    for e in engines:
        if e not in MODULES:
            raise SystemExit(f"--engines: unknown engine {e!r}; allowed: {', '.join(MODULES)}")
    plan = [p for p in plan if p[0] in engines]
    if a.sizes:
        plan = [p for p in plan if p[1] in {int(n) for n in a.sizes.split(",")}]
    if a.cache:
        Path(a.cache).mkdir(parents=True, exist_ok=True)
    path = OUT / f"ramp{'_quick' if a.quick else ''}{'_' + a.tag if a.tag else ''}.json"
    theo, runs = {}, []
    for e, _, rates, _ in plan:
        chi = CHI_MD if e == "edmd" else 1.0
        for rate in [q for q in rates if q >= a.min_rate]:
            if (rate, chi) not in theo:
                theo[(rate, chi)] = theory_jumps(rate, *span(rate), chi=chi)
                full = theory_jumps(rate, *FULL, chi=chi)
                th = theo[(rate, chi)]
                print(f"theory chi={chi:.4f} rate {rate:g} on {span(rate)}: up {th['up']:.6f} "
                      f"down {th['down']:.6f}; on {FULL}: up {full['up']:.6f} down "
                      f"{full['down']:.6f}", flush=True)
                theo[(rate, chi)]["full_range"] = full
    # fast rates first, so an interrupted benchmark still has a table
    order = sorted({(rate, e, N, n_seeds) for e, N, rates, n_seeds in plan for rate in rates
                    if rate >= a.min_rate}, key=lambda k: (-k[0], k[2]))
    for rate, e, N, n_seeds in order:
        for seed in range(n_seeds):
            d = one_run(e, N, rate, seed, a.cache)
            runs.append(d)
            print(f"{e} N={N} rate={rate:g} seed={seed}: up {d['up']:.5f} down {d['down']:.5f} "
                  f"({d['n_collisions'] / N:.0f} coll/particle, {d['cpu_seconds']:.1f} CPU s, "
                  f"flags {d['flags']})", flush=True)
            rows = table_rows(runs, theo)
            write_json(path, dict(
                timing_record(load0), description=__doc__, quick=a.quick,
                settings=dict(e1=E1, e2=E2, phi=PHI, window=WINDOW, t_settle=T_SETTLE, step=STEP,
                              full=FULL, narrow=NARROW, plan=plan,
                              chi_edmd=CHI_MD),
                theory=[dict(rate=k[0], chi=k[1], **v) for k, v in theo.items()],
                runs=runs, table=rows, provenance=provenance({"quick": a.quick,
                                                               "engines": engines})))
    rows = table_rows(runs, theo)
    fits = folds(rows, theo)
    data = read_json(path)
    data.update(folds=fits, timing=timing_record(load0))
    write_json(path, data)
    print_table(rows, fits)
    print(f"\nwrote {path}")


if __name__ == "__main__":
    sys.exit(main())
