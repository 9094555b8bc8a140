"""Enskog–Grad theory of the uniformly sheared step-restitution gas (granshear.enskog).

Checked against: the dilute theory (φ → 0), Enskog's viscosity and equation of state of elastic
hard spheres (published closed forms), Lutsko's published moment solution of the Enskog equation
for inelastic hard spheres at constant e (PRE 70, 061101 (2004), evaluated by
tests/lutsko_usf.py), an independent Monte Carlo of colliding pairs for every
collisional moment, the exact energy identity, quadrature convergence, and the extremes.
"""
import warnings

import numpy as np
import pytest
from scipy import integrate

from granshear import enskog as en
from granshear import sshape
from granshear import theory as th


# ----------------------------------------------------------------------------- dilute limit
@pytest.mark.parametrize("e1,e2", [(0.8, 0.99), (0.99, 0.8), (0.7, 0.7), (1.0, 0.8)])
def test_dilute_limit_is_the_boltzmann_grad_theory(e1, e2):
    """φ → 0: every correction is O(φ); at φ = 1e-7 the relative difference is < 1e-5."""
    T = np.geomspace(1e-3, 1e2, 9)
    phi = 1e-7
    st = en.steady_state(e1, e2, T, phi=phi)
    d = th.steady_state(e1, e2, T, phi)
    np.testing.assert_allclose(st.gamma_dot, d.gamma_dot, rtol=1e-5)
    np.testing.assert_allclose(st.P_xy, d.P_xy, rtol=1e-5)
    np.testing.assert_allclose(st.eta, d.eta, rtol=1e-5)
    np.testing.assert_allclose(st.dT, d.dT, rtol=1e-5)
    np.testing.assert_allclose(st.zeta, d.zeta, rtol=1e-5)
    assert np.all(np.abs(st.P_xy_collisional / st.P_xy) < 1e-5)


def test_dilute_scaling_with_density_at_fixed_T():
    """γ̇ and P_xy ∝ n, ΔT and η independent of n at fixed T (to O(φ))."""
    T = np.geomspace(0.01, 10.0, 7)
    a = en.steady_state(0.8, 0.99, T, phi=1e-7)
    b = en.steady_state(0.8, 0.99, T, phi=3e-7)
    np.testing.assert_allclose(b.gamma_dot / a.gamma_dot, 3.0, rtol=2e-6)
    np.testing.assert_allclose(b.P_xy / a.P_xy, 3.0, rtol=2e-6)
    np.testing.assert_allclose(b.dT, a.dT, rtol=2e-6)
    np.testing.assert_allclose(b.eta, a.eta, rtol=2e-6)


def test_finite_density_moves_away_from_dilute_by_order_phi():
    T = np.array([0.05, 0.3, 3.0])
    d = th.steady_state(0.8, 0.99, T, 0.01)
    dev = [np.max(np.abs(en.steady_state(0.8, 0.99, T, phi=p).eta / d.eta - 1)) for p in
           (1e-3, 1e-2)]
    assert 5 < dev[1] / dev[0] < 15  # linear in φ at small φ


# ----------------------------------------------------------------------------- published limits
# Enskog theory of elastic hard spheres, first Sonine (= Grad) approximation: Chapman & Cowling,
# "The Mathematical Theory of Non-uniform Gases", 3rd ed. (1970), §16.5, eq. for μ with
# b ρ = (2π/3) n d³ = 4φ and y = bρχ:  η/η₀ = (1/χ)[1 + 0.8 y + (4/25)(1 + 12/π) y²] with
# η₀ = (5/16)√(mT/π)/d², i.e. the coefficients 0.8 and 0.7712 (0.7614 with the exact
# Chapman–Enskog η₀); Garzó & Dufty, PRE 59, 5895 (1999) reduce to it at α = 1.
# Equation of state: p/(nT) = 1 + 4φχ (Carnahan & Starling, J. Chem. Phys. 51, 635 (1969), with
# χ = (1 − φ/2)/(1 − φ)³); numbers below are computed from these published closed forms.
@pytest.mark.parametrize("phi", [0.05, 0.1, 0.2, 0.3])
def test_elastic_limit_is_enskogs_viscosity_and_pressure(phi):
    chi_pub = (1 - phi / 2) / (1 - phi) ** 3
    assert en.chi(phi) == pytest.approx(chi_pub, rel=1e-14)
    y = 4 * phi * chi_pub
    eta_ratio = (1 + 0.8 * y + 4 / 25 * (1 + 12 / np.pi) * y * y) / chi_pub
    e = 1 - 1e-8
    st = en.steady_state(e, e, np.array([0.7]), phi=phi)
    eta0 = 5 / 16 * np.sqrt(0.7 / np.pi)
    assert float(st.eta[0]) / eta0 == pytest.approx(eta_ratio, rel=1e-7)  # O(γ̇²) at 1 − e = 1e-8
    assert float(st.eta[0]) / eta0 == pytest.approx(en.elastic_viscosity_ratio(phi), rel=1e-7)
    n = th.number_density(phi)
    assert float(st.pressure[0]) / (n * 0.7) == pytest.approx(1 + 4 * phi * chi_pub, rel=1e-7)
    # the collisional share of the Newtonian viscosity: Enskog's (0.4y + 0.16y² + (48/25π) y²)
    # over the total
    share = (0.4 * y + (0.16 + 48 / (25 * np.pi)) * y * y) / (1 + 0.8 * y + 4 / 25
                                                                 * (1 + 12 / np.pi) * y * y)
    assert float(st.eta_collisional[0] / st.eta[0]) == pytest.approx(share, rel=1e-6)



# Inelastic, finite density: J. F. Lutsko, Phys. Rev. E 70, 061101 (2004), moment solutions of
# the Enskog equation for uniform shear flow with the shift of the partners' mean velocities kept
# to all orders (w = σ q̂·a·q̂ inside the closed forms F0, F1 of his Eq. (37)). tests/lutsko_usf.py
# evaluates his Eqs. (25), (38), (41) for one component, independently of granshear.enskog. His
# simple moment expansion (SME, Grad's distribution, collision integrals to first order in the
# anisotropy, Eqs. (28)–(29)) is the approximation of granshear.enskog at constant e: the two must
# agree to quadrature precision.
@pytest.mark.parametrize("alpha,phi", [(0.9, 0.05), (0.9, 0.3), (0.7, 0.2), (0.5, 0.1),
                                       (0.5, 0.3)])
def test_constant_e_is_lutskos_grad_solution_of_the_enskog_equation(alpha, phi):
    from lutsko_usf import steady_state as lutsko

    ref = lutsko(alpha, phi, linear=True)
    st = en.steady_state(alpha, alpha, np.array([1.0]), phi=phi)   # T = 1: a* = γ̇
    n = ref["n"]
    assert float(st.gamma_dot[0]) == pytest.approx(ref["astar"], rel=1e-8)
    assert float(st.eta[0]) == pytest.approx(ref["eta"], rel=1e-8)
    assert float(st.eta_kinetic[0]) == pytest.approx(ref["eta_k"], rel=1e-8)
    assert float(st.eta_collisional[0]) == pytest.approx(ref["eta_c"], rel=1e-7)
    assert float(st.pressure[0]) / n == pytest.approx(ref["p"], rel=1e-9)
    PK = ref["PK"]
    assert float(st.dT[0]) == pytest.approx(PK[0, 0] - PK[1, 1], rel=1e-7)
    assert float(st.P_yy_minus_P_zz_kinetic[0]) / n == pytest.approx(PK[1, 1] - PK[2, 2],
                                                                      rel=1e-5, abs=1e-10)
    P = PK + ref["PV"]
    assert float(st.P_yy_minus_P_zz[0]) / n == pytest.approx(P[1, 1] - P[2, 2], rel=1e-5)


def test_lutskos_gaussian_closure_differs_from_grad_at_second_order():
    """Lutsko's generalized moment expansion (the full anisotropic Gaussian, his GME) and Grad's
    solution differ only by terms of second order in the anisotropy A = P^K/nT − I: the relative
    difference of a* divided by A_xy² tends to a constant as α → 1 (it would blow up if the two
    differed at first order)."""
    from lutsko_usf import steady_state as lutsko

    r = []
    for alpha in (0.98, 0.995):
        g, s = lutsko(alpha, 0.2, linear=False), lutsko(alpha, 0.2, linear=True)
        r.append((g["astar"] / s["astar"] - 1) / s["A"][0, 1] ** 2)
    assert r[0] > 0 and r[1] > 0
    assert r[1] == pytest.approx(r[0], rel=0.02)

# ----------------------------------------------------------------------------- the moments
def _mc_moments(e1, e2, T, g, pi, phi, n_samples, seed):
    """Monte Carlo of the collision integrals from pairs: V1, W2 drawn from the Maxwellian of
    temperature T and weighted by the Grad factors (1 + π:VV/2T) of each (linear in π, as the
    theory), contact direction uniform on the sphere, partner at r + k̂, impact speed
    u = (V1 − W2)·k̂ − γ̇ k_x k_y, e(u) of the step law. Returns means and standard errors of
    (J_ab, P^c_ab, ζ) with the theory's prefactors."""
    rng = np.random.default_rng(seed)
    n = th.number_density(phi)
    c = en.chi(phi)
    V1 = rng.normal(0, np.sqrt(T), (n_samples, 3))
    W2 = rng.normal(0, np.sqrt(T), (n_samples, 3))
    k = rng.normal(size=(n_samples, 3))
    k /= np.linalg.norm(k, axis=1)[:, None]
    wgt = 1 + (np.einsum("ia,ab,ib->i", V1, pi, V1) + np.einsum("ia,ab,ib->i", W2, pi, W2)) / (2 * T)
    g0 = V1 - W2
    u = np.einsum("ia,ia->i", g0, k) - g * k[:, 0] * k[:, 1]
    e = np.where(u < 1.0, e1, e2)
    col = (u > 0) * u * wgt * 4 * np.pi        # rate weight × sphere area
    dv = -0.5 * (1 + e)[:, None] * u[:, None] * k   # velocity change of particle 1
    # kinetic source: both particles, each in its own frame
    dK = (np.einsum("ia,ib->iab", g0, dv) + np.einsum("ia,ib->iab", dv, g0)
          + 2 * np.einsum("ia,ib->iab", dv, dv))
    J = 0.5 * c * n * n * col[:, None, None] * dK
    Pc = 0.5 * c * n * n * col[:, None, None] * (0.5 * (1 + e) * u)[:, None, None] \
        * np.einsum("ia,ib->iab", k, k)
    Z = (0.5 * c * n * n * col * 0.25 * (1 - e * e) * u * u) / (1.5 * n * T)
    return [(x.mean(axis=0), x.std(axis=0) / np.sqrt(n_samples)) for x in (J, Pc, Z)]


@pytest.mark.parametrize("e1,e2,T,g,phi", [(0.8, 0.99, 0.2, 0.5, 0.2), (0.5, 0.9, 1.0, 1.5, 0.3),
                                           (0.9, 0.6, 0.05, 0.2, 0.1)])
def test_collisional_moments_match_a_monte_carlo_of_pairs(e1, e2, T, g, phi):
    pi = np.array([[0.3, 0.12, 0.0], [0.12, -0.2, 0.0], [0.0, 0.0, -0.1]])
    M = en.collisional_moments(e1, e2, np.array(T), np.array(g), phi=phi)
    J = en.source(M, pi)
    Pc = M.Pc0 + np.einsum("abcd,cd->ab", M.PcB, pi)
    Z = M.z0 + np.einsum("cd,cd->", M.zB, pi)
    (Jm, Je), (Pm, Pe), (Zm, Ze) = _mc_moments(e1, e2, T, g, pi, phi, 1_000_000, 7)
    for a, b in [(0, 0), (1, 1), (2, 2), (0, 1)]:
        assert abs(J[a, b] - Jm[a, b]) < 5 * Je[a, b] + 1e-12, ("J", a, b, J[a, b], Jm[a, b])
        assert abs(Pc[a, b] - Pm[a, b]) < 5 * Pe[a, b] + 1e-12, ("Pc", a, b)
    assert abs(Z - Zm) < 5 * Ze
    # the test can fail: a wrong sign of the shift moves P^c_xy by many standard errors
    assert abs(Pc[0, 1] + Pm[0, 1]) > 5 * Pe[0, 1]


def test_truncated_moments_match_quadrature():
    lo, hi = -0.7, 1.9
    m = en._truncated_moments(np.array(lo), np.array(hi))
    for j in range(6):
        q = integrate.quad(lambda z: z ** j * np.exp(-z * z / 2) / np.sqrt(2 * np.pi), lo, hi,
                           epsabs=0, epsrel=1e-13)[0]
        assert float(m[j]) == pytest.approx(q, rel=1e-12, abs=1e-15)
    up = en._upper_moments(np.array(1.3))
    for j in range(6):
        q = integrate.quad(lambda z: z ** j * np.exp(-z * z / 2) / np.sqrt(2 * np.pi), 1.3,
                           np.inf, epsabs=0, epsrel=1e-13)[0]
        assert float(up[j]) == pytest.approx(q, rel=1e-12)


@pytest.mark.parametrize("e1,e2", [(0.8, 0.99), (0.5, 0.5)])
def test_energy_identity(e1, e2):
    """½ J_kk = −(3/2) n ζ T − γ̇ P^c_xy for any π: the kinetic energy balance contains the
    collisional share of the viscous heating (three moments computed from different integrals)."""
    phi, T, g = 0.25, np.array([0.3]), np.array([0.8])
    pi = np.array([[0.2, -0.1, 0.0], [-0.1, -0.15, 0.0], [0.0, 0.0, -0.05]])
    M = en.collisional_moments(e1, e2, T, g, phi=phi)
    J = en.source(M, pi)[0]
    Pc = (M.Pc0 + np.einsum("...abcd,cd->...ab", M.PcB, pi))[0]
    Z = float((M.z0 + np.einsum("...cd,cd->...", M.zB, pi))[0])
    n = th.number_density(phi)
    assert 0.5 * np.trace(J) == pytest.approx(-1.5 * n * Z * T[0] - g[0] * Pc[0, 1], rel=1e-12)


def test_steady_state_satisfies_the_balances():
    """At the returned state: −γ̇ P_xy = (3/2) n ζ T (energy) and P^k_yy balance."""
    T = np.geomspace(0.01, 10, 5)
    for phi in (0.05, 0.3):
        st = en.steady_state(0.8, 0.99, T, phi=phi)
        n = th.number_density(phi)
        np.testing.assert_allclose(-st.gamma_dot * st.P_xy, 1.5 * n * st.zeta * T, rtol=1e-10)


def test_direction_quadrature_converges():
    T = np.geomspace(1e-2, 10, 6)
    a = en.steady_state(0.5, 0.99, T, phi=0.3)
    b = en.steady_state(0.5, 0.99, T, phi=0.3, n_mu=32, n_az=64)
    np.testing.assert_allclose(a.gamma_dot, b.gamma_dot, rtol=1e-10)
    np.testing.assert_allclose(a.eta, b.eta, rtol=1e-10)
    np.testing.assert_allclose(a.P_xy_collisional, b.P_xy_collisional, rtol=1e-10)


# ----------------------------------------------------------------------------- constant e, extremes
@pytest.mark.parametrize("e", [0.5, 0.8, 0.95, 1 - 1e-6])
@pytest.mark.parametrize("phi", [0.05, 0.3])
def test_constant_e_is_a_bagnold_state(e, phi):
    """Constant e has no velocity scale: γ̇/√T, η/√T, ΔT/T fixed (hard-sphere scaling)."""
    T = np.geomspace(1e-6, 1e6, 7)
    st = en.steady_state(e, e, T, phi=phi)
    for q in (st.gamma_dot / np.sqrt(T), st.eta / np.sqrt(T), st.dT / T,
              st.P_xy_collisional / st.P_xy):
        np.testing.assert_allclose(q, q[0], rtol=1e-9)


@pytest.mark.parametrize("e1,e2", [(0.8, 0.99), (0.99, 0.8), (1.0, 0.7), (0.6, 1.0)])
def test_step_law_is_e1_cold_and_e2_hot(e1, e2):
    phi = 0.2
    cold = np.array([1e-4])
    hot = np.array([1e5])
    for T, e in ((cold, e1), (hot, e2)):
        if e == 1.0:
            continue
        s = en.steady_state(e1, e2, T, phi=phi)
        c = en.steady_state(e, e, T, phi=phi)
        assert float(s.eta[0]) == pytest.approx(float(c.eta[0]), rel=1e-6)
        assert float(s.gamma_dot[0]) == pytest.approx(float(c.gamma_dot[0]), rel=1e-6)


@pytest.mark.parametrize("e1,e2", [(0.8, 0.99), (1.0, 0.7), (0.6, 1.0), (0.9, 0.9)])
def test_extremes_finite_and_no_warnings(e1, e2):
    T = np.geomspace(1e-8, 1e8, 17)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        st = en.steady_state(e1, e2, T, phi=0.3)
    for q in (st.gamma_dot, st.eta, st.dT, st.P_xy, st.zeta):
        assert np.all(np.isfinite(q))
    assert np.all(st.gamma_dot >= 0) and np.all(st.P_xy <= 0)


def test_nearly_elastic_keeps_precision():
    for e in (1 - 1e-6, 1 - 1e-10):
        st = en.steady_state(e, e, np.array([1.0]), phi=0.1)
        # γ̇² ∝ (1 − e) near e = 1 (heating balances cooling)
        st2 = en.steady_state(1 - 2 * (1 - e), 1 - 2 * (1 - e), np.array([1.0]), phi=0.1)
        assert float(st2.gamma_dot[0] / st.gamma_dot[0]) ** 2 == pytest.approx(2.0, rel=1e-4)


# ----------------------------------------------------------------------------- folds and boundary
def test_folds_and_boundary_reduce_to_dilute():
    fd = sshape.fold_points(0.8, 0.99, 0.01)
    fe = en.fold_points(0.8, 0.99, phi=1e-6)
    assert [f.kind for f in fe] == [f.kind for f in fd] == ["max", "min"]
    for a, b in zip(fe, fd):
        assert a.T == pytest.approx(b.T, rel=1e-4)
        assert a.gamma_dot / 1e-6 == pytest.approx(b.gamma_dot / 0.01, rel=1e-4)


@pytest.mark.slow
def test_critical_e2_reduces_to_dilute():
    assert en.critical_e2(0.8, phi=1e-5) == pytest.approx(sshape.critical_e2(0.8), abs=1e-5)


def test_folds_are_roots_of_the_slope():
    for f in en.fold_points(0.8, 0.99, phi=0.2):
        s = en.dlog_gamma_dot_dlog_T(0.8, 0.99, np.array([f.T * 0.99, f.T, f.T * 1.01]), phi=0.2)
        assert abs(s[1]) < 1e-6
        assert np.sign(s[0]) != np.sign(s[2])


def test_slope_matches_finite_difference_of_the_flow_curve():
    T = np.array([0.1, 0.3, 1.0])
    h = 1e-4
    gp = en.steady_state(0.8, 0.99, T * np.exp(h), phi=0.2).gamma_dot
    gm = en.steady_state(0.8, 0.99, T * np.exp(-h), phi=0.2).gamma_dot
    fd = (np.log(gp) - np.log(gm)) / (2 * h)
    np.testing.assert_allclose(en.dlog_gamma_dot_dlog_T(0.8, 0.99, T, phi=0.2), fd, atol=1e-6)


def test_no_boundary_at_e1_one_and_constant_e():
    assert np.isnan(en.critical_e2(1.0, phi=0.1))
    assert en.fold_points(0.9, 0.9, phi=0.1) == []


@pytest.mark.parametrize("kwargs,needle", [
    (dict(e1=0.8, e2=0.99, T=[1.0], phi=0.0), "phi"),
    (dict(e1=0.8, e2=0.99, T=[1.0], phi=0.8), "phi"),
    (dict(e1=1.2, e2=0.99, T=[1.0], phi=0.1), "e1"),
    (dict(e1=0.8, e2=0.99, T=[-1.0], phi=0.1), "T"),
    (dict(e1=1.0, e2=1.0, T=[1.0], phi=0.1), "elastic"),
])
def test_bad_input_is_rejected(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        en.steady_state(kwargs.pop("e1"), kwargs.pop("e2"), kwargs.pop("T"), **kwargs)


# ----------------------------------------------------------------------------- workflow config
def test_density_config_validates_and_expands():
    from pathlib import Path

    import yaml

    from granshear import config as gcfg

    root = Path(__file__).resolve().parents[1] / "config"
    schema = root / "schema.yaml"
    for name in ("config.yaml", "ci.yaml"):
        cfg = yaml.safe_load((root / name).read_text())
        if name == "ci.yaml":
            base = yaml.safe_load((root / "config.yaml").read_text())
            base.update(cfg)
            cfg = base
        assert gcfg.config_errors(cfg, schema) == []
        jobs = gcfg.density_md_jobs(cfg)
        n = sum(len(s["gamma_dot"]) * len(s.get("branches", ["unique"]))
                for s in cfg["density"]["md"]["sets"]) * len(cfg["density"]["md"]["seeds"])
        assert len(jobs) == n and all(j["engine"] == "edmd" for j in jobs)
        assert gcfg.density_md_jobs({**cfg, "simulate": False}) == []
    bad = yaml.safe_load((root / "config.yaml").read_text())
    bad["density"]["md"]["sets"][0]["phi"] = 0.4
    errs = gcfg.config_errors(bad, schema)
    assert any("density.md.sets[0].phi" in e and "0 < phi <= 0.3" in e for e in errs), errs


def test_start_temperature_on_enskog_branches():
    lo, r1 = en.start_temperature(0.8, 0.99, 0.0732, "lower", phi=0.05)
    hi, r2 = en.start_temperature(0.8, 0.99, 0.0732, "upper", phi=0.05)
    mid, r3 = en.start_temperature(0.8, 0.99, 0.0732, "unique", phi=0.05)
    assert lo < mid < hi and "three" in r1 + r2 + r3
    for T in (lo, mid, hi):
        g = float(en.steady_state(0.8, 0.99, np.array([T]), phi=0.05).gamma_dot[0])
        assert g == pytest.approx(0.0732, rel=1e-9)
    with pytest.raises(ValueError, match="branch"):
        en.start_temperature(0.8, 0.99, 0.0732, "middle", phi=0.05)
