"""Grad's moment method for the Enskog equation: uniform shear flow of the step-restitution gas.

The dilute theory (:mod:`granshear.theory`) solves the Boltzmann equation. At volume fraction φ the
Enskog equation adds three things, all kept here (derivation: ``docs/enskog.md``):

1. the pair correlation at contact χ(φ) (Carnahan–Starling) multiplies every collision rate;
2. collisional transfer: momentum crosses the distance d between the centres at every collision,
   so the stress is P = P^k + P^c with the virial part P^c, and the shear work −γ̇ P_xy^c heats
   the gas as well (the kinetic-stress balance contains it, the energy balance is exact);
3. the partners of a collision sit at r and r + d k̂ (k̂ from 1 to 2), where the mean flows differ by
   γ̇ d k_y e_x: the impact speed is u = g₀·k̂ − γ̇ d k_x k_y, g₀ the difference of the two peculiar
   velocities (each relative to its own local flow). The restitution e(u) of the step law is taken
   at this actual impact speed, and the shift is kept to all orders in γ̇ d (no expansion in the
   shear rate).

Grad's closure: f(V) = f_M(V)[1 + (π_ab/2T) V_a V_b] with π = P^k/(nT) − I (traceless), kept to
first order in π as in the dilute theory. With it every collisional moment reduces, for each
contact direction k̂, to truncated moments of the Gaussian normal relative velocity w = g₀·k̂
(variance 2T) over u ∈ (0, v_c) (restitution e1) and u > v_c (e2): closed forms in erfc and exp
(:func:`_truncated_moments`). The direction integral over k̂ is a Gauss–Legendre × trapezoid
product rule (the integrand is smooth; its convergence is tested, and the whole collisional
moment is checked against an independent Monte Carlo of colliding pairs in tests/test_enskog.py).

Steady state at given T (reduced units m = d = v_c = 1, see :mod:`granshear`): the three traceless
kinetic-stress balances, −γ̇(δ_ax P^k_yb + δ_bx P^k_ya) + J_ab = 0, are linear in π and are solved
at fixed γ̇; the trace (energy balance −γ̇ P_xy = (3/2) n ζ T, P_xy = P^k_xy + P^c_xy) then fixes γ̇.
Everything depends on T only through x = v_c²/4T and the scaled shear rate γ̇/√T; the latter is
root-found, vectorised over T.

Limits (tests): φ → 0 is the dilute theory (γ̇, P_xy ∝ n; ΔT, η independent of n at fixed T); e → 1
gives Enskog's shear viscosity of elastic spheres in the first Sonine/Grad approximation,
η/η₀ = 1/χ + (4/5)(4φ) + (4/25)(1 + 12/π)(4φ)² χ (Chapman & Cowling); constant e < 1 is Lutsko's
Grad-level (simple moment expansion) solution of the Enskog equation for uniform shear flow, Phys.
Rev. E 70, 061101 (2004), evaluated from his closed forms in tests/lutsko_usf.py.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from functools import lru_cache

import numpy as np
from scipy import optimize, special

from .restitution import check_e
from . import theory
from .theory import chi_carnahan_starling, check_pair, check_phi, check_T, number_density

__all__ = ["EnskogState", "steady_state", "fold_points", "critical_e2", "bistable_window",
           "flow_curve", "min_slope", "collisional_moments", "chi", "phase_boundary",
           "dlog_gamma_dot_dlog_T", "elastic_viscosity_ratio", "temperatures_at"]

N_MU = 16          # Gauss–Legendre nodes in cos θ (polar axis z); 1e-12 on γ̇, η at φ = 0.3
N_AZ = 32          # trapezoid nodes in the azimuth (periodic: spectral convergence)
SQRT2 = float(np.sqrt(2.0))
INV_SQRT_2PI = float(1.0 / np.sqrt(2.0 * np.pi))


def chi(phi) -> float:
    """Pair correlation at contact, Carnahan–Starling: (1 − φ/2)/(1 − φ)³."""
    return float(chi_carnahan_starling(phi))


# ----------------------------------------------------------------------------- quadrature
@lru_cache(maxsize=8)
def _sphere_rule(n_mu=N_MU, n_az=N_AZ):
    """Nodes k̂ (m, 3) and weights (m,) of a product rule on the unit sphere (weights sum to 4π)."""
    mu, wmu = np.polynomial.legendre.leggauss(int(n_mu))
    az = (np.arange(int(n_az)) + 0.5) * (2.0 * np.pi / int(n_az))
    M, A = np.meshgrid(mu, az, indexing="ij")
    r = np.sqrt(1.0 - M * M)
    k = np.stack([(r * np.cos(A)).ravel(), (r * np.sin(A)).ravel(), M.ravel()], axis=1)
    w = (wmu[:, None] * np.full(int(n_az), 2.0 * np.pi / int(n_az))[None, :]).ravel()
    k.setflags(write=False)
    w.setflags(write=False)
    return k, w


def _upper_moments(a):
    """E[z^j; z > a] for the standard normal z, j = 0..5 (list of arrays of a's shape).

    Recursion m_j = (j − 1) m_{j−2} + a^{j−1} φ(a); m_0 = erfc(a/√2)/2, m_1 = φ(a). At a = +inf
    every term is 0.
    """
    a = np.asarray(a, dtype=float)
    fin = np.isfinite(a)
    af = np.where(fin, a, 0.0)
    ph = np.where(fin, INV_SQRT_2PI * np.exp(-0.5 * af * af), 0.0)
    m0 = np.where(fin, 0.5 * special.erfc(af / SQRT2), 0.0)
    m = [m0, ph]
    apow = np.ones_like(af)
    for j in range(2, 6):
        apow = apow * af
        m.append((j - 1) * m[j - 2] + apow * ph)
    return m


def _truncated_moments(lo, hi):
    """E[z^j; lo < z < hi] (standard normal), j = 0..5, as upper(lo) − upper(hi)."""
    ml, mh = _upper_moments(lo), _upper_moments(hi)
    return [a - b for a, b in zip(ml, mh)]


def _poly_moments(m, sh, p, q):
    """E[(z − sh)^p z^q; region] from the region's moments m[j] of z (binomial expansion)."""
    out = 0.0
    for j in range(p + 1):
        out = out + special.comb(p, j) * (-sh) ** (p - j) * m[j + q]
    return out


# ----------------------------------------------------------------------------- moments
@dataclass(frozen=True)
class Moments:
    """Collisional moments at (T, γ̇) for the Grad distribution with anisotropy π (reduced units).

    Every tensor is (…, 3, 3). ``J0, JB, JD`` give the kinetic-stress source
    J_ab = J0_ab + JB_abcd π_cd + π_ac JD_cb + JD_ac π_cb; ``Pc0, PcB`` the collisional stress
    P^c_ab = Pc0_ab + PcB_abcd π_cd; ``z0, zB`` the cooling rate ζ = z0 + zB_cd π_cd; likewise
    the collision frequency per particle (``r0, rB``) and the rate of collisions above v_c
    (``h0, hB``).
    """

    J0: np.ndarray
    JB: np.ndarray
    JD: np.ndarray
    Pc0: np.ndarray
    PcB: np.ndarray
    z0: np.ndarray
    zB: np.ndarray
    r0: np.ndarray
    rB: np.ndarray
    h0: np.ndarray
    hB: np.ndarray


def collisional_moments(e1, e2, T, gamma_dot, *, phi, v_c=1.0, n_mu=N_MU, n_az=N_AZ) -> Moments:
    """The Enskog collisional moments of the Grad distribution (to first order in π), at arrays
    ``T`` and ``gamma_dot`` of one shape (broadcast), for the step law (e1, e2).

    For contact direction k̂ (partner at r + d k̂), w = g₀·k̂ ~ N(0, 2T), the impact speed is
    u = w − s with s = γ̇ d k_x k_y; collisions need u > 0; e = e1 for u < v_c, e2 above. Per unit
    volume, collisions happen at the rate (χ n²/2) ∫dk̂ E_w[Θ(u) u (1 + π_kk (w² − 2T)/4T)]
    (the Grad weight averaged over the centre-of-mass and tangential relative velocities).
    """
    T = np.asarray(T, dtype=float)
    g = np.asarray(gamma_dot, dtype=float)
    T, g = np.broadcast_arrays(T, g)
    n = number_density(phi)
    c = chi(phi)
    k, wq = _sphere_rule(n_mu, n_az)
    sw = np.sqrt(2.0 * T)[..., None]                       # std of w
    sh = (g[..., None] * k[:, 0] * k[:, 1]) / sw           # s / σ_w, (..., m)
    vcs = v_c / sw
    regions = ((e1, _truncated_moments(sh, sh + vcs)), (e2, _upper_moments(sh + vcs)))
    # E[...] in units: u = σ_w (z − sh), w = σ_w z
    Q = {name: 0.0 for name in ("J0", "J0w", "J2", "P", "Pw", "Z", "Zw", "R", "Rw", "H", "Hw")}
    s2 = sw * sw
    s3 = s2 * sw
    for idx, (e, m) in enumerate(regions):
        def E(p, q):
            return _poly_moments(m, sh, p, q)

        u1, u1w2 = E(1, 0), E(1, 2)
        u2, u2w2 = E(2, 0), E(2, 2)
        u3, u3w2 = E(3, 0), E(3, 2)
        u2w1, u2w3 = E(2, 1), E(2, 3)
        # weight (w² − 2T)/4T = (σ_w² z² − σ_w²)/(2 σ_w²) = (z² − 1)/2 in these units
        def wt(a0, a2):
            return 0.5 * (a2 - a0)
        # J integrand (non-tangential part): −(1+e) u² w + (1+e)² u³/2 with w = u + s, written
        # as −(1 − e²) u³/2 − (1+e) s u² (no cancellation when e → 1: cooling and heating apart)
        oms = (1 - e) * (1 + e)
        j0 = s3 * (-0.5 * oms * u3 - (1 + e) * sh * u2)
        j0w = s3 * wt(-0.5 * oms * u3 - (1 + e) * sh * u2, -0.5 * oms * u3w2 - (1 + e) * sh * u2w2)
        Q["J0"] = Q["J0"] + j0
        Q["J0w"] = Q["J0w"] + j0w
        Q["J2"] = Q["J2"] + s3 * (-0.5 * (1 + e) * u2w1)        # tangential part: −α u² w
        Q["P"] = Q["P"] + s2 * (1 + e) * u2
        Q["Pw"] = Q["Pw"] + s2 * (1 + e) * wt(u2, u2w2)
        Q["Z"] = Q["Z"] + s3 * (1 - e) * (1 + e) * u3
        Q["Zw"] = Q["Zw"] + s3 * (1 - e) * (1 + e) * wt(u3, u3w2)
        Q["R"] = Q["R"] + sw * u1
        Q["Rw"] = Q["Rw"] + sw * wt(u1, u1w2)
        if idx == 1:
            Q["H"] = sw * u1
            Q["Hw"] = sw * wt(u1, u1w2)
    kk = k[:, :, None] * k[:, None, :]                       # (m, 3, 3)
    kkkk = kk[:, :, :, None, None] * kk[:, None, None, :, :]  # (m, 3, 3, 3, 3)

    def t2(q):
        return np.einsum("...m,m,mab->...ab", q, wq, kk)

    def t4(q):
        return np.einsum("...m,m,mabcd->...abcd", q, wq, kkkk)

    pre = 0.5 * c * n * n
    J0 = pre * t2(Q["J0"])
    JB = pre * t4(Q["J0w"] - 2.0 * Q["J2"])
    JD = pre * t2(Q["J2"])
    Pc0 = 0.25 * c * n * n * t2(Q["P"])
    PcB = 0.25 * c * n * n * t4(Q["Pw"])
    zf = c * n / (12.0 * T)
    z0 = zf * np.einsum("...m,m->...", Q["Z"], wq)
    zB = zf[..., None, None] * t2(Q["Zw"])
    r0 = c * n * np.einsum("...m,m->...", Q["R"], wq)
    rB = c * n * t2(Q["Rw"])
    h0 = c * n * np.einsum("...m,m->...", Q["H"], wq)
    hB = c * n * t2(Q["Hw"])
    return Moments(J0=J0, JB=JB, JD=JD, Pc0=Pc0, PcB=PcB, z0=z0, zB=zB, r0=r0, rB=rB, h0=h0,
                   hB=hB)


def source(M: Moments, pi):
    """J_ab for anisotropy π (…, 3, 3)."""
    return (M.J0 + np.einsum("...abcd,...cd->...ab", M.JB, pi)
            + np.einsum("...ac,...cb->...ab", pi, M.JD) + np.einsum("...ac,...cb->...ab", M.JD, pi))


def _pi_from(v):
    """π from (π_xx, π_yy, π_xy) with π_zz = −π_xx − π_yy."""
    v = np.asarray(v)
    pi = np.zeros(v.shape[:-1] + (3, 3))
    pi[..., 0, 0] = v[..., 0]
    pi[..., 1, 1] = v[..., 1]
    pi[..., 2, 2] = -v[..., 0] - v[..., 1]
    pi[..., 0, 1] = pi[..., 1, 0] = v[..., 2]
    return pi


def _balance(M: Moments, pi, g, nT):
    """Kinetic-stress balance −γ̇(δ_ax P^k_yb + δ_bx P^k_ya) + J_ab, P^k = nT(I + π)."""
    J = source(M, pi)
    Pk = nT[..., None, None] * (np.eye(3) + pi)
    S = np.zeros_like(J)
    S[..., 0, :] += Pk[..., 1, :]
    S[..., :, 0] += Pk[..., :, 1]
    return J - g[..., None, None] * S


def _solve_pi(M: Moments, g, nT):
    """π (traceless, xz = yz = 0) from the three traceless balances at fixed γ̇; returns
    (π, trace residual −2γ̇ P^k_xy + J_kk)."""
    basis = [_pi_from(np.broadcast_to(b, g.shape + (3,))) for b in np.eye(3)]
    zero = np.zeros(g.shape + (3, 3))
    B0 = _balance(M, zero, g, nT)
    cols = [_balance(M, b, g, nT) - B0 for b in basis]

    def eqs(X):
        return np.stack([X[..., 0, 0] - X[..., 1, 1], X[..., 1, 1] - X[..., 2, 2], X[..., 0, 1]],
                        axis=-1)

    A = np.stack([eqs(cc) for cc in cols], axis=-1)          # (..., 3 eqs, 3 unknowns)
    rhs = -eqs(B0)
    v = np.linalg.solve(A, rhs[..., None])[..., 0]
    pi = _pi_from(v)
    Bal = _balance(M, pi, g, nT)
    return pi, np.einsum("...aa->...", Bal)


A_FLOOR = 1e-4  # below a* = A_FLOOR n χ (γ̇ ~ 1e-4 collision frequencies): see _residual


def _residual(e1, e2, T, astar, phi, v_c, n_mu, n_az):
    """Energy-balance residual −γ̇ P_xy − (3/2) n ζ T, scaled by n T^{3/2}, at a* = γ̇/√T.

    Returns (R, M, π, ã) with the moments and π evaluated at ã = max(a*, A_FLOOR n χ). Below the
    floor (γ̇ below 1e-4 of the collision frequency) the gas is Newtonian to O(1e-8) (P_xy ∝ γ̇,
    ζ independent of γ̇), so the heating is scaled as (a*/ã)² from ã: when the dissipation is exponentially small (e1 = 1 and T → 0, or
    e2 = 1 and T → ∞) a* follows it down, where the direction quadrature's round-off of the odd
    (xy) moments (~1e-16 of the even ones) would otherwise swamp the heating.
    """
    at = np.maximum(astar, A_FLOOR * number_density(phi) * chi(phi))
    g = at * np.sqrt(T)
    M = collisional_moments(e1, e2, T, g, phi=phi, v_c=v_c, n_mu=n_mu, n_az=n_az)
    n = number_density(phi)
    nT = n * T
    pi, _ = _solve_pi(M, g, nT)
    pxy = (nT * pi[..., 0, 1] + M.Pc0[..., 0, 1]
           + np.einsum("...cd,...cd->...", M.PcB[..., 0, 1, :, :], pi))
    zeta = M.z0 + np.einsum("...cd,...cd->...", M.zB, pi)
    R = (-g * pxy * (astar / at) ** 2 - 1.5 * nT * zeta) / (nT * np.sqrt(T))
    return R, M, pi, at


def _solve_astar(e1, e2, T, phi, v_c, n_mu, n_az, xtol=1e-14, max_iter=200):
    """Vectorised root of the energy balance in ln a*, a* = γ̇/√T (Illinois regula falsi on a
    bracket; converged when every step is below ``xtol`` in ln a*)."""
    T = np.asarray(T, dtype=float)

    def f(u):
        return _residual(e1, e2, T, np.exp(u), phi, v_c, n_mu, n_az)[0]

    # start from the dilute theory with chi (the collisional heating of Enskog lowers γ̇ at fixed
    # T) and step by 1.5x until the root is bracketed: the bracket stays near the physical root,
    # where the direction quadrature is accurate (far above it, s/σ_w is large and the product
    # rule's error can fake a second sign change)
    guess = theory.steady_state(e1, e2, T, phi, v_c, chi(phi)).gamma_dot / np.sqrt(T)
    # no dissipation left in double precision (e1 = 1 and T* ≲ 1e-6: e^{−v_c²/4T} underflows):
    # the gas is elastic there and its steady shear rate is 0
    frozen = f(np.full(T.shape, np.log(1e-300))) >= 0
    if frozen.all():
        return np.zeros(T.shape)
    if frozen.any():
        out = np.zeros(T.shape)
        out[~frozen] = _solve_astar(e1, e2, T[~frozen], phi, v_c, n_mu, n_az, xtol, max_iter)
        return out
    step = np.log(1.5)
    cur = np.log(np.maximum(0.7 * guess, 1e-290))
    fcur = f(cur)
    d = np.where(fcur <= 0, 1.0, -1.0)          # walk up where the heating is too small
    prev, fprev = cur.copy(), fcur.copy()
    for _ in range(2000):
        active = np.where(d > 0, fcur <= 0, fcur >= 0)
        if not active.any():
            break
        prev = np.where(active, cur, prev)
        fprev = np.where(active, fcur, fprev)
        cur = np.where(active, cur + d * step, cur)
        fcur = np.where(active, f(cur), fcur)
    lo, flo = np.where(d > 0, prev, cur), np.where(d > 0, fprev, fcur)
    hi, fhi = np.where(d > 0, cur, prev), np.where(d > 0, fcur, fprev)
    if np.any(fhi <= 0) or np.any(flo >= 0):
        raise FloatingPointError("enskog: could not bracket the steady shear rate (a bug)")
    side = np.zeros(T.shape, dtype=int)
    x_old = np.full(T.shape, np.inf)
    for _ in range(max_iter):
        x = (lo * fhi - hi * flo) / (fhi - flo)
        x = np.clip(x, lo, hi)
        if np.all(np.abs(x - x_old) <= xtol * np.maximum(1.0, np.abs(x))):
            return np.exp(x)
        fx = f(x)
        left = fx < 0
        # Illinois: halve the value kept at an end that survives twice in a row
        flo_keep = np.where(side == -1, 0.5 * flo, flo)
        fhi_keep = np.where(side == 1, 0.5 * fhi, fhi)
        lo, flo = np.where(left, x, lo), np.where(left, fx, flo_keep)
        hi, fhi = np.where(left, hi, x), np.where(left, fhi_keep, fx)
        side = np.where(left, 1, -1)
        x_old = x
    raise FloatingPointError("enskog: the steady shear rate did not converge")


# ----------------------------------------------------------------------------- steady state
@dataclass(frozen=True)
class EnskogState:
    """The steady uniform shear flow of the Enskog–Grad theory, parametrised by T (arrays)."""

    T: np.ndarray
    gamma_dot: np.ndarray
    dT: np.ndarray
    P_xy: np.ndarray
    P_xy_kinetic: np.ndarray
    P_xy_collisional: np.ndarray
    eta: np.ndarray
    eta_kinetic: np.ndarray
    eta_collisional: np.ndarray
    P_yy_minus_P_zz: np.ndarray
    P_yy_minus_P_zz_kinetic: np.ndarray
    pressure: np.ndarray
    zeta: np.ndarray
    collision_frequency: np.ndarray
    fraction_above: np.ndarray
    phi: float
    chi: float

    def __len__(self):
        return np.size(self.T)

    def to_frame(self):
        import pandas as pd

        cols = {}
        for f in fields(self):
            v = getattr(self, f.name)
            name = f.name if f.name in ("phi", "chi", "fraction_above") else f.name + "_star"
            cols[name] = np.ravel(v) if np.ndim(v) else np.full(np.size(self.T), v)
        return pd.DataFrame(cols)


def _checked_roots(e1, e2, T, phi, v_c, n_mu, n_az):
    """The arguments checked, T's shape and flattened values, and a*(T) at each (the energy
    balance's root): what every function of the steady state starts from."""
    e1, e2 = check_pair(e1, e2)
    phi = check_phi(phi)
    T = check_T(T)
    Tf = T.ravel()
    return e1, e2, phi, T.shape, Tf, _solve_astar(e1, e2, Tf, phi, v_c, n_mu, n_az)


def steady_state(e1, e2, T, *, phi, v_c=1.0, n_mu=N_MU, n_az=N_AZ) -> EnskogState:
    """The Enskog–Grad steady state of the step law (e1, e2) at temperatures ``T`` and volume
    fraction ``phi``: γ̇*, ΔT* (kinetic, (P^k_xx − P^k_yy)/n), P_xy* (total, kinetic, collisional),
    η* = −P_xy/γ̇ (and its two parts), P_yy − P_zz, the pressure tr P/3, ζ*, the collision
    frequency per particle and the fraction of collisions above v_c; arrays of the shape of T."""
    e1, e2, phi, shape, Tf, a = _checked_roots(e1, e2, T, phi, v_c, n_mu, n_az)
    R, M, pi, at = _residual(e1, e2, Tf, a, phi, v_c, n_mu, n_az)
    q = a / at                                   # 1 unless a* < A_FLOOR (Newtonian scaling)
    g = a * np.sqrt(Tf)
    gt = at * np.sqrt(Tf)
    n = number_density(phi)
    nT = n * Tf
    Pk = nT[:, None, None] * (np.eye(3) + pi)
    Pc = M.Pc0 + np.einsum("...abcd,...cd->...ab", M.PcB, pi)
    rate = M.r0 + np.einsum("...cd,...cd->...", M.rB, pi)
    above = M.h0 + np.einsum("...cd,...cd->...", M.hB, pi)
    P = Pk + Pc
    eta = -P[:, 0, 1] / gt
    eta_k = -Pk[:, 0, 1] / gt
    eta_c = -Pc[:, 0, 1] / gt
    zeta = 2.0 * g * g * eta / (3.0 * nT)        # the energy balance (exact at the root)
    def r(x):
        return np.reshape(x, shape)

    return EnskogState(
        T=T, gamma_dot=r(g), dT=r((Pk[:, 0, 0] - Pk[:, 1, 1]) / n * q * q),
        P_xy=r(-eta * g), P_xy_kinetic=r(-eta_k * g), P_xy_collisional=r(-eta_c * g),
        eta=r(eta), eta_kinetic=r(eta_k), eta_collisional=r(eta_c),
        P_yy_minus_P_zz=r((P[:, 1, 1] - P[:, 2, 2]) * q * q),
        P_yy_minus_P_zz_kinetic=r((Pk[:, 1, 1] - Pk[:, 2, 2]) * q * q),
        pressure=r(np.einsum("...aa->...", P) / 3.0), zeta=r(zeta), collision_frequency=r(rate),
        fraction_above=r(above / rate), phi=phi, chi=chi(phi))


# ----------------------------------------------------------------------------- folds
SCAN_LOG_T = (np.log(1e-4), np.log(1e4))
N_SCAN = 81
H_FD = 1e-5        # step in ln a* and ln T of the central differences of the energy residual


def dlog_gamma_dot_dlog_T(e1, e2, T, *, phi, v_c=1.0, n_mu=N_MU, n_az=N_AZ):
    """s(T) = d ln γ̇/d ln T of the Enskog–Grad flow curve (fold points are its roots).

    γ̇ = a*(T) √T with a* the root of the energy residual R(ln a*, ln T) = 0, so
    s = 1/2 − (∂R/∂ln T)/(∂R/∂ln a*) (implicit function theorem); the partial derivatives are
    central differences of R with step ``H_FD`` (R is smooth; the error is O(H_FD²) ≈ 1e-10).
    """
    e1, e2, phi, shape, Tf, a = _checked_roots(e1, e2, T, phi, v_c, n_mu, n_az)
    h = H_FD

    def R(aa, TT):
        return _residual(e1, e2, TT, aa, phi, v_c, n_mu, n_az)[0]

    dRa = (R(a * np.exp(h), Tf) - R(a * np.exp(-h), Tf)) / (2 * h)
    dRT = (R(a, Tf * np.exp(h)) - R(a, Tf * np.exp(-h))) / (2 * h)
    return np.reshape(0.5 - dRT / dRa, shape)


@dataclass(frozen=True)
class Fold:
    """A fold of γ̇(T): 'max' ends the lower branch (jump up), 'min' ends the upper branch."""

    T: float
    gamma_dot: float
    eta: float
    dT: float
    kind: str


def _s_scalar(e1, e2, u, phi, v_c, n_mu=N_MU, n_az=N_AZ):
    return float(dlog_gamma_dot_dlog_T(e1, e2, np.array([np.exp(u)]), phi=phi, v_c=v_c,
                                       n_mu=n_mu, n_az=n_az)[0])


def fold_log_T(e1, e2, *, phi, v_c=1.0, n_scan=N_SCAN, xtol=1e-10) -> list[float]:
    """ln T of every fold of the Enskog–Grad γ̇(T), sorted (empty without an S-shape).

    As in :mod:`granshear.sshape`: sign changes of s on a log-T scan, refined by Brent's method,
    and every scan minimum of s below 0.3 refined by bounded minimisation so that a pair of folds
    closer than the scan spacing is not missed.
    """
    e1, e2 = check_pair(e1, e2)
    phi = check_phi(phi)
    if e1 == e2:
        return []
    u = np.linspace(*SCAN_LOG_T, int(n_scan))
    s = dlog_gamma_dot_dlog_T(e1, e2, np.exp(u), phi=phi, v_c=v_c)
    f = lambda v: _s_scalar(e1, e2, v, phi, v_c)  # noqa: E731
    roots = [optimize.brentq(f, u[i], u[i + 1], xtol=xtol)
             for i in np.nonzero(np.sign(s[:-1]) * np.sign(s[1:]) < 0)[0]]
    interior = np.nonzero((s[1:-1] <= s[:-2]) & (s[1:-1] <= s[2:]) & (s[1:-1] < 0.3))[0] + 1
    for i in interior:
        if s[i] < 0 or s[i - 1] < 0 or s[i + 1] < 0:
            continue
        um, sm = _min_near(f, u, s, i)
        if sm < 0:
            roots.append(optimize.brentq(f, u[i - 1], um, xtol=xtol))
            roots.append(optimize.brentq(f, um, u[i + 1], xtol=xtol))
    return sorted(roots)


def _min_near(f, u, s, i, xatol=1e-9):
    lo, hi = u[max(i - 1, 0)], u[min(i + 1, len(u) - 1)]
    res = optimize.minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": xatol})
    return (float(res.x), float(res.fun)) if res.fun < s[i] else (float(u[i]), float(s[i]))


def fold_points(e1, e2, *, phi, v_c=1.0, n_scan=N_SCAN) -> list[Fold]:
    """Fold points of the Enskog–Grad flow curve, ordered by T, with (T*, γ̇*, η*, ΔT*)."""
    lt = fold_log_T(e1, e2, phi=phi, v_c=v_c, n_scan=n_scan)
    if not lt:
        return []
    T = np.exp(np.array(lt))
    st = steady_state(e1, e2, T, phi=phi, v_c=v_c)
    below = dlog_gamma_dot_dlog_T(e1, e2, T * np.exp(-1e-4), phi=phi, v_c=v_c)
    return [Fold(T=float(st.T[k]), gamma_dot=float(st.gamma_dot[k]), eta=float(st.eta[k]),
                 dT=float(st.dT[k]), kind="max" if below[k] > 0 else "min")
            for k in range(len(T))]


def bistable_window(e1, e2, *, phi, v_c=1.0):
    """(γ̇*_down, γ̇*_up) between the two folds, or None without an S-shape."""
    fps = fold_points(e1, e2, phi=phi, v_c=v_c)
    ups = [f for f in fps if f.kind == "max"]
    downs = [f for f in fps if f.kind == "min"]
    if not ups or not downs:
        return None
    return (downs[0].gamma_dot, ups[0].gamma_dot)


MIN_SCAN_LOG_T = (np.log(1e-3), np.log(1e2))
N_MIN_SCAN = 25
MIN_RULE = (12, 24)  # direction rule of the boundary search: s to ~1e-8 (γ̇, η to 5e-9 at φ = 0.3)


def min_slope(e1, e2, *, phi, v_c=1.0, n_scan=N_MIN_SCAN) -> float:
    """min over T of s = d ln γ̇/d ln T (negative ⇔ S-shape; zero on the phase boundary).

    The minimum sits where collisions straddle v_c (T* between ~1e-2 and ~10); the scan covers
    T* ∈ [1e-3, 1e2] (s → 1/2 outside, the Bagnold limits) and its lowest point is refined (to 1e-6
    in ln T: s is flat there). Uses the 12 × 24 direction rule (``MIN_RULE``).
    """
    e1, e2 = check_pair(e1, e2)
    phi = check_phi(phi)
    if e1 == e2:
        return 0.5
    nm, na = MIN_RULE
    u = np.linspace(*MIN_SCAN_LOG_T, int(n_scan))
    s = dlog_gamma_dot_dlog_T(e1, e2, np.exp(u), phi=phi, v_c=v_c, n_mu=nm, n_az=na)
    i = int(np.argmin(s))
    if i == 0 or i == len(u) - 1:
        return float(s[i])
    f = lambda v: _s_scalar(e1, e2, v, phi, v_c, nm, na)  # noqa: E731
    return _min_near(f, u, s, i, xatol=1e-6)[1]


def critical_e2(e1, *, phi, v_c=1.0, xtol=1e-6) -> float:
    """e2 on the Enskog–Grad phase boundary at this e1 and φ: S-shapes exist for e2 above it.

    NaN where no S-shape exists for any e2 < 1 (min_T s ≥ 0 at e2 → 1). Brent's method on
    e2 ↦ min_T s(T; e1, e2) = 0, to ``xtol`` in e2.
    """
    e1 = check_e("e1", e1)
    phi = check_phi(phi)
    if e1 == 1.0:
        return float("nan")
    e2_top = 1.0 - 1e-9
    h = lambda e2: min_slope(e1, e2, phi=phi, v_c=v_c)  # noqa: E731
    if h(e2_top) >= 0.0:
        return float("nan")
    return float(optimize.brentq(h, e1, e2_top, xtol=xtol))


def phase_boundary(e1_values, *, phi, v_c=1.0):
    """The boundary e2_c(e1) at volume fraction φ (NaN where none), as a table."""
    import pandas as pd

    e1v = np.atleast_1d(np.asarray(e1_values, dtype=float))
    return pd.DataFrame({"e1": e1v, "phi": check_phi(phi),
                         "e2_critical": [critical_e2(e, phi=phi, v_c=v_c) for e in e1v]})


def flow_curve(e1, e2, *, phi, T_min=1e-3, T_max=1e2, n=200, v_c=1.0) -> EnskogState:
    """The steady state on a log T grid, with the folds' neighbourhoods densified."""
    if not (T_min > 0 and T_max > T_min):
        raise ValueError(f"need 0 < T_min < T_max, got T_min={T_min}, T_max={T_max}")
    if int(n) < 2:
        raise ValueError(f"n must be >= 2, got {n}")
    T = np.geomspace(T_min, T_max, int(n))
    extra = [fp.T * np.exp(np.linspace(-0.05, 0.05, 21))
             for fp in fold_points(e1, e2, phi=phi, v_c=v_c) if T_min < fp.T < T_max]
    if extra:
        T = np.unique(np.concatenate([T] + extra))
    return steady_state(e1, e2, T, phi=phi, v_c=v_c)


def elastic_viscosity_ratio(phi) -> float:
    """Enskog's shear viscosity of elastic hard spheres over the dilute η₀ = (5/16)√(mT/π)/d²,
    first Sonine (= Grad) approximation (Chapman & Cowling, The Mathematical Theory of
    Non-uniform Gases, 3rd ed., §16.5): 1/χ + (4/5) y/χ + (4/25)(1 + 12/π) y²/χ, y = 4φχ."""
    c = chi(phi)
    y = 4.0 * check_phi(phi) * c
    return (1.0 + 0.8 * y + 0.16 * (1.0 + 12.0 / np.pi) * y * y) / c


def temperatures_at(e1, e2, gamma_dot, *, phi, v_c=1.0, T_range=(1e-6, 1e6)) -> np.ndarray:
    """All T with γ̇(T) = ``gamma_dot`` on the Enskog–Grad flow curve (sorted): one, or three
    inside the bistable window. Brent's method on each monotonic piece between folds."""
    e1, e2 = check_pair(e1, e2)
    g = float(gamma_dot)
    if not (np.isfinite(g) and g > 0):
        raise ValueError(f"gamma_dot must be finite and > 0, got {gamma_dot!r}")
    knots = [np.log(T_range[0])] + fold_log_T(e1, e2, phi=phi, v_c=v_c) + [np.log(T_range[1])]

    def f(u):
        st = steady_state(e1, e2, np.array([np.exp(u)]), phi=phi, v_c=v_c)
        return float(np.log(st.gamma_dot[0]) - np.log(g))

    roots = theory.roots_between_knots(f, knots, xtol=1e-12)
    if not roots:
        raise ValueError(f"gamma_dot={g} has no Enskog steady state for (e1, e2)=({e1}, {e2}) "
                         f"at phi={phi} with T in {T_range}")
    return np.exp(np.array(roots))


def start_temperature(e1, e2, gamma_dot, branch, *, phi):
    """The initial T* of a simulation at finite density started on ``branch`` of the Enskog–Grad
    flow curve: (T_init, rule in words). 'lower'/'upper': the lowest/highest root of γ̇(T) = γ̇
    (the single root outside the bistable window); 'unique': the single root, or the middle
    (unstable) one of three, which lets the run choose its branch."""
    if branch not in ("lower", "upper", "unique"):
        raise ValueError(f"branch must be one of ('lower', 'upper', 'unique'), got {branch!r}")
    roots = temperatures_at(e1, e2, gamma_dot, phi=phi)
    three = roots.size >= 3
    if branch == "lower":
        return float(roots[0]), ("lowest of three Enskog roots (lower branch)" if three
                                 else "unique Enskog root")
    if branch == "upper":
        return float(roots[-1]), ("highest of three Enskog roots (upper branch)" if three
                                  else "unique Enskog root")
    if three:
        return float(roots[1]), "middle (unstable) Enskog root of three: run picks its branch"
    return float(roots[0]), "unique Enskog root"
