"""A run of 10^8 collisions: does the EDMD keep its precision (clock, strain, energy balance)?

    .venv/bin/python benchmarks/long_run_edmd.py [--collisions 1e8] [--n 1000]

Constant e = 0.8 at γ̇* = 0.02 (a Bagnold state), one run. Checks, printed and written to
benchmarks/out/long_run_edmd.json:
- the steady energy balance ζ = −(2/3n) γ̇ P_xy / T (measured cooling rate against shear work);
- T* in each quarter of the steady part (a drift would show precision decaying with run length);
- T* and η* against the 10^6–10^7-collision runs of bench_trade_md (0.1182, 0.0504 at N = 4000).
"""
import argparse
import json
import os
import platform
import sys
import time

import numpy as np

from granshear import edmd
from granshear.io import package_versions, write_json

ap = argparse.ArgumentParser()
ap.add_argument("--collisions", type=float, default=1e8)
ap.add_argument("--n", type=int, default=1000)
ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "out", "long_run_edmd.json"))
a = ap.parse_args()
cpp = a.collisions / a.n
t0 = time.perf_counter()
r = edmd.run_shear(0.8, 0.8, 0.02, n_particles=a.n, collisions_per_particle=cpp, seed=11,
                   keep_series=True)
wall = time.perf_counter() - t0
T = np.asarray(r.extra.get("series", {}).get("T", []), dtype=float)
i0 = len(T) - int(round(r.n_collisions_steady / r.n_collisions * len(T)))
quarters = [float(q.mean()) for q in np.array_split(T[i0:], 4)] if len(T) else []
n = 6 * 0.01 / np.pi
balance = -2.0 * 0.02 * r.P_xy / (3.0 * n * r.T)
out = dict(command=" ".join([os.path.basename(sys.executable)] + sys.argv),
           machine=dict(platform=platform.platform(), cpus=os.cpu_count()),
           versions=package_versions(), n_particles=a.n, n_collisions=r.n_collisions,
           wall_seconds=wall, collisions_per_second=r.n_collisions / wall, t_total=r.t_total,
           strain=0.02 * r.t_total, T=r.T, T_err=r.T_err, eta=r.eta, eta_err=r.eta_err,
           zeta=r.zeta, zeta_balance=balance, zeta_over_balance=r.zeta / balance,
           T_quarters=quarters, steady=r.steady, homogeneous=r.homogeneous, flags=r.flags)
write_json(a.out, out)
print(json.dumps({k: v for k, v in out.items() if k not in ("versions", "machine")}, indent=1))
