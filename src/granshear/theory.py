"""Grad's kinetic theory of the uniformly sheared dilute gas with the step restitution law.

Every function takes reduced quantities (m = d = v_c = 1 unless ``v_c`` is given; see
:mod:`granshear`) and is vectorised over ``T``: arrays in, arrays out.

The equations are those of the paper:

- Ω_5^(1), Ω_7^(1), Ω_7^(2) in closed form (Eq. after "can be evaluated analytically"). They are
  written here as convex combinations of the constant-e values with the weights of the regular
  incomplete gamma functions, e.g. Ω_5^(1) = 2[(1−e1²) P(2, x) + (1−e2²) Q(2, x)] with
  Q(2, x) = (1 + x) e^{−x}, P = 1 − Q. That is algebraically the paper's form and has no cancellation
  at either end (T → 0 or ∞, e → 1).
- ζ = (√(2π)/3) n d² v_T Ω_5^(1), ν = (√(2π)/15) n d² v_T (Ω_7^(1) + 3/2 Ω_7^(2)), v_T = √(2T/m),
  x = m v_c²/(4T).
- The steady state, Eq. (steady): γ̇ = ν √(3ζ / 2(ν−ζ)), ΔT = 3ζT/ν,
  P_xy = −(nT/ν) √(3ζ(ν−ζ)/2), η = nT(ν−ζ)/ν².
- The Bagnold asymptotes of Eq. (Bagnold) for constant e.
- The time-dependent moment equations (dyn_eqs) behind that steady state (:func:`moment_rhs`),
  their Jacobian under an imposed shear rate or an imposed stress, and the eigenvalues at the
  steady state (:func:`stability`, :func:`relaxation_time`). Their integration in time is
  :mod:`granshear.dynamics`.
- The fold temperatures, roots of s = d ln γ̇/d ln T (:func:`fold_log_T`), and the inversion
  γ̇ → T on each monotonic piece between them (:func:`temperatures_at`). :mod:`granshear.sshape`
  builds the S-shape (fold points, window, branches, phase boundary) on these; this module imports
  nothing above :mod:`granshear.restitution`.

NOTES.md item 1: the paper's integral for Ω^(2) prints sin²θ cos²θ; the closed form corresponds
to sin²θ cos³θ, which is what the quadrature test integrates.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy import optimize, special

from .restitution import check_e, check_positive

SQRT_PI = float(np.sqrt(np.pi))
# ζ = A_ZETA n √T Ω5 and ν = A_NU n √T (Ω7^(1) + 3/2 Ω7^(2)): √(2π)/3 · √2 and √(2π)/15 · √2
A_ZETA = 2.0 * SQRT_PI / 3.0
A_NU = 2.0 * SQRT_PI / 15.0


# ----------------------------------------------------------------------------- validation
def check_pair(e1, e2) -> tuple[float, float]:
    """Validate a restitution pair for the *theory*: each e in (0, 1], not both 1."""
    e1 = check_e("e1", e1)
    e2 = check_e("e2", e2)
    if e1 == 1.0 and e2 == 1.0:
        raise ValueError("e1 = e2 = 1 (elastic) has no sheared steady state: "
                         "at least one of e1, e2 must be < 1 (allowed: 0 < e <= 1)")
    return e1, e2


def check_T(T) -> np.ndarray:
    """Temperatures as a float array; every entry must be finite and > 0."""
    T = np.asarray(T, dtype=float)
    if T.size == 0:
        raise ValueError("T is empty: give at least one temperature T* > 0")
    bad = ~(np.isfinite(T) & (T > 0))
    if bad.any():
        raise ValueError(f"T must be finite and > 0 (T* = T/(m v_c^2)); got {T[bad].ravel()[:3]}")
    return T


def check_phi(phi) -> float:
    phi = check_positive("phi", phi)
    if phi >= np.pi / (3.0 * np.sqrt(2.0)):
        raise ValueError(f"phi must be in (0, 0.7405) (below close packing), got {phi}")
    return phi


def number_density(phi: float) -> float:
    """n* = n d³ = 6φ/π."""
    return 6.0 * check_phi(phi) / np.pi


# ----------------------------------------------------------------------------- Ω integrals
def _x(T, v_c):
    return (v_c * v_c) / (4.0 * T)


def _oms(e):
    """1 − e², as (1 − e)(1 + e): exact to round-off even for e = 1 − 1e-12."""
    return (1.0 - e) * (1.0 + e)


def _q2(x):
    """Q(2, x) = (1 + x) e^{−x}: weight of collisions above v_c in Ω_5^(1) and Ω_7^(2)."""
    return special.gammaincc(2.0, x)


def _p2(x):
    return special.gammainc(2.0, x)


def _r(x):
    """(1 + x + x²/3) e^{−x} = Q(2,x)/3 + 2 Q(3,x)/3: weight above v_c in Ω_7^(1)."""
    return special.gammaincc(2.0, x) / 3.0 + 2.0 * special.gammaincc(3.0, x) / 3.0


def _one_minus_r(x):
    return special.gammainc(2.0, x) / 3.0 + 2.0 * special.gammainc(3.0, x) / 3.0


def omega_5_1(e1, e2, T, v_c=1.0):
    """Ω_5^(1) = 2[(1 − e1²) + (e1² − e2²)(1 + x) e^{−x}]."""
    x = _x(check_T(T), check_positive("v_c", v_c))
    return 2.0 * (_oms(e1) * _p2(x) + _oms(e2) * _q2(x))


def omega_7_1(e1, e2, T, v_c=1.0):
    """Ω_7^(1) = 12[(1 − e1²) + (e1² − e2²)(1 + x + x²/3) e^{−x}]."""
    x = _x(check_T(T), check_positive("v_c", v_c))
    return 12.0 * (_oms(e1) * _one_minus_r(x) + _oms(e2) * _r(x))


def omega_7_2(e1, e2, T, v_c=1.0):
    """Ω_7^(2) = 4[(1 + e1)² − (e1 − e2)(2 + e1 + e2)(1 + x) e^{−x}]."""
    x = _x(check_T(T), check_positive("v_c", v_c))
    return 4.0 * ((1.0 + e1) ** 2 * _p2(x) + (1.0 + e2) ** 2 * _q2(x))


def _omega_derivatives(e1, e2, x):
    """dΩ/dx for the three integrals (x = v_c²/4T), closed form."""
    xe = x * np.exp(-x)  # x e^{-x}; no overflow for x >= 0
    d5 = -2.0 * (e1 - e2) * (e1 + e2) * xe
    d71 = -12.0 * (e1 - e2) * (e1 + e2) * (xe + x * xe) / 3.0
    d72 = 4.0 * (e1 - e2) * (2.0 + e1 + e2) * xe
    return d5, d71, d72


# ----------------------------------------------------------------------------- rates
def check_chi(chi) -> float:
    chi = check_positive("chi", chi)
    if chi < 1.0:
        raise ValueError(f"chi (pair correlation at contact) must be >= 1, got {chi}")
    return chi


def zeta(e1, e2, T, phi=0.01, v_c=1.0, chi=1.0):
    """Cooling rate ζ* = χ (√(2π)/3) n √(2T) Ω_5^(1) (χ = 1: the paper's dilute Boltzmann gas)."""
    T = check_T(T)
    return check_chi(chi) * A_ZETA * number_density(phi) * np.sqrt(T) * omega_5_1(e1, e2, T, v_c)


def nu(e1, e2, T, phi=0.01, v_c=1.0, chi=1.0):
    """Grad's effective collision frequency ν* = χ (√(2π)/15) n √(2T) (Ω_7^(1) + 3/2 Ω_7^(2))."""
    T = check_T(T)
    w = omega_7_1(e1, e2, T, v_c) + 1.5 * omega_7_2(e1, e2, T, v_c)
    return check_chi(chi) * A_NU * number_density(phi) * np.sqrt(T) * w


def fraction_above(T, v_c=1.0):
    """Fraction of collisions with normal impact speed above v_c: e^{−m v_c²/4T}.

    Exact for a Maxwellian; the Grad (traceless, second-rank) correction integrates to zero over
    collision orientations, so it is also Grad's prediction.
    """
    return np.exp(-_x(check_T(T), check_positive("v_c", v_c)))


def collision_frequency(T, phi=0.01, chi=1.0):
    """Collisions per particle per unit time, 4 n d² χ √(πT/m) (χ = 1: Boltzmann; Enskog: χ(φ))."""
    return 4.0 * number_density(phi) * chi * np.sqrt(np.pi * check_T(T))


def chi_carnahan_starling(phi):
    """Pair correlation at contact, Carnahan–Starling: (1 − φ/2)/(1 − φ)³."""
    phi = check_phi(phi)
    return (1.0 - 0.5 * phi) / (1.0 - phi) ** 3


def structure_factor_cs(phi):
    """S(k → 0) = n k_B T κ_T of the hard-sphere fluid, Carnahan–Starling:
    (1 − φ)⁴ / (1 + 4φ + 4φ² − 4φ³ + φ⁴)."""
    phi = check_phi(phi)
    return (1.0 - phi) ** 4 / (1.0 + 4 * phi + 4 * phi ** 2 - 4 * phi ** 3 + phi ** 4)


# ----------------------------------------------------------------------------- steady state
@dataclass(frozen=True)
class SteadyState:
    """Grad's steady uniform shear flow, parametrised by T (arrays of the same shape)."""

    T: np.ndarray
    gamma_dot: np.ndarray
    dT: np.ndarray
    P_xy: np.ndarray
    eta: np.ndarray
    zeta: np.ndarray
    nu: np.ndarray
    fraction_above: np.ndarray

    def __len__(self):
        return np.size(self.T)

    def take(self, idx) -> "SteadyState":
        return SteadyState(**{f.name: np.asarray(getattr(self, f.name))[idx] for f in fields(self)})

    def to_frame(self):
        """A tidy table, one row per T, columns named with reduced units."""
        import pandas as pd

        return pd.DataFrame({
            "T_star": np.ravel(self.T), "gamma_dot_star": np.ravel(self.gamma_dot),
            "dT_star": np.ravel(self.dT), "P_xy_star": np.ravel(self.P_xy),
            "eta_star": np.ravel(self.eta), "zeta_star": np.ravel(self.zeta),
            "nu_star": np.ravel(self.nu), "fraction_above": np.ravel(self.fraction_above),
        })


def steady_state(e1, e2, T, phi=0.01, v_c=1.0, chi=1.0) -> SteadyState:
    """Grad's steady state at temperatures ``T`` for the step law (e1, e2) at volume fraction φ.

    Returns γ̇*, ΔT*, P_xy*, η* (and ζ*, ν*, the fraction of collisions above v_c) as arrays of
    the shape of ``T``.

    ``chi`` > 1 scales every collision rate by the pair correlation at contact χ(φ) (Enskog's
    collision-rate correction, e.g. :func:`chi_carnahan_starling`); it keeps the kinetic stress only
    (no collisional transfer), so it is the leading finite-density correction for a dilute MD, not
    Enskog theory. With χ: γ̇ → χ γ̇ and η → η/χ at fixed T. The paper is χ = 1.
    """
    e1, e2 = check_pair(e1, e2)
    T = check_T(T)
    v_c = check_positive("v_c", v_c)
    z = zeta(e1, e2, T, phi, v_c, chi)
    w = nu(e1, e2, T, phi, v_c, chi)
    n = number_density(phi)
    diff = w - z
    if np.any(diff <= 0):  # cannot happen for 0 < e <= 1; a guard against silent NaN
        raise FloatingPointError("nu <= zeta: no steady state (this indicates a bug)")
    gamma_dot = w * np.sqrt(1.5 * z / diff)
    dT = 3.0 * z / w * T
    P_xy = -(n * T / w) * np.sqrt(1.5 * z * diff)
    eta = n * T * diff / (w * w)
    return SteadyState(T=T, gamma_dot=gamma_dot, dT=dT, P_xy=P_xy, eta=eta, zeta=z, nu=w,
                       fraction_above=fraction_above(T, v_c))


def dlog_gamma_dot_dlog_T(e1, e2, T, v_c=1.0):
    """s(T) = d ln γ̇ / d ln T, in closed form. Independent of φ.

    s → 1/2 in both constant-e limits (γ̇ ∝ √T, Bagnold); fold points are its roots.
    """
    e1, e2 = check_pair(e1, e2)
    T = check_T(T)
    x = _x(T, check_positive("v_c", v_c))
    o5 = 2.0 * (_oms(e1) * _p2(x) + _oms(e2) * _q2(x))
    o71 = 12.0 * (_oms(e1) * _one_minus_r(x) + _oms(e2) * _r(x))
    o72 = 4.0 * ((1.0 + e1) ** 2 * _p2(x) + (1.0 + e2) ** 2 * _q2(x))
    d5, d71, d72 = _omega_derivatives(e1, e2, x)
    W, dW = o71 + 1.5 * o72, d71 + 1.5 * d72
    D, dD = A_NU * W - A_ZETA * o5, A_NU * dW - A_ZETA * d5
    # ln γ̇ = const + ½ ln T + ½ [ln Ω5 + 2 ln W − ln D]; d/d ln T = −x d/dx
    # dΩ5/Ω5: both vanish exponentially when e1 = 1 and x → ∞; there, scale both by e^x
    xc = np.minimum(x, 700.0)
    scaled = -2.0 * (e1 - e2) * (e1 + e2) * x / (
        2.0 * (_oms(e1) * _p2(x) * np.exp(xc) + _oms(e2) * (1.0 + x)))
    with np.errstate(invalid="ignore", divide="ignore"):
        r5 = np.where(x > 50.0, scaled, d5 / np.where(x > 50.0, 1.0, o5))
    return 0.5 - 0.5 * x * (r5 + 2.0 * dW / W - dD / D)


# ----------------------------------------------------------------------------- fold temperatures
# The roots of s(T) are needed here (to invert γ̇(T) piece by piece) and by granshear.sshape
# (fold points, window, phase boundary), which builds on this module.
SCAN_LOG_T = (np.log(1e-4), np.log(1e4))
N_SCAN = 161
MIN_PROBE = 0.3  # s minima below this on the scan grid are refined (s = 1/2 far from the step)
XTOL_LOG_T = 1e-13


def _s(e1, e2, u, v_c):
    return float(dlog_gamma_dot_dlog_T(e1, e2, np.exp(u), v_c))


def refine_slope_minimum(e1, e2, u, s, i, v_c):
    """Refine the local minimum of s around index i of the ln T grid ``u`` (values ``s``) by
    bounded Brent minimisation: (u_min, s_min)."""
    lo, hi = u[max(i - 1, 0)], u[min(i + 1, len(u) - 1)]
    res = optimize.minimize_scalar(lambda v: _s(e1, e2, v, v_c), bounds=(lo, hi),
                                   method="bounded", options={"xatol": 1e-12})
    if res.fun < s[i]:
        return float(res.x), float(res.fun)
    return float(u[i]), float(s[i])


def fold_log_T(e1, e2, v_c=1.0, n_scan=N_SCAN, xtol=XTOL_LOG_T) -> list[float]:
    """ln T of every fold point (root of s = d ln γ̇/d ln T), sorted; empty when γ̇(T) is
    monotonic. Independent of φ and χ (both only rescale γ̇).

    1. s is evaluated on a log-T scan grid (``n_scan`` points over T ∈ [1e-4, 1e4]); every sign
       change is refined by Brent's method to ``xtol`` in ln T;
    2. every local minimum of s on the scan grid with s < ``MIN_PROBE`` is refined by bounded
       Brent minimisation, and if the refined minimum is negative its two roots are bracketed by
       the minimum and the neighbouring grid points, and refined. This finds pairs of folds closer
       together than the scan spacing, down to the cusp.
    """
    e1, e2 = check_pair(e1, e2)
    if e1 == e2:
        return []  # constant e: s ≡ 1/2 exactly
    u = np.linspace(*SCAN_LOG_T, int(n_scan))
    s = dlog_gamma_dot_dlog_T(e1, e2, np.exp(u), v_c)
    f = lambda v: _s(e1, e2, v, v_c)  # noqa: E731
    roots = []
    for i in np.nonzero(np.sign(s[:-1]) * np.sign(s[1:]) < 0)[0]:
        roots.append(optimize.brentq(f, u[i], u[i + 1], xtol=xtol, rtol=1e-15))
    # pairs of roots hidden between two scan points: refine each interior local minimum
    interior = np.nonzero((s[1:-1] <= s[:-2]) & (s[1:-1] <= s[2:]) & (s[1:-1] < MIN_PROBE))[0] + 1
    for i in interior:
        if s[i] < 0 or (s[i - 1] < 0) or (s[i + 1] < 0):
            continue  # roots around it already bracketed by sign changes
        um, sm = refine_slope_minimum(e1, e2, u, s, i, v_c)
        if sm < 0:
            roots.append(optimize.brentq(f, u[i - 1], um, xtol=xtol, rtol=1e-15))
            roots.append(optimize.brentq(f, um, u[i + 1], xtol=xtol, rtol=1e-15))
    # the high-T end: with e2 = 1, γ̇ → 0 as T → ∞ (s → −1/2) and the scan may end negative
    return sorted(roots)


def fold_temperatures(e1, e2, phi=0.01, v_c=1.0, n_scan=N_SCAN) -> list[float]:
    """T* of every fold point, sorted (:func:`fold_log_T`; ``phi`` is only validated). The same
    floats as ``Fold.T`` of :func:`granshear.sshape.fold_points`."""
    check_phi(phi)
    lt = fold_log_T(e1, e2, v_c, n_scan)
    return [float(T) for T in check_T(np.exp(np.array(lt)))] if lt else []


# ----------------------------------------------------------------------------- Bagnold
@dataclass(frozen=True)
class Bagnold:
    gamma_dot: np.ndarray
    T: np.ndarray
    dT: np.ndarray
    eta: np.ndarray


def bagnold(e, gamma_dot, phi=0.01) -> Bagnold:
    """Bagnold asymptotes of Eq. (Bagnold) for constant e < 1: T, ΔT ∝ γ̇², η ∝ γ̇."""
    e = check_e("e", e)
    if e == 1.0:
        raise ValueError("bagnold: e must be < 1 (an elastic gas has no Bagnold state)")
    g = np.asarray(gamma_dot, dtype=float)
    if np.any(~np.isfinite(g) | (g < 0)):
        raise ValueError("gamma_dot must be finite and >= 0")
    n = number_density(phi)
    T = 5 * (2 + e) / (12 * np.pi * (1 - e) * (1 + e) ** 2 * (3 - e) ** 2) * g**2 / n**2
    dT = 25 * (2 + e) / (12 * np.pi * (1 + e) ** 2 * (3 - e) ** 3) * g**2 / n**2
    eta = (5 * np.sqrt(15) * (2 + e) ** 1.5
           / (36 * np.pi * np.sqrt(1 - e) * (1 + e) ** 2 * (3 - e) ** 3)) * g / n
    return Bagnold(gamma_dot=g, T=T, dT=dT, eta=eta)


# ----------------------------------------------------------------------------- inversion
LOG_T_RANGE = (np.log(1e-10), np.log(1e10))


def temperatures_at(e1, e2, gamma_dot, phi=0.01, v_c=1.0, rtol=1e-13, chi=1.0) -> np.ndarray:
    """All T with γ̇(T) = ``gamma_dot`` (sorted): one value, or three inside the bistable window.

    Solved on each monotonic piece of γ̇(T) between fold points by Brent's method (χ moves no
    fold in T, see :func:`steady_state`).
    """
    e1, e2 = check_pair(e1, e2)
    g = check_positive("gamma_dot", gamma_dot)
    lg = np.log(g)
    knots = [LOG_T_RANGE[0]] + [np.log(T) for T in fold_temperatures(e1, e2, phi, v_c)] \
        + [LOG_T_RANGE[1]]

    def f(u):
        return float(np.log(steady_state(e1, e2, np.exp(u), phi, v_c, chi).gamma_dot)) - lg

    roots = roots_between_knots(f, knots, xtol=1e-14, rtol=rtol)
    if not roots:
        raise ValueError(f"gamma_dot={g} has no steady state for (e1, e2)=({e1}, {e2}) "
                         f"with T in [1e-10, 1e10]")
    return np.exp(np.array(roots))


def roots_between_knots(f, knots, **brent) -> list:
    """The sorted roots of ``f`` with at most one root between consecutive ``knots`` (a function
    monotonic on each piece, such as ln γ̇ against ln T between fold points): Brent's method
    (``brent``: its tolerances) on each piece whose ends differ in sign; a knot where f is exactly
    0 is a root."""
    roots = []
    for a, b in zip(knots[:-1], knots[1:]):
        fa, fb = f(a), f(b)
        if fa == 0.0:
            roots.append(a)
        elif fa * fb < 0:
            roots.append(optimize.brentq(f, a, b, **brent))
    if not roots and f(knots[-1]) == 0.0:
        roots.append(knots[-1])
    return sorted(set(roots))


def unique_temperature(e1, e2, gamma_dot, phi=0.01, v_c=1.0) -> float:
    """Grad's steady T at ``gamma_dot`` when it is unique; a ValueError listing the three roots
    inside the bistable window (a simulation must then be told which branch to start on)."""
    roots = temperatures_at(e1, e2, gamma_dot, phi, v_c)
    if roots.size != 1:
        raise ValueError(f"T_init=None is ambiguous: gamma_dot={gamma_dot} lies in the bistable "
                         f"window of (e1, e2)=({e1}, {e2}); Grad's T = "
                         f"{', '.join(f'{r:.6g}' for r in roots)}; pass T_init (e.g. one of these) "
                         f"to choose a branch")
    return float(roots[0])


def flow_curve(e1, e2, phi=0.01, T_min=1e-3, T_max=1e2, n=400, v_c=1.0) -> SteadyState:
    """The steady state on a log-spaced T grid, with the fold temperatures inserted exactly and the
    grid densified around them (so plotted folds are sharp)."""
    T_min, T_max = check_positive("T_min", T_min), check_positive("T_max", T_max)
    if not T_max > T_min:
        raise ValueError(f"T_max must be > T_min, got T_min={T_min}, T_max={T_max}")
    if int(n) < 2:
        raise ValueError(f"n must be >= 2, got {n}")
    T = np.geomspace(T_min, T_max, int(n))
    extra = []
    for Tf in fold_temperatures(e1, e2, phi, v_c):
        if T_min < Tf < T_max:
            extra.append(Tf * np.exp(np.linspace(-0.05, 0.05, 41)))
    if extra:
        T = np.unique(np.concatenate([T] + extra))
        T = T[(T >= T_min) & (T <= T_max)]
    return steady_state(e1, e2, T, phi, v_c)


# ----------------------------------------------------------------------------- time dependence
# The moment equations (dyn_eqs) of the paper with Grad's Λ_αβ = ζ nT δ_αβ + ν (P_αβ − nT δ_αβ):
#   dT/dt    = −(2/3n) γ̇ P_xy − ζ T
#   dΔT/dt   = −(2/n)  γ̇ P_xy − ν ΔT
#   dP_xy/dt = −γ̇ n (T − ΔT/3) − ν P_xy
# (P_yy = P_zz = n(T − ΔT/3) is kept by these equations; a difference P_yy − P_zz would decay at
# rate ν, the one mode left out here.) Their fixed points are :func:`steady_state`. Integration in
# time (imposed γ̇(t) or imposed stress, ramps) is in :mod:`granshear.dynamics`.
CONTROLS = ("rate", "stress")


def rates_and_slopes(e1, e2, T, phi=0.01, v_c=1.0, chi=1.0):
    """(ζ, ν, dζ/dT, dν/dT) at ``T``, closed form (x = v_c²/4T, dx/dT = −x/T)."""
    T = check_T(T)
    v_c = check_positive("v_c", v_c)
    x = _x(T, v_c)
    z = zeta(e1, e2, T, phi, v_c, chi)
    w = nu(e1, e2, T, phi, v_c, chi)
    d5, d71, d72 = _omega_derivatives(e1, e2, x)
    pre = check_chi(chi) * number_density(phi) * np.sqrt(T) * x / T
    dz = 0.5 * z / T - pre * A_ZETA * d5
    dw = 0.5 * w / T - pre * A_NU * (d71 + 1.5 * d72)
    return z, w, dz, dw


def _check_control(control) -> str:
    if control not in CONTROLS:
        raise ValueError(f"control must be 'rate' (gamma_dot fixed) or 'stress' (P_xy fixed), "
                         f"got {control!r}")
    return control


def moment_rhs(e1, e2, T, dT, P_xy, gamma_dot, phi=0.01, v_c=1.0, chi=1.0):
    """(dT/dt, dΔT/dt, dP_xy/dt) of Grad's moment equations at the state (T, ΔT, P_xy) under the
    shear rate ``gamma_dot`` (broadcast). Any 0 < e <= 1 (elastic: viscous heating only)."""
    check_e("e1", e1)
    check_e("e2", e2)
    n = number_density(phi)
    z = zeta(e1, e2, T, phi, v_c, chi)
    w = nu(e1, e2, T, phi, v_c, chi)
    T, dT, P_xy, g = (np.asarray(a, dtype=float) for a in (T, dT, P_xy, gamma_dot))
    heat = -g * P_xy / n
    return (2.0 / 3.0 * heat - z * T, 2.0 * heat - w * dT, -g * n * (T - dT / 3.0) - w * P_xy)


def moment_jacobian(e1, e2, T, dT, P_xy, gamma_dot, *, control="rate", phi=0.01, v_c=1.0,
                    chi=1.0):
    """Jacobian of the moment equations at any state, closed form; shape ``T.shape + (k, k)``.

    ``control="rate"``: variables (T, ΔT, P_xy) at fixed γ̇, k = 3. ``control="stress"``:
    variables (T, ΔT) with P_xy held fixed and γ̇ following from dP_xy/dt = 0,
    γ̇ = −ν P_xy / (n (T − ΔT/3)), k = 2 (``gamma_dot`` is then ignored: it is that function).
    """
    _check_control(control)
    check_e("e1", e1)
    check_e("e2", e2)
    n = number_density(phi)
    T, dT, P_xy, g = np.broadcast_arrays(*(np.asarray(a, dtype=float)
                                           for a in (T, dT, P_xy, gamma_dot)))
    z, w, dz, dw = rates_and_slopes(e1, e2, T, phi, v_c, chi)
    a11 = -(z + T * dz)
    if control == "rate":
        J = np.empty(T.shape + (3, 3))
        J[..., 0, :] = np.stack([a11, 0.0 * T, -2.0 / (3.0 * n) * g], axis=-1)
        J[..., 1, :] = np.stack([-dw * dT, -w, -2.0 / n * g], axis=-1)
        J[..., 2, :] = np.stack([-g * n - dw * P_xy, g * n / 3.0, -w], axis=-1)
        return J
    Q = T - dT / 3.0                      # P_yy / n
    sig = -P_xy
    g = w * sig / (n * Q)
    g_T = sig / n * (dw / Q - w / Q**2)
    g_dT = sig * w / (3.0 * n * Q**2)
    J = np.empty(T.shape + (2, 2))
    J[..., 0, :] = np.stack([2.0 * sig / (3.0 * n) * g_T + a11, 2.0 * sig / (3.0 * n) * g_dT], -1)
    J[..., 1, :] = np.stack([2.0 * sig / n * g_T - dw * dT, 2.0 * sig / n * g_dT - w], -1)
    return J


def stability(e1, e2, T, *, control="rate", phi=0.01, v_c=1.0, chi=1.0) -> np.ndarray:
    """Eigenvalues (units v_c/d) of the moment equations linearised about the steady state of
    temperature ``T`` (vectorised: shape ``T.shape + (k,)``, complex, sorted by decreasing real
    part, of a complex pair the one with Im > 0 first; ``[..., 0]`` is the leading one: the state
    is linearly stable iff its real part is < 0).

    ``control="rate"`` (γ̇ held at γ̇(T)): three eigenvalues, of (T, ΔT, P_xy). The leading one is
    real near the S-shape and changes sign exactly at the folds (det J ∝ dγ̇/dT): the middle
    branch, dγ̇/dT < 0, is unstable. The other two are a complex pair −ν ± i√(2/3) γ̇ at leading
    order (the shear rotating ΔT into P_xy).
    ``control="stress"`` (P_xy held at P_xy(T), γ̇ follows): two eigenvalues, of (T, ΔT).
    The left-out mode P_yy − P_zz decays at −ν under either control.
    """
    _check_control(control)
    ss = steady_state(e1, e2, T, phi, v_c, chi)
    J = moment_jacobian(e1, e2, ss.T, ss.dT, ss.P_xy, ss.gamma_dot, control=control, phi=phi,
                        v_c=v_c, chi=chi)
    lam = np.linalg.eigvals(J).astype(complex)  # a real J: conjugate pairs exactly
    order = np.lexsort((-lam.imag, -lam.real), axis=-1)
    return np.take_along_axis(lam, order, axis=-1)


def relaxation_time(e1, e2, T, *, control="rate", phi=0.01, v_c=1.0, chi=1.0) -> np.ndarray:
    """−1/Re λ_0 of :func:`stability`: the time over which the slowest mode (near the folds: T and
    the stress following it along the curve) relaxes to the steady state of temperature ``T``.
    Infinite at a fold under rate control (critical slowing down); negative on an unstable state
    (then its magnitude is the growth time)."""
    lead = stability(e1, e2, T, control=control, phi=phi, v_c=v_c, chi=chi)[..., 0].real
    with np.errstate(divide="ignore"):
        return -1.0 / lead
