"""Do the cell-list options change the physics? run_shear with comoving=True against
comoving=False, or with the default cell margin against none (cell_margin=0).

    taskset -c 1 nice .venv/bin/python benchmarks/bench_comoving_physics.py        # ~5-10 min
    taskset -c 1 nice .venv/bin/python benchmarks/bench_comoving_physics.py --compare margin

The two variants give trajectories that differ at round-off (then chaos), so the results must
agree within their errors. For each state point and seed, both runs (same seed, same start) are
compared: z = (b - a) / sqrt(err_b^2 + err_a^2) (b: comoving, or with the margin; a: lab-frame
cells, or no margin; --compare margin does it with lab-frame and with co-moving cells) for T,
eta, P_yy - P_zz, the
collision frequency and the fraction of impacts above v_c. Over all pairs z should scatter like
a standard normal (|z| > 3 would be a real difference). States: constant e = 0.8 at its Bagnold
shear rate for T = 1 (gamma_dot L / sqrt(T) = 3.3 at N = 4000) and (0.80, 0.99) on the lower
branch at gamma_dot* = 0.0142 (Grad's lower T), phi = 0.01. Writes
benchmarks/out/comoving_physics.json or margin_physics.json (parameters, seeds, versions, git
commit).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from granshear import edmd, theory  # noqa: E402
from granshear.io import provenance, write_json  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"
KEYS = ("T", "eta", "P_yy_minus_P_zz", "collision_frequency", "fraction_above")


def states():
    T8 = 1.0
    gd8 = float(theory.steady_state(0.8, 0.8, T8).gamma_dot)
    Tl = float(min(theory.temperatures_at(0.8, 0.99, 0.0142)))
    return {"e0.8_bagnold": (0.8, 0.8, gd8, T8), "lower_0.0142": (0.8, 0.99, 0.0142, Tl)}


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4000, help="particles (>= 9 cells per side)")
    ap.add_argument("--cpp", type=float, default=1000, help="collisions per particle")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--compare", choices=("comoving", "margin"), default="comoving")
    a = ap.parse_args(argv)
    if a.n < 2000 or a.cpp <= 0 or a.seeds < 1:
        ap.error("--n must be >= 2000 (9 cells per side), --cpp > 0, --seeds >= 1")
    if a.compare == "comoving":     # (label, run_shear keywords of a, of b)
        pairs = [("", dict(comoving=False), dict(comoving=True))]
        na, nb = "lab", "comoving"
    else:
        pairs = [(f"{'co-moving' if cm else 'lab-frame'} cells, ",
                  dict(comoving=cm, cell_margin=0.0), dict(comoving=cm)) for cm in (False, True)]
        na, nb = "no_margin", "margin"
    rows, zs = [], []
    for name, (e1, e2, gd, T) in states().items():
        for label, kw_a, kw_b in pairs:
            for seed in range(a.seeds):
                res = [edmd.run_shear(e1, e2, gd, n_particles=a.n, collisions_per_particle=a.cpp,
                                      T_init=T, seed=seed, **kw) for kw in (kw_a, kw_b)]
                row = dict(state=name, seed=seed, e1=e1, e2=e2, gamma_dot=gd, a=kw_a, b=kw_b)
                for k in KEYS:
                    v0, v1 = getattr(res[0], k), getattr(res[1], k)
                    e0, e1_ = getattr(res[0], k + "_err"), getattr(res[1], k + "_err")
                    z = (v1 - v0) / math.sqrt(e0 ** 2 + e1_ ** 2)
                    row[k] = {na: v0, na + "_err": e0, nb: v1, nb + "_err": e1_, "z": z}
                    zs.append(z)
                rows.append(row)
                print(f"{name:14s} {label}seed {seed}: " + "  ".join(
                    f"{k} {row[k][na]:.5g}±{row[k][na + '_err']:.2g} vs {row[k][nb]:.5g}"
                    f"±{row[k][nb + '_err']:.2g} (z {row[k]['z']:+.2f})" for k in KEYS[:2]),
                    flush=True)
    n = len(zs)
    rms = math.sqrt(sum(z * z for z in zs) / n)
    print(f"all {n} comparisons: rms z = {rms:.2f} (1 expected), max |z| = "
          f"{max(abs(z) for z in zs):.2f}")
    out = OUT / f"{a.compare}_physics.json"
    write_json(out, dict(provenance(dict(n_particles=a.n, collisions_per_particle=a.cpp,
                                         seeds=list(range(a.seeds)), phi=0.01,
                                         compare=a.compare)),
                         rows=rows, rms_z=rms, max_abs_z=max(abs(z) for z in zs)))
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
