"""Grad theory: Ω closed forms against quadrature, Bagnold limits, extremes, bad input."""
import numpy as np
import pytest
from scipy import integrate

from granshear import theory as th
from granshear.restitution import StepRestitution

E_PAIRS = [(0.8, 0.99), (0.99, 0.8), (0.5, 0.95), (0.9, 0.9), (1.0, 0.7), (0.6, 1.0)]
T_GRID = [0.01, 0.1, 0.25, 1.0, 10.0]


def _quad_omega(kind, n, e1, e2, T):
    """Integrate the paper's definitions of Ω_n^(i) over g ∈ (0, ∞), cos θ ∈ (0, 1).

    e is evaluated at the normal impact speed v_n = g cosθ v_T with v_T = √(2T) (g is the relative
    speed in units of v_T: the Maxwellian weight is e^{−g²/2}). The Ω^(2) integrand is
    sin²θ cos³θ (NOTES.md item 1: the paper prints cos²θ, which contradicts its own closed form).
    """
    law = StepRestitution(e1, e2)
    vT = np.sqrt(2.0 * T)
    s = 1.0 / vT  # threshold in g cosθ

    def inner(g):
        def f(c):
            e = law.e(g * c * vT)
            if kind == 1:
                w = (1.0 - e * e) * c**3
            else:
                w = (1.0 + e) ** 2 * (1.0 - c * c) * c**3
            return w
        pts = [s / g] if 0 < s / g < 1 else None
        val = integrate.quad(f, 0.0, 1.0, points=pts, epsabs=0, epsrel=1e-13, limit=200)[0]
        return val * g**n * np.exp(-0.5 * g * g)

    return integrate.quad(inner, 0.0, np.inf, epsabs=0, epsrel=1e-12, limit=400,
                          points=None)[0] if s == 0 else (
        integrate.quad(inner, 0.0, s, epsabs=0, epsrel=1e-12, limit=200)[0]
        + integrate.quad(inner, s, np.inf, epsabs=0, epsrel=1e-12, limit=400)[0])


@pytest.mark.parametrize("e1,e2", [(0.8, 0.99), (0.99, 0.8), (1.0, 0.7), (0.5, 0.95)])
@pytest.mark.parametrize("T", [0.02, 0.25, 3.0])
def test_omega_closed_forms_match_quadrature(e1, e2, T):
    for kind, n, closed in [(1, 5, th.omega_5_1), (1, 7, th.omega_7_1), (2, 7, th.omega_7_2)]:
        q = _quad_omega(kind, n, e1, e2, T)
        c = float(closed(e1, e2, T))
        assert c == pytest.approx(q, rel=1e-8), (kind, n, e1, e2, T)


def test_misprinted_omega2_integrand_is_not_the_closed_form():
    """NOTES.md item 1: with sin²θ cos²θ the quadrature is off by ~60%; the closed form is cos³."""
    e = 0.9
    cos2 = integrate.dblquad(lambda c, g: (1 + e) ** 2 * (1 - c * c) * c**2 * g**7
                             * np.exp(-g * g / 2), 0, np.inf, 0, 1)[0]
    closed = float(th.omega_7_2(e, e, 1.0))
    assert abs(cos2 / closed - 1) > 0.3


def test_constant_e_rates_are_the_known_ones():
    """ζ = (4/3)√π n (1−e²)√T (Haff), ν = ν0 (1+e)(3−e)/4 with ν0 = (16/5) n √(πT)."""
    T = np.geomspace(1e-3, 1e3, 13)
    n = th.number_density(0.01)
    for e in (0.3, 0.8, 0.99):
        assert np.allclose(th.zeta(e, e, T), 4 / 3 * np.sqrt(np.pi) * n * (1 - e * e) * np.sqrt(T),
                           rtol=1e-14)
        nu0 = 16 / 5 * n * np.sqrt(np.pi * T)
        assert np.allclose(th.nu(e, e, T), nu0 * (1 + e) * (3 - e) / 4, rtol=1e-14)


@pytest.mark.parametrize("e", [0.2, 0.5, 0.8, 0.95, 0.99, 1 - 1e-6])
@pytest.mark.parametrize("phi", [0.01, 0.1])
def test_constant_e_steady_state_is_bagnold(e, phi):
    T = np.geomspace(1e-8, 1e8, 33)
    st = th.steady_state(e, e, T, phi)
    b = th.bagnold(e, st.gamma_dot, phi)
    np.testing.assert_allclose(b.T, T, rtol=1e-12)
    np.testing.assert_allclose(b.dT, st.dT, rtol=1e-12)
    np.testing.assert_allclose(b.eta, st.eta, rtol=1e-12)


@pytest.mark.parametrize("e1,e2", [(0.8, 0.99), (0.99, 0.8), (0.6, 0.95), (1.0, 0.8), (0.7, 1.0)])
def test_step_law_approaches_e1_law_cold_and_e2_law_hot(e1, e2):
    cold = th.steady_state(e1, e2, np.array([1e-4, 1e-6, 1e-8]))
    if e1 < 1:
        b = th.bagnold(e1, cold.gamma_dot)
        np.testing.assert_allclose(cold.T / b.T, 1.0, rtol=1e-9)
        np.testing.assert_allclose(cold.eta / b.eta, 1.0, rtol=1e-9)
    hot = th.steady_state(e1, e2, np.array([1e4, 1e6, 1e8]))
    if e2 < 1:
        b = th.bagnold(e2, hot.gamma_dot)
        # corrections are O(x²) = O(1/(16 T²)) relative
        np.testing.assert_allclose(hot.T / b.T, 1.0, rtol=1e-7)
        np.testing.assert_allclose(hot.eta / b.eta, 1.0, rtol=1e-7)


@pytest.mark.parametrize("e1,e2", [(1 - 1e-12, 1 - 1e-12), (1 - 1e-12, 0.8), (0.8, 1 - 1e-12),
                                   (1.0, 0.8), (0.8, 1.0), (0.5, 0.5)])
def test_extremes_finite_and_no_warnings(e1, e2):
    T = np.geomspace(1e-8, 1e8, 161)
    with np.errstate(over="raise", invalid="raise", divide="raise"):  # underflow to 0 is exact here
        st = th.steady_state(e1, e2, T)
        s = th.dlog_gamma_dot_dlog_T(e1, e2, T)
    for name in ("gamma_dot", "dT", "P_xy", "eta", "zeta", "nu"):
        a = getattr(st, name)
        assert np.all(np.isfinite(a)), name
    assert np.all(st.P_xy <= 0) and np.all(st.eta > 0) and np.all(st.gamma_dot >= 0)
    assert np.all(np.isfinite(s))


def test_nearly_elastic_constant_e_keeps_full_precision():
    """e = 1 − 1e-12: ζ ∝ (1 − e²) ≈ 2e-12 must not lose digits to cancellation."""
    e = 1 - 1e-12
    T = np.array([1e-6, 1.0, 1e6])
    z = th.zeta(e, e, T)
    exact = 4 / 3 * np.sqrt(np.pi) * th.number_density(0.01) * (1 - e) * (1 + e) * np.sqrt(T)
    np.testing.assert_allclose(z, exact, rtol=1e-13)
    # step law with e2 → 1: the hot limit tends to the e2 = 1 − 1e-12 cooling rate, not to garbage
    z = th.zeta(0.8, e, np.array([1e8]))
    exact = 4 / 3 * np.sqrt(np.pi) * th.number_density(0.01) * np.sqrt(1e8)
    x = 1 / 4e8
    expected = exact * ((1 - 0.64) * x * x / 2 + (1 - e) * (1 + e))  # P(2,x) ≈ x²/2
    assert float(z[0]) == pytest.approx(float(expected), rel=1e-6)


def test_e1_one_cold_limit_has_vanishing_shear_rate():
    """e1 = 1, e2 < 1: cold gas collides elastically, so γ̇ → 0 faster than any power of T."""
    st = th.steady_state(1.0, 0.8, np.array([1e-3, 1e-2]))
    assert st.gamma_dot[0] < 1e-40 and st.gamma_dot[1] > 0


def test_derivative_matches_finite_difference():
    T = np.geomspace(1e-3, 1e2, 50)
    for e1, e2 in [(0.8, 0.99), (0.99, 0.8), (0.5, 0.9)]:
        h = 1e-6
        lg = lambda t: np.log(th.steady_state(e1, e2, t).gamma_dot)  # noqa: E731
        fd = (lg(T * np.exp(h)) - lg(T * np.exp(-h))) / (2 * h)
        np.testing.assert_allclose(th.dlog_gamma_dot_dlog_T(e1, e2, T), fd, atol=1e-7)


def test_fraction_above_and_collision_frequency():
    assert float(th.fraction_above(0.25)) == pytest.approx(np.exp(-1.0), rel=1e-15)
    n = th.number_density(0.01)
    assert float(th.collision_frequency(1.0, 0.01)) == pytest.approx(4 * n * np.sqrt(np.pi))
    assert th.chi_carnahan_starling(0.01) == pytest.approx(0.995 / 0.99**3, rel=1e-14)


def test_gamma_dot_scales_with_density_eta_does_not():
    T = np.geomspace(1e-2, 10, 7)
    a = th.steady_state(0.8, 0.99, T, phi=0.01)
    b = th.steady_state(0.8, 0.99, T, phi=0.05)
    np.testing.assert_allclose(b.gamma_dot / a.gamma_dot, 5.0, rtol=1e-13)
    np.testing.assert_allclose(b.eta, a.eta, rtol=1e-13)


def test_temperatures_at_inverts_the_flow_curve():
    from granshear.sshape import bistable_window

    lo, hi = bistable_window(0.8, 0.99)
    for g in (0.3 * lo, lo * 1.001, 0.5 * (lo + hi), hi * 0.999, 3 * hi):
        Ts = th.temperatures_at(0.8, 0.99, g)
        inside = lo < g < hi
        assert len(Ts) == (3 if inside else 1)
        np.testing.assert_allclose(th.steady_state(0.8, 0.99, Ts).gamma_dot, g, rtol=1e-12)


@pytest.mark.parametrize("kwargs,needle", [
    (dict(e1=1.0, e2=1.0, T=1.0), "elastic"),
    (dict(e1=0.0, e2=0.8, T=1.0), "e1 must be in (0, 1]"),
    (dict(e1=0.8, e2=1.2, T=1.0), "e2 must be in (0, 1]"),
    (dict(e1=-0.1, e2=0.8, T=1.0), "e1"),
    (dict(e1=float("nan"), e2=0.8, T=1.0), "e1"),
    (dict(e1=0.8, e2=0.9, T=0.0), "T must be finite and > 0"),
    (dict(e1=0.8, e2=0.9, T=[1.0, -1.0]), "T must be finite and > 0"),
    (dict(e1=0.8, e2=0.9, T=1.0, phi=0.0), "phi"),
    (dict(e1=0.8, e2=0.9, T=1.0, phi=-0.01), "phi"),
    (dict(e1=0.8, e2=0.9, T=1.0, v_c=0.0), "v_c"),
    (dict(e1=0.8, e2=0.9, T=1.0, v_c=-1.0), "v_c"),
])
def test_bad_input_is_rejected_with_a_clear_message(kwargs, needle):
    with pytest.raises(ValueError, match=None) as ei:
        th.steady_state(**kwargs)
    assert needle in str(ei.value)


def test_v_c_is_the_unit_of_temperature():
    """T*/v_c²: the steady state at (T, v_c) equals that at (T/v_c², 1) with γ̇ scaled by v_c."""
    T = np.geomspace(1e-2, 1e2, 9)
    a = th.steady_state(0.8, 0.99, T, v_c=2.0)
    b = th.steady_state(0.8, 0.99, T / 4.0)
    np.testing.assert_allclose(a.gamma_dot, 2.0 * b.gamma_dot, rtol=1e-13)
    np.testing.assert_allclose(a.eta, 2.0 * b.eta, rtol=1e-13)


def test_chi_rescales_rates():
    T = np.geomspace(1e-2, 10, 7)
    a = th.steady_state(0.8, 0.99, T)
    b = th.steady_state(0.8, 0.99, T, chi=1.1)
    np.testing.assert_allclose(b.gamma_dot, 1.1 * a.gamma_dot, rtol=1e-14)
    np.testing.assert_allclose(b.eta, a.eta / 1.1, rtol=1e-14)
    np.testing.assert_allclose(b.dT, a.dT, rtol=1e-14)
    with pytest.raises(ValueError, match="chi"):
        th.steady_state(0.8, 0.99, T, chi=0.9)


def test_temperatures_at_with_chi():
    g = 0.02
    T1 = th.temperatures_at(0.8, 0.8, g)
    Tc = th.temperatures_at(0.8, 0.8, g, chi=1.1)
    np.testing.assert_allclose(Tc, T1 / 1.1**2, rtol=1e-12)  # Bagnold: T ∝ (γ̇/χ)²


# ----------------------------------------------------------------------------- time dependence
LAWS_S = [(0.8, 0.99), (0.5, 0.97), (0.89, 0.999)]


@pytest.mark.parametrize("e1,e2", E_PAIRS)
@pytest.mark.parametrize("chi", [1.0, 1.026])
def test_moment_equations_vanish_at_the_steady_state(e1, e2, chi):
    """steady_state is a fixed point of the moment equations to round-off (each residual is
    compared with the size of the terms that cancel in it)."""
    T = np.array(T_GRID)
    s = th.steady_state(e1, e2, T, phi=0.02, chi=chi)
    r = th.moment_rhs(e1, e2, s.T, s.dT, s.P_xy, s.gamma_dot, phi=0.02, chi=chi)
    n = th.number_density(0.02)
    scale = (s.zeta * s.T, s.nu * s.dT, s.nu * np.abs(s.P_xy) + s.gamma_dot * n * s.T)
    for res, sc in zip(r, scale):
        assert np.all(np.abs(res) <= 4e-16 * sc)


@pytest.mark.parametrize("control", ["rate", "stress"])
@pytest.mark.parametrize("e1,e2", [(0.8, 0.99), (0.99, 0.8), (1.0, 0.7), (0.6, 1.0)])
def test_moment_jacobian_matches_finite_differences(e1, e2, control):
    """The closed-form Jacobian against central differences, at states off the steady state."""
    n = th.number_density(0.01)
    rng = np.random.default_rng(1)
    for T in (0.03, 0.2, 1.5):
        dT, P, g = 0.2 * T, -0.3 * n * T, 0.011 + 0.01 * rng.random()
        J = th.moment_jacobian(e1, e2, T, dT, P, g, control=control)
        if control == "rate":
            def f(y):
                return np.array(th.moment_rhs(e1, e2, y[0], y[1], y[2], g))
            y0 = np.array([T, dT, P])
        else:
            def f(y):  # P_xy held: gamma_dot from dP_xy/dt = 0
                gs = -float(th.nu(e1, e2, y[0])) * P / (n * (y[0] - y[1] / 3))
                return np.array(th.moment_rhs(e1, e2, y[0], y[1], P, gs)[:2])
            y0 = np.array([T, dT])
        fd = np.empty_like(J)
        for j in range(y0.size):
            h = 1e-6 * abs(y0[j])
            yp, ym = y0.copy(), y0.copy()
            yp[j] += h
            ym[j] -= h
            fd[:, j] = (f(yp) - f(ym)) / (2 * h)
        np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-8 * np.abs(fd).max())


@pytest.mark.parametrize("e1,e2", LAWS_S)
def test_leading_rate_eigenvalue_changes_sign_exactly_at_the_folds(e1, e2):
    """Under rate control the leading eigenvalue is < 0 on the lower and upper branches, > 0 on
    the middle one, and its roots (Brent in ln T) are the folds that sshape root-finds."""
    from scipy import optimize

    from granshear import sshape as ss

    folds = ss.fold_points(e1, e2)
    assert len(folds) == 2

    def lead(u):
        return float(th.stability(e1, e2, np.exp(u))[0].real)

    for f in folds:
        u = np.log(f.T)
        assert lead(u - 0.01) * lead(u + 0.01) < 0
        root = optimize.brentq(lead, u - 0.01, u + 0.01, xtol=1e-14, rtol=1e-15)
        assert abs(root - u) < 1e-9, (f.kind, root - u)
    T = np.geomspace(1e-3, 1e2, 400)
    lam = th.stability(e1, e2, T)[:, 0].real
    middle = (T > folds[0].T) & (T < folds[1].T)
    assert np.all(lam[middle] > 0) and np.all(lam[~middle] < 0)
    # the leading mode is real; the other two are a decaying complex pair
    lam_all = th.stability(e1, e2, T)
    assert np.all(lam_all[:, 0].imag == 0) and np.all(lam_all[:, 1:].real < 0)


@pytest.mark.parametrize("e1,e2", LAWS_S + [(0.99, 0.8), (0.8, 0.95), (0.8, 1.0)])
def test_stress_control_stabilises_every_branch(e1, e2):
    """Under stress control the steady state is stable at every T, the middle branch included,
    and the flow curve is single-valued in the stress: -P_xy(T) increases with T."""
    T = np.geomspace(1e-3, 1e3, 600)
    lam = th.stability(e1, e2, T, control="stress")
    assert lam.shape == (600, 2)
    assert np.all(lam.real < 0)
    assert np.all(np.diff(-th.steady_state(e1, e2, T).P_xy) > 0)


def test_stability_shapes_and_controls():
    assert th.stability(0.8, 0.99, 0.2).shape == (3,)
    assert th.stability(0.8, 0.99, [[0.1, 0.2]], control="stress").shape == (1, 2, 2)
    lam = th.stability(0.8, 0.99, [0.1, 0.3, 1.0])
    assert np.all(np.diff(lam.real, axis=-1) <= 0)  # sorted, leading first
    with pytest.raises(ValueError, match="control must be 'rate'"):
        th.stability(0.8, 0.99, 0.2, control="strain")
    with pytest.raises(ValueError, match="T must be finite and > 0"):
        th.stability(0.8, 0.99, -1.0)
    with pytest.raises(ValueError, match="e1 = e2 = 1"):
        th.stability(1.0, 1.0, 0.2)


def test_relaxation_time_diverges_at_the_folds_like_one_over_s():
    """Critical slowing down: under rate control tau = -1/lambda_0 diverges at each fold with
    tau * s finite and continuous across it (s = d ln gamma_dot/d ln T); under stress control tau
    stays finite there."""
    from granshear import sshape as ss

    for f in ss.fold_points(0.8, 0.99):
        prods = []
        for fac in (1 - 1e-4, 1 + 1e-4):
            T = f.T * fac
            tau = float(th.relaxation_time(0.8, 0.99, T))
            s = float(th.dlog_gamma_dot_dlog_T(0.8, 0.99, T))
            assert abs(tau) > 1e6
            prods.append(tau * s)
        assert prods[0] > 0 and prods[1] == pytest.approx(prods[0], rel=1e-3)
        assert 0 < float(th.relaxation_time(0.8, 0.99, f.T, control="stress")) < 1e3
