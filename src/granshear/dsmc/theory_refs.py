"""Grad's theory and the Maxwellian references in the DSMC's conventions (floats, χ as the
Enskog factor of the collision rate). Everything Grad's theory says lives in
:mod:`granshear.theory`; these are thin adapters for the analysis, the benchmarks and the tests
that compare the DSMC with it."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from granshear import theory as _th

number_density = _th.number_density


def collision_frequency_maxwell(T, phi=0.01, chi=1.0):
    """Collisions per particle per unit time of a Maxwellian gas: 4 χ n √(π T)."""
    return _th.collision_frequency(T, phi, chi)


def zeta_theory(e1, e2, T, phi=0.01, chi=1.0, v_c=1.0):
    """ζ(T) of the step law for a Maxwellian gas (:func:`granshear.theory.zeta`)."""
    return _th.zeta(e1, e2, T, phi, v_c, chi)


def haff_T(t, T0, zeta0):
    """Haff's law for constant e: T(t) = T0 / (1 + ζ0 t / 2)², ζ0 = ζ(T0)."""
    return T0 / (1.0 + 0.5 * zeta0 * np.asarray(t, dtype=float)) ** 2


def grad_state(e1, e2, T, phi=0.01):
    """Grad's steady state at one temperature T, as floats."""
    st = _th.steady_state(e1, e2, float(T), phi=phi)
    return SimpleNamespace(**{k: float(np.asarray(getattr(st, k))) for k in
                              ("T", "gamma_dot", "dT", "P_xy", "eta", "zeta", "nu")})


def grad_temperatures(e1, e2, gamma_dot, phi=0.01) -> np.ndarray:
    """All Grad temperatures with γ̇(T) = gamma_dot (:func:`granshear.theory.temperatures_at`)."""
    return np.asarray(_th.temperatures_at(e1, e2, gamma_dot, phi=phi), dtype=float)
