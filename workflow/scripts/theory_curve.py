"""Flow curve and fold points of one restitution law (rule theory_curve)."""
import numpy as np
import pandas as pd

from granshear import sshape, theory
from granshear.config import job_logging
from granshear.io import provenance, write_table

log = job_logging(snakemake.log[0])
e1, e2 = float(snakemake.wildcards.e1), float(snakemake.wildcards.e2)
p = dict(snakemake.params)
phi = float(p["phi"])

ss = theory.flow_curve(e1, e2, phi=phi, T_min=p["T_min"], T_max=p["T_max"], n=p["n_T"])
folds = sshape.fold_points(e1, e2, phi=phi)
log.info("(e1, e2) = (%g, %g): %d points, %d folds", e1, e2, len(ss.T), len(folds))

# branch label of every point, from the folds below it: after a gamma_dot maximum ('max') the
# curve runs backwards (d gamma_dot/dT < 0: unstable), after a minimum ('min') forwards again.
# No fold: 'unique'; two: lower / unstable / upper; one (only at e2 = 1): lower / unstable.
T = np.asarray(ss.T, dtype=float)
k = np.searchsorted(np.sort([f.T for f in folds]), T)
seg = [] if folds else ["unique"]
stable_seen = 0
for i in range(len(folds) + 1 if folds else 0):
    rising = (folds[0].kind == "max") if i == 0 else (folds[i - 1].kind == "min")
    if rising:
        seg.append("lower" if stable_seen == 0 else "upper")
        stable_seen += 1
    else:
        seg.append("unstable")
branch = [seg[i] for i in k]

gd = np.asarray(ss.gamma_dot, dtype=float)
df = pd.DataFrame({
    "e1": e1, "e2": e2, "phi": phi,
    "T_star": T, "gamma_dot_star": gd, "dT_star": ss.dT, "P_xy_star": ss.P_xy,
    "eta_star": ss.eta, "zeta_star": ss.zeta, "nu_star": ss.nu,
    "fraction_above": ss.fraction_above, "branch": branch,
})
# Bagnold asymptotes (constant e = e1 and e = e2) at the same shear rates; NaN for e = 1
for name, e in (("e1", e1), ("e2", e2)):
    if e < 1.0:
        b = theory.bagnold(e, gd, phi=phi)
        df[f"T_bagnold_{name}_star"] = b.T
        df[f"dT_bagnold_{name}_star"] = b.dT
        df[f"eta_bagnold_{name}_star"] = b.eta
    else:
        for q in ("T", "dT", "eta"):
            df[f"{q}_bagnold_{name}_star"] = np.nan

fold_df = pd.DataFrame({
    "e1": e1, "e2": e2, "phi": phi,
    "fold": np.arange(len(folds), dtype=int),
    # 'max': gamma_dot local maximum, the lower branch ends (jump up);
    # 'min': gamma_dot local minimum, the upper branch ends (jump down)
    "kind": [f.kind for f in folds],
    "T_star": [f.T for f in folds], "gamma_dot_star": [f.gamma_dot for f in folds],
    "eta_star": [f.eta for f in folds], "dT_star": [f.dT for f in folds],
})

meta = provenance({"e1": e1, "e2": e2, **p}, seed=None)
write_table(snakemake.output.folds, fold_df, meta)
write_table(snakemake.output.curve, df, meta)
