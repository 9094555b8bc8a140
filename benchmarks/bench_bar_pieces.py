"""Are the T* error bars of short pieces of a steady run honest? Fixed-length runs at e = 0.8,
gamma_dot* = 0.02 (phi = 0.01, started at Grad's T), steady part cut into consecutive pieces of
--piece collisions per particle; per piece, the seed spread of the means over the rms of the bars
T's error rule reports for the piece (granshear.stats.steady_means), and the same with blocking
alone where it has a plateau (the rule without the relaxation bound there); also for the steady
part as a whole.

    taskset -c 1 nice .venv/bin/python benchmarks/bench_bar_pieces.py --engine edmd --seeds 32 --cpp 600 --piece 143
    taskset -c 1 nice .venv/bin/python benchmarks/bench_bar_pieces.py --engine dsmc --seeds 32 --cpp 1200 --piece 300
    ... --seeds 1 --seed0 5 --cpp 5904 --piece 144     # one long run: spread over its pieces

With one seed the spread is over the pieces of that run. Writes
benchmarks/out/bar_pieces_<engine>_<seeds>x<cpp>.json.
"""
from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from granshear import dsmc, edmd, stats  # noqa: E402
from granshear.config import start_temperature  # noqa: E402
from granshear.io import provenance, write_json  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"


def series(engine, cpp, seed, n_particles):
    """(steady T series, relaxation floor in samples, samples per collision per particle)."""
    T0, _ = start_temperature(0.8, 0.8, 0.02, "unique")
    if engine == "edmd":
        r = edmd.run_shear(0.8, 0.8, 0.02, n_particles=n_particles, collisions_per_particle=cpp,
                           T_init=T0, seed=seed, keep_series=True)
        T, tf = np.asarray(r.extra["series"]["T"]), r.extra["tau_floor_samples"]
    else:
        from granshear.dsmc.shear import analyse_shear
        r = dsmc.run_shear(0.8, 0.8, 0.02, n_particles=n_particles, collisions_per_particle=cpp,
                           T_init=T0, seed=seed, keep_trace=True)
        T, tf = r.extra["trace"].T, analyse_shear(r.extra["trace"], 0.02)["tau_floor_samples"]
    per_cpp = T.size / (r.n_collisions / r.n_particles)
    return T[r.extra["i_transient"]:], float(tf), per_cpp


def bars(x, tf):
    flags = []
    blocking = stats.mean_sem(x, flags, "T", tf, slow=True)[1]
    return stats.steady_means([], x, [], tf)["T_err"], blocking, not flags


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--engine", choices=("edmd", "dsmc"), required=True)
    ap.add_argument("--seeds", type=int, default=32)
    ap.add_argument("--seed0", type=int, default=0)
    ap.add_argument("--cpp", type=float, required=True, help="collisions per particle per run")
    ap.add_argument("--piece", type=float, required=True, help="piece length, collisions per particle")
    ap.add_argument("--n-particles", type=int, default=2000)
    a = ap.parse_args()
    if a.seeds < 1 or a.piece <= 0 or a.cpp < 2 * a.piece:
        raise SystemExit("need --seeds >= 1, --piece > 0 and --cpp >= 2 x --piece")
    t0 = time.time()
    runs = [series(a.engine, a.cpp, a.seed0 + s, a.n_particles) for s in range(a.seeds)]
    m = int(min(r[2] for r in runs) * a.piece)
    n_pieces = min(r[0].size // m for r in runs)
    # pieces[s][k] = (mean, rule bar, blocking-alone bar, blocking converged)
    pieces = [[(x[k * m:(k + 1) * m].mean(), *bars(x[k * m:(k + 1) * m], tf))
               for k in range(n_pieces)] for x, tf, _ in runs]
    rows = []

    def row(label, cells):
        mu = np.array([c[0] for c in cells])
        sp = float(np.std(mu, ddof=1))
        rule = float(np.sqrt(np.mean([c[1] ** 2 for c in cells])))
        blk = float(np.sqrt(np.mean([c[2] ** 2 for c in cells])))
        rows.append(dict(label=label, n=len(cells), mean=float(mu.mean()),
                         spread_over_bar=sp / rule, spread_over_blocking_bar=sp / blk,
                         ratio_uncertainty=1 / math.sqrt(2 * (len(cells) - 1)),
                         blocking_converged=int(sum(c[3] for c in cells))))
        r = rows[-1]
        print(f"{label:>14}  n {r['n']:3d}  mean T {r['mean']:.5f}  spread/bar {r['spread_over_bar']:.3f}"
              f"  spread/blocking-alone bar {r['spread_over_blocking_bar']:.3f}"
              f"  (±{r['ratio_uncertainty']:.2f})  blocking plateau {r['blocking_converged']}/{r['n']}")

    print(f"{a.engine}: pieces of {m} samples ({a.piece:g} collisions/particle), relaxation floor "
          f"{np.mean([r[1] for r in runs]):.1f} samples, {n_pieces} pieces per run")
    if a.seeds >= 2:
        row("whole run", [(x.mean(), *bars(x, tf)) for x, tf, _ in runs])
        for k in range(n_pieces):
            row(f"piece {k}", [pieces[s][k] for s in range(a.seeds)])
    if n_pieces >= 2:
        for s in range(a.seeds if a.seeds < 4 else 0):
            row(f"seed {a.seed0 + s}", pieces[s])
    write_json(OUT / f"bar_pieces_{a.engine}_{a.seeds}x{a.cpp:g}.json",
               dict(args=vars(a), piece_samples=m, rows=rows, wall_seconds=time.time() - t0,
                    provenance=provenance(vars(a), [a.seed0 + s for s in range(a.seeds)])))


if __name__ == "__main__":
    main()
