"""Is every collision found? The next collision of the engine against the brute-force reference
(edmd.reference: all pairs, 27 Lees–Edwards images, no cells) at many states along long sheared
runs, in the geometry of the letter's ramps and stress runs (N = 1000: 12 cells of 3.12 d with
the default 1 d margin, close to its bound (ell - 1) / 2).

    taskset -c 1 .venv/bin/python benchmarks/check_edmd_brute_force.py            # ~6 min
    taskset -c 1 .venv/bin/python benchmarks/check_edmd_brute_force.py --checks 100 --cases 0.1

For each case (shear rate; (e1, e2) = (0.80, 0.99), phi = 0.01, T_init 0.3, seed 11) the run
advances 50-3000 collisions (random, seeded), then the engine's next collision is compared with
the reference's from the same state: the same pair, and the time to 1e-9. Prints per case the
cells, the checks, the mismatches (0 expected), the collisions run, the Lees–Edwards column
shifts and the final T; writes benchmarks/out/check_edmd_brute_force.json.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from granshear import edmd  # noqa: E402
from granshear.edmd import kernels as K  # noqa: E402
from granshear.edmd.reference import reference_run  # noqa: E402
from granshear.io import provenance, write_json  # noqa: E402

OUT = Path(__file__).resolve().parent / "out" / "check_edmd_brute_force.json"
E1, E2 = 0.8, 0.99


def check(N, gd, n_checks, margin, seed=11, T_init=0.3):
    kw = {} if margin is None else dict(cell_margin=margin)
    s = edmd.System(N, gamma_dot=gd, e1=E1, e2=E2, T_init=T_init, seed=seed, log_collisions=8,
                    **kw)
    rng = np.random.default_rng(seed)
    bad, t0 = [], time.time()
    for c in range(n_checks):
        s.ip[K.I_NLOG] = 0                         # the log keeps only the checked collision
        s.run(n_collisions=int(rng.integers(50, 3000)))
        ref = np.zeros((1, 4))
        t_ref = s.time + reference_run(s.positions(), s.velocities(), s.L, gd,
                                       float(s.fp[K.F_F0]), E1, E2, 1.0, 1, ref)
        s.ip[K.I_NLOG] = 0
        s.run(n_collisions=1)
        got = s.collision_log()[-1]
        same = ({int(got[1]), int(got[2])} == {int(ref[0, 1]), int(ref[0, 2])}
                and abs(got[0] - t_ref) <= 1e-9 * (1.0 + abs(t_ref)))
        if not same:
            bad.append(dict(check=c, engine=got.tolist(), reference=ref[0].tolist(), t_ref=t_ref))
        if (c + 1) % 100 == 0:
            print(f"  gamma_dot {gd:g}: {c + 1}/{n_checks} checks, {len(bad)} mismatches, "
                  f"T = {s.temperature():.4g}, {time.time() - t0:.0f} s", file=sys.stderr,
                  flush=True)
    return dict(n_particles=N, gamma_dot=gd, nc=s.nc, ell=s.ell, cell_margin=s.cell_margin,
                comoving=s.comoving, checks=n_checks, mismatches=len(bad), details=bad,
                collisions=int(s.n_collisions), le_shifts=float(s.acc[K.A_NSHIFT]),
                T_final=float(s.temperature()))


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="particles (default 1000)")
    ap.add_argument("--cases", type=float, nargs="+", default=[0.0142, 0.0138, 0.1],
                    help="shear rates gamma_dot* (default 0.0142 0.0138 0.1)")
    ap.add_argument("--checks", type=int, default=700, help="checks per case (default 700)")
    ap.add_argument("--margin", type=float, default=None,
                    help="cell_margin in d (default: the System's)")
    a = ap.parse_args(argv)
    if a.n < 60:
        ap.error(f"--n must be >= 60, got {a.n}")
    if a.checks < 1:
        ap.error(f"--checks must be >= 1, got {a.checks}")
    if any(not (g > 0.0) for g in a.cases):
        ap.error(f"--cases: shear rates must be > 0, got {a.cases}")
    rows = [check(a.n, gd, a.checks, a.margin) for gd in a.cases]
    print(f"{'gamma_dot*':>10s} {'cells':>12s} {'margin':>6s} {'checks':>6s} {'mismatch':>8s} "
          f"{'collisions':>10s} {'LE shifts':>9s} {'T* end':>8s}")
    for r in rows:
        print(f"{r['gamma_dot']:10g} {r['nc']:4d} x {r['ell']:5.3f} {r['cell_margin']:6.2f} "
              f"{r['checks']:6d} {r['mismatches']:8d} {r['collisions']:10d} "
              f"{r['le_shifts']:9.0f} {r['T_final']:8.4g}")
    write_json(OUT, dict(provenance(dict(n_particles=a.n, cases=a.cases, checks=a.checks,
                                         margin=a.margin), seed=11), rows=rows))
    print(f"wrote {OUT}")
    return 1 if any(r["mismatches"] for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
