"""EDMD speed/accuracy trade: error of T* and eta* against CPU seconds, varying N and run length.

    taskset -c 0 .venv/bin/python benchmarks/bench_trade_md.py            # full (~15-20 min, 1 core)
    taskset -c 0 .venv/bin/python benchmarks/bench_trade_md.py --quick    # < 1 min

State points (phi = 0.01):

* (e1, e2) = (0.80, 0.99) at gamma_dot* = 0.0142 (inside Grad's bistable window 0.01370-0.01477),
  lower branch (T_init = lowest Grad root) and upper branch (T_init = highest root);
* constant e: (0.80, 0.80) at gamma_dot* = 0.02 (T_init = the unique Grad root = Bagnold).

For each point: one long, large *reference* run (N_ref, cpp_ref), then a grid of (N, cpp) with
several independent seeds. Per cell of the grid:

* statistical error of ONE run = std over seeds / |mean| (ddof=1); compared with the mean reported
  T_err / eta_err ("honesty" = std_seeds / <reported err>: ~1 if the error bars are honest; with 3-4
  seeds this ratio itself is uncertain by ~40%);
* systematic error = (mean over seeds - reference) / reference (finite N, transient, ...), with its
  own uncertainty sqrt(std^2/n_seeds + ref_err^2) / reference;
* total error of ONE run = rms over seeds of (x_i - reference) / reference;
* CPU seconds per run (time.process_time of the run_shear call, one thread).

A run "stayed on its branch" if its T is on the same side of Grad's unstable middle root as the
branch's Grad root (the basins are separated by the middle root; MD's T differs from Grad's by ~10%
only, far less than the factor ~3 between roots). Runs that left their branch, or are not steady,
are kept in the table but counted separately; the cheapest-settings search only accepts cells
where every seed stayed on its branch and was steady.

Finite-N bias: T and eta at the longest cpp for each N, against N (and the reference N_ref).

Writes benchmarks/out/trade_md[_quick].json (incrementally, after every point) and
benchmarks/out/trade_md[_quick].{pdf,png}.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"

POINTS = [
    dict(name="e0.80_0.99_gd0.0142_lower", e1=0.80, e2=0.99, gamma_dot=0.0142, branch="lower"),
    dict(name="e0.80_0.99_gd0.0142_upper", e1=0.80, e2=0.99, gamma_dot=0.0142, branch="upper"),
    dict(name="e0.80_0.80_gd0.02", e1=0.80, e2=0.80, gamma_dot=0.02, branch="unique"),
]

FULL = dict(
    ref=dict(N=4000, cpp=3000, seed=1000),
    # (N, cpp list, n_seeds): N = 4000 x cpp = 3000 is the reference run itself (not repeated)
    grid=[(250, [250, 1000, 3000], 4), (1000, [250, 1000, 3000], 3), (4000, [250, 1000], 3)],
)
QUICK = dict(
    ref=dict(N=1000, cpp=400, seed=1000),
    grid=[(250, [100, 300], 3), (1000, [100], 2)],
)
TARGETS = (0.01, 0.05)


def branch_roots(p):
    from granshear import theory
    roots = np.asarray(theory.temperatures_at(p["e1"], p["e2"], p["gamma_dot"]), dtype=float)
    if p["branch"] == "lower":
        T0 = float(roots[0])
    elif p["branch"] == "upper":
        T0 = float(roots[-1])
    else:
        if roots.size != 1:
            raise ValueError(f"{p['name']}: expected a unique Grad root, got {roots}")
        T0 = float(roots[0])
    T_mid = float(roots[1]) if roots.size == 3 else None
    return roots, T0, T_mid


def on_branch(T, branch, T_mid):
    if T_mid is None or not np.isfinite(T):
        return bool(np.isfinite(T))
    return bool(T < T_mid) if branch == "lower" else bool(T > T_mid)


def one_run(p, N, cpp, seed, T0, T_mid):
    from granshear.edmd import run_shear
    c0 = time.process_time()
    w0 = time.perf_counter()
    r = run_shear(p["e1"], p["e2"], p["gamma_dot"], n_particles=N, collisions_per_particle=cpp,
                  T_init=T0, seed=seed, log_every=1e9)
    cpu = time.process_time() - c0
    wall = time.perf_counter() - w0
    return dict(N=N, cpp=cpp, seed=seed, T=r.T, T_err=r.T_err, eta=r.eta, eta_err=r.eta_err,
                dT=r.dT, steady=bool(r.steady), homogeneous=r.homogeneous, flags=list(r.flags),
                n_collisions=int(r.n_collisions), n_collisions_steady=int(r.n_collisions_steady),
                t_transient=r.t_transient, t_total=r.t_total, cpu_seconds=cpu, wall_seconds=wall,
                on_branch=on_branch(r.T, p["branch"], T_mid),
                ratio_T_grad_chi=r.extra.get("ratio_T_chi"),
                ratio_eta_grad_chi=r.extra.get("ratio_eta_chi"))


def cell_stats(runs, ref):
    out = {"N": runs[0]["N"], "cpp": runs[0]["cpp"], "n_seeds": len(runs),
           "cpu_seconds_mean": float(np.mean([r["cpu_seconds"] for r in runs])),
           "n_steady": int(sum(r["steady"] for r in runs)),
           "n_on_branch": int(sum(r["on_branch"] for r in runs)),
           "n_flagged": int(sum(bool(r["flags"]) for r in runs)),
           "flags": sorted({f for r in runs for f in r["flags"]})}
    for q in ("T", "eta"):
        x = np.array([r[q] for r in runs], dtype=float)
        e = np.array([r[q + "_err"] for r in runs], dtype=float)
        m = float(np.mean(x))
        s = float(np.std(x, ddof=1)) if x.size > 1 else math.nan
        R, Re = ref[q], ref[q + "_err"]
        out[q] = dict(
            mean=m, std=s, reported_err_mean=float(np.nanmean(e)),
            stat_rel=s / abs(m),
            honesty=s / float(np.nanmean(e)) if np.nanmean(e) > 0 else math.nan,
            z_max=float(np.max(np.abs(x - m) / e)) if np.all(e > 0) else math.nan,
            sys_rel=(m - R) / R,
            sys_rel_err=math.sqrt(s * s / x.size + Re * Re) / abs(R),
            total_rel=float(np.sqrt(np.mean((x - R) ** 2))) / abs(R))
    return out


def cheapest(cells, q, kind, target):
    ok = [c for c in cells if c["n_steady"] == c["n_seeds"] and c["n_on_branch"] == c["n_seeds"]
          and np.isfinite(c[q][kind]) and abs(c[q][kind]) <= target]
    if not ok:
        return None
    c = min(ok, key=lambda c: c["cpu_seconds_mean"])
    return dict(N=c["N"], cpp=c["cpp"], cpu_seconds=c["cpu_seconds_mean"], value=c[q][kind])


def plot(result, path_stem):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from granshear.io import atomic_path
    pts = result["points"]
    fig, axes = plt.subplots(2, len(pts), figsize=(4.2 * len(pts), 7), squeeze=False)
    for j, P in enumerate(pts):
        Ns = sorted({c["N"] for c in P["cells"]})
        for i, q in enumerate(("T", "eta")):
            ax = axes[i, j]
            for k, N in enumerate(Ns):
                cs = sorted([c for c in P["cells"] if c["N"] == N],
                            key=lambda c: c["cpu_seconds_mean"])
                t = [c["cpu_seconds_mean"] for c in cs]
                col = f"C{k}"
                ax.loglog(t, [c[q]["total_rel"] for c in cs], "o-", color=col,
                          label=f"N={N} total")
                ax.loglog(t, [c[q]["stat_rel"] for c in cs], "s--", color=col, mfc="none",
                          label=f"N={N} stat")
                for c, tt in zip(cs, t):
                    if c["n_on_branch"] < c["n_seeds"] or c["n_steady"] < c["n_seeds"]:
                        ax.plot(tt, c[q]["total_rel"], "x", color="k", ms=10)
            for tg in TARGETS:
                ax.axhline(tg, color="0.6", lw=0.8, ls=":")
            ax.set_xlabel("CPU seconds per run")
            ax.set_ylabel(f"relative error of {'T*' if q == 'T' else 'η*'}")
            ax.set_title(P["name"], fontsize=8)
            if i == 0 and j == 0:
                ax.legend(fontsize=6)
    fig.suptitle("EDMD speed/accuracy (x: a seed left its branch or was not steady)", fontsize=9)
    fig.tight_layout()
    for ext in ("pdf", "png"):
        with atomic_path(f"{path_stem}.{ext}") as tmp:
            fig.savefig(tmp, dpi=120)
    plt.close(fig)


def print_point(P):
    print(f"\n== {P['name']}  T_init={P['T_init']:.5g}  Grad roots={P['grad_roots']}")
    r = P["reference"]
    print(f"   reference N={r['N']} cpp={r['cpp']}: T={r['T']:.5g}+-{r['T_err']:.2g} "
          f"eta={r['eta']:.5g}+-{r['eta_err']:.2g} steady={r['steady']} on_branch={r['on_branch']}"
          f" flags={r['flags']} cpu={r['cpu_seconds']:.1f}s")
    print(f"   {'N':>5} {'cpp':>5} {'cpu_s':>7} | {'T stat':>7} {'T sys':>14} {'T tot':>7} "
          f"{'hon':>5} | {'eta stat':>8} {'eta sys':>14} {'eta tot':>7} {'hon':>5} | st/br/n")
    for c in P["cells"]:
        t, e = c["T"], c["eta"]
        print(f"   {c['N']:5d} {c['cpp']:5d} {c['cpu_seconds_mean']:7.2f} | {t['stat_rel']:7.2%} "
              f"{t['sys_rel']:+7.2%}±{t['sys_rel_err']:5.2%} {t['total_rel']:7.2%} "
              f"{t['honesty']:5.2f} | {e['stat_rel']:8.2%} {e['sys_rel']:+7.2%}±"
              f"{e['sys_rel_err']:5.2%} {e['total_rel']:7.2%} {e['honesty']:5.2f} | "
              f"{c['n_steady']}/{c['n_on_branch']}/{c['n_seeds']}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="tiny grid, < 1 min")
    ap.add_argument("--points", default="all", help="comma-separated point indices (default all)")
    args = ap.parse_args()
    cfg = QUICK if args.quick else FULL
    tag = "_quick" if args.quick else ""
    from granshear.edmd import run_shear
    from granshear.io import cpu_model, git_commit, package_versions, write_json

    c0 = time.process_time()
    run_shear(0.8, 0.8, 0.02, n_particles=250, collisions_per_particle=4, seed=0, log_every=1e9)
    compile_cpu = time.process_time() - c0
    pts = POINTS if args.points == "all" else [POINTS[int(i)] for i in args.points.split(",")]
    result = dict(
        description="EDMD speed/accuracy trade (see benchmarks/bench_trade_md.py docstring)",
        command=" ".join([sys.executable] + sys.argv),
        machine=dict(cpu=cpu_model(), cpus=os.cpu_count(), platform=platform.platform(),
                     affinity=sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                     else None, loadavg=os.getloadavg()),
        versions=package_versions(), git=git_commit(), config=cfg, targets=TARGETS,
        compile_cpu_seconds=compile_cpu, phi=0.01, points=[])
    jpath = OUT / f"trade_md{tag}.json"
    for p in pts:
        roots, T0, T_mid = branch_roots(p)
        ref = one_run(p, cfg["ref"]["N"], cfg["ref"]["cpp"], cfg["ref"]["seed"], T0, T_mid)
        P = dict(p, T_init=T0, grad_roots=roots.tolist(), T_mid=T_mid, reference=ref, runs=[],
                 cells=[])
        for N, cpps, ns in cfg["grid"]:
            for cpp in cpps:
                runs = [one_run(p, N, cpp, s, T0, T_mid) for s in range(ns)]
                P["runs"] += runs
                P["cells"].append(cell_stats(runs, ref))
        P["cheapest"] = {f"{q}_{kind}_{tg:g}": cheapest(P["cells"], q, kind, tg)
                         for q in ("T", "eta") for kind in ("stat_rel", "total_rel")
                         for tg in TARGETS}
        # finite-N bias at the longest run length available for each N (+ the reference)
        fn = []
        for N in sorted({c["N"] for c in P["cells"]}):
            c = max([c for c in P["cells"] if c["N"] == N], key=lambda c: c["cpp"])
            fn.append(dict(N=N, cpp=c["cpp"], T=c["T"]["mean"],
                           T_sem=c["T"]["std"] / math.sqrt(c["n_seeds"]), eta=c["eta"]["mean"],
                           eta_sem=c["eta"]["std"] / math.sqrt(c["n_seeds"])))
        fn.append(dict(N=ref["N"], cpp=ref["cpp"], T=ref["T"], T_sem=ref["T_err"], eta=ref["eta"],
                       eta_sem=ref["eta_err"], reference=True))
        P["finite_N"] = fn
        result["points"].append(P)
        result["total_cpu_seconds"] = time.process_time() - c0
        write_json(jpath, result)
        print_point(P)
        print("   cheapest (N, cpp, cpu s) with all seeds steady and on branch:")
        for k, v in P["cheapest"].items():
            print(f"     {k:22s} " + (f"N={v['N']:5d} cpp={v['cpp']:5d} {v['cpu_seconds']:7.2f} s"
                                       f"  ({v['value']:+.2%})" if v else "none in grid"))
        print("   finite-N (longest runs): " + "; ".join(
            f"N={f['N']}: T={f['T']:.5g}±{f['T_sem']:.1g} eta={f['eta']:.5g}±{f['eta_sem']:.1g}"
            for f in fn))
        sys.stdout.flush()
        plot(result, OUT / f"trade_md{tag}")
    print(f"\nwrote {jpath} and {OUT / f'trade_md{tag}'}.pdf/.png; total CPU "
          f"{result['total_cpu_seconds']:.0f} s")


if __name__ == "__main__":
    main()
