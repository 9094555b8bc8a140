"""Speed and accuracy of the DSMC engine (granshear.dsmc).

Prints tables and writes benchmarks/out/bench_dsmc[_quick].json (with machine info, versions,
git commit and the command) and the plots benchmarks/out/bench_dsmc_*.{pdf,png}. Run on one core:

    .venv/bin/python benchmarks/bench_dsmc.py            # full, ~5-10 min
    .venv/bin/python benchmarks/bench_dsmc.py --quick    # ~1-2 min
    .venv/bin/python benchmarks/bench_dsmc.py --sections speed,dt

Sections
--------
speed   collisions per second vs N and streaming scheme (numba compile excluded)
dt      time-step error: T*, η*, ΔT* at several dt_factor for Strang (O(Δt²)) and Lie (O(Δt))
        splitting, the fit to Δt → 0 (dsmc.extrapolate_dt), and the splitting-free "exact" scheme
trade   error of T* and η* vs CPU seconds at fixed state points, varying N and collisions per
        particle: statistical (std over seeds) and systematic (mean over seeds vs a long, large
        reference run); the cheapest settings for 1 % and 5 %
hcs     homogeneous cooling: ζ/ζ_Maxwell and a2 at e = 0.8 (Haff's law corrections), step-law
        fraction above v_c
grad    steady shear at constant e = 0.8, 0.9, 0.95: DSMC/Grad ratios of T*, η*, ΔT*, (P_yy−P_zz)/nT
branch  (0.80, 0.99) across Grad's bistable window, started on the lower and on the upper branch
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from granshear import dsmc  # noqa: E402
from granshear.io import provenance, write_json  # noqa: E402

HERE = Path(__file__).resolve().parent
OUT = HERE / "out"
PHI = 0.01
N_DENS = 6 * PHI / math.pi


def _theory():
    from granshear import sshape, theory

    return theory, sshape


def table(rows, cols, fmt=None, title=None):
    fmt = fmt or {}
    if title:
        print(f"\n## {title}")
    w = {c: max(len(c), *(len(_f(r.get(c), fmt.get(c))) for r in rows)) for c in cols}
    print("  ".join(c.rjust(w[c]) for c in cols))
    for r in rows:
        print("  ".join(_f(r.get(c), fmt.get(c)).rjust(w[c]) for c in cols))
    sys.stdout.flush()


def _f(v, f):
    if v is None:
        return "-"
    if isinstance(v, float):
        return format(v, f or ".4g")
    return str(v)


def _savefig(fig, stem):
    from granshear.io import atomic_path
    for ext in ("pdf", "png"):
        with atomic_path(OUT / f"{stem}.{ext}") as tmp:
            fig.savefig(tmp, dpi=130, bbox_inches="tight")


# ============================================================================ 1. speed
def bench_speed(quick):
    dsmc.run_shear(0.8, 0.8, 0.02, n_particles=500, collisions_per_particle=10)  # compile/cache
    budget = 5e5 if quick else 3e6
    rows = []
    for N in (1000, 10_000, 100_000):
        for mode in ("strang", "exact", "lie"):
            for f in ((0.1,) if quick else (0.1, 0.3)):
                r = dsmc.run_shear(0.8, 0.8, 0.02, n_particles=N,
                                   collisions_per_particle=budget / N, seed=1, dt_factor=f,
                                   streaming=mode)
                rows.append(dict(N=N, streaming=mode, dt_factor=f,
                                 coll_per_s=r.extra["collisions_per_second"],
                                 ns_per_coll=1e9 / r.extra["collisions_per_second"],
                                 acceptance=r.extra["acceptance"], wall_s=r.wall_seconds,
                                 n_collisions=r.n_collisions))
    table(rows, ["N", "streaming", "dt_factor", "coll_per_s", "ns_per_coll", "acceptance",
                 "wall_s"], {"coll_per_s": ".3g", "ns_per_coll": ".0f", "acceptance": ".3f",
                             "wall_s": ".2f"}, "speed (e=0.8, gamma_dot=0.02)")
    return rows


# ============================================================================ 2. Δt error
def bench_dt(quick):
    theory, sshape = _theory()
    points = [dict(name="e0.80", e1=0.8, e2=0.8, gd=0.02, T_init=None)]
    if sshape is not None and not quick:
        lo, hi = sshape.bistable_window(0.8, 0.99)
        gd = math.sqrt(lo * hi)
        Ts = theory.temperatures_at(0.8, 0.99, gd, phi=PHI)
        points.append(dict(name="S-upper", e1=0.8, e2=0.99, gd=gd, T_init=float(Ts[-1])))
    if quick:
        N, cpp, seeds, dts = 4000, 250, (0,), (0.1, 0.2, 0.4, 0.8)
    else:
        N, cpp, seeds, dts = 10_000, 600, (0, 1), (0.05, 0.1, 0.2, 0.4, 0.8)
    out = []
    for p in points:
        for mode in ("strang", "lie", "exact"):
            fs = dts if mode != "exact" else (dts[0], dts[-1])
            sc = dsmc.dt_scan(p["e1"], p["e2"], p["gd"], fs, n_particles=N,
                              collisions_per_particle=cpp, streaming=mode, seeds=seeds,
                              T_init=p["T_init"])
            rows = []
            for k, f in enumerate(fs):
                row = dict(point=p["name"], streaming=mode, dt_factor=f)
                for q in ("T", "eta", "dT"):
                    row[q] = sc["per_dt"][q][0][k]
                    row[q + "_err"] = sc["per_dt"][q][1][k]
                    if sc["fits"]:
                        fit = sc["fits"][q]
                        row[q + "_dev_%"] = 100 * (row[q] / fit.value - 1)
                rows.append(row)
            fits = {}
            for q, fit in sc["fits"].items():
                fits[q] = dict(value=fit.value, err=fit.err, slope=fit.slope,
                               slope_err=fit.slope_err, order=fit.order,
                               terms=[list(t) for t in fit.terms],
                               chi2_per_dof=fit.chi2_per_dof,
                               rel_error_at={str(f): fit.relative_error_at(f) for f in dts})
            table(rows, ["point", "streaming", "dt_factor", "T", "T_err", "T_dev_%", "eta",
                         "eta_err", "eta_dev_%", "dT", "dT_dev_%"],
                  {k: ".3f" for k in ("T_dev_%", "eta_dev_%", "dT_dev_%")},
                  f"time-step error {p['name']} {mode} (N={N}, cpp={cpp}, seeds={len(seeds)})")
            for q, fit in fits.items():
                print(f"   fit {q}: Δt→0 {fit['value']:.5g} ± {fit['err']:.2g}, "
                      f"slope {fit['slope']:.3g} ± {fit['slope_err']:.2g} (·f^{fit['order']}), "
                      f"chi2/dof {fit['chi2_per_dof']:.2f}, rel. error at f=0.1: "
                      f"{100 * fit['rel_error_at'].get('0.1', math.nan):.3f} %")
            out.append(dict(point=p, streaming=mode, N=N, cpp=cpp, seeds=list(seeds),
                            rows=rows, fits=fits))
    _plot_dt(out, quick)
    return out


def _plot_dt(out, quick):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    pts = sorted({o["point"]["name"] for o in out})
    fig, axes = plt.subplots(len(pts), 2, figsize=(9, 3.4 * len(pts)), squeeze=False)
    for i, pn in enumerate(pts):
        for j, q in enumerate(("T", "eta")):
            ax = axes[i, j]
            ref = None
            for o in out:
                if o["point"]["name"] != pn:
                    continue
                f = np.array([r["dt_factor"] for r in o["rows"]])
                y = np.array([r[q] for r in o["rows"]])
                e = np.array([r[q + "_err"] for r in o["rows"]])
                if o["streaming"] == "strang" and o["fits"]:
                    ref = o["fits"][q]["value"]
                ax.errorbar(f, y, e, marker="o", capsize=2, label=o["streaming"])
                if o["fits"]:
                    fit = o["fits"][q]
                    ff = np.linspace(0, f.max(), 50)
                    ax.plot(ff, fit["value"] + sum(c * ff**p for p, c in fit["terms"]), ":", lw=1)
            if ref:
                ax.axhline(ref, color="k", lw=0.5)
            ax.set_xlabel("dt_factor = Δt ν_coll(T)")
            ax.set_ylabel(f"{q}*")
            ax.set_title(f"{pn}: {q}* vs Δt (lines: fits to Δt → 0)", fontsize=9)
            ax.legend(fontsize=8)
    fig.tight_layout()
    _savefig(fig, "bench_dsmc_dt" + ("_quick" if quick else ""))
    plt.close(fig)


# ============================================================================ 3. speed/accuracy
def _state_points():
    theory, sshape = _theory()
    pts = [dict(name="const e=0.8", e1=0.8, e2=0.8, gd=0.02, T_init=None, T_mid=None)]
    if sshape is not None:
        lo, hi = sshape.bistable_window(0.8, 0.99)
        gd = math.sqrt(lo * hi)
        Ts = theory.temperatures_at(0.8, 0.99, gd, phi=PHI)
        pts.append(dict(name="(0.8,0.99) lower", e1=0.8, e2=0.99, gd=gd, T_init=float(Ts[0]),
                        T_mid=float(Ts[1])))
        pts.append(dict(name="(0.8,0.99) upper", e1=0.8, e2=0.99, gd=gd, T_init=float(Ts[-1]),
                        T_mid=float(Ts[1])))
    return pts


def bench_trade(quick):
    # The upper branch of the S-shape relaxes slowly (rate 2 s ζ with s = d ln γ̇/d ln T small near
    # the folds, a correlation time of ~10² collisions per particle), so its reference is longer.
    if quick:
        refs = {"const": (20_000, 1000), "lower": (20_000, 1000), "upper": (20_000, 2000)}
        Ns, cpps, seeds, max_work = (300, 1000, 3000), (100, 300, 1000), tuple(range(4)), 1e6
    else:
        refs = {"const": (40_000, 2500), "lower": (40_000, 2500), "upper": (20_000, 10_000)}
        Ns, cpps, seeds, max_work = (300, 1000, 3000, 10_000), (100, 300, 1000, 3000), \
            tuple(range(6)), 1e7
    res = []
    for p in _state_points():
        ref_N, ref_cpp = refs[p["name"].split()[-1] if "(" in p["name"] else "const"]
        ref = dsmc.run_shear(p["e1"], p["e2"], p["gd"], n_particles=ref_N,
                             collisions_per_particle=ref_cpp, T_init=p["T_init"], seed=12345)
        refd = dict(T=ref.T, T_err=ref.T_err, eta=ref.eta, eta_err=ref.eta_err, wall=ref.wall_seconds,
                    flags=ref.flags, N=ref_N, cpp=ref_cpp)
        print(f"\n reference {p['name']}: N={ref_N} cpp={ref_cpp}: T*={ref.T:.6g}±{ref.T_err:.2g} "
              f"eta*={ref.eta:.6g}±{ref.eta_err:.2g} ({ref.wall_seconds:.1f} s) flags={ref.flags}")
        rows = []
        for N in Ns:
            for cpp in cpps:
                if N * cpp > max_work:
                    continue
                runs, cpu = [], []
                for s in seeds:
                    c0 = time.process_time()
                    runs.append(dsmc.run_shear(p["e1"], p["e2"], p["gd"], n_particles=N,
                                               collisions_per_particle=cpp, T_init=p["T_init"],
                                               seed=s))
                    cpu.append(time.process_time() - c0)
                row = dict(point=p["name"], N=N, cpp=cpp,
                           cpu_s=float(np.mean(cpu)),  # whole run_shear call incl. analysis
                           not_steady=sum(not r.steady for r in runs), n_seeds=len(runs))
                if p["T_mid"] is not None:  # runs that ended on the other branch
                    up = "upper" in p["name"]
                    row["switched"] = sum((r.T < p["T_mid"]) if up else (r.T > p["T_mid"])
                                          for r in runs)
                for q in ("T", "eta"):
                    x = np.array([getattr(r, q) for r in runs])
                    rv = getattr(ref, q)
                    stat = float(np.std(x, ddof=1) / abs(rv))
                    sys_ = float(np.mean(x) / rv - 1)
                    sys_err = math.hypot(stat / math.sqrt(len(x)), getattr(ref, q + "_err") / abs(rv))
                    row[q + "_stat_%"] = 100 * stat
                    row[q + "_sys_%"] = 100 * sys_
                    row[q + "_sys_err_%"] = 100 * sys_err
                    row[q + "_err_reported_%"] = 100 * float(np.mean([getattr(r, q + "_err")
                                                                     for r in runs]) / abs(rv))
                    row[q + "_total_%"] = 100 * math.hypot(stat, sys_)
                rows.append(row)
        cols = ["point", "N", "cpp", "cpu_s", "T_stat_%", "T_err_reported_%", "T_sys_%",
                "T_sys_err_%", "eta_stat_%", "eta_sys_%", "T_total_%", "eta_total_%",
                "not_steady"] + (["switched"] if p["T_mid"] is not None else [])
        table(rows, cols, {c: ".3f" for c in cols if c.endswith("%")} | {"cpu_s": ".3f"},
              f"speed/accuracy {p['name']} (gamma_dot={p['gd']:.5g}, T_init={p['T_init']}, "
              f"seeds={len(seeds)})")
        cheapest = {}
        for tgt in (1.0, 5.0):
            ok = [r for r in rows if max(r["T_total_%"], r["eta_total_%"]) < tgt
                  and r["not_steady"] == 0 and r.get("switched", 0) == 0]
            if ok:
                b = min(ok, key=lambda r: r["cpu_s"])
                cheapest[f"{tgt:g}%"] = dict(N=b["N"], cpp=b["cpp"], cpu_s=b["cpu_s"],
                                            T_total_pct=b["T_total_%"],
                                            eta_total_pct=b["eta_total_%"])
            else:
                cheapest[f"{tgt:g}%"] = None
            print(f"   cheapest for < {tgt:g} % (T* and eta*, total = hypot(stat, sys)): "
                  f"{cheapest[f'{tgt:g}%']}")
        model = model_cheapest(rows)
        print(f"   model: {model}")
        res.append(dict(point=p, reference=refd, rows=rows, cheapest=cheapest, model=model))
    _plot_trade(res, quick)
    return res


def model_cheapest(rows, targets=(1.0, 5.0), cpp_min=300):
    """A smoother answer than the cheapest measured cell: fit stat = A/√(N·cpp) (cells with
    cpp >= cpp_min, i.e. many relaxation times) and |sys| = B/N (weighted by the error of the
    bias), per quantity, and cpu = c·N·cpp; then the cheapest (N, cpp) on the grid N in
    {300, 1000, 3000, 10^4, 3·10^4}, cpp in {100, 300, 1000, 3000, 10^4} with hypot(stat, sys) <
    target for both T* and η*. Returns {target: {...}} and the fitted constants."""
    rows = [r for r in rows if r["cpp"] >= cpp_min] or rows
    W = np.array([r["N"] * r["cpp"] for r in rows], dtype=float)
    N = np.array([r["N"] for r in rows], dtype=float)
    c = float(np.median([r["cpu_s"] / (r["N"] * r["cpp"]) for r in rows]))
    fit = {}
    for q in ("T", "eta"):
        stat = np.array([r[q + "_stat_%"] for r in rows])
        A = float(np.exp(np.median(np.log(stat * np.sqrt(W)))))
        sys_ = np.array([r[q + "_sys_%"] for r in rows])
        se = np.array([max(r[q + "_sys_err_%"], 1e-6) for r in rows])
        x = 1.0 / N
        B = float(np.sum(sys_ * x / se**2) / np.sum(x * x / se**2))
        B_err = float(1.0 / math.sqrt(np.sum(x * x / se**2)))
        fit[q] = dict(A_pct=A, B_pct=B, B_err_pct=B_err)
    out = {"fit": fit, "cpu_per_collision_s": c}
    for tgt in targets:
        best = None
        for n in (300, 1000, 3000, 10_000, 30_000):
            for cpp in (100, 300, 1000, 3000, 10_000):
                err = max(math.hypot(fit[q]["A_pct"] / math.sqrt(n * cpp), fit[q]["B_pct"] / n)
                          for q in fit)
                if err < tgt and (best is None or n * cpp < best["N"] * best["cpp"]):
                    best = dict(N=n, cpp=cpp, predicted_error_pct=err, cpu_s=c * n * cpp)
        out[f"{tgt:g}%"] = best
    return out


def _plot_trade(res, quick):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, len(res), figsize=(4.2 * len(res), 7), squeeze=False)
    for j, block in enumerate(res):
        rows = block["rows"]
        Ns = sorted({r["N"] for r in rows})
        for i, q in enumerate(("T", "eta")):
            ax = axes[i, j]
            for N in Ns:
                rr = sorted([r for r in rows if r["N"] == N], key=lambda r: r["cpu_s"])
                x = [r["cpu_s"] for r in rr]
                ax.loglog(x, [r[q + "_total_%"] for r in rr], "o-", label=f"N={N} total")
                ax.loglog(x, [max(abs(r[q + "_sys_%"]), 1e-3) for r in rr], "x:", color=
                          ax.lines[-1].get_color(), alpha=0.6)
                for r in rr:
                    ax.annotate(f"{r['cpp']}", (r["cpu_s"], r[q + "_total_%"]), fontsize=6,
                                xytext=(2, 2), textcoords="offset points")
            for tgt in (1, 5):
                ax.axhline(tgt, color="k", lw=0.5, ls="--")
            ax.set_xlabel("CPU seconds per run (1 core)")
            ax.set_ylabel(f"relative error of {q}* [%]")
            ax.set_title(f"{block['point']['name']}: {q}*", fontsize=9)
            ax.legend(fontsize=6, title="o total, x |systematic|; labels: coll/particle",
                      title_fontsize=6)
    fig.tight_layout()
    _savefig(fig, "bench_dsmc_trade" + ("_quick" if quick else ""))
    plt.close(fig)


# ============================================================================ 4. HCS
def bench_hcs(quick):
    N, cpp, seeds = (30_000, 15, (0, 1)) if quick else (100_000, 20, (0, 1, 2, 3))
    e = 0.8
    zr, a2s = [], []
    for s in seeds:
        c = dsmc.run_cooling(e, e, n_particles=N, collisions_per_particle=cpp, seed=s)
        k = len(c.zeta) // 4  # after ~5 collisions per particle: the HCS has formed
        zr.append(float(np.mean(c.zeta[k:] / dsmc.zeta_theory(e, e, c.T_mid[k:]))))
        a2s.append(float(np.mean(c.a2[1:][k:])))
        T_haff_end = float(c.T[-1] / c.haff()[-1])
    a2_sonine = 16 * (1 - e) * (1 - 2 * e * e) / (81 - 17 * e + 30 * e * e * (1 - e))
    out = dict(e=e, N=N, cpp=cpp, seeds=list(seeds),
               zeta_over_maxwell=float(np.mean(zr)),
               zeta_over_maxwell_err=float(np.std(zr, ddof=1) / math.sqrt(len(zr))),
               a2=float(np.mean(a2s)), a2_err=float(np.std(a2s, ddof=1) / math.sqrt(len(a2s))),
               a2_sonine=a2_sonine, zeta_sonine_factor=1 + 3 * a2_sonine / 16,
               T_over_haff_end=T_haff_end, T_end_over_T0=float(c.T[-1] / c.T0))
    # step law: fraction above and ζ along the cooling curve through T ~ v_c²
    c = dsmc.run_cooling(0.8, 0.99, n_particles=N, collisions_per_particle=2 * cpp, seed=0)
    k = len(c.zeta) // 10
    out["step"] = dict(
        e1=0.8, e2=0.99, T_range=[float(c.T[k]), float(c.T[-1])],
        zeta_over_theory=float(np.mean(c.zeta[k:] / dsmc.zeta_theory(0.8, 0.99, c.T_mid[k:]))),
        fraction_above_over_maxwell=float(np.nansum(c.fraction_above[k:] * c.collision_frequency[k:])
                                          / np.sum(np.exp(-1 / (4 * c.T_mid[k:]))
                                                   * c.collision_frequency[k:])))
    print(f"\n## homogeneous cooling e=0.8 (N={N}, cpp={cpp}, {len(seeds)} seeds)\n"
          f"   zeta/zeta_Maxwell = {out['zeta_over_maxwell']:.4f} ± {out['zeta_over_maxwell_err']:.4f}"
          f" (Sonine 1+3a2/16 = {out['zeta_sonine_factor']:.4f})\n"
          f"   a2 = {out['a2']:.4f} ± {out['a2_err']:.4f} (first Sonine approximation "
          f"{a2_sonine:.4f}); T_end/Haff = {T_haff_end:.4f} at T_end/T0 = {out['T_end_over_T0']:.3g}\n"
          f"   step law (0.8,0.99), T {out['step']['T_range'][0]:.3f} -> "
          f"{out['step']['T_range'][1]:.3f}: zeta/zeta_theory(T) = "
          f"{out['step']['zeta_over_theory']:.4f}, fraction above / exp(-1/4T) = "
          f"{out['step']['fraction_above_over_maxwell']:.4f}")
    return out


# ============================================================================ 5. Grad ratios
def bench_grad(quick):
    N, cpp = (4000, 400) if quick else (10_000, 2000)
    rows = []
    for e in (0.8, 0.9, 0.95):
        r = dsmc.run_shear(e, e, 0.02, n_particles=N, collisions_per_particle=cpp, seed=1)
        ex = r.extra
        nT = N_DENS * r.T
        rows.append(dict(e=e, T=r.T, T_err=r.T_err,
                         T_ratio=ex["ratio_T"], T_ratio_err=ex["ratio_T_err"],
                         eta_ratio=ex["ratio_eta"], eta_ratio_err=ex["ratio_eta_err"],
                         dT_ratio=ex["ratio_dT"], dT_ratio_err=ex["ratio_dT_err"],
                         Pyy_Pzz_over_nT=r.P_yy_minus_P_zz / nT,
                         Pyy_Pzz_over_nT_err=r.P_yy_minus_P_zz_err / nT,
                         zeta_over_maxwell=r.zeta / ex["zeta_theory_at_T"],
                         zeta_over_balance=r.zeta / ex["zeta_balance"],
                         frac_above=r.fraction_above,
                         frac_above_over_maxwell=r.fraction_above / ex["fraction_above_maxwell"],
                         nu_over_maxwell=r.collision_frequency / ex["collision_frequency_maxwell"],
                         a2=ex["a2"], steady=r.steady, flags=",".join(r.flags)))
    # the step law on both branches in the middle of Grad's bistable window
    theory, sshape = _theory()
    if sshape is not None:
        lo, hi = sshape.bistable_window(0.8, 0.99)
        gd = math.sqrt(lo * hi)
        Ts = theory.temperatures_at(0.8, 0.99, gd, phi=PHI)
        Ns, cpps = (4000, 400) if quick else (20_000, 2000)
        for br, T0 in (("lower", float(Ts[0])), ("upper", float(Ts[-1]))):
            r = dsmc.run_shear(0.8, 0.99, gd, n_particles=Ns, collisions_per_particle=cpps,
                               T_init=T0, seed=1)
            ex = r.extra
            nT = N_DENS * r.T
            rows.append(dict(e=f"(0.8,0.99){br}", T=r.T, T_err=r.T_err,
                             T_ratio=ex["ratio_T"], T_ratio_err=ex["ratio_T_err"],
                             eta_ratio=ex["ratio_eta"], eta_ratio_err=ex["ratio_eta_err"],
                             dT_ratio=ex["ratio_dT"], dT_ratio_err=ex["ratio_dT_err"],
                             Pyy_Pzz_over_nT=r.P_yy_minus_P_zz / nT,
                             Pyy_Pzz_over_nT_err=r.P_yy_minus_P_zz_err / nT,
                             zeta_over_maxwell=r.zeta / ex["zeta_theory_at_T"],
                             zeta_over_balance=r.zeta / ex["zeta_balance"],
                             frac_above=r.fraction_above,
                             frac_above_over_maxwell=r.fraction_above
                             / ex["fraction_above_maxwell"],
                             frac_above_over_maxwell_err=r.fraction_above_err
                             / ex["fraction_above_maxwell"],
                             nu_over_maxwell=r.collision_frequency
                             / ex["collision_frequency_maxwell"],
                             a2=ex["a2"], steady=r.steady, flags=",".join(r.flags),
                             gamma_dot=gd, N=Ns, cpp=cpps))
    table(rows, ["e", "T_ratio", "T_ratio_err", "eta_ratio", "eta_ratio_err", "dT_ratio",
                 "dT_ratio_err", "Pyy_Pzz_over_nT", "Pyy_Pzz_over_nT_err", "zeta_over_maxwell",
                 "zeta_over_balance", "frac_above_over_maxwell", "nu_over_maxwell", "a2",
                 "steady"],
          {c: ".4f" for c in ("T_ratio", "T_ratio_err", "eta_ratio", "eta_ratio_err", "dT_ratio",
                              "dT_ratio_err", "Pyy_Pzz_over_nT", "Pyy_Pzz_over_nT_err",
                              "zeta_over_maxwell", "zeta_over_balance",
                              "frac_above_over_maxwell", "nu_over_maxwell", "a2")},
          f"DSMC/Grad: constant e at gamma_dot=0.02 (N={N}, cpp={cpp}); step law mid-window")
    return dict(N=N, cpp=cpp, rows=rows)


# ============================================================================ 6. branches
def bench_branch(quick):
    theory, sshape = _theory()
    if sshape is None:
        print("\n(branch: granshear.theory / sshape not available, skipped)")
        return None
    lo, hi = sshape.bistable_window(0.8, 0.99)
    try:
        from granshear.config import start_temperature
    except ImportError:
        start_temperature = None
    N, cpp = (3000, 800) if quick else (5000, 2000)
    gds = (np.array([0.0128, 0.0138, 0.0143, 0.0150]) if quick else
           np.array([0.0125, 0.0131, 0.0135, 0.0138, 0.0141, 0.0144, 0.0147, 0.0150, 0.0156]))
    rows = []
    for gd in gds:
        Ts = theory.temperatures_at(0.8, 0.99, gd, phi=PHI)
        for br in ("lower", "upper"):
            if start_temperature is not None:
                T0 = float(start_temperature(0.8, 0.99, float(gd), br, phi=PHI)[0])
            else:
                T0 = float(Ts[0] if br == "lower" else Ts[-1])
            r = dsmc.run_shear(0.8, 0.99, float(gd), n_particles=N, collisions_per_particle=cpp,
                               T_init=T0, seed=3, keep_trace=True)
            T = r.extra.pop("trace").T
            rows.append(dict(gamma_dot=float(gd), in_window=bool(lo < gd < hi), start=br,
                             T_start=T0, T_grad_all=",".join(f"{x:.4g}" for x in Ts),
                             T_dsmc=r.T, T_err=r.T_err,
                             T_over_grad=r.T / float(Ts[np.argmin(np.abs(np.log(Ts / r.T)))]),
                             eta=r.eta, eta_over_grad=r.extra.get("ratio_eta"),
                             T_last10pct=float(np.mean(T[-max(1, len(T) // 10):])),
                             steady=r.steady))
    table(rows, ["gamma_dot", "in_window", "start", "T_grad_all", "T_start", "T_dsmc",
                 "T_err", "T_over_grad", "T_last10pct", "eta", "steady"],
          {"gamma_dot": ".5f", "T_over_grad": ".3f"},
          f"(0.80, 0.99) across Grad's bistable window ({lo:.5f}, {hi:.5f}), N={N}, cpp={cpp}")
    return dict(window=[lo, hi], N=N, cpp=cpp, rows=rows)


SECTIONS = {"speed": bench_speed, "dt": bench_dt, "trade": bench_trade, "hcs": bench_hcs,
            "grad": bench_grad, "branch": bench_branch}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small runs (~1-2 min)")
    ap.add_argument("--sections", default=",".join(SECTIONS),
                    help=f"comma-separated subset of {','.join(SECTIONS)}")
    a = ap.parse_args(argv)
    secs = [s.strip() for s in a.sections.split(",") if s.strip()]
    bad = [s for s in secs if s not in SECTIONS]
    if bad:
        ap.error(f"unknown sections {bad}; choose from {list(SECTIONS)}")
    OUT.mkdir(parents=True, exist_ok=True)
    cmd = " ".join([".venv/bin/python", "benchmarks/bench_dsmc.py"] + list(sys.argv[1:]))
    print(f"# {cmd}")
    result = {"command": cmd, "quick": a.quick, "provenance": provenance({"sections": secs},
                                                                          seed=None)}
    print(f"# machine: {result['provenance']['machine']}, numba "
          f"{result['provenance']['versions'].get('numba')}")
    t0 = time.perf_counter()
    for s in secs:
        ts = time.perf_counter()
        result[s] = SECTIONS[s](a.quick)
        result.setdefault("section_seconds", {})[s] = time.perf_counter() - ts
        print(f"   [{s}: {result['section_seconds'][s]:.0f} s]")
    result["total_seconds"] = time.perf_counter() - t0
    name = "bench_dsmc" + ("_quick" if a.quick else "") + (
        "" if secs == list(SECTIONS) else "_" + "_".join(secs))
    write_json(OUT / f"{name}.json", result)
    print(f"\n# total {result['total_seconds']:.0f} s; wrote {OUT / (name + '.json')}")


if __name__ == "__main__":
    main()
