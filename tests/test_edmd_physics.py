"""EDMD against theory: constant-e shear vs Grad/Bagnold, the step law's fraction of collisions
above v_c and cooling rate, long conservation runs. Ratios are printed (run with -s); asserts are
physically justified bands only (Grad is not exact, NOTES.md item 4; finite density adds
chi(0.01) = 1.026). Nothing here is tuned to match.

Fast versions run by default (small N, short); the full ones are marked slow.
"""
import math

import numpy as np
import pytest

from granshear import edmd, theory
from granshear.edmd import System


def _report(r, label):
    ex = r.extra
    line = (f"[{label}] e=({r.e1},{r.e2}) gd={r.gamma_dot} N={r.n_particles} "
            f"coll={r.n_collisions} T={r.T:.5g}±{r.T_err:.2g} eta={r.eta:.5g}±{r.eta_err:.2g} "
            f"dT={r.dT:.5g}±{r.dT_err:.2g} | MD/Grad: T {ex['ratio_T']:.4f}±{ex['ratio_T_err']:.4f}"
            f" eta {ex['ratio_eta']:.4f}±{ex['ratio_eta_err']:.4f} dT {ex['ratio_dT']:.4f}±"
            f"{ex['ratio_dT_err']:.4f} | MD/Grad(chi={ex['chi_cs']:.4f}): T "
            f"{ex['ratio_T_chi']:.4f} eta {ex['ratio_eta_chi']:.4f} dT {ex['ratio_dT_chi']:.4f} | "
            f"P_xy^c/P_xy={r.P_xy_collisional / r.P_xy:.4f} (P_yy-P_zz)/nT="
            f"{r.P_yy_minus_P_zz / (ex['n_density'] * r.T):.4f}±"
            f"{r.P_yy_minus_P_zz_err / (ex['n_density'] * r.T):.4f} steady={r.steady} "
            f"homogeneous={r.homogeneous} flags={r.flags} wall={r.wall_seconds:.1f}s "
            f"rate={ex['collisions_per_second']:.3g}/s")
    print(line)
    return line


def _check_constant_e(r):
    ex = r.extra
    assert r.steady, r.flags
    assert r.homogeneous, r.flags
    # Grad (chi = 1, the paper) within 10% + 3 standard errors of the run: Grad's own error (DSMC/Grad
    # = 0.93 for T at e = 0.8) + finite density (chi - 1 = 2.6%) is ~9.5% at e = 0.8, and a 300k-
    # collision run scatters by 0.5% (8 seeds at N = 1000: MD/Grad T = 0.898-0.920, mean 0.907), so
    # a bare 10% bound failed for 1 seed in 8 with either engine version, on statistics alone.
    for q in ("T", "eta", "dT"):
        assert abs(ex[f"ratio_{q}"] - 1.0) < 0.10 + 3.0 * ex[f"ratio_{q}_err"], \
            (q, ex[f"ratio_{q}"], ex[f"ratio_{q}_err"])
    # Bagnold's T for constant e is Grad's T (same formula) -- consistency of the references
    b = theory.bagnold(r.e1, r.gamma_dot, r.phi)
    assert float(b.T) == pytest.approx(ex["grad"]["T"], rel=1e-9)
    # steady energy balance: measured cooling rate = shear heating / (3nT/2)
    assert r.zeta == pytest.approx(ex["zeta_balance"], rel=5 * r.zeta_err / r.zeta + 0.01)


@pytest.mark.parametrize("e", [0.8, 0.9])
def test_constant_e_vs_grad_fast(e):
    r = edmd.run_shear(e, e, 0.05, n_particles=1000, collisions_per_particle=300, seed=1)
    _report(r, "fast")
    _check_constant_e(r)


@pytest.mark.slow
@pytest.mark.parametrize("e", [0.8, 0.9])
def test_constant_e_vs_grad(e):
    r = edmd.run_shear(e, e, 0.05, n_particles=4000, collisions_per_particle=1500, seed=2)
    _report(r, "slow")
    _check_constant_e(r)


def _check_step(r):
    ex = r.extra
    assert r.steady, r.flags
    f_th = math.exp(-1.0 / (4.0 * r.T))
    # fraction of collisions above v_c vs the Maxwellian (= Grad to linear order) at the measured T
    ratio_f = r.fraction_above / f_th
    ratio_z = r.zeta / ex["zeta_theory_at_T_chi"]
    ratio_z1 = r.zeta / ex["zeta_theory_at_T"]
    print(f"[step] e=({r.e1},{r.e2}) gd={r.gamma_dot:.5g} T={r.T:.5g}±{r.T_err:.2g}: "
          f"fraction_above={r.fraction_above:.5f}±{r.fraction_above_err:.5f} vs exp(-1/4T)="
          f"{f_th:.5f} ratio {ratio_f:.4f} | zeta={r.zeta:.5g}±{r.zeta_err:.2g} vs theory(chi) "
          f"{ex['zeta_theory_at_T_chi']:.5g} ratio {ratio_z:.4f}±{r.zeta_err / ex['zeta_theory_at_T_chi']:.4f}"
          f" (chi=1: {ratio_z1:.4f}) | MD/Grad T {ex['ratio_T']:.4f} eta {ex['ratio_eta']:.4f} "
          f"(chi: T {ex['ratio_T_chi']:.4f} eta {ex['ratio_eta_chi']:.4f}) flags={r.flags}")
    # Grad's linear theory drops second-order anisotropy; a Gaussian with the *measured* kinetic
    # temperature tensor keeps it. It matters in the tail (x = 1/4T large): it must explain most
    # of the deviation from the isotropic Maxwellian.
    ratio_fa = r.fraction_above / ex["fraction_above_anisotropic_gaussian"]
    ratio_za = r.zeta / ex["zeta_anisotropic_gaussian_chi"]
    print(f"        anisotropic Gaussian (measured P^k/n): fraction ratio {ratio_fa:.4f}, "
          f"zeta ratio {ratio_za:.4f} (factor {ex['zeta_anisotropy_factor']:.4f})")
    assert abs(ratio_za - 1.0) < 0.05
    assert abs(ratio_fa - 1.0) <= abs(ratio_f - 1.0) + 0.01
    if 1.0 / (4.0 * r.T) < 1.0:       # not in the far tail: the isotropic Maxwellian is close too
        assert abs(ratio_fa - 1.0) < 0.03
        assert abs(ratio_f - 1.0) < 0.03
    else:
        # far tail (v_c > 2 thermal speeds): the overpopulated high-energy tail of a sheared
        # inelastic gas (non-Gaussian cumulants) adds to the anisotropy; measured 8% at x = 2.5
        assert abs(ratio_fa - 1.0) < 0.15
    assert abs(ratio_z - 1.0) < 0.10


def _gd_at(e1, e2, T):
    return float(theory.steady_state(e1, e2, T).gamma_dot)


@pytest.mark.parametrize("e1,e2,T", [(0.99, 0.8, 0.5), (0.8, 0.95, 1.0)])
def test_step_law_fraction_and_cooling_fast(e1, e2, T):
    gd = _gd_at(e1, e2, T)
    r = edmd.run_shear(e1, e2, gd, n_particles=1000, collisions_per_particle=300, seed=3,
                       T_init=T)
    _check_step(r)


@pytest.mark.slow
@pytest.mark.parametrize("e1,e2,T", [(0.99, 0.8, 0.5), (0.99, 0.8, 2.0), (0.8, 0.95, 0.3),
                                     (0.8, 0.99, 0.1)])
def test_step_law_fraction_and_cooling(e1, e2, T):
    gd = _gd_at(e1, e2, T)
    r = edmd.run_shear(e1, e2, gd, n_particles=4000, collisions_per_particle=1000, seed=4,
                       T_init=T)
    _check_step(r)


@pytest.mark.slow
def test_elastic_conservation_1e6():
    s = System(2000, T_init=1.0, seed=12)
    E0, P0 = s.kinetic_energy(), s.momentum()
    s.run(n_collisions=1_000_000)
    E1, P1 = s.kinetic_energy(), s.momentum()
    print(f"[conservation] 1e6 collisions: dE/E = {(E1 - E0) / E0:.3e}, |dP| = "
          f"{np.abs(P1 - P0).max():.3e}, min distance {s.min_distance():.15f}")
    assert abs(E1 - E0) / E0 < 1e-11
    assert np.abs(P1 - P0).max() < 1e-9
    assert s.min_distance() > 1.0 - 1e-9
    assert s.check_calendar()


@pytest.mark.slow
def test_enskog_collision_frequency_large():
    N = 10000
    s = System(N, T_init=1.0, seed=13)
    s.run(n_collisions=10 * N)
    t0, c0 = s.time, s.n_collisions
    s.run(n_collisions=2_000_000)
    omega = 2.0 * (s.n_collisions - c0) / (N * (s.time - t0))
    expect = edmd.enskog_collision_frequency(s.temperature(), s.phi) * (N - 1) / N
    print(f"[enskog] N={N}: omega MD/Enskog(CS) = {omega / expect:.5f}")
    assert abs(omega / expect - 1.0) < 0.01
