"""The engine-comparison table: ratios against Grad on the branch a run ended on."""
import numpy as np
import pandas as pd
import pytest

from granshear import theory as th
from granshear.compare import ratios_to_theory


def _row(engine, e1, e2, g, T, branch="unique", scale=1.0):
    st = th.steady_state(e1, e2, T)
    return dict(engine=engine, e1=e1, e2=e2, gamma_dot_star=g, branch=branch, seed=0,
                steady=True, homogeneous=True, n_particles=100, collisions_per_particle=10,
                T_star=scale * T, T_star_err=0.01 * T, eta_star=scale * float(st.eta),
                eta_star_err=0.0, dT_star=scale * float(st.dT), dT_star_err=0.0)


def test_ratios_are_one_on_the_theory_and_pick_the_branch():
    lo, hi = 0.0137, 0.0147
    g = 0.0142
    Ts = th.temperatures_at(0.8, 0.99, g)
    md = pd.DataFrame([_row("dsmc", 0.8, 0.99, g, Ts[0], "lower"),
                       # started on the upper branch but fell to the lower one
                       _row("edmd", 0.8, 0.99, g, Ts[0], "upper", scale=1.05),
                       _row("edmd", 0.8, 0.8, 0.02, float(th.temperatures_at(0.8, 0.8, 0.02)[0]))])
    r = ratios_to_theory(md)
    assert list(r.theory_branch) == ["lower", "lower", "unique"]
    np.testing.assert_allclose(r.loc[[0, 2], "T_star_ratio"], 1.0, rtol=1e-12)
    np.testing.assert_allclose(r.loc[1, ["T_star_ratio", "eta_star_ratio"]].astype(float), 1.05,
                               rtol=1e-12)
    # Enskog rate factor at constant e: T ∝ 1/χ² at fixed γ̇
    chi = th.chi_carnahan_starling(0.01)
    assert r.loc[2, "T_star_grad_chi_ratio"] == pytest.approx(chi**-2, rel=1e-10)
    assert r.loc[2, "eta_star_grad_chi_ratio"] == pytest.approx(chi**-2, rel=1e-9)  # η ∝ √T/χ
    assert np.isnan(r.loc[1, "T_star_over_dsmc"])  # no DSMC run started on 'upper'
