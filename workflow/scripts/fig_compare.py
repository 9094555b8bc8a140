"""Supplementary figure: simulations / Grad at the same state points, for every engine (rule
fig_compare). Writes the ratio table too."""
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from granshear import plotting as gp
from granshear.compare import QUANTITIES, ratios_to_theory
from granshear.config import job_logging
from granshear.io import provenance, write_table

log = job_logging(snakemake.log[0])
gp.use_style()
md = pd.read_csv(snakemake.input.md)
rat = ratios_to_theory(md, phi=float(snakemake.params.phi))
write_table(snakemake.output.table, rat, provenance({"inputs": [snakemake.input.md]}))

points = rat[["e1", "e2", "gamma_dot_star", "branch"]].drop_duplicates().reset_index(drop=True)
labels = [(f"e={p.e1:g}" if p.e1 == p.e2 else f"({p.e1:g}, {p.e2:g})")
          + f"\n$\\dot\\gamma^*$={p.gamma_dot_star:g}" + ("" if p.branch == "unique" else f"\n{p.branch}")
          for p in points.itertuples()]
names = {"T_star": r"$T^*_\mathrm{sim} / T^*_\mathrm{Grad}$",
         "eta_star": r"$\eta^*_\mathrm{sim} / \eta^*_\mathrm{Grad}$",
         "dT_star": r"$\Delta T^*_\mathrm{sim} / \Delta T^*_\mathrm{Grad}$"}
engines = [e for e in ("dsmc", "edmd") if e in set(rat.engine)]
offset = {e: (i - (len(engines) - 1) / 2) * 0.18 for i, e in enumerate(engines)}
markers = {"dsmc": "s", "edmd": "o"}
colors = {"dsmc": "#8172b2", "edmd": "#2ca02c"}
fig, axes = plt.subplots(len(QUANTITIES), 1, figsize=(max(4.0, 1.0 * len(points) + 1.5), 6.5),
                         sharex=True)
x = np.arange(len(points))
for ax, q in zip(axes, QUANTITIES):
    ax.axhline(1.0, color=gp.THEORY_COLOR, lw=1.0, label="Grad (dilute, the paper)")
    for i, p in enumerate(points.itertuples()):
        m = ((rat.e1 == p.e1) & (rat.e2 == p.e2) & (rat.gamma_dot_star == p.gamma_dot_star)
             & (rat.branch == p.branch))
        sub = rat[m]
        gchi = sub[f"{q}_grad_chi_ratio"].iloc[0]
        ax.plot([i - 0.35, i + 0.35], [gchi, gchi], color="0.4", ls="--", lw=1.0,
                label=r"Grad with Enskog rate factor $\chi(\varphi)$" if i == 0 else None)
        for e in engines:
            s = sub[sub.engine == e]
            if s.empty:
                continue
            ok = bool(s.steady.astype(bool).all())
            ax.errorbar(i + offset[e] + np.zeros(len(s)), s[f"{q}_ratio"], yerr=s[f"{q}_ratio_err"],
                        fmt=markers[e], color=colors[e], mfc=colors[e] if ok else "white",
                        label=gp.ENGINE_NAMES[e] if i == 0 else None)
    ax.set_ylabel(names[q])
    ax.grid(axis="y", lw=0.3, color="0.85")
axes[0].legend(loc="best", ncol=2)
axes[-1].set_xticks(x, labels, fontsize=7)
axes[0].set_title(r"Simulations against Grad's theory at the same $(e_1, e_2, \dot\gamma^*)$;"
                  "\nDSMC/Grad: Grad's error; EDMD/DSMC: finite density (hollow: not steady)")
fig.tight_layout()
gp.save_outputs(fig, snakemake)
log.info("%d runs at %d points", len(rat), len(points))
