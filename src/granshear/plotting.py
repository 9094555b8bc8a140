"""One style for all figures: labels with units, line and marker conventions, atomic PDF+PNG output.

Conventions used by every figure script (``workflow/scripts/fig*.py``):

* Grad's theory: solid lines; unstable branch (dγ̇/dT < 0): dotted; fold points: open circles.
* Bagnold asymptotes (constant e): dashed, e1 in blue-grey, e2 in brown-grey.
* Simulations: filled symbols with one-standard-error bars; started on the lower branch: ▲,
  upper branch: ▼, from the unique state: ●. Runs that did not reach a steady state (or, MD,
  whose profiles are not those of uniform shear) are drawn hollow.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from .drive import NOT_REACHED  # noqa: E402
from .io import atomic_path  # noqa: E402

# axis labels (reduced units, see granshear.__init__)
GAMMA_DOT = r"$\dot\gamma^* = \dot\gamma\, d / v_\mathrm{c}$"
T_STAR = r"$T^* = T / (m v_\mathrm{c}^2)$"
DT_STAR = r"$\Delta T^* = \Delta T / (m v_\mathrm{c}^2)$"
ETA_STAR = r"$\eta^* = \eta\, d^2 / (m v_\mathrm{c})$"
LABELS = {"T_star": T_STAR, "dT_star": DT_STAR, "eta_star": ETA_STAR, "gamma_dot_star": GAMMA_DOT}

THEORY_COLOR = "black"
BAGNOLD_COLORS = {"e1": "#4c72b0", "e2": "#b05a2c"}
BRANCH_MARKERS = {"lower": "^", "upper": "v", "unique": "o"}
BRANCH_COLORS = {"lower": "#1f77b4", "upper": "#d62728", "unique": "#2ca02c"}
ENGINE_NAMES = {"edmd": "EDMD", "dsmc": "DSMC"}

STYLE = {
    "figure.dpi": 100,
    "savefig.dpi": 200,
    "font.size": 9,
    "axes.labelsize": 9,
    "axes.titlesize": 9,
    "legend.fontsize": 7,
    "legend.frameon": False,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "lines.linewidth": 1.4,
    "lines.markersize": 5,
    "errorbar.capsize": 2,
    "pdf.fonttype": 42,
    "savefig.bbox": "tight",
}


def use_style() -> None:
    plt.rcParams.update(STYLE)


def e_label(e1, e2) -> str:
    return rf"$(e_1, e_2) = ({e1:g}, {e2:g})$"


def save(fig, *paths) -> None:
    """Write ``fig`` to every path (format from the suffix), each atomically."""
    for p in paths:
        with atomic_path(p) as tmp:
            fig.savefig(tmp, format=Path(p).suffix.lstrip("."))
    plt.close(fig)


def save_outputs(fig, smk) -> None:
    """Write a figure script's outputs: ``pdf`` and ``png`` and, if the rule names one, ``meta``,
    a JSON provenance record (input tables, parameters, versions, commit) that traces the figure
    back to its data. ``smk`` is the ``snakemake`` object of the script."""
    from .io import provenance, write_json

    save(fig, smk.output.pdf, smk.output.png)
    meta = dict(smk.output.items()).get("meta")
    if meta:
        params = {k: v for k, v in smk.params.items()} if hasattr(smk.params, "items") else {}
        write_json(meta, provenance({"inputs": [str(p) for p in smk.input],
                                     "outputs": [str(smk.output.pdf), str(smk.output.png)],
                                     "rule": getattr(smk, "rule", None), **params}))


def read_tables(paths) -> pd.DataFrame:
    """Concatenate CSV tables (an empty frame for no paths)."""
    paths = list(paths)
    if not paths:
        return pd.DataFrame()
    return pd.concat([pd.read_csv(p) for p in paths], ignore_index=True)


def select(df: pd.DataFrame, e1, e2, tol=1e-9) -> pd.DataFrame:
    """Rows of ``df`` for the law (e1, e2)."""
    if df.empty:
        return df
    m = (np.abs(df["e1"] - e1) < tol) & (np.abs(df["e2"] - e2) < tol)
    return df[m]


def beyond_theory_fold(md: pd.DataFrame) -> np.ndarray:
    """Per run: its T* lies on a branch of Grad's S-shape (by the fold temperatures) that Grad's
    theory, with the engine's chi (EDMD: Carnahan-Starling at its phi, DSMC: 1), does not have at
    the run's shear rate. Such a run sits past the theory's fold, next to the simulation's own fold,
    where T relaxes slower than the theory's relaxation time says and its error bar is not to be
    trusted (measured at (0.80, 0.99), gamma_dot* = 0.0138, upper branch: T wanders by +-10 % over
    ~10^4 time units)."""
    from granshear import theory          # lazy: the figures of the theory alone need no roots
    out = np.zeros(len(md), dtype=bool)
    if md.empty or "T_star" not in md:
        return out
    for i, r in enumerate(md.itertuples(index=False)):
        T, e1, e2, gd = float(r.T_star), float(r.e1), float(r.e2), float(r.gamma_dot_star)
        if not (np.isfinite(T) and T > 0 and gd > 0):
            continue
        phi = float(getattr(r, "phi", 0.01))
        chi = theory.chi_carnahan_starling(phi) if str(r.engine) == "edmd" else 1.0
        try:
            folds = np.sort(np.atleast_1d(theory.fold_temperatures(e1, e2, phi)))
            if folds.size == 0:
                continue
            roots = np.atleast_1d(theory.temperatures_at(e1, e2, gd, phi, chi=chi))
        except ValueError:              # outside the theory's range: nothing to compare with
            continue
        out[i] = np.searchsorted(folds, T) not in set(np.searchsorted(folds, roots).tolist())
    return out


def seed_average(md: pd.DataFrame, quantity: str, fold_check: bool = True) -> pd.DataFrame:
    """Mean over seeds of ``quantity`` per (engine, e1, e2, gamma_dot*, branch), with its error.

    The error combines the runs' own standard errors and, with several seeds, the scatter between
    them: err = max(sqrt(sum err_i^2)/k, std/sqrt(k)). ``fold_check``: mark runs past the fold of
    dilute Grad theory (:func:`beyond_theory_fold`; off where another theory is the reference,
    e.g. Enskog at finite density).
    """
    keys = ["engine", "e1", "e2", "gamma_dot_star", "branch"]
    if md.empty:
        return pd.DataFrame(columns=keys + [quantity, f"{quantity}_err", "steady", "homogeneous",
                                            "target_reached", "beyond_fold", "n_seeds"])
    err = f"{quantity}_err"

    def agg(g):
        v = g[quantity].to_numpy(float)
        e = g[err].to_numpy(float) if err in g else np.full(len(g), np.nan)
        k = np.isfinite(v).sum()
        mean = np.nanmean(v) if k else np.nan
        own = np.sqrt(np.nansum(e**2)) / max(k, 1)
        spread = np.nanstd(v, ddof=1) / np.sqrt(k) if k > 1 else 0.0
        homog = g["homogeneous"] if "homogeneous" in g else pd.Series([True] * len(g))
        flags = g["flags"].fillna("").astype(str) if "flags" in g else pd.Series([""] * len(g))
        return pd.Series({quantity: mean, err: max(own, spread), "n_seeds": int(k),
                          # a run with rel_error that stopped at its cap first
                          "target_reached": not flags.str.contains(NOT_REACHED).any(),
                          "beyond_fold": bool(g["beyond_fold"].any()) if "beyond_fold" in g
                          else False,
                          "steady": bool(g["steady"].astype(bool).all()),
                          # MD only (NaN/None for DSMC): profiles consistent with uniform shear
                          "homogeneous": bool((homog.astype(object) != False).all())})  # noqa: E712

    md = md.assign(beyond_fold=beyond_theory_fold(md) if fold_check else False)
    return md.groupby(keys, as_index=False).apply(agg, include_groups=False).reset_index(drop=True)


def plot_md(ax, md: pd.DataFrame, quantity: str, label_engine=True, branches=None,
            fold_check: bool = True) -> None:
    """Simulation symbols with error bars, one marker per start branch: filled, half-filled when
    a run asked for an error (``rel_error``) reached its cap first (its bar is what it reached:
    next to a fold of the S-shape, where T settles slowly), grey when it lies past the theory's
    fold (:func:`beyond_theory_fold`: at the simulation's own fold, its bar not to be trusted),
    hollow when not steady or not homogeneous."""
    avg = seed_average(md, quantity, fold_check)
    order = {"lower": 0, "upper": 1, "unique": 2}
    for branch in sorted(avg["branch"].unique(), key=lambda b: (order.get(b, 9), b)):
        if branches is not None and branch not in branches:
            continue
        g = avg[avg["branch"] == branch]
        g = g.sort_values("gamma_dot_star")
        engine = ENGINE_NAMES.get(str(g["engine"].iloc[0]), str(g["engine"].iloc[0]))
        label = {"lower": f"{engine}, started on lower branch",
                 "upper": f"{engine}, started on upper branch",
                 "unique": engine}.get(branch, f"{engine} ({branch})")
        steady = g["steady"].astype(bool).to_numpy()
        homog = g["homogeneous"].astype(bool).to_numpy()
        ok = steady & homog
        reached = g["target_reached"].astype(bool).to_numpy()
        fold = g["beyond_fold"].astype(bool).to_numpy()
        bad = "not steady" if homog[~ok].all() else "not steady or not homogeneous"
        color = BRANCH_COLORS.get(branch, "0.3")
        marker = BRANCH_MARKERS.get(branch, "s")
        yerr = g[f"{quantity}_err"].to_numpy(float)
        yerr = np.where(np.isfinite(yerr), yerr, 0.0)
        for mask, face, fill, lab in (
                (ok & reached & ~fold, color, "full", label),
                (ok & ~reached & ~fold, color, "left",
                 f"{label} (requested error not reached: cap)"),
                (ok & fold, "0.75", "full", f"{label} (past the theory's fold: at the "
                                            f"simulation's own fold, T not settled)"),
                (~ok, "none", "full", f"{label} ({bad})")):
            if mask.any():
                ax.errorbar(g["gamma_dot_star"].to_numpy()[mask], g[quantity].to_numpy(float)[mask],
                            yerr=yerr[mask], fmt=marker, color=color, mfc=face, mec=color,
                            fillstyle=fill, mfcalt="white", ms=5, lw=0.8, zorder=5,
                            label=lab if label_engine else None)
