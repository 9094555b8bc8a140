"""Supplementary figure: the whole S-curve of one law in time-dependent Grad theory (rule fig_scurve).

(a) the flow curve in the (gamma_dot*, sigma* = -P_xy*) plane, log-log: solid where the steady
    state is stable under rate control, dotted where it is not (the middle branch); under stress
    control every state is stable and sigma*(T*) is monotonic, so each stress selects one state.
    The inset zooms into the window on linear axes, with one shear rate (three states) and one
    stress (one state) marked.
(b) the relaxation time of T, -1/Re lambda_0, against T* under both controls, with the error
    rule's floor (granshear.stats.relaxation_floor: the rate-control time on stable states,
    1/(2 s zeta), s floored at 0.05, on the unstable branch).
(c) hysteresis loops T* against the instantaneous gamma_dot* of the configured ramps, the steady
    S-curve behind.
(d) the jump delay |ln(gamma_dot_jump / gamma_dot_fold)| against the ramp rate, with the
    saddle-node passage law rate^(2/3) as a dashed guide; simulated ramps (when the config has
    scurve.md) as open squares, the mean over seeds with its standard error, against Grad's fold.
(e), (f) only with simulated ramps: their loops, T* and eta* against the instantaneous
    gamma_dot* (block averages, one line per seed), with the theory's loop under the same ramp.

Optional simulation overlays (lists of CSV paths, empty by default; workflow/rules/scurve.smk):
* stress: columns engine, e1, e2, sigma_star, gamma_dot_star, gamma_dot_err and optionally
  T_star, T_err, start (the branch the run started from) -> squares with error bars in (a);
* md_jumps: the columns of results/tables/ramp_jumps.csv with source = the engine, and seed
  -> (d);
* md_loops: columns engine, e1, e2, rate, seed, sweep, gamma_dot_star, T_star, eta_star -> (e), (f).
"""
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from granshear import plotting as gp
from granshear.config import job_logging

log = job_logging(snakemake.log[0])
gp.use_style()
inp = snakemake.input
c = pd.read_csv(inp.stability).sort_values("T_star")
jumps = pd.read_csv(inp.jumps)
loops = pd.read_csv(inp.loops)
e1, e2 = float(c["e1"].iloc[0]), float(c["e2"].iloc[0])
stress_md = gp.select(gp.read_tables(inp.stress), e1, e2)
md_jumps = gp.select(gp.read_tables(inp.md_jumps), e1, e2)
md_loops = gp.select(gp.read_tables(inp.md_loops), e1, e2)
if not md_loops.empty and "seed" not in md_loops:
    md_loops["seed"] = 0

SIGMA = r"$\sigma^* = -P_{xy} d^3 / (m v_\mathrm{c}^2)$"
TAU = r"relaxation time $\tau^* = -v_\mathrm{c} / (d\,\mathrm{Re}\,\lambda_0)$"
g_up = float(jumps.loc[jumps["sweep"] == "up", "gamma_dot_fold_star"].iloc[0])
g_down = float(jumps.loc[jumps["sweep"] == "down", "gamma_dot_fold_star"].iloc[0])
fold_rows = [c.iloc[(c["gamma_dot_star"] - g).abs().argmin()] for g in (g_up, g_down)]


def tex_number(x):
    """1e-05 -> $10^{-5}$, 3e-07 -> $3 \\times 10^{-7}$."""
    m, e = f"{x:.0e}".split("e")
    head = "" if m == "1" else m + r" \times "
    return "$" + head + f"10^{{{int(e)}}}$"


def plural(n, word):
    return f"{n} {word}" + ("" if n == 1 else "s")


def draw_curve(ax, y, label=True, color=gp.THEORY_COLOR):
    """The steady curve: stable under rate control solid, unstable dotted (one segment each)."""
    for b, g in c.groupby("branch", sort=False):
        stable = bool(g["stable_rate"].all())
        lab = None
        if label and b == "lower":
            lab = "Grad, stable under rate control"
        elif label and b == "middle":
            lab = "unstable under rate control (stable under stress control)"
        ax.plot(g["gamma_dot_star"], g[y], color=color, ls="-" if stable else ":",
                zorder=3, label=lab)


n_rows = 3 if not md_loops.empty else 2
fig, axes = plt.subplots(n_rows, 2, figsize=(7.2, 3.2 * n_rows), layout="constrained")

# (a) flow curve in the (gamma_dot, sigma) plane
ax = axes[0, 0]
draw_curve(ax, "sigma_star")
ax.set_xscale("log")
ax.set_yscale("log")
ax.set_xlabel(gp.GAMMA_DOT)
ax.set_ylabel(SIGMA)
ax.set_title("(a) flow curve, " + gp.e_label(e1, e2))
ins = ax.inset_axes([0.56, 0.08, 0.42, 0.42])
span = g_up - g_down
win = c[(c["gamma_dot_star"] > g_down - 1.5 * span) & (c["gamma_dot_star"] < g_up + 1.5 * span)]
draw_curve(ins, "sigma_star", label=False)
g_mid = 0.5 * (g_up + g_down)
ins.axvline(g_mid, color=gp.BRANCH_COLORS["lower"], lw=0.8, ls="--")
s_mid = float(np.interp(0.5, [0, 1], [win["sigma_star"].min(), win["sigma_star"].max()]))
ins.axhline(s_mid, color=gp.BRANCH_COLORS["upper"], lw=0.8, ls="--")
ins.set_xlim(win["gamma_dot_star"].min(), win["gamma_dot_star"].max())
ins.set_ylim(win["sigma_star"].min(), win["sigma_star"].max())
ins.tick_params(labelsize=6)
ins.text(0.04, 0.93, r"fixed $\sigma^*$: one state", color=gp.BRANCH_COLORS["upper"], fontsize=6,
         transform=ins.transAxes, va="top")
ins.text(0.04, 0.83, r"fixed $\dot\gamma^*$: three", color=gp.BRANCH_COLORS["lower"], fontsize=6,
         transform=ins.transAxes, va="top")
for f in fold_rows:
    for a in (ax, ins):
        a.plot(f["gamma_dot_star"], f["sigma_star"], "o", mfc="white", mec="black", ms=4, zorder=6)
if not stress_md.empty:
    for eng, g in stress_md.groupby("engine"):
        for a in (ax, ins):
            a.errorbar(g["gamma_dot_star"], g["sigma_star"], xerr=g.get("gamma_dot_err"), fmt="s",
                       color=gp.BRANCH_COLORS["unique"], mfc="none", ms=4, lw=0.8, zorder=5,
                       label=f"{gp.ENGINE_NAMES.get(eng, eng)}, stress-controlled" if a is ax else None)
ax.legend(loc="upper left")

# (b) relaxation time of T
ax = axes[0, 1]
for ctl, col in (("rate", "black"), ("stress", gp.BRANCH_COLORS["unique"])):
    tau = c[f"tau_{ctl}_star"].to_numpy(float)
    stable = tau > 0
    ax.plot(c["T_star"].where(stable), np.abs(tau), color=col, ls="-",
            label=f"{ctl} control" + (" (stable)" if ctl == "rate" else ": all stable"))
    if (~stable).any():
        ax.plot(c["T_star"].where(~stable), np.abs(tau), color=col, ls=":",
                label=f"{ctl} control, unstable: growth time")
ax.plot(c["T_star"], c["tau_error_rule_star"], ls="--", color="0.5", lw=1.0,
        label=r"error rule's floor (unstable branch: $1/(2 s \zeta)$, $s \geq 0.05$)")
for f in fold_rows:
    ax.axvline(f["T_star"], color="0.8", lw=0.8, zorder=0)
ax.set_xscale("log")
ax.set_yscale("log")
ax.set_xlabel(gp.T_STAR)
ax.set_ylabel(TAU)
ax.set_ylim(top=30 * np.nanmax(np.abs(c["tau_rate_star"])))  # room for the legend
ax.set_title("(b) critical slowing down at the folds")
ax.legend(loc="upper right")

# (c) hysteresis loops
ax = axes[1, 0]
draw_curve(ax, "T_star", label=False)
cmap = plt.get_cmap("viridis")
rates = sorted(loops["rate"].unique(), reverse=True)
for i, r in enumerate(rates):
    g = loops[loops["rate"] == r]
    col = cmap(0.15 + 0.7 * i / max(len(rates) - 1, 1))
    kind = str(g["kind"].iloc[0])
    unit = r"d\ln\dot\gamma^*/dt^*" if kind == "log" else r"d\dot\gamma^*/dt^*"
    ax.plot(g["gamma_dot_star"], g["T_star"], color=col, lw=1.0, label=rf"ramp ${unit}$ = {tex_number(r)}")
for f in fold_rows:
    ax.plot(f["gamma_dot_star"], f["T_star"], "o", mfc="white", mec="black", ms=5, zorder=6)
lo, hi = loops["gamma_dot_star"].min(), loops["gamma_dot_star"].max()
vis = c[(c["gamma_dot_star"] >= lo) & (c["gamma_dot_star"] <= hi)]
ax.set_xlim(lo, hi)
ax.set_ylim(0.8 * min(vis["T_star"].min(), loops["T_star"].min()),
            4.0 * max(vis["T_star"].max(), loops["T_star"].max()))  # room for the legend
ax.set_yscale("log")
ax.set_xlabel(gp.GAMMA_DOT)
ax.set_ylabel(gp.T_STAR)
ax.set_title("(c) ramps up and down through the window")
ax.legend(loc="upper left")

# (d) jump delays against the ramp rate
ax = axes[1, 1]
done = jumps[jumps["completed"].astype(bool)]
for sweep, m in (("up", "^"), ("down", "v")):
    g = done[done["sweep"] == sweep].sort_values("rate")
    ax.plot(g["rate"], g["delay"], m + "-", color=gp.BRANCH_COLORS["lower" if sweep == "up" else "upper"],
            ms=5, lw=0.8, label=f"jump {sweep} (theory)")
ENGINE_COLORS = {"dsmc": "#9467bd", "edmd": "#ff7f0e"}
if not md_jumps.empty:
    ok = md_jumps[md_jumps["completed"].astype(bool)]
    for (src, sweep), g in ok.groupby(["source", "sweep"]):
        st = g.groupby("rate")["delay"].agg(["mean", "std", "count"]).reset_index()
        sem = (st["std"] / np.sqrt(st["count"])).where(st["count"] > 1)
        ax.errorbar(st["rate"], st["mean"], yerr=sem, fmt="s" if sweep == "up" else "D",
                    mfc="none", color=ENGINE_COLORS.get(src, "0.3"), ms=4, lw=0.8, capsize=2,
                    label=f"{gp.ENGINE_NAMES.get(src, src)}, jump {sweep} "
                          f"(vs Grad's fold; {plural(int(st['count'].max()), 'seed')})")
if len(done):
    r0 = done["rate"].min()
    ref = done[done["rate"] == r0]["delay"].mean()
    rr = np.geomspace(done["rate"].min(), done["rate"].max(), 50)
    ax.plot(rr, ref * (rr / r0) ** (2 / 3), ls="--", color="0.5", lw=1.0,
            label=r"$\propto$ rate$^{2/3}$ (saddle-node passage)")
ax.set_xscale("log")
ax.set_yscale("log")
kind = str(jumps["kind"].iloc[0])
ax.set_xlabel(r"ramp rate $d\ln\dot\gamma^*/dt^*$" if kind == "log"
              else r"ramp rate $d\dot\gamma^*/dt^*$")
ax.set_ylabel(r"jump delay $|\ln(\dot\gamma^*_\mathrm{jump} / \dot\gamma^*_\mathrm{fold})|$")
ax.set_title("(d) jumps converge to the folds")
d_max = float(np.nanmax(done["delay"], initial=0.0)) if len(done) else 0.0
if np.isfinite(d_max) and d_max > 0:
    ax.set_ylim(top=50.0 * d_max)  # room for the legend above the symbols
ax.legend(loc="upper left", fontsize=6)
n_missing = int((~jumps["completed"].astype(bool)).sum())
if n_missing:
    ax.text(0.98, 0.03, f"{n_missing} sweep(s) too fast to jump: not drawn", transform=ax.transAxes,
            ha="right", va="bottom", fontsize=6, color="0.4")

# (e), (f) simulated ramps against the theory under the same ramp
if not md_loops.empty:
    styles = ["-", "--", ":", "-."]
    md_rates = sorted(md_loops["rate"].unique(), reverse=True)
    for ax, q, lab, title in ((axes[2, 0], "T_star", gp.T_STAR, "(e) simulated ramps: temperature"),
                              (axes[2, 1], "eta_star", gp.ETA_STAR, "(f) simulated ramps: viscosity")):
        draw_curve(ax, q, label=False, color="0.65")
        ax.plot([], [], color="0.65", label="Grad, steady")
        for i, r in enumerate(md_rates):
            ls = styles[i % len(styles)]
            th = loops[np.isclose(loops["rate"], r, rtol=1e-9)]
            if not th.empty:
                ax.plot(th["gamma_dot_star"], th[q], color=gp.THEORY_COLOR, ls=ls, lw=1.2,
                        zorder=4, label=f"Grad, ramp {tex_number(r)}")
            for eng, g in md_loops[np.isclose(md_loops["rate"], r, rtol=1e-9)].groupby("engine"):
                for j, (seed, gs) in enumerate(g.groupby("seed")):
                    n_part = int(gs["n_particles"].iloc[0]) if "n_particles" in gs else None
                    ax.plot(gs["gamma_dot_star"], gs[q], color=ENGINE_COLORS.get(eng, "0.4"),
                            ls=ls, lw=0.7, alpha=0.8, zorder=3,
                            label=(f"{gp.ENGINE_NAMES.get(eng, eng)} (N = {n_part}), ramp "
                                   f"{tex_number(r)}, {plural(g['seed'].nunique(), 'seed')}") if j == 0
                            else None)
        for f in fold_rows:
            ax.plot(f["gamma_dot_star"], f[q], "o", mfc="white", mec="0.5", ms=5, zorder=6)
        lo, hi = md_loops["gamma_dot_star"].min(), md_loops["gamma_dot_star"].max()
        vis = c[(c["gamma_dot_star"] >= lo) & (c["gamma_dot_star"] <= hi)]
        ax.set_xlim(lo, hi)
        ax.set_ylim(0.8 * min(vis[q].min(), md_loops[q].min()),
                    4.0 * max(vis[q].max(), md_loops[q].max()))  # room for the legend
        ax.set_yscale("log")
        ax.set_xlabel(gp.GAMMA_DOT + " (instantaneous)")
        ax.set_ylabel(lab)
        ax.set_title(title)
        ax.legend(loc="upper left", fontsize=6)

log.info("(e1, e2) = (%g, %g): %d curve points, %d loops, %d jump rows, overlays: %d stress, "
         "%d jump, %d loop rows; %d panels", e1, e2, len(c), len(rates), len(jumps), len(stress_md),
         len(md_jumps), len(md_loops), 2 * n_rows)
gp.save_outputs(fig, snakemake)
