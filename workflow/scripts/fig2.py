"""Fig. 2: the S-shaped eta*(gamma_dot*): stable branches solid, unstable dotted, folds marked,
Bagnold asymptotes dashed, simulations started on the lower and upper branches, and (when
md.fig2.stress lists stresses) stress-controlled simulations as diamonds, coloured by Grad's
branch of the imposed stress, with error bars on both gamma_dot* and eta*. Panel (b) zooms into
the bistable window on linear axes."""
import matplotlib.pyplot as plt
import pandas as pd

from granshear import plotting as gp
from granshear.config import job_logging

log = job_logging(snakemake.log[0])
gp.use_style()
c = pd.read_csv(snakemake.input.curve[0]).sort_values("T_star")
folds = pd.read_csv(snakemake.input.folds[0])
md = gp.read_tables(snakemake.input.md)
e1, e2 = float(c["e1"].iloc[0]), float(c["e2"].iloc[0])
md = gp.select(md, e1, e2)
stress = gp.select(gp.read_tables(snakemake.input.get("stress", [])), e1, e2)
STRESS_COLORS = {"lower": gp.BRANCH_COLORS["lower"], "middle": "#9467bd",
                 "upper": gp.BRANCH_COLORS["upper"], "unique": gp.BRANCH_COLORS["unique"]}


def plot_stress(ax):
    """Stress-controlled runs: one diamond per run, filled when steady and homogeneous."""
    for b in ("lower", "middle", "upper", "unique"):
        g = stress[stress["branch"] == b]
        if g.empty:
            continue
        engine = gp.ENGINE_NAMES.get(str(g["engine"].iloc[0]), str(g["engine"].iloc[0]))
        ok = (g["steady"].astype(bool) & g["homogeneous"].fillna(True).astype(bool)).to_numpy()
        col = STRESS_COLORS[b]
        for mask, face, lab in ((ok, col, f"{engine}, stress-controlled ({b} branch)"),
                                (~ok, "none", f"{engine}, stress-controlled ({b}; not steady "
                                              f"or not homogeneous)")):
            if mask.any():
                ax.errorbar(g["gamma_dot_star"].to_numpy(float)[mask],
                            g["eta_star"].to_numpy(float)[mask],
                            xerr=g["gamma_dot_err"].fillna(0).to_numpy(float)[mask],
                            yerr=g["eta_star_err"].fillna(0).to_numpy(float)[mask], fmt="D",
                            color=col, mfc=face, mec=col, ms=5, lw=0.8, zorder=7, label=lab)


fig, axes = plt.subplots(1, 2, figsize=(7.0, 4.2), layout="constrained")


def draw(ax, log_axes):
    for b, g in c.groupby("branch", sort=False):
        style = {"lower": ("-", "stable branches"), "upper": ("-", None),
                 "unique": ("-", "Grad theory"), "unstable": (":", "unstable branch")}.get(b, ("-", None))
        ax.plot(g["gamma_dot_star"], g["eta_star"], color=gp.THEORY_COLOR, ls=style[0], zorder=3,
                label=style[1])
    for name, e in (("e1", e1), ("e2", e2)):
        ax.plot(c["gamma_dot_star"], c[f"eta_bagnold_{name}_star"], ls="--", lw=1.0,
                color=gp.BAGNOLD_COLORS[name], zorder=2, label=rf"Bagnold, $e = e_{name[1]} = {e:g}$")
    if not folds.empty:
        ax.plot(folds["gamma_dot_star"], folds["eta_star"], "o", mfc="white", mec="black", ms=6,
                zorder=6, label=r"folds ($\partial\eta^*/\partial\dot\gamma^* = \infty$)")
    if len(folds) == 2:
        ax.axvspan(folds["gamma_dot_star"].min(), folds["gamma_dot_star"].max(), color="0.9",
                   zorder=0, label="bistable window (theory)")
    if not md.empty:
        gp.plot_md(ax, md, "eta_star")
    if not stress.empty:
        plot_stress(ax)
    if log_axes:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_xlabel(gp.GAMMA_DOT)
    ax.set_ylabel(gp.ETA_STAR)


ax = axes[0]
draw(ax, True)
ax.set_xlim(c["gamma_dot_star"].min(), c["gamma_dot_star"].max())
ax.set_ylim(c["eta_star"].min() / 2, c["eta_star"].max() * 2)
ax.set_title("(a) " + gp.e_label(e1, e2))

ax = axes[1]
draw(ax, False)
if len(folds) == 2:
    g_lo, g_hi = folds["gamma_dot_star"].min(), folds["gamma_dot_star"].max()
    span = max(g_hi - g_lo, 1e-12)
    x0, x1 = g_lo - 3 * span, g_hi + 3 * span
    sims = [d for d in (md, stress) if not d.empty]
    if sims:  # show every simulated point near the window
        pts = pd.concat([d[["gamma_dot_star"]] for d in sims])
        near = pts[(pts["gamma_dot_star"] > g_lo / 1.6) & (pts["gamma_dot_star"] < g_hi * 1.6)]
        if not near.empty:
            x0 = min(x0, near["gamma_dot_star"].min() - 0.5 * span)
            x1 = max(x1, near["gamma_dot_star"].max() + 0.5 * span)
    ax.set_xlim(x0, x1)
    vis = c[(c["gamma_dot_star"] >= x0) & (c["gamma_dot_star"] <= x1)]["eta_star"]
    pad = 0.1 * (vis.max() - vis.min())
    ax.set_ylim(vis.min() - pad, vis.max() + pad)
    ax.set_title("(b) the bistable window (linear axes)")
else:
    ax.set_title("(b) no S-shape for this law")
log.info("(e1, e2)=(%g, %g): %d folds, %d simulation runs, %d stress-controlled", e1, e2,
         len(folds), len(md), len(stress))

handles, labels = axes[0].get_legend_handles_labels()
fig.legend(handles, labels, loc="outside lower center", ncol=3)
gp.save_outputs(fig, snakemake)
