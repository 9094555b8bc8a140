"""One stress-controlled simulation (rule run_stress_md): wildcards -> granshear.<engine>.run_stress
-> JSON result. The run starts on Grad's steady state at the imposed stress (T_init and the
initial shear rate); the controller (granshear.control.StressController) then holds -P_xy* at
sigma*."""
import importlib
import os
import traceback

from granshear import control
from granshear.checkpoint import SUFFIX, run_resumable
from granshear.config import job_logging
from granshear.io import provenance, write_json

log = job_logging(snakemake.log[0])
w = snakemake.wildcards
e1, e2, sigma, seed = float(w.e1), float(w.e2), float(w.sigma), int(w.seed)
phi = float(snakemake.params.phi)
n_particles = int(snakemake.params.n_particles)
cpp = float(snakemake.params.collisions_per_particle)   # the cap when rel_error is set
rel_error = snakemake.params.rel_error
rel_error = None if rel_error is None else float(rel_error)
g = control.stress_state(e1, e2, sigma, phi)
T_init, gd_init = float(g.T), float(g.gamma_dot)
log.info("%s: e1=%g e2=%g sigma*=%g seed=%d N=%d coll/particle=%g; Grad at this stress: T*=%.6g "
         "gamma_dot*=%.6g", w.engine, e1, e2, sigma, seed, n_particles, cpp, T_init, gd_init)
log.info("NUMBA_CACHE_DIR=%s", os.environ.get("NUMBA_CACHE_DIR"))

run_stress = importlib.import_module(f"granshear.{w.engine}").run_stress
# checkpoints as in run_md.py: <result>.ckpt every md.checkpoint_every_s seconds, resumed by a rerun
ckpt_path = snakemake.output[0] + SUFFIX
ckpt_every = snakemake.config.get("md", {}).get("checkpoint_every_s", 300.0)
log.info("rel_error=%s; checkpoint %s every %s s", rel_error, ckpt_path, ckpt_every)
try:
    res = run_resumable(run_stress, e1, e2, sigma, path=ckpt_path, every=ckpt_every,
                        n_particles=n_particles, collisions_per_particle=cpp, phi=phi,
                        T_init=T_init, gamma_dot_init=gd_init, seed=seed, rel_error=rel_error)
except RuntimeError as err:
    # a physical failure of this point is recorded as a flagged NaN result (see run_md.py)
    log.error("run failed: %s\n%s", err, traceback.format_exc())
    res = control.StressRunResult(engine=w.engine, e1=e1, e2=e2, gamma_dot=float("nan"), phi=phi,
                                  n_particles=n_particles, seed=seed, T_init=T_init, sigma=sigma,
                                  flags=[f"failed:{type(err).__name__}: {err}"])
r = res.to_dict()
log.info("done in %.1f s: gamma_dot*=%.6g+-%.2g T*=%.6g+-%.2g eta*=%.6g+-%.2g steady=%s flags=%s",
         r["wall_seconds"], r["gamma_dot"], r["gamma_dot_err"], r["T"], r["T_err"], r["eta"],
         r["eta_err"], r["steady"], r["flags"])
params = {"figure": "fig2", "engine": w.engine, "e1": e1, "e2": e2, "sigma": sigma, "phi": phi,
          "n_particles": n_particles, "collisions_per_particle": cpp, "rel_error": rel_error,
          "T_init": T_init,
          "gamma_dot_init": gd_init, "start": "Grad's steady state at sigma"}
write_json(snakemake.output[0], {"params": params, "result": r,
                                 "provenance": provenance(params, seed=seed)})
if os.path.exists(ckpt_path):       # a failed run's (a finished one removed its own)
    os.remove(ckpt_path)
