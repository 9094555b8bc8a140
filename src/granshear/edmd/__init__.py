"""Event-driven molecular dynamics of inelastic hard spheres under Lees–Edwards shear.

- :mod:`.kernels`   numba kernels (pair prediction, sheared cells, event loop)
- :mod:`.calendar`  the event calendar: a Paul calendar queue
- :mod:`.system`    :class:`System`: state, set-up, chunked driver, state access
- :mod:`.reference` brute-force O(N^2) reference engine for tests
- :mod:`.shear`     :func:`run_shear`: one steady-shear run -> ShearRunResult, its analysis;
  :func:`run_stress` (imposed stress), :func:`run_ramp` (shear-rate ramp): :mod:`granshear.control`
The sampling loop, the error-target stop rule and the result's common parts are
:mod:`granshear.drive`'s, shared with the DSMC (:mod:`granshear.dsmc` has the same layout).
"""
from .system import InelasticCollapseError, System, box_side, chi_cs, enskog_collision_frequency

__all__ = ["System", "InelasticCollapseError", "box_side", "chi_cs",
           "enskog_collision_frequency"]
from .shear import run_ramp, run_shear, run_stress  # noqa: E402

__all__ += ["run_shear", "run_stress", "run_ramp", "simulate"]


def simulate(n_particles, n_collisions, *, phi=0.01, gamma_dot=0.0, e1=1.0, e2=1.0, T_init=1.0,
             seed=0, **kw) -> System:
    """Build a :class:`System` and run it for ``n_collisions`` collisions; returns it (synced)."""
    return System(n_particles, phi=phi, gamma_dot=gamma_dot, e1=e1, e2=e2, T_init=T_init,
                  seed=seed, **kw).run(n_collisions=n_collisions)
