"""Fig. 1: T*, dT*, eta* vs gamma_dot* for each (e1, e2) set (columns), theory + Bagnold + MD."""
import matplotlib.pyplot as plt
import pandas as pd

from granshear import plotting as gp
from granshear.config import job_logging

log = job_logging(snakemake.log[0])
gp.use_style()
curves = [pd.read_csv(p) for p in snakemake.input.curves]
md = gp.read_tables(snakemake.input.md)
rows = ["T_star", "dT_star", "eta_star"]
ncol = len(curves)
fig, axes = plt.subplots(3, ncol, figsize=(3.3 * ncol, 7.0), sharex="col", squeeze=False)

for j, c in enumerate(curves):
    e1, e2 = float(c["e1"].iloc[0]), float(c["e2"].iloc[0])
    c = c.sort_values("T_star")
    for i, q in enumerate(rows):
        ax = axes[i, j]
        # theory, branch by branch (a curve without folds is one 'unique' branch)
        for b, g in c.groupby("branch", sort=False):
            ax.plot(g["gamma_dot_star"], g[q], color=gp.THEORY_COLOR,
                    ls=":" if b == "unstable" else "-", zorder=3,
                    label="Grad theory" if b in ("unique", "lower") else None)
        lo, hi = c[q].min(), c[q].max()
        for name, e in (("e1", e1), ("e2", e2)):
            col = f"{q.replace('_star', '')}_bagnold_{name}_star"
            if c[col].notna().any():
                ax.plot(c["gamma_dot_star"], c[col], ls="--", lw=1.0, color=gp.BAGNOLD_COLORS[name],
                        zorder=2, label=rf"Bagnold, $e = e_{name[1]} = {e:g}$")
        sub = gp.select(md, e1, e2)
        if not sub.empty:
            gp.plot_md(ax, sub, q)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(lo / 2, hi * 2)
        ax.set_xlim(c["gamma_dot_star"].min(), c["gamma_dot_star"].max())
        ax.set_ylabel(gp.LABELS[q])
        if i == 2:
            ax.set_xlabel(gp.GAMMA_DOT)
        if i == 0:
            ax.set_title(f"({chr(97 + j)}) " + gp.e_label(e1, e2))
    axes[0, j].legend(loc="upper left")
    log.info("panel %d: (e1, e2)=(%g, %g), %d theory points, %d simulation runs",
             j, e1, e2, len(c), len(gp.select(md, e1, e2)))

fig.tight_layout()
gp.save_outputs(fig, snakemake)
