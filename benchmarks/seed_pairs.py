"""Do two seeds per point agree within their bars? For a finished pipeline run with two seeds
per point (e.g. the precise preset), per table: rms and max of (seed 0 - seed 1) / combined bar
over the points where both runs reached their error target (1 = honest bars).

    .venv/bin/python benchmarks/seed_pairs.py results

Writes benchmarks/out/seed_pairs.json.
"""
import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd

from granshear.io import provenance, write_json

OUT = Path(__file__).resolve().parent / "out"
KEYS = ["engine", "e1", "e2", "gamma_dot_star", "branch"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path)
    a = ap.parse_args()
    out = {}
    for name in ("md_fig1.csv", "md_fig2.csv", "md_compare.csv"):
        f = a.results / "tables" / name
        if not f.exists():
            raise SystemExit(f"{f}: no such table (results must be a finished pipeline run)")
        t = pd.read_csv(f, comment="#")
        t = t[~t["flags"].fillna("").astype(str).str.contains("error_target_not_reached")]
        for q in ("T_star", "eta_star"):
            z = [(x[q].iloc[0] - x[q].iloc[1]) / math.hypot(x[q + "_err"].iloc[0], x[q + "_err"].iloc[1])
                 for _, x in t.groupby(KEYS) if len(x) == 2]
            if not z:
                continue
            z = np.array(z)
            out[f"{name}:{q}"] = dict(pairs=len(z), rms_z=float(np.sqrt(np.mean(z ** 2))),
                                      max_abs_z=float(np.abs(z).max()))
            print(f"{name:15s} {q:9s} pairs {len(z):3d}  rms z {out[f'{name}:{q}']['rms_z']:.2f}"
                  f"  max |z| {out[f'{name}:{q}']['max_abs_z']:.2f}"
                  f"  (rms uncertainty ~{1 / math.sqrt(2 * len(z)):.2f})")
    if not out:
        raise SystemExit("no point with two seeds that both reached their target")
    write_json(OUT / "seed_pairs.json", dict(tables=out, results=str(a.results),
                                            provenance=provenance(vars(a) | {"results": str(a.results)}, [0, 1])))


if __name__ == "__main__":
    main()
