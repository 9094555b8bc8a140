"""EDMD at the extremes: a short report of what the engine does at the edges of its range.

    taskset -c 0 .venv/bin/python benchmarks/extremes_edmd.py            # ~4-5 min, one core
    taskset -c 0 .venv/bin/python benchmarks/extremes_edmd.py --quick    # < 1 min (smaller runs)

Every case runs in a forked child with a timeout (a hang is reported as TIMEOUT, never waited on).
Each case ends in one of:

* ``ok``             steady, homogeneous, finite, and within the stated physical band of its
                     reference (Grad with chi, DSMC with chi, or an exact invariant);
* ``flagged``        not steady / inhomogeneous / error not converged - reported, not silent;
* ``error``          a clear exception (type and message recorded);
* ``BAD``            silent failure: NaN without flags, steady=True outside the band, a hang,
                     an invariant broken. The script exits 1 if any case is BAD.

Bands (all relative):
* near-elastic (e -> 1) against Grad with chi: 3% (Grad vs Navier-Stokes/Chapman-Enskog at
  gamma_dot/nu ~ 0.03: first Sonine correction to eta ~1.6%, chi, O(phi) collisional transfer)
  + 3 sigma_eff, sigma_eff = max(reported err, sqrt(2/(3N)) sqrt(2 tau / cpp_steady)) with
  tau = 1/(1-e^2) collisions per particle: the temperature mode of N particles relaxes that slowly,
  so reported block errors of short runs are not trusted;
* against DSMC run with chi = chi_CS(phi) (Boltzmann-Enskog without collisional transfer): 7% +
  3 sigma: at phi = 0.01 Enskog collisional transfer raises eta by ~3% and T ~ eta by ~3-5%.

Writes benchmarks/out/extremes_edmd[_quick].json.
"""
from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import platform
import sys
import time
import traceback
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"
PHI = 0.01


# ============================================================================ harness
def _child(fn, kw, conn):
    try:
        out = fn(**kw)
        conn.send(("ok", out))
    except BaseException as exc:  # noqa: BLE001 - everything is reported
        conn.send(("exc", dict(type=type(exc).__name__, message=str(exc),
                               traceback=traceback.format_exc(limit=3))))
    finally:
        conn.close()


def run_with_timeout(fn, timeout, **kw):
    """fn(**kw) in a forked child; ('ok', value) | ('exc', info) | ('timeout', None)."""
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    p = ctx.Process(target=_child, args=(fn, kw, child))
    c0 = time.perf_counter()
    p.start()
    child.close()
    if parent.poll(timeout):
        status, val = parent.recv()
        p.join(10)
    else:
        status, val = "timeout", None
        p.kill()
        p.join()
    return status, val, time.perf_counter() - c0


def summarise(r) -> dict:
    x = r.extra
    return dict(T=r.T, T_err=r.T_err, eta=r.eta, eta_err=r.eta_err, dT=r.dT, steady=bool(r.steady),
                homogeneous=r.homogeneous, flags=list(r.flags), n_particles=r.n_particles,
                n_collisions=int(r.n_collisions), n_collisions_steady=int(r.n_collisions_steady),
                t_total=r.t_total, t_transient=r.t_transient, zeta=r.zeta, zeta_err=r.zeta_err,
                zeta_balance=x.get("zeta_balance"), ratio_T_chi=x.get("ratio_T_chi"),
                ratio_eta_chi=x.get("ratio_eta_chi"), grad_chi=x.get("grad_chi"),
                strain_total=x.get("strain_total"), series_summary=x.get("series_summary"),
                cps=x.get("collisions_per_second"), wall_seconds=r.wall_seconds,
                cpu_seconds=time.process_time())


def md(e1, e2, gamma_dot, N, cpp, T_init=None, seed=0, keep_series=False):
    from granshear.edmd import run_shear
    c0 = time.process_time()
    r = run_shear(e1, e2, gamma_dot, n_particles=N, collisions_per_particle=cpp, phi=PHI,
                  T_init=T_init, seed=seed, log_every=1e9, keep_series=keep_series)
    s = summarise(r)
    s["cpu_seconds"] = time.process_time() - c0
    if keep_series:
        s["series_T"] = r.extra["series"]["T"]
        s["series_dt"] = r.extra["series"]["dt"]
    return s


def dsmc_ref(e1, e2, gamma_dot, N, cpp, seed=0):
    from granshear import dsmc
    from granshear.edmd import chi_cs
    r = dsmc.run_shear(e1, e2, gamma_dot, n_particles=N, collisions_per_particle=cpp, phi=PHI,
                       seed=seed, chi=chi_cs(PHI), log_every=1e9)
    return dict(T=r.T, T_err=r.T_err, eta=r.eta, eta_err=r.eta_err, steady=bool(r.steady),
                flags=list(r.flags))


def silent_nan(s) -> bool:
    bad = not (np.isfinite(s["T"]) and (np.isfinite(s["eta"]) or s.get("gamma_dot") == 0))
    return bool(bad and s["steady"])


def classify(s, checks) -> tuple[str, str]:
    """checks: list of (name, rel_dev, band). Returns (outcome, note)."""
    if silent_nan(s):
        return "BAD", "NaN reported as steady"
    if not np.isfinite(s["T"]) and not s["flags"]:
        return "BAD", "NaN without a flag"
    if not s["steady"]:
        return "flagged", "not steady: " + ",".join(f for f in s["flags"] if "steady" in f
                                                    or "drift" in f or "too_few" in f)
    if s["homogeneous"] is False:
        return "flagged", "inhomogeneous: " + ",".join(f for f in s["flags"] if "inhom" in f)
    out = [f"{n} {d:+.1%} (band {b:.1%})" for n, d, b in checks]
    if any(abs(d) > b for _, d, b in checks):
        return "BAD", "steady but outside band: " + "; ".join(out)
    return "ok", "; ".join(out)


def near_elastic_band(s, e, model=0.03):
    floor = slow_mode_floor(s, e)
    bT = model + 3 * max(s["T_err"] / s["T"], floor)
    bE = 2 * model + 3 * max(s["eta_err"] / s["eta"], floor)
    return bT, bE


# ============================================================================ cases
def case_near_elastic(quick):
    from granshear import theory
    rows = []
    T1 = float(theory.temperatures_at(0.999, 0.999, 0.02, PHI)[0])
    cpp_long = 1500 if quick else 4000
    N = 250 if quick else 500
    runs = [
        ("e=0.999 cold start T_grad/4, cpp=300", (0.999, 0.999, 0.02, 250, 300, T1 / 4)),
        ("e=0.999 cold start T_grad/4, cpp=1000", (0.999, 0.999, 0.02, 250, 1000, T1 / 4)),
        (f"e=0.999 from Grad T, N={N} cpp={cpp_long}", (0.999, 0.999, 0.02, N, cpp_long, None)),
        (f"(0.8,0.999) gd=0.02 from Grad T, N={N} cpp={cpp_long}",
         (0.8, 0.999, 0.02, N, cpp_long, None)),
    ]
    for name, (e1, e2, gd, n, cpp, T0) in runs:
        st, s, w = run_with_timeout(md, 300, e1=e1, e2=e2, gamma_dot=gd, N=n, cpp=cpp, T_init=T0)
        rows.append(finish(name, st, s, w, lambda s, e2=e2: ne_checks(s, e2)))
    return rows


def ne_checks(s, e):
    bT, bE = near_elastic_band(s, e)
    return [("T/Grad_chi", s["ratio_T_chi"] - 1, bT), ("eta/Grad_chi", s["ratio_eta_chi"] - 1, bE)]


def slow_mode_floor(s, e):
    """Relative error floor of a run-mean T (or eta) from the slow temperature mode: N particles
    fluctuate by sqrt(2/(3N)), correlated over tau = 1/(1-e^2) collisions per particle."""
    cpp_st = max(s["n_collisions_steady"] / s["n_particles"], 1.0)
    tau = 1.0 / (1.0 - min(e, 0.9999) ** 2)
    return math.sqrt(2.0 / (3.0 * s["n_particles"])) * math.sqrt(min(1.0, 2.0 * tau / cpp_st))


def dsmc_checks(s, ref, e_max, band=0.07):
    out = []
    fl = slow_mode_floor(s, e_max)
    for q in ("T", "eta"):
        sig = math.hypot(max(s[q + "_err"] / s[q], fl), ref[q + "_err"] / ref[q])
        out.append((f"{q}/DSMC_chi", s[q] / ref[q] - 1, band + 3 * sig))
    return out


def finish(name, st, s, wall, checks_fn):
    if st == "timeout":
        return dict(case=name, outcome="BAD", note="TIMEOUT (hang)", wall=wall)
    if st == "exc":
        return dict(case=name, outcome="error", note=f"{s['type']}: {s['message']}", wall=wall)
    checks = checks_fn(s) if s["steady"] else []
    oc, note = classify(s, checks)
    return dict(case=name, outcome=oc, note=note, wall=wall, result=s)


def case_strong_dissipation(quick):
    rows = []
    ref = dsmc_ref(0.5, 0.5, 0.02, 2000, 500 if quick else 1000)
    for N, cpp in ([(1000, 200)] if quick else [(1000, 300), (10000, 100)]):
        st, s, w = run_with_timeout(md, 300, e1=0.5, e2=0.5, gamma_dot=0.02, N=N, cpp=cpp)
        rows.append(finish(f"e=0.5 gd=0.02 N={N} cpp={cpp} (vs DSMC_chi T={ref['T']:.4g})", st,
                           s, w, lambda s: dsmc_checks(s, ref, 0.5)))
    for e in (0.2, 0.1):
        st, s, w = run_with_timeout(md, 120, e1=e, e2=e, gamma_dot=0.02, N=250, cpp=300)
        rows.append(finish(f"e={e} gd=0.02 N=250 cpp=300 (collapse risk; no reference)", st, s,
                           w, lambda s: [("zeta/zeta_balance", s["zeta"] / s["zeta_balance"] - 1,
                                          0.05)]))
    return rows


def case_gamma_extremes(quick):
    rows = []
    N, cpp = (250, 300) if quick else (1000, 800)
    for e1, e2, gd in ((0.99, 0.80, 0.001), (0.99, 0.80, 0.1), (0.80, 0.95, 0.003),
                       (0.80, 0.95, 0.1)):
        ref = dsmc_ref(e1, e2, gd, 2000, 3000 if gd < 0.01 else 1000)
        st, s, w = run_with_timeout(md, 300, e1=e1, e2=e2, gamma_dot=gd, N=N, cpp=cpp)
        tag = f"({e1},{e2}) gd={gd} N={N} cpp={cpp} (DSMC_chi T={ref['T']:.4g}" + \
            ("" if ref["steady"] else ", DSMC not steady") + ")"
        rows.append(finish(tag, st, s, w, lambda s, ref=ref, e=max(e1, e2): dsmc_checks(s, ref, e)))
    return rows


def long_run(N, cpp):
    s = md(0.8, 0.8, 0.02, N, cpp, keep_series=True)
    T, dt = np.array(s.pop("series_T")), np.array(s.pop("series_dt"))
    i0 = len(T) - int(round(s["n_collisions_steady"] / s["n_collisions"] * len(T)))
    tail = T[i0:]
    h = len(tail) // 2
    s["T_first_half"], s["T_second_half"] = float(tail[:h].mean()), float(tail[h:].mean())
    s["sample_dt_spread"] = float(dt.max() - dt.min())
    return s


def elastic_conservation(N, n_coll):
    from granshear.edmd import System
    s = System(N, phi=PHI, gamma_dot=0.0, e1=1.0, e2=1.0, T_init=1.0, seed=3)
    E0, P0 = s.kinetic_energy(), s.momentum()
    c0 = time.process_time()
    s.run(n_collisions=n_coll)
    return dict(n_collisions=s.n_collisions, dE_rel=abs(s.kinetic_energy() / E0 - 1),
                dP=float(np.abs(s.momentum() - P0).max()), min_distance=s.min_distance(),
                t_total=s.time, cpu_seconds=time.process_time() - c0,
                finite=bool(np.isfinite(s.positions()).all()))


def case_long(quick):
    rows = []
    N, cpp = (1000, 1000) if quick else (1000, 15000)
    st, s, w = run_with_timeout(long_run, 900, N=N, cpp=cpp)
    name = f"long run (0.8,0.8) gd=0.02 N={N}, {N * cpp:.2g} collisions"
    if st != "ok":
        rows.append(finish(name, st, s, w, None))
    else:
        bal = s["zeta"] / s["zeta_balance"] - 1
        halves = (s["T_second_half"] - s["T_first_half"]) / s["T"]
        sig = 2 * s["T_err"] / s["T"] * math.sqrt(2)     # two halves, each ~sqrt(2) x the error
        checks = [("zeta/zeta_balance", bal, 0.01 + 3 * s["zeta_err"] / s["zeta"]),
                  ("T 2nd half / 1st half", halves, 3 * sig + 1e-3)]
        oc, note = classify(s, checks)
        rows.append(dict(case=name, outcome=oc, note=note, wall=w, result=s))
    n_el = 200_000 if quick else 5_000_000
    st, s, w = run_with_timeout(elastic_conservation, 600, N=1000, n_coll=n_el)
    name = f"elastic gd=0, N=1000, {n_el:.2g} collisions: energy/momentum/overlap"
    if st != "ok":
        rows.append(finish(name, st, s, w, None))
    else:
        ok = s["dE_rel"] < 1e-9 and s["dP"] < 1e-8 and s["min_distance"] > 1 - 1e-9 and s["finite"]
        rows.append(dict(case=name, outcome="ok" if ok else "BAD",
                         note=f"|dE/E|={s['dE_rel']:.1e} |dP|={s['dP']:.1e} "
                              f"min_dist={s['min_distance']:.12f}", wall=w, result=s))
    return rows


def free_streaming_strain(strain, gamma_dot=1.0, chunk=None):
    """4 particles, no peculiar velocity, z-separated (no collision possible), sheared: every
    particle moves exactly with the flow u = gamma_dot*(y - L/2) along x (the engine's frame has
    the mid-plane at rest). One epoch (T = 0: chunk_dt is infinite)."""
    from granshear.edmd import System
    L = 20.0
    pos = np.array([[1.0, 0.6, 2.0], [5.0, 1.1, 7.0], [9.0, 1.7, 12.0], [13.0, 2.3, 17.0]])
    vel = np.zeros_like(pos)
    u = gamma_dot * (pos[:, 1] - 0.5 * L)
    vel[:, 0] = u
    s = System(4, gamma_dot=gamma_dot, e1=1.0, e2=1.0, box=L, positions=pos, velocities=vel,
               cell_size=4.0)
    c0 = time.process_time()
    if chunk is None:
        s.run(t=strain / gamma_dot)
    else:
        for _ in range(int(round(strain / gamma_dot / chunk))):
            s.run(t=chunk)
    p = s.positions()
    xexp = np.mod(pos[:, 0] + u * s.time, L)
    dx = np.abs(p[:, 0] - xexp)
    dx = np.minimum(dx, L - dx)
    return dict(strain=s.strain, strain_periods=s.strain_periods, offset=s.offset, L=L,
                t=s.time, n_collisions=s.n_collisions, finite=bool(np.isfinite(p).all()),
                in_box=bool(((p >= 0) & (p < L)).all()), max_dx=float(dx.max()),
                max_dy=float(np.abs(p[:, 1:] - pos[:, 1:]).max()),
                max_dv=float(np.abs(s.velocities() - vel).max()),
                cpu_seconds=time.process_time() - c0)


def initial_strain_equivalence(periods=10 ** 7, frac=0.25, n_coll=20000):
    """A sheared inelastic run started at strain (periods, frac) must be bit-identical to one at
    strain frac: the whole periods are bookkeeping only."""
    from granshear.edmd import System
    a = System(250, gamma_dot=0.02, e1=0.8, e2=0.99, T_init=0.1, seed=5, strain=frac)
    b = System(250, gamma_dot=0.02, e1=0.8, e2=0.99, T_init=0.1, seed=5, strain=(periods, frac))
    c = System(250, gamma_dot=0.02, e1=0.8, e2=0.99, T_init=0.1, seed=5,
               strain=float(periods) + frac)
    for s in (a, b, c):
        s.run(n_collisions=n_coll)
    return dict(same_b=bool(np.array_equal(a.positions(), b.positions())
                            and np.array_equal(a.velocities(), b.velocities())),
                same_c=bool(np.array_equal(a.positions(), c.positions())
                            and np.array_equal(a.velocities(), c.velocities())),
                strain_a=a.strain, strain_b=b.strain, strain_c=c.strain,
                offset_b=b.offset, L=b.L, offset_in_box=bool(0 <= b.offset < b.L))


def case_strain(quick):
    rows = []
    S = 1e5 if quick else 1e7
    # one epoch: the clock runs to t = S (the engine rebases only between chunks; T = 0 makes
    # System.run's chunk infinite); chunked: epochs of 100 time units, as in normal runs
    for chunk, tol in ((None, 1e-3), (100.0, 1e-6)):
        st, s, w = run_with_timeout(free_streaming_strain, 600, strain=S, chunk=chunk)
        name = (f"free streaming to strain {S:.0e}, "
                + ("one epoch" if chunk is None else f"epochs of {chunk:g}"))
        if st != "ok":
            rows.append(finish(name, st, s, w, None))
            continue
        ok = (s["finite"] and s["in_box"] and 0 <= s["offset"] < s["L"]
              and s["n_collisions"] == 0 and s["max_dx"] < tol and s["max_dv"] == 0.0
              and s["max_dy"] == 0.0 and abs(s["strain"] - S) < 1e-9 * S)
        rows.append(dict(case=name, outcome="ok" if ok else "BAD",
                         note=f"strain={s['strain']:.12g} offset={s['offset']:.6g} in "
                              f"[0,{s['L']:g}), max|x - exact|={s['max_dx']:.1e} (tol {tol:g}), "
                              f"max|dv|={s['max_dv']:.0e}, cpu {s['cpu_seconds']:.1f} s",
                         wall=w, result=s))
    st, s, w = run_with_timeout(initial_strain_equivalence, 120)
    name = "initial strain (1e7 periods + 0.25) == strain 0.25, bit for bit"
    if st != "ok":
        rows.append(finish(name, st, s, w, None))
    else:
        ok = s["same_b"] and s["same_c"] and s["offset_in_box"]
        rows.append(dict(case=name, outcome="ok" if ok else "BAD",
                         note=f"tuple: {s['same_b']}, float: {s['same_c']}, strain={s['strain_b']:.10g}",
                         wall=w, result=s))
    return rows


def case_N(quick):
    rows = []
    from granshear import theory
    Tg = float(theory.temperatures_at(0.8, 0.8, 0.02, PHI)[0])
    Ns = [(2, 10), (3, 300), (10, 300), (100, 300), (10 ** 4, 20)] + \
        ([] if quick else [(10 ** 5, 10)])
    for N, cpp in Ns:
        st, s, w = run_with_timeout(md, 300, e1=0.8, e2=0.8, gamma_dot=0.02, N=N, cpp=cpp,
                                    T_init=Tg)
        # reference: the N = 4000 long run of bench_trade_md (T = 0.1180, eta = 0.0503 at this
        # point is checked there); here only: finite, flagged when short, and within 10% of
        # Grad_chi x 0.953 (the MD/Grad ratio at N >= 1000) for N >= 100 (small boxes L < lambda
        # are a different, Knudsen, regime: reported, no band)
        def chk(s, N=N):
            if N < 100:
                return [("T/Grad_chi (no band: L < few mean free paths)",
                         s["ratio_T_chi"] - 1, math.inf)]
            return [("T/(0.953 Grad_chi)", s["ratio_T_chi"] / 0.953 - 1, 0.10)]
        rows.append(finish(f"N={N} (0.8,0.8) gd=0.02 cpp={cpp}", st, s, w, chk))
    return rows


CASES = [("near_elastic", case_near_elastic), ("strong_dissipation", case_strong_dissipation),
         ("gamma_dot_extremes", case_gamma_extremes), ("huge_strain", case_strain),
         ("N_range", case_N), ("long_run", case_long)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", default="", help="comma-separated case group names")
    args = ap.parse_args()
    from granshear.edmd import run_shear
    from granshear.io import git_commit, package_versions, write_json
    run_shear(0.8, 0.8, 0.02, n_particles=250, collisions_per_particle=4, log_every=1e9)  # compile
    tag = "_quick" if args.quick else ""
    out = dict(description="EDMD at the extremes (benchmarks/extremes_edmd.py docstring)",
               command=" ".join([sys.executable] + sys.argv), versions=package_versions(),
               git=git_commit(), machine=dict(platform=platform.platform(), cpus=os.cpu_count(),
                                              affinity=sorted(os.sched_getaffinity(0))),
               rows=[])
    c0 = time.perf_counter()
    only = set(filter(None, args.only.split(",")))
    for gname, fn in CASES:
        if only and gname not in only:
            continue
        for row in fn(args.quick):
            row["group"] = gname
            out["rows"].append(row)
            print(f"[{row['outcome']:7s}] {row['case']}  ({row['wall']:.1f} s)\n          "
                  f"{row['note']}", flush=True)
        out["wall_seconds"] = time.perf_counter() - c0
        write_json(OUT / f"extremes_edmd{tag}.json", out)
    nbad = sum(r["outcome"] == "BAD" for r in out["rows"])
    print(f"\n{len(out['rows'])} cases, {nbad} BAD; wall {out['wall_seconds']:.0f} s; wrote "
          f"{OUT / f'extremes_edmd{tag}.json'}")
    return 1 if nbad else 0


if __name__ == "__main__":
    sys.exit(main())
