"""Fig. 3: eta*(gamma_dot*) for fixed e2 and varying e1 in 3D (log10 axes), with the line through
the fold points (where d eta*/d gamma_dot* diverges), which closes at the cusp."""
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from granshear import plotting as gp
from granshear.config import job_logging

log = job_logging(snakemake.log[0])
gp.use_style()
curves = [pd.read_csv(p).sort_values("T_star") for p in snakemake.input.curves]
curves.sort(key=lambda c: float(c["e1"].iloc[0]))
line = pd.read_csv(snakemake.input.fold_line)
e2 = float(curves[0]["e2"].iloc[0])

fig = plt.figure(figsize=(6.0, 5.0))
# draw back to front ourselves (mplot3d's depth sort of lines is unreliable): at the azimuth
# below the largest e1 is farthest from the viewer
ax = fig.add_subplot(projection="3d", computed_zorder=False)
e1s = np.array([float(c["e1"].iloc[0]) for c in curves])
cmap = plt.get_cmap("viridis")
norm = plt.Normalize(e1s.min(), e1s.max())
for k, (c, e1) in enumerate(sorted(zip(curves, e1s), key=lambda p: -p[1])):
    x = np.log10(c["gamma_dot_star"].to_numpy())
    z = np.log10(c["eta_star"].to_numpy())
    ax.plot(x, np.full_like(x, e1), z, color=cmap(norm(e1)), lw=1.0, zorder=k)

if not line.empty:
    # lower-branch ends (gamma_dot maxima) by increasing e1, then upper-branch ends back: one line
    up = line[line["kind"] == "max"].sort_values("e1")
    down = line[line["kind"] == "min"].sort_values("e1", ascending=False)
    path = pd.concat([up, down])
    ax.plot(np.log10(path["gamma_dot_star"]), path["e1"], np.log10(path["eta_star"]),
            color="crimson", lw=2.2, zorder=len(curves) + 1,
            label=r"line of fold points ($\partial\eta^*/\partial\dot\gamma^*$ diverges)")
    ax.legend(loc="upper left")

ax.set_xlabel(r"$\log_{10}\dot\gamma^*$  ($\dot\gamma^* = \dot\gamma d/v_\mathrm{c}$)", labelpad=6)
ax.set_ylabel(r"$e_1$", labelpad=4)
ax.zaxis.set_rotate_label(False)
ax.set_zlabel(r"$\log_{10}\eta^*$  ($\eta^* = \eta d^2/(m v_\mathrm{c})$)", labelpad=8, rotation=90)
ax.set_title(rf"$e_2 = {e2:g}$")
ax.view_init(elev=22, azim=-110)  # looking along the e1 axis from the large-e1 side: the S's face us
log.info("e2=%g: %d curves, %d fold points on the line", e2, len(curves), len(line))
gp.save_outputs(fig, snakemake)
