"""The result of one simulation run, shared by the MD (:mod:`granshear.edmd`) and DSMC engines.

All quantities reduced (see :mod:`granshear`); ``*_err`` are one standard error from block
averages over the steady part of the run. Quantities an engine does not measure are NaN.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field


@dataclass
class ShearRunResult:
    engine: str
    e1: float
    e2: float
    gamma_dot: float
    phi: float
    n_particles: int
    seed: int
    T_init: float | None
    # steady-state averages
    T: float = math.nan
    T_err: float = math.nan
    dT: float = math.nan
    dT_err: float = math.nan
    eta: float = math.nan
    eta_err: float = math.nan
    P_xy: float = math.nan            # total shear stress (kinetic + collisional)
    P_xy_err: float = math.nan
    P_xy_kinetic: float = math.nan
    P_xy_collisional: float = math.nan
    P_yy_minus_P_zz: float = math.nan
    P_yy_minus_P_zz_err: float = math.nan
    collision_frequency: float = math.nan  # collisions per particle per unit time
    collision_frequency_err: float = math.nan
    fraction_above: float = math.nan       # fraction of collisions with v_n > v_c
    fraction_above_err: float = math.nan
    zeta: float = math.nan                 # measured cooling rate: energy lost / (time * N * 3T/2)
    zeta_err: float = math.nan
    # run bookkeeping
    n_collisions: int = 0
    n_collisions_steady: int = 0
    wall_seconds: float = math.nan
    t_total: float = math.nan              # simulated time
    t_transient: float = math.nan          # simulated time at which the steady part starts
    steady: bool = False                   # False: never reached a steady state (see flags)
    homogeneous: bool | None = None        # MD only: profiles consistent with uniform shear
    flags: list[str] = field(default_factory=list)
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)
