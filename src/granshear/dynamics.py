"""Grad's moment equations in time: relaxation under an imposed shear rate or shear stress, and
shear-rate ramps through the bistable window (hysteresis loops and jump shear rates).

The equations are :func:`granshear.theory.moment_rhs` (the letter's Eq. (dyn_eqs) with Grad's
ν(T) and ζ(T) of the step law); their linearisation about the steady state is
:func:`granshear.theory.stability`. This module integrates them with scipy's ``solve_ivp`` in the
dimensionless variables

    y = (ln T, a = ΔT/T, b = P_xy/(nT))          (rate control, γ̇(t) imposed)
    y = (ln T, a),  b = −σ/(nT)                    (stress control, P_xy = −σ imposed)

so that T stays positive and one absolute tolerance fits every component. Under stress control
the shear rate follows algebraically from dP_xy/dt = 0: γ̇ = ν σ / (n (T − ΔT/3)) (an ideal,
infinitely fast rheometer; a simulation's feedback approaches it when its time constant is short
against 1/ν). Layers: restitution → theory → sshape → dynamics.

Ramps (:func:`ramp`): γ̇ goes up from ``gamma_dot_min`` to ``gamma_dot_max`` and back at a constant
rate r, either r = d ln γ̇/dt (``kind="log"``) or r = dγ̇/dt (``kind="linear"``), starting from the
lower-branch steady state. A *jump* is where T(t) crosses the geometric mean of the two fold
temperatures, T_J = √(T_fold,max T_fold,min): on a slow ramp T stays below it on the lower branch
and above it on the upper one, and crosses it only during a jump. As r → 0 the jump shear rates
converge to the folds; the delay behind the fold, ln(γ̇_jump/γ̇_fold), shrinks like r^(2/3) (slow
passage through a saddle-node).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import integrate, optimize

from . import theory as th
from .restitution import check_e, check_positive
from .sshape import fold_points

RAMP_KINDS = ("log", "linear")


@dataclass(frozen=True)
class Trajectory:
    """A solution of the moment equations at times ``t``: T*, ΔT*, P_xy*, γ̇* (arrays)."""

    t: np.ndarray
    T: np.ndarray
    dT: np.ndarray
    P_xy: np.ndarray
    gamma_dot: np.ndarray
    control: str

    @property
    def eta(self) -> np.ndarray:
        """Instantaneous −P_xy/γ̇ (NaN where γ̇ = 0)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.gamma_dot > 0, -self.P_xy / self.gamma_dot, np.nan)

    def to_frame(self):
        import pandas as pd

        return pd.DataFrame({"t_star": self.t, "gamma_dot_star": self.gamma_dot,
                             "T_star": self.T, "dT_star": self.dT, "P_xy_star": self.P_xy,
                             "eta_star": self.eta})


# ----------------------------------------------------------------------------- right-hand sides
def _rates(law, T):
    e1, e2, phi, v_c, chi = law
    return (float(th.zeta(e1, e2, T, phi, v_c, chi)), float(th.nu(e1, e2, T, phi, v_c, chi)))


def rate_rhs(t, y, law, gamma_dot_of_t):
    """dy/dt of y = (ln T, ΔT/T, P_xy/(nT)) at imposed γ̇(t): the integrator's right-hand side."""
    T = np.exp(y[0])
    a, b = y[1], y[2]
    z, w = _rates(law, T)
    g = gamma_dot_of_t(t)
    L = -2.0 / 3.0 * g * b - z                      # d ln T / dt
    return np.array([L, -2.0 * g * b - w * a - a * L, -g * (1.0 - a / 3.0) - w * b - b * L])


def stress_gamma_dot(law, sigma, T, a):
    """The shear rate that holds P_xy at −σ: ν σ / (n T (1 − a/3)), a = ΔT/T."""
    n = th.number_density(law[2])
    return _rates(law, T)[1] * sigma / (n * T * (1.0 - a / 3.0))


def stress_rhs(t, y, law, sigma):
    """dy/dt of y = (ln T, ΔT/T) with P_xy = −σ held (γ̇ from :func:`stress_gamma_dot`)."""
    T = np.exp(y[0])
    a = y[1]
    n = th.number_density(law[2])
    z, w = _rates(law, T)
    b = -sigma / (n * T)
    g = w * sigma / (n * T * (1.0 - a / 3.0))
    L = -2.0 / 3.0 * g * b - z
    return np.array([L, -2.0 * g * b - w * a - a * L])


# ----------------------------------------------------------------------------- validation
def _law(e1, e2, phi, v_c, chi):
    return (check_e("e1", e1), check_e("e2", e2), th.check_phi(phi), check_positive("v_c", v_c),
            th.check_chi(chi))


def _check_start(T0, dT0, P_xy0, n):
    T0 = check_positive("T0", T0)
    a, b = float(dT0) / T0, float(P_xy0) / (n * T0)
    if not (np.isfinite(a) and np.isfinite(b)):
        raise ValueError(f"dT0 and P_xy0 must be finite, got dT0={dT0}, P_xy0={P_xy0}")
    # a positive-definite kinetic stress: P_xx = nT(1 + 2a/3) > 0, P_yy = nT(1 − a/3) > 0,
    # P_xy² < P_xx P_yy
    if not (-1.5 < a < 3.0 and b * b < (1 + 2 * a / 3) * (1 - a / 3)):
        raise ValueError(f"(T0, dT0, P_xy0) = ({T0}, {dT0}, {P_xy0}) is not a kinetic stress: "
                         f"need -3/2 < dT0/T0 < 3 and P_xy0^2 < P_xx P_yy "
                         f"= (nT0)^2 (1 + 2a/3)(1 - a/3), a = dT0/T0")
    return T0, a, b


def _gamma_dot_fn(gamma_dot):
    if callable(gamma_dot):
        return gamma_dot
    g = float(gamma_dot)
    if not (np.isfinite(g) and g >= 0):
        raise ValueError(f"gamma_dot must be a finite number >= 0 or a callable t -> gamma_dot, "
                         f"got {gamma_dot!r}")
    return lambda t: g


def _solve(fun, t_end, y0, args, t_eval, rtol, atol, method, dense=False, t_start=0.0):
    t_end = float(t_end)
    if not (np.isfinite(t_end) and t_end > t_start):
        raise ValueError(f"t_end must be finite and > {t_start}, got {t_end}")
    if t_eval is not None:
        t_eval = np.asarray(t_eval, dtype=float)
        if t_eval.ndim != 1 or np.any(t_eval < t_start) or np.any(t_eval > t_end):
            raise ValueError(f"t_eval must be a 1-d array of times in [{t_start}, {t_end}]")
    sol = integrate.solve_ivp(fun, (t_start, t_end), np.asarray(y0, dtype=float), method=method,
                              t_eval=t_eval, args=args, rtol=rtol, atol=atol,
                              dense_output=dense)
    if not sol.success:
        raise FloatingPointError(f"moment equations: integration failed ({sol.message})")
    return sol


# ----------------------------------------------------------------------------- integration
def integrate_rate(e1, e2, gamma_dot, t_end, *, T0, dT0=0.0, P_xy0=0.0, t_eval=None, phi=0.01,
                   v_c=1.0, chi=1.0, rtol=1e-10, atol=1e-12, method="LSODA") -> Trajectory:
    """Integrate the moment equations from (T0, ΔT0, P_xy0) at t = 0 to ``t_end`` under an
    imposed shear rate: a number (constant) or a callable t -> γ̇*(t) >= 0.

    The default start is isotropic (a Maxwellian, as a simulation starts). Any 0 < e <= 1,
    including e1 = e2 = 1 (elastic: viscous heating only) and γ̇ = 0 (homogeneous cooling).
    Returns the states at ``t_eval`` (default: the solver's own steps)."""
    law = _law(e1, e2, phi, v_c, chi)
    n = th.number_density(phi)
    T0, a0, b0 = _check_start(T0, dT0, P_xy0, n)
    fn = _gamma_dot_fn(gamma_dot)
    sol = _solve(rate_rhs, t_end, [np.log(T0), a0, b0], (law, fn), t_eval, rtol, atol, method)
    return _rate_trajectory(sol.t, sol.y, fn, n)


def _rate_trajectory(t, y, fn, n):
    T = np.exp(y[0])
    g = np.array([fn(s) for s in t], dtype=float)
    return Trajectory(t=t, T=T, dT=y[1] * T, P_xy=y[2] * n * T, gamma_dot=g, control="rate")


def integrate_stress(e1, e2, sigma, t_end, *, T0, dT0=0.0, t_eval=None, phi=0.01, v_c=1.0,
                     chi=1.0, rtol=1e-10, atol=1e-12, method="LSODA") -> Trajectory:
    """Integrate the moment equations from (T0, ΔT0) with the shear stress held: P_xy = −σ
    (σ = ``sigma`` > 0 in units m v_c²/d³) from t = 0 on, the shear rate following from
    dP_xy/dt = 0 (:func:`stress_gamma_dot`)."""
    law = _law(e1, e2, phi, v_c, chi)
    n = th.number_density(phi)
    sigma = check_positive("sigma", sigma)
    T0, a0, b0 = _check_start(T0, dT0, -sigma, n)
    sol = _solve(stress_rhs, t_end, [np.log(T0), a0], (law, sigma), t_eval, rtol, atol, method)
    T = np.exp(sol.y[0])
    g = np.array([stress_gamma_dot(law, sigma, T_, a_) for T_, a_ in zip(T, sol.y[1])])
    return Trajectory(t=sol.t, T=T, dT=sol.y[1] * T, P_xy=np.full_like(T, -sigma), gamma_dot=g,
                      control="stress")


# ----------------------------------------------------------------------------- ramps
@dataclass(frozen=True)
class Ramp:
    """A shear-rate ramp up and back down: the loop and its two jumps.

    ``loop`` holds the states (``sweep[i]`` is 'up' or 'down'); ``gamma_dot_jump_up`` /
    ``_down`` the shear rates at which T crossed ``T_jump`` going up / down (NaN if it did not in
    that sweep: the ramp was too fast, or the range does not reach the fold); ``gamma_dot_fold_up``
    (γ̇ maximum, end of the lower branch) and ``gamma_dot_fold_down`` (minimum) are the
    quasi-static limits."""

    e1: float
    e2: float
    kind: str
    rate: float
    loop: Trajectory
    sweep: np.ndarray
    T_jump: float
    gamma_dot_jump_up: float
    gamma_dot_jump_down: float
    gamma_dot_fold_up: float
    gamma_dot_fold_down: float


def ramp_profile(kind, rate, gamma_dot_min, gamma_dot_max):
    """(γ̇(t), t_turn, t_end) of the up-and-down ramp: up from ``gamma_dot_min`` to
    ``gamma_dot_max`` at constant d ln γ̇/dt (``kind="log"``) or dγ̇/dt (``"linear"``) = ``rate``,
    then back down at the same rate."""
    if kind not in RAMP_KINDS:
        raise ValueError(f"kind must be 'log' (rate = d ln gamma_dot/dt) or 'linear' "
                         f"(rate = d gamma_dot/dt), got {kind!r}")
    rate = check_positive("rate", rate)
    g0, g1 = check_positive("gamma_dot_min", gamma_dot_min), check_positive("gamma_dot_max",
                                                                          gamma_dot_max)
    if not g1 > g0:
        raise ValueError(f"gamma_dot_max must be > gamma_dot_min, got {g0}, {g1}")
    if kind == "log":
        t_turn = np.log(g1 / g0) / rate

        def gd(t):
            return g0 * np.exp(rate * (t if t <= t_turn else 2.0 * t_turn - t))
    else:
        t_turn = (g1 - g0) / rate

        def gd(t):
            return g0 + rate * (t if t <= t_turn else 2.0 * t_turn - t)
    return gd, t_turn, 2.0 * t_turn


def _crossing(sol, t_a, t_b, lnTJ, upward):
    """First time in [t_a, t_b] where ln T of the dense solution crosses ln T_J in the given
    direction, refined by Brent's method; None if it does not."""
    ts = np.linspace(t_a, t_b, 4001)
    u = sol.sol(ts)[0] - lnTJ
    idx = np.nonzero((u[:-1] < 0) & (u[1:] >= 0) if upward else (u[:-1] > 0) & (u[1:] <= 0))[0]
    if not idx.size:
        return None
    i = idx[0]
    return optimize.brentq(lambda s: sol.sol(s)[0] - lnTJ, ts[i], ts[i + 1], xtol=1e-12 * t_b,
                           rtol=1e-14)


def ramp(e1, e2, rate, *, gamma_dot_min, gamma_dot_max, kind="log", n_out=2001, phi=0.01,
         v_c=1.0, chi=1.0, rtol=1e-10, atol=1e-12, method="LSODA") -> Ramp:
    """Ramp the shear rate up from ``gamma_dot_min`` to ``gamma_dot_max`` and back (see
    :func:`ramp_profile`), starting on the lower-branch steady state at ``gamma_dot_min``; return
    the loop (``n_out`` states per sweep) and the jump shear rates.

    The law must have an S-shape and [gamma_dot_min, gamma_dot_max] must contain its bistable
    window (each is checked before any integration)."""
    law = _law(e1, e2, phi, v_c, chi)
    fps = fold_points(e1, e2, phi, v_c)
    if len(fps) != 2:
        raise ValueError(f"ramp: (e1, e2) = ({e1}, {e2}) has no bistable window "
                         f"({len(fps)} fold points); a ramp needs an S-shaped flow curve")
    g_up, g_down = fps[0].gamma_dot * chi, fps[1].gamma_dot * chi   # chi rescales gamma_dot(T)
    gd, t_turn, t_end = ramp_profile(kind, rate, gamma_dot_min, gamma_dot_max)
    if not (gamma_dot_min < g_down and gamma_dot_max > g_up):
        raise ValueError(f"ramp: [gamma_dot_min, gamma_dot_max] = [{gamma_dot_min}, "
                         f"{gamma_dot_max}] must contain the bistable window [{g_down:.6g}, "
                         f"{g_up:.6g}] of (e1, e2) = ({e1}, {e2})")
    if int(n_out) < 2:
        raise ValueError(f"n_out must be >= 2, got {n_out}")
    ss = th.steady_state(e1, e2, th.temperatures_at(e1, e2, gamma_dot_min, phi, v_c, chi=chi)[0],
                         phi, v_c, chi)
    n = th.number_density(phi)
    y0 = [np.log(float(ss.T)), float(ss.dT / ss.T), float(ss.P_xy / (n * ss.T))]
    # two pieces, so that no step straddles the kink of γ̇(t) at the turn
    sols = []
    for ta, tb in ((0.0, t_turn), (t_turn, t_end)):
        s = _solve(rate_rhs, tb, y0, (law, gd), None, rtol, atol, method, dense=True, t_start=ta)
        sols.append(s)
        y0 = s.y[:, -1]
    lnTJ = 0.5 * (np.log(fps[0].T) + np.log(fps[1].T))
    t_u = _crossing(sols[0], 0.0, t_turn, lnTJ, upward=True)
    t_d = _crossing(sols[1], t_turn, t_end, lnTJ, upward=False)
    ts = [np.linspace(0.0, t_turn, int(n_out)), np.linspace(t_turn, t_end, int(n_out))]
    y = np.concatenate([s.sol(t) for s, t in zip(sols, ts)], axis=1)
    loop = _rate_trajectory(np.concatenate(ts), y, gd, n)
    return Ramp(e1=law[0], e2=law[1], kind=kind, rate=float(rate), loop=loop,
                sweep=np.repeat(["up", "down"], int(n_out)), T_jump=float(np.exp(lnTJ)),
                gamma_dot_jump_up=float(gd(t_u)) if t_u is not None else np.nan,
                gamma_dot_jump_down=float(gd(t_d)) if t_d is not None else np.nan,
                gamma_dot_fold_up=float(g_up), gamma_dot_fold_down=float(g_down))
