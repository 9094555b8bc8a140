"""The shared figure helpers (granshear.plotting) used by workflow/scripts/fig*.py."""
import math

import numpy as np
import pandas as pd
import pytest

from granshear import plotting as gp


def md_table():
    return pd.DataFrame({
        "engine": "edmd", "e1": 0.8, "e2": 0.99, "gamma_dot_star": [0.01, 0.01, 0.02, 0.03],
        "branch": ["lower", "lower", "upper", "unique"], "seed": [0, 1, 0, 0],
        "eta_star": [1.0, 1.2, 2.0, math.nan], "eta_star_err": [0.1, 0.1, 0.2, math.nan],
        "steady": [True, True, False, False], "homogeneous": [True, True, True, None]})


def test_seed_average():
    avg = gp.seed_average(md_table(), "eta_star").set_index(["gamma_dot_star", "branch"])
    row = avg.loc[(0.01, "lower")]
    assert row["eta_star"] == pytest.approx(1.1)
    # max(own errors combined = sqrt(2)*0.1/2, scatter = std/sqrt(2) = 0.1)
    assert row["eta_star_err"] == pytest.approx(0.1)
    assert row["n_seeds"] == 2 and bool(row["steady"])
    assert not bool(avg.loc[(0.02, "upper")]["steady"])
    assert math.isnan(avg.loc[(0.03, "unique")]["eta_star"])  # a failed run stays NaN
    assert bool(avg.loc[(0.03, "unique")]["homogeneous"])      # None (not measured) is not False


def test_inhomogeneous_is_hollow():
    import matplotlib.pyplot as plt
    df = md_table()
    df.loc[0:1, "homogeneous"] = False
    fig, ax = plt.subplots()
    gp.plot_md(ax, df, "eta_star")
    labels = ax.get_legend_handles_labels()[1]
    assert any("not steady or not homogeneous" in lab for lab in labels), labels
    plt.close(fig)


def test_error_target_not_reached_is_half_filled():
    """A run that reached its cap before its requested error is marked and labelled as such."""
    import matplotlib.pyplot as plt
    df = md_table()
    df["flags"] = ["", "error_not_converged:T;error_target_not_reached", "", ""]
    avg = gp.seed_average(df, "eta_star").set_index(["gamma_dot_star", "branch"])
    assert not bool(avg.loc[(0.01, "lower")]["target_reached"])     # one of its two seeds
    assert bool(avg.loc[(0.02, "upper")]["target_reached"])
    fig, ax = plt.subplots()
    gp.plot_md(ax, df, "eta_star")
    handles, labels = ax.get_legend_handles_labels()
    lab = [x for x in labels if "requested error not reached" in x]
    assert len(lab) == 1 and "lower branch" in lab[0], labels
    assert handles[labels.index(lab[0])].lines[0].get_fillstyle() == "left"
    plt.close(fig)


def test_past_the_theory_fold_is_marked():
    """(0.80, 0.99) at gamma_dot* = 0.0138: Grad with the EDMD's chi_CS(0.01) has no upper branch
    there (its window starts at 0.01404), so an EDMD run that stays up (T* 0.62) is past the
    theory's fold; the DSMC's Grad (chi = 1) has that branch, and a run that fell to the lower
    one is on an existing branch."""
    import matplotlib.pyplot as plt
    df = pd.DataFrame({
        "engine": ["edmd", "edmd", "edmd", "dsmc"], "e1": 0.8, "e2": 0.99, "phi": 0.01,
        "gamma_dot_star": [0.0138, 0.0138, 0.0143, 0.0138], "seed": 0,
        "branch": ["upper", "lower", "upper", "upper"], "T_star": [0.617, 0.079, 0.89, 0.68],
        "eta_star": [0.14, 0.03, 0.17, 0.15], "eta_star_err": 0.001, "steady": True,
        "homogeneous": True, "flags": ""})
    assert gp.beyond_theory_fold(df).tolist() == [True, False, False, False]
    assert not gp.beyond_theory_fold(df.assign(e2=0.8, T_star=0.12, gamma_dot_star=0.02)).any()
    fig, ax = plt.subplots()
    gp.plot_md(ax, df, "eta_star")
    labels = ax.get_legend_handles_labels()[1]
    assert sum("past the theory's fold" in x for x in labels) == 1, labels
    plt.close(fig)


def test_plot_md_and_save(tmp_path):
    import matplotlib.pyplot as plt
    gp.use_style()
    fig, ax = plt.subplots()
    gp.plot_md(ax, md_table(), "eta_star")
    labels = ax.get_legend_handles_labels()[1]
    assert labels[0].endswith("lower branch") and "upper branch (not steady)" in labels[1]
    gp.save(fig, tmp_path / "f.pdf", tmp_path / "f.png")
    assert (tmp_path / "f.pdf").stat().st_size > 0 and (tmp_path / "f.png").stat().st_size > 0
    assert not list(tmp_path.glob(".*part*"))


def test_select_and_read_tables(tmp_path):
    df = md_table()
    assert len(gp.select(df, 0.8, 0.99)) == 4 and gp.select(df, 0.8, 0.95).empty
    assert gp.read_tables([]).empty
    df.to_csv(tmp_path / "a.csv", index=False)
    assert len(gp.read_tables([tmp_path / "a.csv", tmp_path / "a.csv"])) == 8
