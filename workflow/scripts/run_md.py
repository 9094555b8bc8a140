"""One simulation of uniform shear (rule run_md): wildcards -> granshear engine -> JSON result."""
import importlib
import os
import traceback

from granshear.checkpoint import SUFFIX, run_resumable
from granshear.config import job_logging, start_temperature
from granshear.io import provenance, write_json
from granshear.simresult import ShearRunResult

log = job_logging(snakemake.log[0])
w = snakemake.wildcards
e1, e2, gamma_dot, seed = float(w.e1), float(w.e2), float(w.gamma_dot), int(w.seed)
phi = float(snakemake.params.phi)
n_particles = int(snakemake.params.n_particles)
cpp = float(snakemake.params.collisions_per_particle)   # the cap when rel_error is set
rel_error = getattr(snakemake.params, "rel_error", None)
rel_error = None if rel_error is None else float(rel_error)

# the finite-density figure (rules/density.smk) starts from the Enskog theory at its own phi
if getattr(snakemake.params, "start_theory", "grad") == "enskog":
    from granshear.enskog import start_temperature as enskog_start

    T_init, T_init_rule = enskog_start(e1, e2, gamma_dot, w.branch, phi=phi)
else:
    T_init, T_init_rule = start_temperature(e1, e2, gamma_dot, w.branch, phi=phi)
figure = getattr(snakemake.params, "figure", None) or w.fig
log.info("%s: e1=%g e2=%g gamma_dot*=%g branch=%s seed=%d N=%d coll/particle=%g rel_error=%s "
         "T_init*=%.6g (%s)", w.engine, e1, e2, gamma_dot, w.branch, seed, n_particles, cpp,
         rel_error, T_init, T_init_rule)
log.info("NUMBA_CACHE_DIR=%s", os.environ.get("NUMBA_CACHE_DIR"))

# The run's state goes to <result>.ckpt every md.checkpoint_every_s seconds: a job killed mid-run
# (kill -9, a cluster's time limit) and started again continues from there, to the result the
# uninterrupted run gives. Snakemake does not know the file (not an output), so it neither
# deletes it as an incomplete output nor takes it for a result; the finished run removes it.
# The interval comes from the config, not a rule parameter: changing it must rerun nothing.
ckpt_path = snakemake.output[0] + SUFFIX
ckpt_every = snakemake.config.get("md", {}).get("checkpoint_every_s", 300.0)
run_shear = importlib.import_module(f"granshear.{w.engine}").run_shear


def simulate():
    return run_resumable(run_shear, e1, e2, gamma_dot, path=ckpt_path, every=ckpt_every,
                         n_particles=n_particles, collisions_per_particle=cpp, phi=phi,
                         T_init=T_init, seed=seed, rel_error=rel_error)


log.info("checkpoint %s every %s s", ckpt_path, ckpt_every)
try:
    res = simulate()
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
if rel_error is not None and "rel_error" in r["extra"]:
    ex = r["extra"]
    log.info("error target %g %s: relative errors T* %.3g, eta* %.3g after %.0f of %g "
             "collisions/particle (%d checks)", rel_error,
             "reached" if ex["error_target_reached"] else "NOT reached (cap)", ex["rel_error_T"],
             ex["rel_error_eta"], ex["collisions_per_particle_used"], cpp, ex["n_error_checks"])

params = {"figure": figure, "engine": w.engine, "e1": e1, "e2": e2, "gamma_dot": gamma_dot,
          "branch": w.branch, "phi": phi, "n_particles": n_particles,
          "collisions_per_particle": cpp, "rel_error": rel_error, "T_init": T_init,
          "T_init_rule": T_init_rule}
write_json(snakemake.output[0], {"params": params, "result": r,
                                 "provenance": provenance(params, seed=seed)})
if os.path.exists(ckpt_path):       # a failed run's (a finished one removed its own)
    os.remove(ckpt_path)
