"""Homogeneous cooling (γ̇ = 0) with the DSMC: :func:`run_cooling` -> :class:`CoolingResult`."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .system import simulate
from .theory_refs import haff_T, zeta_theory


@dataclass
class CoolingResult:
    e1: float
    e2: float
    n_particles: int
    seed: int
    T0: float
    t: np.ndarray            # sample times (first entry t = 0)
    T: np.ndarray            # T(t)
    a2: np.ndarray
    zeta: np.ndarray         # measured ζ per interval (entry k: interval ending at t[k], k>=1)
    T_mid: np.ndarray        # mean T of that interval (∫T dt / Δt)
    fraction_above: np.ndarray
    collision_frequency: np.ndarray
    momentum: np.ndarray     # Σ V / (N √T0) at the end (zero but for rounding)
    n_collisions: int
    wall_seconds: float
    V_final: np.ndarray = None
    params: dict = field(default_factory=dict)

    def haff(self, zeta0=None):
        """Haff's law through (0, T0) with ζ0 = ζ(T0) of the theory (Maxwellian) by default."""
        if zeta0 is None:
            zeta0 = float(zeta_theory(self.e1, self.e2, self.T0, self.params["phi"],
                                      self.params["chi"]))
        return haff_T(self.t, self.T0, zeta0)


def run_cooling(e1, e2, *, n_particles, collisions_per_particle, T0=1.0, phi=0.01, seed=0,
                dt_factor=0.1, chi=1.0, streaming="strang", sample_every=None,
                init_P=None) -> CoolingResult:
    """Homogeneous cooling state (γ̇ = 0) from a Maxwellian (or Gaussian ``init_P``) at T0."""
    tr = simulate(e1, e2, 0.0, n_particles=n_particles,
                  collisions_per_particle=collisions_per_particle, phi=phi, T_init=T0, seed=seed,
                  dt_factor=dt_factor, chi=chi, streaming=streaming, sample_every=sample_every,
                  init_P=init_P, progress_desc=f"dsmc-hcs e=({e1:g},{e2:g}) N={n_particles}")
    T = np.concatenate([[tr.T0], tr.T])
    t = np.concatenate([[0.0], tr.t])
    a2_0 = tr.M4_0 / (15.0 * tr.T0**2) - 1.0
    with np.errstate(invalid="ignore", divide="ignore"):
        fa = np.where(tr.n_coll > 0, tr.n_above / np.maximum(tr.n_coll, 1), np.nan)
    return CoolingResult(e1=float(e1), e2=float(e2), n_particles=tr.n_particles, seed=int(seed),
                         T0=tr.T0, t=t, T=T, a2=np.concatenate([[a2_0], tr.a2]),
                         zeta=tr.zeta_series, T_mid=tr.T_dt / tr.dt, fraction_above=fa,
                         collision_frequency=tr.collision_frequency_series,
                         momentum=tr.V_final.sum(axis=0) / (tr.n_particles * math.sqrt(tr.T0)),
                         n_collisions=tr.n_collisions, wall_seconds=tr.wall_seconds,
                         V_final=tr.V_final, params=tr.params)

