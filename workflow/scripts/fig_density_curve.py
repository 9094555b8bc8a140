"""Flow curve of the Enskog–Grad theory at one phi, with the dilute theory (chi = 1) and the dilute
theory with collision rates x chi(phi) on the same T grid (rule enskog_flow_curve)."""
import numpy as np
import pandas as pd

from granshear import enskog, theory
from granshear.config import job_logging
from granshear.io import provenance, write_table

log = job_logging(snakemake.log[0])
w = snakemake.wildcards
phi, e1, e2 = float(w.phi), float(w.e1), float(w.e2)
p = snakemake.params
st = enskog.flow_curve(e1, e2, phi=phi, T_min=float(p.T_min), T_max=float(p.T_max), n=int(p.n_T))
df = st.to_frame()
s = enskog.dlog_gamma_dot_dlog_T(e1, e2, st.T, phi=phi)
df.insert(0, "e1", e1)
df.insert(1, "e2", e2)
df["branch"] = np.where(s < 0, "unstable", "stable")
c = enskog.chi(phi)
for tag, chi in (("dilute", 1.0), ("dilute_chi", c)):
    d = theory.steady_state(e1, e2, st.T, phi, chi=chi)
    df[f"gamma_dot_{tag}_star"] = d.gamma_dot
    df[f"eta_{tag}_star"] = d.eta
for name, e in (("e1", e1), ("e2", e2)):  # Enskog Bagnold asymptotes: constant e, eta ∝ gamma_dot
    if e < 1.0:
        b = enskog.steady_state(e, e, np.array([1.0]), phi=phi)
        df[f"eta_bagnold_{name}_star"] = float(b.eta[0] / b.gamma_dot[0]) * st.gamma_dot
folds = enskog.fold_points(e1, e2, phi=phi)
log.info("phi=%g (%g, %g): %d T points, %d folds", phi, e1, e2, len(df), len(folds))
write_table(snakemake.output[0], df, provenance({
    "phi": phi, "e1": e1, "e2": e2, "T_min": float(p.T_min), "T_max": float(p.T_max),
    "n_T": int(p.n_T), "folds": [f.__dict__ for f in folds],
    "theory": "granshear.enskog.flow_curve; dilute: granshear.theory.steady_state (chi = 1, chi_CS)"}))
