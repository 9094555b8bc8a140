"""Stress-controlled runs and shear-rate ramps (granshear.control) for (e1, e2) = (0.80, 0.99):

    taskset -c 1 nice .venv/bin/python benchmarks/bench_stress.py            # full (~30 min, 1 core)
    taskset -c 1 nice .venv/bin/python benchmarks/bench_stress.py --quick    # ~3 min
    ... --only overhead,middle                                               # some sections

Sections (each written to benchmarks/out/stress[_quick].json as soon as it is done):

* ``linear``: the controller in the linearised moment equations (control.controlled_stability):
  leading eigenvalue against the ideal stress control's, per branch and tau_nu.
* ``overhead``: EDMD run_stress against run_shear at the same state, same N, same collision
  budget, alternately on the same core (reference: run_shear); wall seconds per collision ratio,
  and the rebuild time the run itself measured.
* ``middle``: the middle branch from both outer branches (T_init and gamma_dot_init of the lower
  and of the upper Grad branch at gamma_dot* = 0.0143), EDMD and DSMC, against Grad's state at the
  same stress; and a second middle stress from the lower start (a negative slope dgamma_dot/dsigma
  between the two is the middle branch's signature).
* ``unbiased``: run_shear at gamma_dot_0 on the lower and upper branches, then run_stress at that
  run's sigma_0 = -P_xy: gamma_dot, T, eta compared, z = difference / combined error, where the
  combined error includes sigma_0's own error carried along Grad's local slopes.
* ``homogeneity``: the density and peculiar-velocity profiles along y of EDMD stress runs on the
  middle branch for N = 1000, 4000, 16000 (box sides 37.4, 59.4, 94.3 d).
* ``ramps``: run_ramp (log ramp 0.012 <-> 0.0165) with both engines against dynamics.ramp.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from granshear import control, dsmc, edmd, theory
from granshear.io import provenance, read_json, write_json

E1, E2, PHI = 0.80, 0.99, 0.01
GD_START = 0.0143          # the outer-branch starts for the middle branch
T_MID = (0.25, 0.35)       # Grad middle-branch temperatures whose stresses are imposed


def sigma_at(T):
    return -float(theory.steady_state(E1, E2, T, PHI).P_xy)


def roots(gd):
    return np.sort(np.asarray(theory.temperatures_at(E1, E2, gd, PHI), dtype=float))


def slopes(T):
    """d ln sigma, d ln gamma_dot, d ln eta per d ln T on Grad's curve at T (central difference)."""
    h = 1e-5
    a = theory.steady_state(E1, E2, T * math.exp(-h), PHI)
    b = theory.steady_state(E1, E2, T * math.exp(h), PHI)
    d = {q: (math.log(abs(float(getattr(b, q)))) - math.log(abs(float(getattr(a, q))))) / (2 * h)
         for q in ("P_xy", "gamma_dot", "eta")}
    return d["P_xy"], d["gamma_dot"], d["eta"]


def summary(r, stress=False):
    d = dict(T=r.T, T_err=r.T_err, eta=r.eta, eta_err=r.eta_err, gamma_dot=r.gamma_dot,
             sigma=-r.P_xy, sigma_err=r.P_xy_err, steady=r.steady, homogeneous=r.homogeneous,
             n_particles=r.n_particles, n_collisions=r.n_collisions, wall_seconds=r.wall_seconds,
             flags=r.flags)
    if stress:
        d.update(gamma_dot_err=r.gamma_dot_err, sigma_target=r.sigma,
                 grad_at_sigma=r.extra.get("grad_at_sigma"),
                 grad_at_sigma_chi=r.extra.get("grad_at_sigma_chi"),
                 n_rebuilds=r.extra.get("n_rebuilds"), rebuild_fraction=r.extra.get("rebuild_fraction"))
    if r.engine == "edmd" and "profiles" in r.extra:
        p = r.extra["profiles"]
        d["profiles"] = {k: p.get(k) for k in ("y_centres_over_L", "density", "density_err",
                                               "u_peculiar", "u_peculiar_err", "z_density_max",
                                               "z_velocity_max", "u_peculiar_over_sqrtT_max")}
        d["box_L"] = r.extra.get("box_L")
    return d


def sec_linear(q):
    rows = []
    for T in (0.08, 0.131, 0.25, 0.4, 0.7):
        br = "lower" if T < 0.1456 else ("middle" if T < 0.5269 else "upper")
        ideal = complex(theory.stability(E1, E2, T, control="stress", phi=PHI)[0])
        rate = complex(theory.stability(E1, E2, T, control="rate", phi=PHI)[0])
        row = dict(T=T, branch=br, nu=float(theory.nu(E1, E2, T, PHI)), ideal_stress=[ideal.real, ideal.imag],
                   rate_control=[rate.real, rate.imag], controlled={})
        for tn in (0.5, 1.0, 2.0, 4.0, 8.0, 16.0):
            lam = control.controlled_stability(E1, E2, T, tn, PHI)
            row["controlled"][str(tn)] = [[float(x.real), float(x.imag)] for x in lam]
        rows.append(row)
        lead = {tn: v[0] for tn, v in row["controlled"].items()}
        print(f"T*={T:<6} {br:7s} ideal {ideal.real:+.2e}  rate {rate.real:+.2e}  " +
              "  ".join(f"tau_nu={tn}: {v[0]:+.2e}{v[1]:+.1e}i" for tn, v in lead.items()))
    return rows


def sec_overhead(q):
    N = 1000
    cpp = 100 if q else 300
    sig = sigma_at(T_MID[0])
    Tl = float(roots(GD_START)[0])
    out = []
    for rep in range(2 if q else 4):
        a = edmd.run_shear(E1, E2, GD_START, n_particles=N, collisions_per_particle=cpp, phi=PHI,
                           T_init=Tl, seed=rep)
        b = edmd.run_stress(E1, E2, sig, n_particles=N, collisions_per_particle=cpp, phi=PHI,
                            T_init=Tl, gamma_dot_init=GD_START, seed=rep)
        ra = a.wall_seconds / a.n_collisions
        rb = b.wall_seconds / b.n_collisions
        out.append(dict(rep=rep, shear_us_per_collision=ra * 1e6, stress_us_per_collision=rb * 1e6,
                        ratio=rb / ra, n_rebuilds=b.extra["n_rebuilds"],
                        rebuild_fraction=b.extra["rebuild_fraction"],
                        rebuilds_per_particle_collision=b.extra["n_rebuilds"] / (b.n_collisions / N)))
        print(f"overhead N={N}: stress/shear wall per collision = {rb / ra:.3f} "
              f"(rebuilds {b.extra['n_rebuilds']}, {100 * b.extra['rebuild_fraction']:.1f}% of the "
              f"stress run's wall time)")
    # the rebuild itself against collisions, per N
    from granshear.edmd.shear import rebuilt_at_rate
    per_n = []
    for n in ((1000, 4000) if q else (1000, 4000, 16000)):
        s = edmd.System(n, phi=PHI, gamma_dot=GD_START, e1=E1, e2=E2, T_init=Tl, seed=1)
        s.run(n_collisions=2 * n)
        s.sync()
        t = time.perf_counter()
        for i in range(10):
            s = rebuilt_at_rate(s, GD_START * (1.0 + 1e-3 * (i % 2)))
        tr = (time.perf_counter() - t) / 10
        t = time.perf_counter()
        s.run(n_collisions=n)
        tc = (time.perf_counter() - t) / n
        per_n.append(dict(N=n, rebuild_in_collisions_per_particle=tr / tc / n))
        print(f"  N={n}: one rebuild costs {tr / tc / n:.3f} collisions per particle")
    return dict(pairs=out, rebuild_cost=per_n, reference="edmd.run_shear, same N, cpp, core")


def sec_middle(q):
    Ne, ce = (500, 600) if q else (1000, 3000)
    Nd, cd = (2000, 300) if q else (10000, 1500)
    r = roots(GD_START)
    starts = {"lower": float(r[0]), "upper": float(r[-1])}
    out = []
    for T_grad in T_MID[:1] if q else T_MID:
        sig = sigma_at(T_grad)
        for start, T0 in starts.items():
            if T_grad != T_MID[0] and start == "upper":
                continue
            for eng, mod, N, cpp in (("edmd", edmd, Ne, ce), ("dsmc", dsmc, Nd, cd)):
                res = mod.run_stress(E1, E2, sig, n_particles=N, collisions_per_particle=cpp,
                                     phi=PHI, T_init=T0, gamma_dot_init=GD_START, seed=3)
                d = summary(res, True)
                d.update(engine=eng, start=start, T_grad=T_grad, sigma=sig)
                out.append(d)
                g = d["grad_at_sigma_chi"] if eng == "edmd" else d["grad_at_sigma"]
                print(f"middle {eng} sigma={sig:.6g} from {start}: gd={res.gamma_dot:.5g}"
                      f"+-{res.gamma_dot_err:.2g} T={res.T:.4g}+-{res.T_err:.2g} "
                      f"eta={res.eta:.4g}+-{res.eta_err:.2g}; /Grad T {g['ratio_T']:.3f}"
                      f"+-{g['ratio_T_err']:.3f} gd {g['ratio_gamma_dot']:.3f}"
                      f"+-{g['ratio_gamma_dot_err']:.3f} eta {g['ratio_eta']:.3f}"
                      f"+-{g['ratio_eta_err']:.3f} steady={res.steady} flags={res.flags}")
    return out


def sec_unbiased(q):
    Ne, ce = (500, 600) if q else (1000, 2500)
    Nd, cd = (2000, 300) if q else (10000, 1000)
    pts = {"lower": 0.0125, "upper": 0.0155}
    out = []
    for br, gd in pts.items():
        T0 = float(roots(gd)[0] if br == "lower" else roots(gd)[-1])
        for eng, mod, N, cpp in (("edmd", edmd, Ne, ce), ("dsmc", dsmc, Nd, cd)):
            a = mod.run_shear(E1, E2, gd, n_particles=N, collisions_per_particle=cpp, phi=PHI,
                              T_init=T0, seed=5)
            sig0, sig0_err = -a.P_xy, a.P_xy_err
            b = mod.run_stress(E1, E2, sig0, n_particles=N, collisions_per_particle=cpp, phi=PHI,
                               T_init=T0, gamma_dot_init=gd, seed=6)
            ss, sg, se = slopes(a.T)
            rel = sig0_err / sig0                     # carried to each quantity at fixed sigma
            row = dict(engine=eng, branch=br, gamma_dot_0=gd, sigma_0=sig0, sigma_0_err=sig0_err,
                       shear=summary(a), stress=summary(b, True), z={})
            for qn, x_a, e_a, x_b, e_b, s_q in (
                    ("gamma_dot", gd, 0.0, b.gamma_dot, b.gamma_dot_err, sg),
                    ("T", a.T, a.T_err, b.T, b.T_err, 1.0),
                    ("eta", a.eta, a.eta_err, b.eta, b.eta_err, se)):
                prop = abs(x_a * rel * s_q / ss)
                err = math.sqrt(e_a ** 2 + e_b ** 2 + prop ** 2)
                row["z"][qn] = dict(shear=x_a, stress=x_b, diff_rel=x_b / x_a - 1.0,
                                    combined_err_rel=err / abs(x_a), z=(x_b - x_a) / err)
            out.append(row)
            print(f"unbiased {eng} {br} gd0={gd}: " + "  ".join(
                f"{k}: {v['stress']:.5g} vs {v['shear']:.5g} ({100 * v['diff_rel']:+.2f}% "
                f"+-{100 * v['combined_err_rel']:.2f}%, z={v['z']:+.2f})" for k, v in row["z"].items()))
    return out


def sec_homogeneity(q):
    sizes = ((500, 400), (2000, 200)) if q else ((1000, 2000), (4000, 800), (16000, 300))
    sig = sigma_at(T_MID[0])
    out = []
    for N, cpp in sizes:       # started on Grad's state at sigma (the shortest transient)
        r = edmd.run_stress(E1, E2, sig, n_particles=N, collisions_per_particle=cpp, phi=PHI,
                            seed=7)
        d = summary(r, True)
        out.append(d)
        p = d["profiles"]
        print(f"homogeneity N={N} L={d['box_L']:.1f}: homogeneous={r.homogeneous} "
              f"z_density_max={p['z_density_max']:.2f} z_velocity_max={p['z_velocity_max']:.2f} "
              f"|u|/sqrt(T) max={p['u_peculiar_over_sqrtT_max']:.3f} density min/max "
              f"{min(p['density']):.3f}/{max(p['density']):.3f}; gd={r.gamma_dot:.5g}"
              f"+-{r.gamma_dot_err:.2g} T={r.T:.4g}+-{r.T_err:.2g} flags={r.flags}")
    return out


def sec_ramps(q):
    rates = (3e-5,) if q else (3e-5, 1e-5)
    out = []
    for rate in rates:
        for eng, mod, N in (("edmd", edmd, 500), ("dsmc", dsmc, 2000 if q else 4000)):
            r = mod.run_ramp(E1, E2, rate, gamma_dot_min=0.012, gamma_dot_max=0.0165,
                             n_particles=N, phi=PHI, seed=11)
            th = r.theory
            out.append(dict(engine=eng, rate=rate, n_particles=N, T_jump=r.T_jump,
                            gamma_dot_jump_up=r.gamma_dot_jump_up,
                            gamma_dot_jump_down=r.gamma_dot_jump_down, theory=th,
                            n_collisions=r.n_collisions, wall_seconds=r.wall_seconds,
                            flags=r.flags, loop=r.loop, extra=r.extra))
            print(f"ramp {eng} rate={rate:g} N={N}: jump up {r.gamma_dot_jump_up:.5g} (theory "
                  f"{th.get('gamma_dot_jump_up', math.nan):.5g}), down {r.gamma_dot_jump_down:.5g} "
                  f"(theory {th.get('gamma_dot_jump_down', math.nan):.5g}); folds "
                  f"{th.get('gamma_dot_fold_up', math.nan):.5g}/{th.get('gamma_dot_fold_down', math.nan):.5g}; "
                  f"{r.n_collisions} coll, {r.wall_seconds:.0f} s, flags={r.flags}")
    return out


SECTIONS = {"linear": sec_linear, "overhead": sec_overhead, "middle": sec_middle,
            "unbiased": sec_unbiased, "ramps": sec_ramps, "homogeneity": sec_homogeneity}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", default=",".join(SECTIONS))
    ap.add_argument("--tag", default="", help="suffix of the output file (parallel sections)")
    a = ap.parse_args(argv)
    out_path = (Path(__file__).parent / "out" /
                f"stress{'_quick' if a.quick else ''}{'_' + a.tag if a.tag else ''}.json")
    data = read_json(out_path) if out_path.exists() else {}
    for name in a.only.split(","):
        t = time.time()
        print(f"== {name}", flush=True)
        data[name] = SECTIONS[name](a.quick)
        data.setdefault("seconds", {})[name] = time.time() - t
        data["provenance"] = provenance({"quick": a.quick, "sections": a.only, "e1": E1, "e2": E2,
                                         "phi": PHI, "argv": sys.argv})
        write_json(out_path, data)
        print(f"   ({time.time() - t:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
