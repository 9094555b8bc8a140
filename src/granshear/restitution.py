"""The restitution law of the paper, Eq. (def_COR): e(v_n) = e1 − (e1 − e2) Θ(v_n − v_c).

One law object serves the theory, the MD and the DSMC. Numba kernels cannot take the dataclass, so
they take its ``params`` tuple ``(e1, e2, v_c)`` and call :func:`e_step`, the same function the
Python side uses through :meth:`StepRestitution.e`.

Θ(0) is taken as 0: a collision exactly at v_n = v_c uses e1 (a set of measure zero).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def e_step(v_n, e1, e2, v_c):
    """Restitution coefficient for normal impact speed ``v_n`` (>= 0)."""
    return e2 if v_n > v_c else e1


def check_e(name: str, value: float) -> float:
    """Return ``value`` as a float if it is a restitution coefficient in (0, 1], else raise."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number in (0, 1], got {value!r}") from None
    if not (0.0 < v <= 1.0):  # also rejects NaN
        raise ValueError(f"{name} must be in (0, 1] (0 < e <= 1), got {value!r}")
    return v


def check_positive(name: str, value: float) -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise a ValueError naming it."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not (np.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


@dataclass(frozen=True)
class StepRestitution:
    """e(v_n) = e1 for v_n <= v_c, e2 above. Constant restitution is e1 == e2.

    Elastic e1 = e2 = 1 is a valid *law* (the MD uses it for conservation tests); the theory
    rejects it because an elastic sheared gas has no steady state.
    """

    e1: float
    e2: float
    v_c: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "e1", check_e("e1", self.e1))
        object.__setattr__(self, "e2", check_e("e2", self.e2))
        object.__setattr__(self, "v_c", check_positive("v_c", self.v_c))

    @property
    def params(self) -> tuple[float, float, float]:
        """``(e1, e2, v_c)`` for numba kernels, to be passed to :func:`e_step`."""
        return (self.e1, self.e2, self.v_c)

    @property
    def is_constant(self) -> bool:
        return self.e1 == self.e2

    @property
    def is_elastic(self) -> bool:
        return self.e1 == 1.0 and self.e2 == 1.0

    def e(self, v_n):
        """Vectorised e(v_n) for a scalar or array of normal impact speeds."""
        v_n = np.asarray(v_n, dtype=float)
        out = np.where(v_n > self.v_c, self.e2, self.e1)
        return out if out.ndim else float(out)
