"""Compile an engine's numba kernels into the shared cache with one tiny run (rule warmup_numba)."""
import importlib
import os
import time

from granshear.config import job_logging
from granshear.io import provenance, write_json

log = job_logging(snakemake.log[0])
engine = snakemake.wildcards.engine
p = dict(snakemake.params)
log.info("NUMBA_CACHE_DIR=%s", os.environ.get("NUMBA_CACHE_DIR"))
t0 = time.perf_counter()
mod = importlib.import_module(f"granshear.{engine}")
res = mod.run_shear(0.9, 0.9, 0.05, n_particles=int(p["n_particles"]),
                    collisions_per_particle=float(p["collisions_per_particle"]),
                    phi=float(p["phi"]), seed=0)
dt = time.perf_counter() - t0
log.info("%s warm-up (compile + tiny run) took %.1f s", engine, dt)
write_json(snakemake.output[0], {"engine": engine, "seconds": dt,
                                 "numba_cache_dir": os.environ.get("NUMBA_CACHE_DIR"),
                                 "provenance": provenance(p, seed=0)})
