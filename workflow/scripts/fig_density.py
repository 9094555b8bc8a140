"""Supplementary figure: eta*(gamma_dot*) at finite density. One panel per phi: the Enskog–Grad
flow curve (stable solid, unstable dotted), its Bagnold asymptotes (dashed), the dilute theory and
the dilute theory with collision rates x chi(phi) (thin), and EDMD symbols started on the Enskog
branches. Log axes."""
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from granshear import plotting as gp
from granshear.config import job_logging

log = job_logging(snakemake.log[0])
gp.use_style()
curves = [pd.read_csv(p).sort_values("T_star") for p in snakemake.input.curves]
curves.sort(key=lambda c: float(c["phi"].iloc[0]))
md = gp.read_tables(snakemake.input.md)

fig, axes = plt.subplots(1, len(curves), figsize=(3.5 * len(curves), 3.6), layout="constrained",
                         squeeze=False)
for ax, c in zip(axes[0], curves):
    phi, e1, e2 = float(c["phi"].iloc[0]), float(c["e1"].iloc[0]), float(c["e2"].iloc[0])
    g, eta = c["gamma_dot_star"].to_numpy(), c["eta_star"].to_numpy()
    unstable = (c["branch"] == "unstable").to_numpy()
    ax.plot(g, np.where(unstable, np.nan, eta), color=gp.THEORY_COLOR, zorder=3,
            label="Enskog–Grad")
    if unstable.any():
        ax.plot(np.where(unstable, g, np.nan), eta, color=gp.THEORY_COLOR, ls=":", zorder=3,
                label="Enskog–Grad, unstable branch")
    ax.plot(c["gamma_dot_dilute_chi_star"], c["eta_dilute_chi_star"], color="0.55", lw=0.9,
            zorder=2, label=r"dilute theory, rates $\times\chi(\varphi)$")
    ax.plot(c["gamma_dot_dilute_star"], c["eta_dilute_star"], color="0.55", lw=0.9, ls="-.",
            zorder=2, label="dilute theory")
    for name, e in (("e1", e1), ("e2", e2)):
        col = f"eta_bagnold_{name}_star"
        if col in c:
            ax.plot(g, c[col], ls="--", lw=0.9, color=gp.BAGNOLD_COLORS[name], zorder=1,
                    label=rf"Bagnold (Enskog), $e = {e:g}$")
    sel = md[np.isclose(md["phi"], phi)] if not md.empty else md
    sel = gp.select(sel, e1, e2)
    if not sel.empty:
        gp.plot_md(ax, sel, "eta_star", fold_check=False)   # the reference here is Enskog's
        log.info("phi=%g: %d EDMD runs", phi, len(sel))
    ax.set_xscale("log")
    ax.set_yscale("log")
    x0 = min(g.min(), sel["gamma_dot_star"].min() / 2) if not sel.empty else g.min()
    ax.set_xlim(max(x0, g.min()), g.max())
    ax.set_xlabel(gp.GAMMA_DOT)
    ax.set_ylabel(gp.ETA_STAR)
    ax.set_title(rf"$\varphi = {phi:g}$, " + gp.e_label(e1, e2))
handles, labels = axes[0][0].get_legend_handles_labels()
seen = dict(zip(labels, handles))
for ax in axes[0][1:]:
    h, l = ax.get_legend_handles_labels()
    seen.update({k: v for k, v in zip(l, h) if k not in seen})
fig.legend(list(seen.values()), list(seen.keys()), loc="outside lower center", ncol=3, fontsize=7)
gp.save_outputs(fig, snakemake)
