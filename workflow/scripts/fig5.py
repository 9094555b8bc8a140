"""Supplementary Fig. 5: the S-shape at finite density (Enskog–Grad theory).
(a) the boundary e2_c(e1) for every phi, with the dilute (Boltzmann–Grad) one; S-shapes exist above
each line. (b) the bistable window of one law against phi: Enskog (shaded) and dilute (dashed,
gamma_dot* ∝ phi), log axes (the dilute window is a power law, slope 1)."""
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from granshear import plotting as gp
from granshear.config import job_logging

log = job_logging(snakemake.log[0])
gp.use_style()
bnds = [pd.read_csv(p).sort_values("e1") for p in snakemake.input.boundaries]
win = pd.read_csv(snakemake.input.window).sort_values("phi")

fig, (ax, bx) = plt.subplots(1, 2, figsize=(7.2, 3.4), layout="constrained")
cmap = plt.get_cmap("viridis")
if bnds:  # the dilute boundary does not depend on phi: every table carries it on its e1 values
    d0 = pd.concat(bnds).drop_duplicates("e1").sort_values("e1")
    ok = d0["e2_dilute_critical"].notna()
    ax.plot(d0.loc[ok, "e1"], d0.loc[ok, "e2_dilute_critical"], color="black", ls="--", lw=1.2,
            zorder=4, label=r"dilute (Boltzmann–Grad, any $\varphi$)")
# inset: the shift of the boundary, e2_c(phi) - e2_c(dilute), which is small on the main scale
ins = ax.inset_axes([0.2, 0.56, 0.38, 0.37])
for k, b in enumerate(sorted(bnds, key=lambda t: float(t["phi"].iloc[0]))):
    phi = float(b["phi"].iloc[0])
    ok = b["e2_critical"].notna()
    color = cmap(0.15 + 0.7 * k / max(len(bnds) - 1, 1))
    ax.plot(b.loc[ok, "e1"], b.loc[ok, "e2_critical"], "o-", ms=3, lw=1.2, color=color,
            label=rf"Enskog–Grad, $\varphi = {phi:g}$")
    ok2 = ok & b["e2_dilute_critical"].notna()
    ins.plot(b.loc[ok2, "e1"], 1e3 * (b.loc[ok2, "e2_critical"] - b.loc[ok2, "e2_dilute_critical"]),
             "o-", ms=2.5, lw=1.0, color=color)
    log.info("phi=%g: e2_c = %s", phi, b["e2_critical"].round(6).tolist())
ins.axhline(0.0, color="black", ls="--", lw=0.8)
ins.set_xlabel(r"$e_1$", fontsize=7, labelpad=1)
ins.set_ylabel(r"$10^3\,(e_2^\mathrm{c} - e_2^\mathrm{c,dilute})$", fontsize=7, labelpad=1)
ins.tick_params(labelsize=6)
ax.set_xlabel(r"$e_1$ (restitution for $v_n < v_\mathrm{c}$)")
ax.set_ylabel(r"$e_2^\mathrm{c}$ (S-shape for $e_2 > e_2^\mathrm{c}$)")
ax.set_title(r"(a) phase boundary $e_2^\mathrm{c}(e_1)$")
ax.legend(loc="lower right", fontsize=7)

e1, e2 = float(win["e1"].iloc[0]), float(win["e2"].iloc[0])
ok = win["gamma_dot_up_critical"].notna()
bx.fill_between(win.loc[ok, "phi"], win.loc[ok, "gamma_dot_down_critical"],
                win.loc[ok, "gamma_dot_up_critical"], color="#bcd4e6", zorder=1,
                label="bistable window, Enskog–Grad")
for col, lab in (("gamma_dot_up_critical", r"fold: lower branch ends (jump up)"),
                 ("gamma_dot_down_critical", r"fold: upper branch ends (jump down)")):
    bx.plot(win.loc[ok, "phi"], win.loc[ok, col], "o-", ms=3, lw=1.0,
            color="#1f77b4" if "up" in col else "#d62728", zorder=3, label=lab)
okd = win["gamma_dot_up_dilute_critical"].notna()
for col in ("gamma_dot_up_dilute_critical", "gamma_dot_down_dilute_critical"):
    bx.plot(win.loc[okd, "phi"], win.loc[okd, col], ls="--", color="0.3", lw=1.0, zorder=2,
            label=r"dilute theory ($\dot\gamma^* \propto \varphi$)" if "up" in col else None)
bx.set_xscale("log")
bx.set_yscale("log")
bx.set_xlabel(r"volume fraction $\varphi$")
bx.set_ylabel(gp.GAMMA_DOT)
bx.set_title("(b) bistable window, " + gp.e_label(e1, e2))
bx.legend(loc="upper left", fontsize=7)
rel = (win["gamma_dot_up_critical"] / win["gamma_dot_down_critical"] - 1).round(4).tolist()
log.info("(%g, %g): relative window width vs phi %s: %s", e1, e2, win["phi"].tolist(), rel)
gp.save_outputs(fig, snakemake)
