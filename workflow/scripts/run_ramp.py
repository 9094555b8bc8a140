"""One simulated shear-rate ramp (rule run_ramp_md): wildcards -> granshear.<engine>.run_ramp ->
JSON result. From Grad's lower branch at scurve.ramp.gamma_dot_min (settled for t_settle), up to
gamma_dot_max and back at the rate of the wildcard (scurve.ramp.kind). Stored: the loop averaged
over blocks of ``window`` in ln gamma_dot (granshear.control.block_loop), the jump shear rates
(where that loop's T* crosses T_J = sqrt(T_fold,max T_fold,min) of Grad's theory) and the
theory's jumps under the same ramp; the per-sample series are left out (10^5-10^6 samples for a
slow ramp). A ramp costs seconds to minutes (no checkpoint: a killed job is rerun whole)."""
import importlib
import os

from granshear.config import job_logging
from granshear.io import provenance, write_json

log = job_logging(snakemake.log[0])
w = snakemake.wildcards
p = snakemake.params
e1, e2, rate, seed = float(w.e1), float(w.e2), float(w.rate), int(w.seed)
params = {"figure": "scurve", "engine": w.engine, "e1": e1, "e2": e2, "rate": rate,
          "kind": str(p.kind), "gamma_dot_min": float(p.gamma_dot_min),
          "gamma_dot_max": float(p.gamma_dot_max), "phi": float(p.phi),
          "n_particles": int(p.n_particles), "t_settle": float(p.t_settle),
          "window": float(p.window), "start": "Grad's lower branch at gamma_dot_min"}
log.info("%s ramp: %s", w.engine, params)
log.info("NUMBA_CACHE_DIR=%s", os.environ.get("NUMBA_CACHE_DIR"))
run_ramp = importlib.import_module(f"granshear.{w.engine}").run_ramp
r = run_ramp(e1, e2, rate, gamma_dot_min=params["gamma_dot_min"],
             gamma_dot_max=params["gamma_dot_max"], n_particles=params["n_particles"],
             kind=params["kind"], t_settle=params["t_settle"], phi=params["phi"], seed=seed,
             window=params["window"])
result = {k: getattr(r, k) for k in ("engine", "e1", "e2", "kind", "rate", "n_particles", "seed",
                                     "loop", "T_jump", "gamma_dot_jump_up", "gamma_dot_jump_down",
                                     "theory", "n_collisions", "wall_seconds", "flags")}
result["n_samples"] = int(len(r.t))
result["protocol"] = r.extra.get("protocol")
log.info("done in %.1f s (%d collisions, %d samples): jump up at gamma_dot*=%.6g (theory %.6g), "
         "down at %.6g (theory %.6g); flags=%s", r.wall_seconds, r.n_collisions, len(r.t),
         r.gamma_dot_jump_up, r.theory.get("gamma_dot_jump_up", float("nan")),
         r.gamma_dot_jump_down, r.theory.get("gamma_dot_jump_down", float("nan")), r.flags)
write_json(snakemake.output[0], {"params": params, "result": result,
                                 "provenance": provenance(params, seed=seed)})
