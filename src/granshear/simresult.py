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


# result field -> column of the workflow's tables (reduced quantities carry the suffix _star)
TABLE_COLUMNS = {"T": "T_star", "T_err": "T_star_err", "dT": "dT_star", "dT_err": "dT_star_err",
                 "eta": "eta_star", "eta_err": "eta_star_err", "P_xy": "P_xy_star",
                 "P_xy_err": "P_xy_star_err", "P_yy_minus_P_zz": "P_yy_minus_P_zz_star",
                 "P_yy_minus_P_zz_err": "P_yy_minus_P_zz_star_err",
                 "collision_frequency": "collision_frequency_star",
                 "collision_frequency_err": "collision_frequency_star_err",
                 "fraction_above": "fraction_above", "fraction_above_err": "fraction_above_err",
                 "zeta": "zeta_star", "zeta_err": "zeta_star_err",
                 "gamma_dot_err": "gamma_dot_err"}


def table_row(result: dict, fields, **first) -> dict:
    """One row of a results table from a run's ``result`` dict (:meth:`ShearRunResult.to_dict`).

    ``first``: the identifying columns, in order; ``fields``: the result fields to tabulate (keys
    of :data:`TABLE_COLUMNS`; a field the run lacks gives None); then the run's diagnostics.
    """
    row = dict(first)
    row.update({TABLE_COLUMNS[k]: result.get(k) for k in fields})
    row.update({"steady": result["steady"], "homogeneous": result["homogeneous"],
                "flags": ";".join(result.get("flags") or []),
                "n_collisions": result["n_collisions"], "wall_seconds": result["wall_seconds"]})
    return row
