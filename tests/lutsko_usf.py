"""Lutsko's moment solution of the Enskog equation for uniform shear flow, one component.

J. F. Lutsko, "Rheology of dense polydisperse granular fluids under shear", Phys. Rev. E 70,
061101 (2004). For one species (x_r = 1, reduced mass m_12 = m/2, σ_12 = σ) in D = 3, with
m = σ = 1 (granshear's units), the generalized moment expansion (GME) takes f Gaussian in the
peculiar velocity, f ∝ exp(−V·G·V), and its steady second-moment equation, Eq. (25), reads

    a (δ_ix G⁻¹_yj + δ_jx G⁻¹_yi) = n χ E_ij,

with the collision integral in closed form, Eq. (38) with (36)–(37):

    E_ij = −(1+α)/2 ∫dq̂ X F1(w/X) [(G⁻¹q̂)_i q̂_j + (G⁻¹q̂)_j q̂_i]
           + (1+α)²/8 ∫dq̂ q̂_i q̂_j X³ {(w/X) F0(w/X) + F1(w/X) [2 (w/X)² + 2]},
    X = √(q̂·(G₁⁻¹ + G₂⁻¹)·q̂) = √(2 q̂·G⁻¹·q̂),   w = σ q̂·a·q̂ = a q_x q_y,
    F0(x) = erf x − 1,   F1(x) = e^{−x²}/√π + x (erf x − 1),

the integral over the whole unit sphere of contact directions. The temperature is
T = tr G⁻¹/6 (Eq. (27)), the kinetic stress P^K = (n/2) G⁻¹ (Eq. (20)) and the collisional
stress, Eq. (41),

    P^V_ij = −(1/8) n² χ (1+α) m_12 ∫dq̂ q̂_i q̂_j X² [F0(w/X) + 2 (w/X) F1(w/X)].

The simple moment expansion (SME, Eqs. (28)–(29), Grad's distribution f_M [1 + A:H/2]) is the
same collision integral to first order in A = P^K/(nT) − I (the Grad distribution is the
Gaussian linearised in its anisotropy); ``linear=True`` solves that linearised problem, which is
the approximation of :mod:`granshear.enskog` at constant e, ``linear=False`` Lutsko's GME.

Written from the paper's formulas, independently of granshear.enskog: its own direction rule
(Gauss–Legendre in q_x × trapezoid in the azimuth about x), its own root finder.
"""
from __future__ import annotations

import numpy as np
from scipy import optimize, special

SQRT_PI = np.sqrt(np.pi)


def _rule(n_mu=24, n_az=48):
    mu, wmu = np.polynomial.legendre.leggauss(n_mu)
    az = 2 * np.pi * np.arange(n_az) / n_az
    M, A = np.meshgrid(mu, az, indexing="ij")
    s = np.sqrt(1 - M ** 2)
    q = np.stack([M.ravel(), (s * np.cos(A)).ravel(), (s * np.sin(A)).ravel()], axis=1)
    w = (wmu[:, None] * np.full(n_az, 2 * np.pi / n_az)[None, :]).ravel()
    return q, w


Q, W = _rule()
QQ = Q[:, :, None] * Q[:, None, :]


def F0(x):
    return special.erf(x) - 1.0


def F1(x):
    return np.exp(-x * x) / SQRT_PI + x * (special.erf(x) - 1.0)


def collision_E(Ginv, a, alpha):
    """Eq. (38) for one component (n χ taken out)."""
    X = np.sqrt(2.0 * np.einsum("mi,ij,mj->m", Q, Ginv, Q))
    x = a * Q[:, 0] * Q[:, 1] / X
    Gq = Q @ Ginv
    t1 = (W * X * F1(x))[:, None, None] * (Gq[:, :, None] * Q[:, None, :]
                                          + Q[:, :, None] * Gq[:, None, :])
    t2 = (W * X ** 3 * (x * F0(x) + F1(x) * (2 * x * x + 2)))[:, None, None] * QQ
    return -(1 + alpha) / 2 * t1.sum(0) + (1 + alpha) ** 2 / 8 * t2.sum(0)


def collisional_stress(Ginv, a, alpha, n, chi):
    """Eq. (41), one component, m_12 = 1/2."""
    X = np.sqrt(2.0 * np.einsum("mi,ij,mj->m", Q, Ginv, Q))
    x = a * Q[:, 0] * Q[:, 1] / X
    v = (W * X ** 2 * (F0(x) + 2 * x * F1(x)))[:, None, None] * QQ
    return -n * n * chi * (1 + alpha) / 16 * v.sum(0)


def _ginv(A):
    return 2.0 * (np.eye(3) + A)         # T = 1: G⁻¹ = 2 P^K/(n m) = 2 (I + A)


def _A(v):
    axx, ayy, axy = v
    return np.array([[axx, axy, 0.0], [axy, ayy, 0.0], [0.0, 0.0, -axx - ayy]])


_BASIS = [_A(b) for b in np.eye(3)]


def _linearised(fun, A, a, alpha, h=1e-5):
    """fun(G⁻¹(A)) to first order in A about A = 0 (central differences, error ~h²)."""
    f0 = fun(_ginv(0 * A), a, alpha)
    out = f0.copy()
    coef = (A[0, 0], A[1, 1], A[0, 1])
    for c, b in zip(coef, _BASIS):
        d = (fun(_ginv(h * b), a, alpha) - fun(_ginv(-h * b), a, alpha)) / (2 * h)
        out = out + c * d
    return out


def steady_state(alpha, phi, *, linear=True):
    """Steady USF at T = 1 (m = σ = 1, so a* = a σ √(m/T) = a): a*, the anisotropy A of the
    kinetic stress, P^K/(nT), P^V/(nT), η = −P_xy/a with its kinetic and collisional parts, and
    p/(nT) = tr P/(3nT)."""
    n = 6 * phi / np.pi
    chi = (1 - phi / 2) / (1 - phi) ** 3

    def E(A, a):
        if linear:
            return _linearised(collision_E, A, a, alpha)
        return collision_E(_ginv(A), a, alpha)

    def eqs(u):
        A = _A(u[:3])
        a = np.exp(u[3])
        G = _ginv(A)
        lhs = np.zeros((3, 3))
        lhs[0, :] += G[1, :]
        lhs[:, 0] += G[:, 1]
        R = a * lhs - n * chi * E(A, a)
        return np.array([R[0, 0], R[1, 1], R[2, 2], R[0, 1]]) / (n * chi)

    # start: the dilute Grad solution at this α (β = (1+α)(3−α)/4, ζ* = (5/12)(1−α²) in units of
    # ν = (16/5) n χ √π; P_yy = P_zz = 1 − ζ*/β, P_xx = 3 − 2 P_yy, a*² = (3/2) ζ* β²/P_yy)
    beta, zeta = (1 + alpha) * (3 - alpha) / 4, 5 * (1 - alpha ** 2) / 12
    pyy = 1 - zeta / beta
    a_nu = np.sqrt(1.5 * zeta * beta ** 2 / pyy)
    nu = 16 / 5 * n * chi * np.sqrt(np.pi)
    u0 = np.array([2 - 2 * pyy, pyy - 1, -a_nu * pyy / beta, np.log(a_nu * nu)])
    sol = optimize.root(eqs, u0, method="hybr", options={"xtol": 1e-12})
    # (the central differences of the linearisation leave ~1e-10 of noise in the residual)
    if np.max(np.abs(eqs(sol.x))) > 1e-8:
        raise RuntimeError(f"Lutsko USF: no steady state for alpha={alpha}, phi={phi}")
    A = _A(sol.x[:3])
    a = float(np.exp(sol.x[3]))
    if linear:
        PV = _linearised(lambda G, aa, al: collisional_stress(G, aa, al, n, chi), A, a, alpha)
    else:
        PV = collisional_stress(_ginv(A), a, alpha, n, chi)
    PK = n * (np.eye(3) + A)
    P = PK + PV
    return dict(astar=a, A=A, PK=PK / n, PV=PV / n, eta=-P[0, 1] / a, eta_k=-PK[0, 1] / a,
                eta_c=-PV[0, 1] / a, p=np.trace(P) / 3 / n, n=n, chi=chi)
