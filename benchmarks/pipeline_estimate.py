"""MD cost of the fixed-length config and of the precise preset, estimated from one finished
default-config run (its results/ directory): collisions per run and their CPU at given rates.

    .venv/bin/python benchmarks/pipeline_estimate.py results [--edmd-rate 4.0e5] [--dsmc-rate 5.6e6]

- fixed lengths (md.<fig>.rel_error null, Fig. 2 at 12000 collisions/particle): every run of the
  same job list to its fixed length (compare: its engines' collisions_per_particle; finite-density
  runs as run);
- precise (0.3 %, EDMD N = 5000, DSMC N = 20000, two seeds, caps 20000 / 40000 / 20000, stress
  2500): per run max(default length, default length x (error at the stop / 0.003)^2 x N_default /
  N_precise), at most the cap; a run that reached its cap in the default is at the preset's cap.
Rates: collisions per CPU second (bench_rel_error.py's fixed-length runs, N = 2000). Prints the
collisions and the CPU seconds of the collisions alone.
"""
import argparse
import glob

import pandas as pd

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("results")
ap.add_argument("--edmd-rate", type=float, default=4.0e5)
ap.add_argument("--dsmc-rate", type=float, default=5.6e6)
a = ap.parse_args()
RATE = {"edmd": a.edmd_rate, "dsmc": a.dsmc_rate}
FIXED = {"md_fig1.csv": 3000, "md_fig2.csv": 12000, "md_fig2_stress.csv": 2500}
PRECISE = dict(rel=0.003, N={"edmd": 5000, "dsmc": 20000}, seeds=2,
               cap={"md_fig1.csv": 20000, "md_fig2.csv": 40000, "md_compare.csv": 20000,
                    "md_fig2_stress.csv": 2500})
tot = {k: {"edmd": 0.0, "dsmc": 0.0} for k in ("default", "fixed", "precise")}
for f in sorted(glob.glob(f"{a.results}/tables/md_*.csv")):
    name = f.split("/")[-1]
    for r in pd.read_csv(f, comment="#").itertuples():
        flags = r.flags if isinstance(r.flags, str) else ""
        tot["default"][r.engine] += r.n_collisions
        if name == "md_density.csv":            # fixed length in every config
            tot["fixed"][r.engine] += r.n_collisions
            tot["precise"][r.engine] += r.n_collisions
            continue
        per = r.collisions_per_particle if name == "md_compare.csv" else FIXED[name]
        tot["fixed"][r.engine] += per * r.n_particles
        cpp1 = r.n_collisions / r.n_particles
        err = max(abs(r.T_star_err / r.T_star), abs(r.eta_star_err / r.eta_star))
        Np, cap = PRECISE["N"][r.engine], PRECISE["cap"][name]
        cpp = cap if "error_target_not_reached" in flags else \
            min(cap, max(cpp1, cpp1 * (err / PRECISE["rel"]) ** 2 * r.n_particles / Np))
        tot["precise"][r.engine] += cpp * Np * PRECISE["seeds"]
for k, v in tot.items():
    cpu = sum(v[e] / RATE[e] for e in RATE)
    print(f"{k:8s} MD collisions EDMD {v['edmd']:.3g}, DSMC {v['dsmc']:.3g}; "
          f"CPU of the collisions {cpu:.0f} s")
