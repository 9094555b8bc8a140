"""Branch stability along the flow curve of one S-shaped law, under rate and stress control, and
the relaxation time of T near its folds (rule scurve_stability).

Outputs (each with its .meta.json provenance):
* curve:   per T* of the flow curve: gamma_dot*, sigma* = -P_xy*, eta*, s = d ln gamma_dot/d ln T,
           the eigenvalues (leading real part; the rest as columns) under both controls, stable
           flags, tau = -1/Re lambda_0 under both controls, the error rule's floor
           (granshear.stats.relaxation_floor: the rate-control tau on stable states, 1/(2 s zeta)
           with s floored at 0.05 elsewhere) and the unfloored energy-balance 1/(2 s zeta);
* summary: branch (lower / middle / upper) x control: stable everywhere or not, the range of the
           leading eigenvalue;
* relax:   tau at a few distances from each fold, with the ratios to the error rule.
"""
import numpy as np
import pandas as pd

from granshear import sshape, stats, theory
from granshear.config import job_logging
from granshear.io import provenance, write_table

log = job_logging(snakemake.log[0])
p = dict(snakemake.params)
e1, e2, phi = float(p["e1"]), float(p["e2"]), float(p["phi"])
folds = sshape.fold_points(e1, e2, phi=phi)
if len(folds) != 2:
    raise ValueError(f"scurve: (e1, e2) = ({e1}, {e2}) has {len(folds)} fold points, not an "
                     f"S-shape (config key 'scurve')")
T_f = np.array([f.T for f in folds])


def branch_of(T):
    return np.array(["lower", "middle", "upper"])[np.searchsorted(T_f, T)]


def table(T):
    """Stability and relaxation times at temperatures T (a 1-d array)."""
    st = theory.steady_state(e1, e2, T, phi)
    lam = {c: theory.stability(e1, e2, T, control=c, phi=phi) for c in theory.CONTROLS}
    s = theory.dlog_gamma_dot_dlog_T(e1, e2, T)
    tau_rule = np.array([stats.relaxation_floor(e1, e2, t, z, 1.0)[1]
                         for t, z in zip(T, st.zeta)])
    with np.errstate(divide="ignore"):
        d = {"e1": e1, "e2": e2, "phi": phi, "T_star": T, "gamma_dot_star": st.gamma_dot,
             "sigma_star": -st.P_xy, "eta_star": st.eta, "dT_star": st.dT, "zeta_star": st.zeta,
             "nu_star": st.nu, "s": s, "branch": branch_of(T)}
        for c, l in lam.items():
            d[f"lambda0_{c}"] = l[:, 0].real
            for k in range(1, l.shape[1]):
                d[f"lambda{k}_{c}_re"], d[f"lambda{k}_{c}_im"] = l[:, k].real, l[:, k].imag
            d[f"stable_{c}"] = l[:, 0].real < 0
            d[f"tau_{c}_star"] = -1.0 / l[:, 0].real
        d["tau_error_rule_star"] = tau_rule
        d["tau_one_over_2_s_zeta_star"] = 1.0 / (2.0 * s * st.zeta)
    return pd.DataFrame(d)


ss = theory.flow_curve(e1, e2, phi=phi, T_min=p["T_min"], T_max=p["T_max"], n=p["n_T"])
T = np.asarray(ss.T, dtype=float)
T = T[np.all(np.abs(np.log(T[:, None] / T_f[None, :])) > 1e-12, axis=1)]  # folds: tau = inf
curve = table(T)

rows = []
for b in ("lower", "middle", "upper"):
    g = curve[curve["branch"] == b]
    for c in theory.CONTROLS:
        lead = g[f"lambda0_{c}"]
        rows.append({"e1": e1, "e2": e2, "phi": phi, "branch": b, "control": c,
                     "T_star_min": g["T_star"].min(), "T_star_max": g["T_star"].max(),
                     "n_points": len(g), "stable": bool((lead < 0).all()),
                     "unstable_points": int((lead >= 0).sum()),
                     "lambda0_min": lead.min(), "lambda0_max": lead.max()})
summary = pd.DataFrame(rows)

offsets = np.array([-0.3, -0.1, -0.03, -0.01, 0.01, 0.03, 0.1, 0.3])
Tr = np.concatenate([f.T * (1.0 + offsets) for f in folds])
relax = table(Tr)
relax.insert(3, "fold", np.repeat([f.kind for f in folds], offsets.size))
relax.insert(4, "T_over_T_fold", np.tile(1.0 + offsets, len(folds)))
relax["ratio_to_error_rule"] = relax["tau_rate_star"] / relax["tau_error_rule_star"]
relax["ratio_to_one_over_2_s_zeta"] = relax["tau_rate_star"] / relax["tau_one_over_2_s_zeta_star"]
relax = relax[["e1", "e2", "phi", "fold", "T_over_T_fold", "T_star", "gamma_dot_star", "branch",
               "s", "zeta_star", "tau_rate_star", "tau_stress_star", "tau_error_rule_star",
               "tau_one_over_2_s_zeta_star", "ratio_to_error_rule", "ratio_to_one_over_2_s_zeta"]]

for r in summary.itertuples():
    log.info("%s branch, %s control: %s (lambda0 in [%.3g, %.3g])", r.branch, r.control,
             "stable" if r.stable else "UNSTABLE", r.lambda0_min, r.lambda0_max)
meta = provenance({**p, "folds_T_star": T_f.tolist()})
write_table(snakemake.output.curve, curve, meta)
write_table(snakemake.output.summary, summary, meta)
write_table(snakemake.output.relax, relax, meta)
