"""Speed and accuracy of the theory part of all four figures.

Prints tables and writes benchmarks/out/theory.json. Run:

    .venv/bin/python benchmarks/bench_theory.py            # the paper's grids from config/config.yaml

Measures (one core; interpreter start-up and imports excluded):
1. wall time of the theory behind Figs. 1–4 on the grids of the config;
2. fold-location error against the number of scan points, for the method used (scan + Brent on
   sign changes + refinement of local minima) and for a naive grid-only estimate (linear
   interpolation of the sign change of s = d ln γ̇/d ln T), and the closest approach to the cusp at
   which each still detects the S-shape;
3. precision of the phase boundary against the root tolerance.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from granshear import sshape as ss
from granshear import theory as th
from granshear.io import package_versions, write_json

HERE = Path(__file__).resolve().parent


def load_grids(path: Path) -> dict:
    """Figure grids from the workflow config (so the benchmark measures what the pipeline runs)."""
    import yaml

    from granshear.config import grid

    cfg = yaml.safe_load(path.read_text())
    t = cfg["theory"]
    return {
        "phi": cfg.get("phi", 0.01),
        "fig1": [(s["e1"], s["e2"]) for s in cfg["fig1"]["sets"]],
        "fig2": (cfg["fig2"]["e1"], cfg["fig2"]["e2"]),
        "fig3_e2": cfg["fig3"]["e2"],
        "fig3_e1": grid(cfg["fig3"]["e1"]),
        "fig3_fold_e1": grid(cfg["fig3"]["fold_line_e1"]),
        "fig4_e1": grid(cfg["fig4"]["e1"]),
        "fig4_e2": grid(cfg["fig4"]["e2"]),
        "fig4_boundary_e1": grid(cfg["fig4"]["boundary_e1"]),
        "n_T": t["n_T"],
        "T_range": (t["T_min"], t["T_max"]),
    }


def theory_of_all_figures(g: dict) -> dict:
    """Everything the four figures compute from theory; returns per-figure wall seconds."""
    phi, nT, (Tlo, Thi) = g["phi"], g["n_T"], g["T_range"]
    out = {}
    t0 = time.perf_counter()
    for e1, e2 in g["fig1"]:
        st = th.flow_curve(e1, e2, phi, Tlo, Thi, nT)
        for e in {e1, e2} - {1.0}:
            th.bagnold(e, st.gamma_dot, phi)
    out["fig1"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    e1, e2 = g["fig2"]
    ss.branches(e1, e2, phi, nT, Tlo, Thi)
    ss.fold_points(e1, e2, phi)
    ss.bistable_window(e1, e2, phi)
    out["fig2"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for e1 in g["fig3_e1"]:
        th.flow_curve(e1, g["fig3_e2"], phi, Tlo, Thi, nT)
    for e1 in g["fig3_fold_e1"]:
        ss.fold_points(e1, g["fig3_e2"], phi)
    out["fig3"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    ss.classify(g["fig4_e1"], g["fig4_e2"], phi)
    ss.phase_boundary(g["fig4_boundary_e1"], phi)
    out["fig4"] = time.perf_counter() - t0
    out["total"] = sum(out.values())
    return out


def naive_grid_folds(e1, e2, n):
    """Grid-only estimate: linear interpolation of the sign changes of s on an n-point scan."""
    u = np.linspace(*ss.SCAN_LOG_T, n)
    s = th.dlog_gamma_dot_dlog_T(e1, e2, np.exp(u))
    idx = np.nonzero(np.sign(s[:-1]) * np.sign(s[1:]) < 0)[0]
    return [u[i] - s[i] * (u[i + 1] - u[i]) / (s[i + 1] - s[i]) for i in idx]


def fold_error_table(e1=0.8, e2=0.99):
    ref = ss.fold_log_T(e1, e2, n_scan=4001)
    rows = []
    for n in (11, 21, 41, 81, 161, 321, 641, 1281):
        t0 = time.perf_counter()
        got = ss.fold_log_T(e1, e2, n_scan=n)
        dt = time.perf_counter() - t0
        naive = naive_grid_folds(e1, e2, n)
        err = max(abs(a - b) for a, b in zip(got, ref)) if len(got) == len(ref) else float("nan")
        nerr = (max(abs(a - b) for a, b in zip(naive, ref)) if len(naive) == len(ref)
                else float("nan"))
        rows.append({"n_scan": n, "seconds": dt, "max_err_lnT_rootfind": err,
                     "max_err_lnT_grid_only": nerr})
    return rows


def cusp_detection_table(e1=0.8):
    """Closest distance above the cusp, e2 − e2_c, at which the S-shape is still detected."""
    e2c = ss.critical_e2(e1)
    deltas = np.geomspace(1e-2, 1e-9, 36)
    rows = []
    for n in (11, 21, 41, 81, 161, 321):
        best_rf = best_naive = float("nan")
        for d in deltas:
            if len(ss.fold_log_T(e1, e2c + d, n_scan=n)) == 2:
                best_rf = d
            if len(naive_grid_folds(e1, e2c + d, n)) == 2:
                best_naive = d
        rows.append({"n_scan": n, "min_delta_e2_rootfind": best_rf,
                     "min_delta_e2_grid_only": best_naive})
    return rows


def boundary_precision_table(e1=0.8):
    ref = ss.critical_e2(e1, xtol=1e-14)
    rows = []
    for xtol in (1e-3, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12):
        t0 = time.perf_counter()
        c = ss.critical_e2(e1, xtol=xtol)
        rows.append({"xtol": xtol, "seconds": time.perf_counter() - t0, "abs_err_e2": abs(c - ref)})
    return rows


def _table(rows):
    keys = list(rows[0])
    lines = [" | ".join(keys), " | ".join("---" for _ in keys)]
    for r in rows:
        lines.append(" | ".join(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k])
                                for k in keys))
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", default=str(HERE.parent / "config" / "config.yaml"))
    ap.add_argument("--out", default=str(HERE / "out" / "theory.json"))
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    g = load_grids(Path(a.config))
    theory_of_all_figures(g)  # warm (imports, scipy caches)
    runs = [theory_of_all_figures(g) for _ in range(a.repeat)]
    best = {k: min(r[k] for r in runs) for k in runs[0]}
    print(f"# theory of Figs. 1-4 on the grids of {a.config} (best of {a.repeat}, one core)")
    print(_table([{"figure": k, "seconds": v} for k, v in best.items()]))
    print(f"grid sizes: fig3 {len(g['fig3_e1'])} curves x {g['n_T']} T, "
          f"{len(g['fig3_fold_e1'])} fold-line points; fig4 "
          f"{len(g['fig4_e1'])}x{len(g['fig4_e2'])} classification, "
          f"{len(g['fig4_boundary_e1'])} boundary points")
    fe = fold_error_table()
    print("\n# fold location error in ln T* vs scan points, (0.80, 0.99)")
    print(_table(fe))
    cd = cusp_detection_table()
    print("\n# closest approach to the cusp (e1 = 0.80) at which the S-shape is detected")
    print(_table(cd))
    bp = boundary_precision_table()
    print("\n# phase boundary e2_c(0.80) error vs root tolerance")
    print(_table(bp))
    result = {"command": " ".join([os.path.basename(sys.executable)] + sys.argv),
              "machine": {"platform": platform.platform(), "processor": platform.processor(),
                          "cpus": os.cpu_count()},
              "versions": package_versions(), "figures_seconds": best,
              "fold_error": fe, "cusp_detection": cd, "boundary_precision": bp}
    write_json(a.out, result)
    print(f"\nwrote {a.out}")


if __name__ == "__main__":
    main()
