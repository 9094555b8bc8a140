"""Does the uniformly sheared state stay uniform as the box grows? EDMD at φ = 0.1-0.2, low e.

Dense inelastic shear flow is unstable at long wavelengths: above some box size the MD leaves
uniform shear (density bands along the gradient y, clusters). For each (e, φ) this runs
granshear.edmd.run_shear's engine at growing N (box side L = (Nπ/6φ)^(1/3)) at the shear rate of
the Enskog steady state with T* = 0.1 (constant e: the state depends only on γ̇*/√T*, so the
choice sets the time unit alone) and records
  - run_shear's own diagnostics: steady, homogeneous, z_density_max / z_velocity_max (the
    time-averaged density and mean-velocity profiles along y against uniform shear, threshold 5);
  - snapshots of the configuration (every 20 samples over the last two thirds of the run): the
    density along x, y and z in slabs of ~3 d and in cubic cells of ~4 d, as the variance of the
    bin counts over mean × S(0), S(0) = (1-φ)^4/(1+4φ+4φ²-4φ³+φ⁴) the Carnahan–Starling structure
    factor at k = 0 (of order 1 for a uniform fluid, somewhat above it for bins of a few d;
    clusters or bands make it grow with the box), averaged over the snapshots;
  - in the same snapshots, the coherent flow (velocity_indices): the share of the peculiar
    kinetic energy in the slab mean flows along x, y, z, per velocity component (a secondary
    flow such as v_x(z) raises T* with no density structure);
  - T*, η* against the Enskog theory at the MD's γ̇*.

    taskset -c 1 nice .venv/bin/python benchmarks/density_boxes.py           # ~30-60 min
    .venv/bin/python benchmarks/density_boxes.py --quick                     # seconds

Writes benchmarks/out/density_boxes.json atomically after every run (with provenance).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from granshear import drive
from granshear import enskog as en
from granshear import theory
from granshear.edmd import kernels as K
from granshear.edmd import shear as es
from granshear.io import provenance, write_json

HERE = Path(__file__).resolve().parent

# (e, phi, N): in order of priority (the output is written after every run)
RUNS = [
    (0.7, 0.2, 1000), (0.7, 0.2, 4000), (0.7, 0.2, 16000),
    (0.7, 0.1, 4000), (0.7, 0.1, 16000),
    (0.5, 0.2, 4000), (0.5, 0.2, 16000),
    (0.7, 0.2, 32000),
]


def density_indices(pos, L, phi, cell=4.0):
    """Variance/(mean S(0)) of the bin counts of the positions along x, y, z and in cubes."""
    p = pos - L * np.floor(pos / L)
    s0 = theory.structure_factor_cs(phi)
    nb = max(4, int(round(L / 3.0)))
    out = {"n_bins_1d": nb}
    for k, name in enumerate("xyz"):
        c = np.bincount(np.minimum((p[:, k] / L * nb).astype(int), nb - 1), minlength=nb)
        out[f"index_{name}"] = float(np.var(c) / (np.mean(c) * s0))
        out[f"amplitude_{name}"] = float(np.max(np.abs(c / np.mean(c) - 1.0)))
    nc = max(2, int(round(L / cell)))
    idx = np.minimum((p / L * nc).astype(int), nc - 1)
    flat = (idx[:, 0] * nc + idx[:, 1]) * nc + idx[:, 2]
    c = np.bincount(flat, minlength=nc ** 3)
    out["n_cells_3d"] = nc
    out["cell_side_3d"] = L / nc
    out["index_cells"] = float(np.var(c) / (np.mean(c) * s0))
    return out


def velocity_indices(sysm, gamma_dot):
    """Coherent flow in slabs along x, y, z, from run_shear's own per-sample measure
    (granshear.edmd.kernels.slab_flow, read as granshear.edmd.shear.secondary_flow reads it):
    per axis a the index E_a / (3 T (n_slabs - 1)) (~1 uniform, grows with a secondary flow) and
    the share of the peculiar kinetic energy in the slabs' mean flows,
    (E_a - 3 T (n_slabs - 1)) / sum |V|^2, also per velocity component c (which component
    carries it tells the mode)."""
    nb = es.slab_bins(sysm.L)
    e = np.zeros(10)
    K.slab_flow(sysm.pos, sysm.vel, gamma_dot, sysm.L, nb, np.zeros((3, nb)),
                np.zeros((3, nb, 3)), e)
    noise = e[9] / sysm.N * (nb - 1)         # 3 T (n_slabs - 1)
    ec = e[:9].reshape(3, 3)
    out = {}
    for k, name in enumerate("xyz"):
        out[f"vindex_{name}"] = float(ec[k].sum() / noise)
        out[f"vshare_{name}"] = float((ec[k].sum() - noise) / e[9])
        for c, cname in enumerate("xyz"):
            out[f"vshare_{name}_{cname}"] = float((ec[k, c] - noise / 3.0) / e[9])
    return out


class Snapshots:
    """A :func:`granshear.drive.run` control that takes the density indices of the configuration
    every ``every`` samples once a third of the collision budget is spent (it never stops the
    run)."""

    def __init__(self, L, phi, budget, every=20):
        self.L, self.phi, self.budget, self.every = L, phi, budget, every
        self.rows = []

    def update(self, engine):
        if engine.n_samples % self.every == 0 and engine.n_collisions > self.budget / 3:
            row = density_indices(engine.sys.positions(), self.L, self.phi)
            row.update(velocity_indices(engine.sys, engine.gamma_dot))
            self.rows.append(row)
        return None

    def summary(self):
        out = {"n_snapshots": len(self.rows)}
        if not self.rows:
            return out
        for k in ("index_x", "index_y", "index_z", "index_cells", "amplitude_x", "amplitude_y",
                  "amplitude_z", "vindex_x", "vindex_y", "vindex_z", "vshare_x", "vshare_y",
                  "vshare_z") + tuple(f"vshare_{a}_{c}" for a in "xyz" for c in "xyz"):
            v = np.array([r[k] for r in self.rows])
            out[k] = float(v.mean())
            out[k + "_err"] = float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan
            out[k + "_max"] = float(v.max())
        out["n_bins_1d"] = self.rows[0]["n_bins_1d"]
        out["cell_side_3d"] = self.rows[0]["cell_side_3d"]
        return out


def one(e, phi, N, cpp, seed):
    T0 = 0.1
    gd = float(en.steady_state(e, e, np.array([T0]), phi=phi).gamma_dot[0])
    law, N, cpp, phi, gd, T0, seed, budget = es.check_args(e, e, gd, N, cpp, phi, T0, seed)
    T_init, T_grad = es.start_temperature(law, gd, phi, T0)
    opt = es.run_options({"log_every": 60.0, "keep_series": True}, N, T_init, phi)
    engine = es.ShearRun(law, N, cpp, phi, gd, T_init, T_grad, seed, budget, opt)
    snaps = Snapshots(engine.sys.L, phi, budget)
    t0 = time.perf_counter()
    r = drive.run(engine, control=snaps)
    wall = time.perf_counter() - t0
    ex, prof = r.extra, r.extra.get("profiles", {})
    L = engine.sys.L
    row = dict(e=e, phi=phi, N=N, box_L=L, gamma_dot=gd, T_init=T_init,
               collisions_per_particle=cpp, seed=seed, strain=ex.get("strain_total"),
               T=r.T, T_err=r.T_err, eta=r.eta, eta_err=r.eta_err, steady=r.steady,
               homogeneous=r.homogeneous, z_density_max=prof.get("z_density_max"),
               z_velocity_max=prof.get("z_velocity_max"), flags=r.flags, wall_seconds=wall,
               collisions_per_second=ex.get("collisions_per_second"),
               n_cells_per_side=ex.get("n_cells_per_side"), cell_side=ex.get("cell_side"),
               n_profile_bins=opt["n_bins"], profile=prof)
    row.update(snaps.summary())
    series = ex.pop("series", None)
    if series is not None:          # T per sample, thinned to ~100 points, and the sample length
        T = np.asarray(series["T"])
        row["T_series"] = T[::max(1, T.size // 100)].tolist()
        row["T_series_stride_samples"] = max(1, T.size // 100)
        row["sample_dt"] = opt["sample_dt"]
        row["snapshot_amplitude_z"] = [r["amplitude_z"] for r in snaps.rows]
        row["snapshot_index_cells"] = [r["index_cells"] for r in snaps.rows]
    if r.T > 0 and math.isfinite(r.T):
        s = en.steady_state(e, e, np.array([r.T]), phi=phi)
        # constant e: gamma_dot ∝ √T on the Enskog curve, so T_E = T_MD (γ̇_MD/γ̇_E(T_MD))²
        TE = r.T * (gd / float(s.gamma_dot[0])) ** 2
        row["T_enskog_over_md"] = TE / r.T
        row["eta_enskog_over_md"] = float(s.eta[0]) * math.sqrt(TE / r.T) / r.eta \
            if r.eta else math.nan
    return row


def fmt(r):
    return (f"e={r['e']:.2f} phi={r['phi']:.2f} N={r['N']:6d} L={r['box_L']:6.2f} | "
            f"T {r['T']:.4g}±{r['T_err']:.1g} (E/MD {r.get('T_enskog_over_md', math.nan):.3f}) "
            f"eta {r['eta']:.4g}±{r['eta_err']:.1g} (E/MD {r.get('eta_enskog_over_md', math.nan):.3f})"
            f" | steady {r['steady']} hom {r['homogeneous']} zd {r['z_density_max']:.1f} "
            f"zu {r['z_velocity_max']:.1f} (|u|/√T ≤ {r['profile'].get('u_peculiar_over_sqrtT_max', math.nan):.3f}, "
            f"|ρ/ρ̄−1| ≤ {np.max(np.abs(np.asarray(r['profile'].get('density', [1.0])) - 1)):.3f}) | "
            f"idx x {r.get('index_x', math.nan):.2f} y {r.get('index_y', math.nan):.2f} "
            f"z {r.get('index_z', math.nan):.2f} cells {r.get('index_cells', math.nan):.2f} "
            f"({r['n_snapshots']} snapshots; slab |ρ/ρ̄−1| x {r.get('amplitude_x', math.nan):.2f} "
            f"y {r.get('amplitude_y', math.nan):.2f} z {r.get('amplitude_z', math.nan):.2f}) | "
            f"flow share x {r.get('vshare_x', math.nan):.3f} y {r.get('vshare_y', math.nan):.3f} "
            f"z {r.get('vshare_z', math.nan):.3f} (v_x(z) {r.get('vshare_z_x', math.nan):.3f}) | "
            f"strain {r['strain']:.0f} "
            f"{r['collisions_per_second']:.3g}/s {r['wall_seconds']:.0f} s | {r['flags']}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="tiny runs (seconds), a smoke test")
    ap.add_argument("--cpp", type=float, default=300, help="collisions per particle per run")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", type=str, default=None, help="comma list of RUNS indices")
    ap.add_argument("--runs", type=str, default=None,
                    help="runs as e:phi:N,e:phi:N,... instead of the built-in list")
    ap.add_argument("--out", type=Path, default=HERE / "out" / "density_boxes.json")
    a = ap.parse_args(argv)
    runs = RUNS if a.only is None else [RUNS[int(i)] for i in a.only.split(",")]
    if a.runs:
        runs = [(float(e), float(p), int(n)) for e, p, n in (x.split(":") for x in a.runs.split(","))]
    cpp = a.cpp
    if a.quick:
        runs, cpp = [(0.7, 0.2, 250), (0.7, 0.2, 500)], 20
    params = dict(runs=runs, collisions_per_particle=cpp, seed=a.seed, command=" ".join(sys.argv))
    doc = {"params": params, "rows": []}
    for e, phi, N in runs:
        doc["rows"].append(one(e, phi, N, cpp, a.seed))
        print(fmt(doc["rows"][-1]), flush=True)
        doc["provenance"] = provenance(params, seed=a.seed)
        write_json(a.out, doc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
