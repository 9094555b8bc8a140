"""Do the cell margins move the EDMD's jumps? run_ramp with the default cell margin against none
(cell_margin=0), the settings of bench_ramp.py (N = 1000, (0.80, 0.99), d ln gamma_dot*/dt* =
rate, log ramp), seed by seed.

    taskset -c 1 nice .venv/bin/python benchmarks/ramp_margin_ab.py               # ~16 min
    taskset -c 1 nice .venv/bin/python benchmarks/ramp_margin_ab.py --seeds 3 --rate 3e-6
    taskset -c 1 nice .venv/bin/python benchmarks/ramp_margin_ab.py --first-seed 14   # 14 more

The two variants' trajectories differ at round-off (then chaos), so their jump shear rates must
agree within the seed scatter: prints both means +- standard errors per leg and
z = (margin - none) / combined error; writes benchmarks/out/ramp_margin_ab.json
(ramp_margin_ab_from<first>.json with --first-seed).
"""
from __future__ import annotations

import argparse
import math
import os
import statistics as st
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_ramp as B  # noqa: E402

from granshear import edmd  # noqa: E402
from granshear.io import provenance, write_json  # noqa: E402

OUT = Path(__file__).resolve().parent / "out" / "ramp_margin_ab.json"


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1e-6, help="d ln gamma_dot*/dt* (default 1e-6)")
    ap.add_argument("--seeds", type=int, default=14, help="number of seeds (default 14)")
    ap.add_argument("--first-seed", type=int, default=0, help="seeds first..first+n-1")
    a = ap.parse_args(argv)
    if not (0.0 < a.rate <= 1e-4):
        ap.error(f"--rate must be in (0, 1e-4], got {a.rate}")
    if a.seeds < 2:
        ap.error(f"--seeds must be >= 2, got {a.seeds}")
    if a.first_seed < 0:
        ap.error(f"--first-seed must be >= 0, got {a.first_seed}")
    lo, hi = B.span(a.rate)
    runs = []
    for seed in range(a.first_seed, a.first_seed + a.seeds):
        for margin in (0.0, None):
            c0 = time.process_time()
            kw = {} if margin is None else dict(cell_margin=margin)
            r = edmd.run_ramp(B.E1, B.E2, a.rate, gamma_dot_min=lo, gamma_dot_max=hi,
                              n_particles=1000, kind="log", t_settle=B.T_SETTLE, step=B.STEP,
                              phi=B.PHI, seed=seed, window=B.WINDOW, **kw)
            runs.append(dict(seed=seed, cell_margin="default" if margin is None else margin,
                             up=r.gamma_dot_jump_up, down=r.gamma_dot_jump_down, flags=r.flags,
                             cpu_seconds=time.process_time() - c0))
            print(f"seed {seed} margin {runs[-1]['cell_margin']}: up {r.gamma_dot_jump_up:.6f} "
                  f"down {r.gamma_dot_jump_down:.6f}", file=sys.stderr, flush=True)
    rows = []
    for leg in ("up", "down"):
        x = {m: [r[leg] for r in runs if r["cell_margin"] == m and math.isfinite(r[leg])]
             for m in (0.0, "default")}
        mean = {m: st.mean(v) for m, v in x.items()}
        se = {m: st.stdev(v) / math.sqrt(len(v)) for m, v in x.items()}
        z = (mean["default"] - mean[0.0]) / math.hypot(se["default"], se[0.0])
        rows.append(dict(leg=leg, none=mean[0.0], none_se=se[0.0], margin=mean["default"],
                         margin_se=se["default"], z=z, n=[len(x[0.0]), len(x["default"])]))
        print(f"{leg:>4s}: no margin {mean[0.0]:.6f} +- {se[0.0]:.6f}, default margin "
              f"{mean['default']:.6f} +- {se['default']:.6f}, "
              f"relative {mean['default'] / mean[0.0] - 1:+.2%}, z = {z:+.2f}")
    out = OUT if a.first_seed == 0 else OUT.with_name(f"ramp_margin_ab_from{a.first_seed}.json")
    write_json(out, dict(provenance(dict(rate=a.rate, seeds=a.seeds, first_seed=a.first_seed,
                                         n_particles=1000)), rows=rows, runs=runs))
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
