"""One simulation of uniform shear (rule run_md): wildcards -> granshear engine -> JSON result."""
import importlib
import os
import traceback

from granshear.config import job_logging, start_temperature
from granshear.io import provenance, write_json
from granshear.simresult import ShearRunResult

log = job_logging(snakemake.log[0])
w = snakemake.wildcards
e1, e2, gamma_dot, seed = float(w.e1), float(w.e2), float(w.gamma_dot), int(w.seed)
phi = float(snakemake.params.phi)
n_particles = int(snakemake.params.n_particles)
cpp = float(snakemake.params.collisions_per_particle)

# the finite-density figure (rules/density.smk) starts from the Enskog theory at its own phi
if getattr(snakemake.params, "start_theory", "grad") == "enskog":
    from granshear.enskog import start_temperature as enskog_start

    T_init, T_init_rule = enskog_start(e1, e2, gamma_dot, w.branch, phi=phi)
else:
    T_init, T_init_rule = start_temperature(e1, e2, gamma_dot, w.branch, phi=phi)
figure = getattr(snakemake.params, "figure", None) or w.fig
log.info("%s: e1=%g e2=%g gamma_dot*=%g branch=%s seed=%d N=%d coll/particle=%g T_init*=%.6g (%s)",
         w.engine, e1, e2, gamma_dot, w.branch, seed, n_particles, cpp, T_init, T_init_rule)
log.info("NUMBA_CACHE_DIR=%s", os.environ.get("NUMBA_CACHE_DIR"))

run_shear = importlib.import_module(f"granshear.{w.engine}").run_shear
try:
    res = run_shear(e1, e2, gamma_dot, n_particles=n_particles, collisions_per_particle=cpp,
                    phi=phi, T_init=T_init, seed=seed)
except RuntimeError as err:
    # a physical failure of this one point (e.g. inelastic collapse: the event rate diverges) is
    # recorded as a flagged, NaN result so the figure is still drawn; bad arguments or bugs
    # (ValueError, TypeError, ...) still stop the job
    log.error("run failed: %s\n%s", err, traceback.format_exc())
    res = ShearRunResult(engine=w.engine, e1=e1, e2=e2, gamma_dot=gamma_dot, phi=phi,
                         n_particles=n_particles, seed=seed, T_init=T_init,
                         flags=[f"failed:{type(err).__name__}: {err}"])
r = res.to_dict()
log.info("done in %.1f s: T*=%.6g+-%.2g eta*=%.6g+-%.2g steady=%s flags=%s", r["wall_seconds"],
         r["T"], r["T_err"], r["eta"], r["eta_err"], r["steady"], r["flags"])

params = {"figure": figure, "engine": w.engine, "e1": e1, "e2": e2, "gamma_dot": gamma_dot,
          "branch": w.branch, "phi": phi, "n_particles": n_particles,
          "collisions_per_particle": cpp, "T_init": T_init, "T_init_rule": T_init_rule}
write_json(snakemake.output[0], {"params": params, "result": r,
                                 "provenance": provenance(params, seed=seed)})
