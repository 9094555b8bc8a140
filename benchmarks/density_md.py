"""EDMD at finite density against the Enskog–Grad theory and the dilute theory with χ only.

For each point (restitution law, φ, γ̇*, start branch) one granshear.edmd.run_shear run; the table
compares T*, η* and its kinetic and collisional parts with
  - granshear.enskog (Enskog–Grad: χ, collisional transfer, shifted impact speeds), on the branch
    nearest to the MD temperature;
  - granshear.theory with chi = χ(φ) (collision rates × χ, kinetic stress only: "dilute + χ").
It records the homogeneity diagnostics of run_shear (density / velocity profiles along y) and the
box. A speed section times φ = 0.3 against φ = 0.01 (same N, e, collisions), alternately, in this
process on the same core (the reference is the dilute run).

    taskset -c 1 nice .venv/bin/python benchmarks/density_md.py            # ~15-40 min on a shared core
    .venv/bin/python benchmarks/density_md.py --quick                      # seconds: tiny runs

Writes benchmarks/out/density_md.json (atomically, after every point, with provenance).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from granshear import enskog as en
from granshear import theory as th
from granshear.edmd import run_shear
from granshear.io import provenance, write_json

HERE = Path(__file__).resolve().parent

# (e1, e2, phi, gamma_dot*, branch); constant-e gamma_dot gives T* ~ 0.1 (any value would do)
POINTS = [
    (0.9, 0.9, 0.05, 0.0639, "unique"),
    (0.9, 0.9, 0.1, 0.1279, "unique"),
    (0.9, 0.9, 0.2, 0.2326, "unique"),
    (0.9, 0.9, 0.3, 0.2957, "unique"),
    # step law (0.80, 0.99): Enskog windows 0.0705-0.0760 (phi 0.05), 0.1400-0.1507 (0.1),
    # 0.2521-0.2709 (0.2); mid-window from both branches, then outside the window
    (0.8, 0.99, 0.2, 0.2615, "lower"),
    (0.8, 0.99, 0.2, 0.2615, "upper"),
    (0.8, 0.99, 0.05, 0.0732, "lower"),
    (0.8, 0.99, 0.05, 0.0732, "upper"),
    (0.8, 0.99, 0.1, 0.1454, "lower"),
    (0.8, 0.99, 0.1, 0.1454, "upper"),
    (0.8, 0.99, 0.2, 0.23, "unique"),
    (0.8, 0.99, 0.2, 0.30, "unique"),
    (0.8, 0.99, 0.05, 0.064, "unique"),
    (0.8, 0.99, 0.05, 0.083, "unique"),
    (0.7, 0.7, 0.2, 0.4389, "unique"),
    # phi = 0.3: Enskog window 0.3191-0.3432, mid-window from both branches
    (0.8, 0.99, 0.3, 0.331, "lower"),
    (0.8, 0.99, 0.3, 0.331, "upper"),
]


def start_T(e1, e2, gd, phi, branch):
    roots = en.temperatures_at(e1, e2, gd, phi=phi)
    if branch == "lower":
        return float(roots[0])
    if branch == "upper":
        return float(roots[-1])
    if roots.size != 1:
        raise ValueError(f"{(e1, e2, phi, gd)}: {roots.size} Enskog roots, choose a branch")
    return float(roots[0])


def nearest(roots, T):
    return float(roots[int(np.argmin(np.abs(np.log(np.asarray(roots) / T))))])


def compare(e1, e2, phi, gd, res):
    """Theory at the MD shear rate on the branch nearest to the MD's T."""
    out = {}
    Te = nearest(en.temperatures_at(e1, e2, gd, phi=phi), res.T)
    s = en.steady_state(e1, e2, np.array([Te]), phi=phi)
    out["enskog"] = dict(T=Te, eta=float(s.eta[0]), eta_kinetic=float(s.eta_kinetic[0]),
                         eta_collisional=float(s.eta_collisional[0]), dT=float(s.dT[0]),
                         fraction_above=float(s.fraction_above[0]))
    # at the MD's own temperature: the flow curve gamma_dot(T) itself (near a fold, d gamma_dot/dT
    # -> 0 turns a small error in gamma_dot(T) into a large one in T at fixed gamma_dot)
    s = en.steady_state(e1, e2, np.array([res.T]), phi=phi)
    out["enskog_at_T"] = dict(gamma_dot=float(s.gamma_dot[0]), eta=float(s.eta[0]),
                              eta_kinetic=float(s.eta_kinetic[0]),
                              eta_collisional=float(s.eta_collisional[0]))
    c = en.chi(phi)
    Tc = nearest(th.temperatures_at(e1, e2, gd, phi, chi=c), res.T)
    d = th.steady_state(e1, e2, np.array([Tc]), phi, chi=c)
    out["dilute_chi"] = dict(T=Tc, eta=float(d.eta[0]), dT=float(d.dT[0]), chi=c)
    return out


class _R:  # the fields of a ShearRunResult that compare() reads, from a stored row
    def __init__(self, row):
        self.T = row["T"]


def run_point(p, N, cpp_const, cpp_step, seed):
    e1, e2, phi, gd, branch = p
    T0 = start_T(e1, e2, gd, phi, branch)
    cpp = cpp_const if e1 == e2 else cpp_step
    t0 = time.perf_counter()
    r = run_shear(e1, e2, gd, n_particles=N, collisions_per_particle=cpp, phi=phi, T_init=T0,
                  seed=seed, log_every=60.0)
    wall = time.perf_counter() - t0
    ex = r.extra
    prof = ex.get("profiles", {})
    row = dict(e1=e1, e2=e2, phi=phi, gamma_dot=gd, branch=branch, T_init=T0, N=N,
               collisions_per_particle=cpp, seed=seed, box_L=ex["box_L"],
               n_cells_per_side=ex["n_cells_per_side"], cell_side=ex["cell_side"],
               T=r.T, T_err=r.T_err, eta=r.eta, eta_err=r.eta_err, dT=r.dT, dT_err=r.dT_err,
               eta_kinetic=-r.P_xy_kinetic / gd, eta_kinetic_err=ex["P_xy_kinetic_err"] / gd,
               eta_collisional=-r.P_xy_collisional / gd,
               eta_collisional_err=ex["P_xy_collisional_err"] / gd,
               fraction_above=r.fraction_above, steady=r.steady, homogeneous=r.homogeneous,
               z_density_max=prof.get("z_density_max"), z_velocity_max=prof.get("z_velocity_max"),
               u_peculiar_over_sqrtT_max=prof.get("u_peculiar_over_sqrtT_max"),
               flags=r.flags, wall_seconds=wall, collisions_per_second=ex["collisions_per_second"],
               events_per_collision=ex["events_per_collision"], strain=ex["strain_total"])
    row["theory"] = compare(e1, e2, phi, gd, r)
    return row


def speed(N, cpp, pairs, cells=()):
    """φ = 0.3 (run_shear's default cells, then each target cell side of ``cells``) against
    φ = 0.01 (constant e = 0.9, T* ≈ 0.1 start), alternately, ``pairs`` rounds."""
    configs = [(0.01, 0.0133, None), (0.3, 0.2957, None)] + [(0.3, 0.2957, c) for c in cells]
    out = []
    for k in range(pairs):
        for phi, gd, cell in configs:
            kw = {} if cell is None else {"cell_size": cell}
            r = run_shear(0.9, 0.9, gd, n_particles=N, collisions_per_particle=cpp, phi=phi,
                          T_init=0.1, seed=100 + k, **kw)
            out.append(dict(pair=k, phi=phi, cell_size=cell,
                            collisions_per_second=r.extra["collisions_per_second"],
                            events_per_collision=r.extra["events_per_collision"],
                            n_cells_per_side=r.extra["n_cells_per_side"],
                            cell_side=r.extra["cell_side"], box_L=r.extra["box_L"],
                            T=r.T, T_err=r.T_err, eta=r.eta, eta_err=r.eta_err))
    m = len(configs)
    ratios = {f"phi={c[0]}, cell_size={c[2]}": [out[m * k + j]["collisions_per_second"]
                                                 / out[m * k]["collisions_per_second"]
                                                 for k in range(pairs)]
              for j, c in enumerate(configs) if j > 0}
    return dict(runs=out, ratio_over_phi001=ratios,
                ratio_phi03_over_phi001=ratios["phi=0.3, cell_size=None"])


def fmt_row(r):
    t = r["theory"]
    en_, dc = t["enskog"], t["dilute_chi"]
    return (f"{r['e1']:.2f} {r['e2']:.2f} {r['phi']:.2f} {r['gamma_dot']:.4f} {r['branch']:>6} | "
            f"T {r['T']:.4g}±{r['T_err']:.1g} E {en_['T']/r['T']:.3f} D {dc['T']/r['T']:.3f} | "
            f"eta {r['eta']:.4g}±{r['eta_err']:.1g} E {en_['eta']/r['eta']:.3f} "
            f"D {dc['eta']/r['eta']:.3f} | k {r['eta_kinetic']:.4g} E {en_['eta_kinetic']/r['eta_kinetic']:.3f}"
            f" | c {r['eta_collisional']:.4g} E {en_['eta_collisional']/r['eta_collisional']:.3f} | "
            f"hom {r['homogeneous']} zd {r['z_density_max']:.1f} zu {r['z_velocity_max']:.1f} | "
            f"at T_MD: gd_E/gd {t['enskog_at_T']['gamma_dot']/r['gamma_dot']:.3f} "
            f"eta_E/eta {t['enskog_at_T']['eta']/r['eta']:.3f} | "
            f"{r['collisions_per_second']:.3g}/s")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="tiny runs (seconds), for a smoke test")
    ap.add_argument("--n-particles", type=int, default=1000)
    ap.add_argument("--cpp-const", type=float, default=1500)
    ap.add_argument("--cpp-step", type=float, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-speed", action="store_true")
    ap.add_argument("--speed-only", action="store_true", help="only the speed section")
    ap.add_argument("--speed-cells", type=float, nargs="*", default=[],
                    help="extra target cell sides (in d) timed at phi = 0.3")
    ap.add_argument("--speed-cpp", type=float, default=200,
                    help="collisions per particle of each speed run")
    ap.add_argument("--speed-pairs", type=int, default=2, help="rounds of the speed section")
    ap.add_argument("--only", type=str, default=None, help="comma list of point indices")
    ap.add_argument("--out", type=Path, default=HERE / "out" / "density_md.json")
    ap.add_argument("--report", type=Path, nargs="+", default=None,
                    help="recompute the theory columns of stored JSON files and print the table")
    a = ap.parse_args(argv)
    if a.report:
        from granshear.io import read_json

        for path in a.report:
            doc = read_json(path)
            for r in doc["rows"]:
                r["theory"] = compare(r["e1"], r["e2"], r["phi"], r["gamma_dot"], _R(r))
                print(fmt_row(r))
            write_json(path, doc)
        return 0
    N, cc, cs = a.n_particles, a.cpp_const, a.cpp_step
    pts = POINTS
    if a.only:
        pts = [POINTS[int(i)] for i in a.only.split(",")]
    if a.quick:
        N, cc, cs, pts = 250, 20, 20, POINTS[:1] + POINTS[4:5]
    params = dict(n_particles=N, cpp_const=cc, cpp_step=cs, seed=a.seed, points=pts,
                  speed_cells=a.speed_cells, speed_cpp=a.speed_cpp, speed_pairs=a.speed_pairs,
                  command=" ".join(sys.argv))
    rows = []
    doc = {"params": params, "rows": rows}
    for p in ([] if a.speed_only else pts):
        rows.append(run_point(p, N, cc, cs, a.seed))
        print(fmt_row(rows[-1]), flush=True)
        doc["provenance"] = provenance(params, seed=a.seed)
        write_json(a.out, doc)
    if not a.no_speed:
        sp = speed(N, 20 if a.quick else a.speed_cpp, 1 if a.quick else a.speed_pairs,
                   a.speed_cells)
        doc["speed"] = sp
        for key, x in sp["ratio_over_phi001"].items():
            print(f"speed {key} / phi=0.01 (N={N}, e=0.9):", ", ".join(f"{v:.3f}" for v in x),
                  flush=True)
        for r in sp["runs"]:
            print(f"  phi={r['phi']} cell_size={r['cell_size']}: "
                  f"{r['collisions_per_second']:.3g} coll/s, "
                  f"{r['events_per_collision']:.2f} events/coll, cells {r['n_cells_per_side']}^3 "
                  f"of {r['cell_side']:.2f} d, L={r['box_L']:.2f}")
        doc["provenance"] = provenance(params, seed=a.seed)
        write_json(a.out, doc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
