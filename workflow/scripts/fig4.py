"""Fig. 4: phase diagram in (e1, e2). Shaded: S-shape (multivalued eta*(gamma_dot*)), from the
grid classification; line: the root-found boundary e2_c(e1)."""
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.colors import ListedColormap
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from granshear import plotting as gp
from granshear.config import job_logging

log = job_logging(snakemake.log[0])
gp.use_style()
cls = pd.read_csv(snakemake.input.classify)
bnd = pd.read_csv(snakemake.input.boundary).sort_values("e1")


def edges(v):
    v = np.asarray(v, dtype=float)
    if v.size == 1:
        return np.array([v[0] - 0.005, v[0] + 0.005])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


e1v = np.sort(cls["e1"].unique())
e2v = np.sort(cls["e2"].unique())
grid = cls.pivot_table(index="e2", columns="e1", values="n_folds").reindex(index=e2v, columns=e1v)
n_folds = grid.to_numpy()
s_shape = (n_folds >= 2).astype(float)
one_fold = n_folds == 1  # only at e2 = 1: gamma_dot(T) has a maximum, no steady state above it

fig, ax = plt.subplots(figsize=(3.6, 3.3))
ax.pcolormesh(edges(e1v), edges(e2v), np.ma.masked_where(s_shape == 0, s_shape),
              cmap=ListedColormap(["#bcd4e6"]), vmin=0, vmax=1, shading="flat", zorder=1)
if one_fold.any():
    ax.pcolormesh(edges(e1v), edges(e2v), np.ma.masked_where(~one_fold, one_fold.astype(float)),
                  cmap=ListedColormap(["#e6c8bc"]), vmin=0, vmax=1, shading="flat", zorder=1)
ok = bnd["e2_critical"].notna()
ax.plot(bnd.loc[ok, "e1"], bnd.loc[ok, "e2_critical"], color="black", lw=1.5, zorder=3)
diag = np.array([min(e1v.min(), e2v.min()), max(e1v.max(), e2v.max())])
ax.plot(diag, diag, color="0.4", ls="--", lw=0.8, zorder=2)
xlim = (edges(e1v)[0], edges(e1v)[-1])
ylim = (edges(e2v)[0], edges(e2v)[-1])
outside = []
for e1, e2, name in snakemake.params.marks:  # the laws of Figs. 1 and 2
    if not (xlim[0] <= e1 <= xlim[1] and ylim[0] <= e2 <= ylim[1]):
        outside.append(f"Fig. {name} ({e1:g}, {e2:g})")
        continue
    ax.plot(e1, e2, marker="*", color="crimson", ms=8, zorder=4)
    ax.annotate(f"Fig. {name}", (e1, e2), textcoords="offset points", xytext=(4, -9), fontsize=7,
                color="crimson")
if outside:
    ax.text(0.02, 0.015, "outside this view: " + ", ".join(outside), transform=ax.transAxes,
            fontsize=6, color="crimson", va="bottom")
e2_fig3 = float(snakemake.params.fig3_e2)
ax.axhline(e2_fig3, color="crimson", lw=0.8, ls=":", zorder=2)
ax.annotate("Fig. 3", (xlim[0], e2_fig3), textcoords="offset points", xytext=(2, 2), fontsize=7,
            color="crimson")
ax.text(0.35, 0.38, "single-valued\n" + r"$\eta^*(\dot\gamma^*)$", transform=ax.transAxes,
        ha="center", va="center", fontsize=8, color="0.3")
ax.set_xlim(*xlim)
ax.set_ylim(*ylim)
ax.set_xlabel(r"$e_1$ (restitution for $v_n < v_\mathrm{c}$)")
ax.set_ylabel(r"$e_2$ (restitution for $v_n > v_\mathrm{c}$)")
handles = [Patch(facecolor="#bcd4e6", label=r"shaded: S-shape (multivalued $\eta^*(\dot\gamma^*)$)"),
           Line2D([], [], color="black", lw=1.5, label=r"boundary $e_2^\mathrm{c}(e_1)$ (root-found)"),
           Line2D([], [], color="0.4", ls="--", lw=0.8, label=r"$e_1 = e_2$ (constant $e$)")]
if one_fold.any():
    handles.insert(1, Patch(facecolor="#e6c8bc", label=r"one fold ($e_2 = 1$): no steady state at high $\dot\gamma^*$"))
ax.legend(handles=handles, loc="lower right", bbox_to_anchor=(1.0, 0.06), frameon=True,
          framealpha=0.9)
log.info("grid %d x %d, %d S-shaped cells; boundary at %d of %d e1 values",
         len(e1v), len(e2v), int(s_shape.sum()), int(ok.sum()), len(bnd))
gp.save_outputs(fig, snakemake)
