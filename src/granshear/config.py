"""Workflow configuration: validation with readable messages, grids, job lists, MD start states.

The Snakemake workflow (``Snakefile``) reads ``config/config.yaml`` (or a file given with
``--configfile``), checks it with :func:`check_config` against ``config/schema.yaml`` and then
builds its job lists with the helpers here, so the same code is testable without Snakemake.

Conventions
-----------
* Every number that becomes part of a file name goes through :func:`fmt` (10 significant digits,
  no trailing zeros: ``0.8``, ``0.0137``, ``1e-05``), and every rule reads its numbers back from the
  wildcards with ``float``, so the job that runs is exactly the job that is named.
* A *grid* in the config is either an explicit list of numbers or
  ``{start, stop, num, spacing: linear|log}`` (both ends included); see :func:`grid`.
* A simulation *branch* is ``lower``, ``upper`` or ``unique``: which theoretical steady state the
  run starts from (:func:`start_temperature`).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

BRANCHES = ("lower", "upper", "unique")
ENGINES = ("edmd", "dsmc")
MD_FIGURES = ("fig1", "fig2", "compare")  # "compare": every point run by several engines


def source_digest(root: Path | None = None, n: int = 12) -> str:
    """Hex digest of every ``.py`` file under ``root`` (default: this package), paths and contents:
    names the numba cache directory of a workflow run, so compiled kernels are never reused across
    source edits (numba's own cache check looks at a kernel's file alone, not at the modules it
    inlines)."""
    import hashlib
    root = Path(__file__).resolve().parent if root is None else Path(root)
    h = hashlib.sha1()
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(p.read_bytes())
    return h.hexdigest()[:n]


class ConfigError(ValueError):
    """A config value is outside what the schema allows; the message names key and allowed range."""


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------
def _key(path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<top level>"


def _describe(error) -> str:
    """The 'allowed' text of the failing (sub)schema: its description, else jsonschema's message."""
    desc = error.schema.get("description") if isinstance(error.schema, dict) else None
    return desc or error.message


def _messages(error) -> list[str]:
    key = _key(error.absolute_path)
    if error.validator in ("anyOf", "oneOf") and error.context:
        # report the alternatives' description and the most specific reason
        best = max(error.context, key=lambda e: len(e.absolute_path))
        return [f"config key '{key}': {error.instance!r} is not allowed. Allowed: "
                f"{_describe(error)} (closest reason: {_key(best.absolute_path)}: {best.message})"]
    if error.validator == "required":
        return [f"config key '{key}': {error.message}"]
    if error.validator == "additionalProperties":
        return [f"config key '{key}': {error.message} (check the spelling; allowed keys are "
                f"{sorted(error.schema.get('properties', {}))})"]
    return [f"config key '{key}': {error.instance!r} is not allowed. Allowed: {_describe(error)}"]


def load_schema(schema_path) -> dict:
    import yaml
    with open(schema_path) as fh:
        return yaml.safe_load(fh)


def config_errors(config: dict, schema: dict | str | Path) -> list[str]:
    """All schema violations of ``config``, one readable line each (key path + allowed range)."""
    import jsonschema
    if not isinstance(schema, dict):
        schema = load_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path)))
    out = []
    for e in errors:
        out.extend(_messages(e))
    out.extend(semantic_errors(config))
    return out


def semantic_errors(config: dict) -> list[str]:
    """Checks a JSON schema cannot express (ordering of grid ends, T range)."""
    out = []
    th = config.get("theory") or {}
    if isinstance(th.get("T_min"), (int, float)) and isinstance(th.get("T_max"), (int, float)):
        if not th["T_min"] < th["T_max"]:
            out.append(f"config key 'theory': T_min ({th['T_min']}) must be < T_max ({th['T_max']})")
    out.extend(_scurve_errors(config, config.get("phi", 0.01)))
    out.extend(_scurve_md_errors(config, config.get("phi", 0.01)))
    out.extend(_size_errors(config))
    for fig in ("fig1",):
        md = ((config.get("md") or {}).get(fig)) or {}
        for k in ("stress", "stress_collisions_per_particle"):
            if isinstance(md, dict) and md.get(k) not in (None, []):
                out.append(f"config key 'md.{fig}.{k}': stress-controlled runs are drawn in Fig. 2 "
                           f"only (md.fig2.{k})")
    return out


def _size_errors(config: dict) -> list[str]:
    """With ``rel_error`` set, a figure's N must keep the finite-size bias under a third of it
    (:func:`granshear.drive.min_particles`), or be 'auto'; 'auto' needs ``rel_error``."""
    from granshear.drive import FINITE_SIZE_C, min_particles
    out = []
    for fig in MD_FIGURES:
        md = (config.get("md") or {}).get(fig)
        if not isinstance(md, dict):
            continue
        rel = md.get("rel_error")
        if not (rel is None or (isinstance(rel, (int, float)) and 0 < rel < 1)):
            continue  # the schema reports it
        sizes = [(f"md.{fig}", md.get("engine", "edmd"), md)]
        sizes += [(f"md.{fig}.engines.{e}", e, v) for e, v in (md.get("engines") or {}).items()
                  if isinstance(v, dict)]
        for key, engine, block in sizes:
            n = block.get("n_particles")
            if n is None or engine not in ENGINES:
                continue
            if n == "auto":
                if rel is None:
                    out.append(f"config key '{key}.n_particles': 'auto' needs md.{fig}.rel_error "
                               f"(a number in (0, 1)); without it give an integer >= 2")
            elif isinstance(n, int) and not isinstance(n, bool) and rel is not None:
                need = min_particles(engine, rel)
                if n < need:
                    out.append(f"config key '{key}.n_particles': {n} is too small for "
                               f"md.{fig}.rel_error = {rel:g}. Allowed: an integer >= {need} (the "
                               f"{engine} finite-size bias of T* is about -{FINITE_SIZE_C[engine]:g}"
                               f"/N and may take at most a third of rel_error), or 'auto'")
    return out


def _scurve_errors(config: dict, phi) -> list[str]:
    """The ramp range of ``scurve`` must contain the law's bistable window (so the law must have
    one): checked against Grad's fold points, which take milliseconds."""
    sc = config.get("scurve")
    ramp = sc.get("ramp") if isinstance(sc, dict) else None
    if not isinstance(ramp, dict):
        return []
    num = (int, float)
    e1, e2, lo, hi = sc.get("e1"), sc.get("e2"), ramp.get("gamma_dot_min"), ramp.get("gamma_dot_max")
    if not all(isinstance(v, num) and not isinstance(v, bool) for v in (e1, e2, lo, hi, phi)):
        return []  # the schema reports those
    if not (0 < e1 <= 1 and 0 < e2 <= 1 and lo > 0 and hi > 0 and 0 < phi <= 0.3):
        return []
    if not lo < hi:
        return [f"config key 'scurve.ramp': gamma_dot_min ({lo}) must be < gamma_dot_max ({hi})"]
    from granshear import sshape
    win = None if e1 == e2 else sshape.bistable_window(e1, e2, phi)
    if win is None:
        return [f"config key 'scurve': (e1, e2) = ({e1}, {e2}) has no bistable window; the "
                f"ramps need an S-shaped law (e.g. e1 = 0.8, e2 = 0.99)"]
    if not (lo < win[0] and hi > win[1]):
        return [f"config key 'scurve.ramp': [gamma_dot_min, gamma_dot_max] = [{lo}, {hi}] must "
                f"contain the bistable window [{win[0]:.6g}, {win[1]:.6g}] of (e1, e2) = "
                f"({e1}, {e2}) at phi = {phi}"]
    return []


RAMP_MAX_COLLISIONS_PER_PARTICLE = 1e6


def _scurve_md_errors(config: dict, phi) -> list[str]:
    """The simulated ramps of ``scurve.md``: ``simulate`` must be on, and each rate's ramp over
    scurve.ramp's range may take at most RAMP_MAX_COLLISIONS_PER_PARTICLE collisions per particle
    as the engines count them, pair collisions / N (an upper estimate: its duration times half the
    collision frequency on Grad's hottest state in the range; a ramp spends much of its time on
    the lower branch and takes ~2-4x fewer). A guard against a rate mistyped by orders of
    magnitude; slower ramps: benchmarks/bench_ramp.py."""
    sc = config.get("scurve")
    md = sc.get("md") if isinstance(sc, dict) else None
    ramp = sc.get("ramp") if isinstance(sc, dict) else None
    if not isinstance(md, dict) or not isinstance(ramp, dict):
        return []
    if not config.get("simulate", True):
        return []  # simulate=false: theory only, the ramps are not run (scurve_ramp_jobs)
    num = (int, float)
    engines = md.get("engines")
    e1, e2, lo, hi = sc.get("e1"), sc.get("e2"), ramp.get("gamma_dot_min"), ramp.get("gamma_dot_max")
    kind = ramp.get("kind", "log")
    t_settle = md.get("t_settle", 1000.0)
    if not (isinstance(engines, dict) and kind in ("log", "linear")
            and all(isinstance(v, num) and not isinstance(v, bool)
                    for v in (e1, e2, lo, hi, phi, t_settle))
            and 0 < e1 <= 1 and 0 < e2 <= 1 and 0 < lo < hi and 0 < phi <= 0.3 and t_settle >= 0):
        return []  # the schema and _scurve_errors report those
    from granshear import theory
    from granshear.dynamics import ramp_profile
    try:
        T_hot = float(np.max(theory.temperatures_at(e1, e2, hi, phi)))
        omega = 0.5 * float(theory.collision_frequency(T_hot, phi))   # pair collisions / N
    except (ValueError, RuntimeError):
        return []
    out = []
    for engine, spec in engines.items():
        rates = spec.get("rates") if isinstance(spec, dict) else None
        if not isinstance(rates, list):
            continue
        for r in rates:
            if not (isinstance(r, num) and not isinstance(r, bool) and r > 0):
                continue
            t_end = t_settle + ramp_profile(kind, r, lo, hi)[2]
            cpp = t_end * omega
            if cpp > RAMP_MAX_COLLISIONS_PER_PARTICLE:
                r_min = r * (cpp - t_settle * omega) / (RAMP_MAX_COLLISIONS_PER_PARTICLE
                                                        - t_settle * omega)
                out.append(f"config key 'scurve.md.engines.{engine}.rates': the ramp at rate "
                           f"{r:g} over [{lo:g}, {hi:g}] takes up to ~{cpp:.2g} collisions per particle; "
                           f"allowed: rates >= {r_min:.2g} (at most "
                           f"{RAMP_MAX_COLLISIONS_PER_PARTICLE:.0e} collisions per particle)")
    return out


def scurve_ramp_jobs(config: dict) -> list[dict]:
    """One dict per simulated ramp of ``scurve.md``: engine, e1, e2 (scurve's law), rate, seed
    (strings). Empty when scurve.md is absent or ``simulate`` is false."""
    sc = config.get("scurve") or {}
    md = sc.get("md")
    if not md or not config.get("simulate", True):
        return []
    e1, e2 = fmt(sc["e1"]), fmt(sc["e2"])
    return [dict(engine=engine, e1=e1, e2=e2, rate=fmt(r), seed=str(int(seed)))
            for engine, spec in md["engines"].items() for r in spec["rates"]
            for seed in md.get("seeds", [0])]


def scurve_ramp_rates(config: dict) -> list[float]:
    """The distinct rates of the simulated ramps (the theory draws its loop at each)."""
    return sorted({float(j["rate"]) for j in scurve_ramp_jobs(config)}, reverse=True)


BOOLEAN_KEYS = ("simulate",)


def coerce_cli_values(config: dict) -> dict:
    """``--config simulate=false`` arrives as the string 'false'; make such booleans booleans."""
    for k in BOOLEAN_KEYS:
        v = config.get(k)
        if isinstance(v, str) and v.strip().lower() in ("true", "false", "yes", "no", "1", "0"):
            config[k] = v.strip().lower() in ("true", "yes", "1")
    return config


def check_config(config: dict, schema: dict | str | Path) -> None:
    """Raise :class:`ConfigError` listing every bad key of ``config``; return quietly if valid."""
    errs = config_errors(config, schema)
    if errs:
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(errs))


# --------------------------------------------------------------------------------------------
# grids and names
# --------------------------------------------------------------------------------------------
def fmt(x: float) -> str:
    """Canonical text of a number in file names and wildcards (10 significant digits)."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"cannot name a file after {x!r}")
    s = f"{x:.10g}"
    return "0" if s == "-0" else s


def grid(spec) -> list[float]:
    """Expand a grid spec: a list of numbers, or ``{start, stop, num, spacing}`` (ends included).

    Values are rounded to 10 significant digits (so 0.5 + 3*0.025 is 0.575, not 0.5750000000000001)
    and returned sorted without duplicates.
    """
    if isinstance(spec, (int, float)):
        values = [float(spec)]
    elif isinstance(spec, dict):
        num = int(spec["num"])
        if spec.get("spacing", "linear") == "log":
            values = np.geomspace(float(spec["start"]), float(spec["stop"]), num)
        else:
            values = np.linspace(float(spec["start"]), float(spec["stop"]), num)
    else:
        values = [float(v) for v in spec]
    return sorted({float(fmt(v)) for v in values})


def curve_sets(config: dict, fig: str) -> list[tuple[str, str]]:
    """The (e1, e2) sets, as formatted strings, whose theory curves figure ``fig`` shows."""
    if fig == "fig1":
        return [(fmt(s["e1"]), fmt(s["e2"])) for s in config["fig1"]["sets"]]
    if fig == "fig2":
        return [(fmt(config["fig2"]["e1"]), fmt(config["fig2"]["e2"]))]
    if fig == "fig3":
        e2 = config["fig3"]["e2"]
        return [(fmt(e1), fmt(e2)) for e1 in grid(config["fig3"]["e1"])]
    raise KeyError(fig)


def md_enabled(config: dict, fig: str) -> bool:
    """Whether figure ``fig`` overlays simulations (global ``simulate`` and a non-empty point list)."""
    if not config.get("simulate", True):
        return False
    md = (config.get("md") or {}).get(fig) or {}
    return any(s.get("gamma_dot") for s in md.get("sets", []))


def fig_engines(md: dict) -> list[str]:
    """The engines of one simulation block: its ``engines`` mapping (compare) or its ``engine``."""
    if "engines" in md:
        return [e for e in ENGINES if e in md["engines"]]
    return [md.get("engine", "edmd")]


def md_settings(config: dict, fig: str, engine: str) -> dict:
    """The run settings of ``fig``'s simulations with ``engine`` (per-engine sizes override)."""
    md = dict(config["md"][fig])
    md.update((md.pop("engines", None) or {}).get(engine, {}))
    if md.get("n_particles") == "auto":
        from granshear.drive import min_particles
        md["n_particles"] = min_particles(engine, md["rel_error"])
    return md


def md_jobs(config: dict, fig: str) -> list[dict]:
    """One dict per simulation of figure ``fig``: engine, e1, e2, gamma_dot, branch, seed (strings).

    Duplicates (the same point listed twice) are dropped; the order is the config's.
    """
    if not md_enabled(config, fig):
        return []
    md = config["md"][fig]
    return point_jobs(md["sets"], md.get("seeds", [0]), fig_engines(md))


def point_jobs(sets, seeds, engines, with_phi=False) -> list[dict]:
    """One dict per (engine, set, gamma_dot, branch, seed) of simulation ``sets`` (strings
    formatted with :func:`fmt`; the set's phi first when ``with_phi``), in the config's order,
    duplicates dropped."""
    jobs, seen = [], set()
    for engine in engines:
        for s in sets:
            for gd in s.get("gamma_dot", []):
                for branch in s.get("branches", ["unique"]):
                    for seed in seeds:
                        job = dict(phi=fmt(s["phi"])) if with_phi else {}
                        job.update(engine=engine, e1=fmt(s["e1"]), e2=fmt(s["e2"]),
                                   gamma_dot=fmt(gd), branch=branch, seed=str(int(seed)))
                        k = tuple(job.values())
                        if k not in seen:
                            seen.add(k)
                            jobs.append(job)
    return jobs


def stress_jobs(config: dict) -> list[dict]:
    """One dict per stress-controlled run overlaid on Fig. 2 (``md.fig2.stress``: a list or grid
    of sigma* = -P_xy*): engine, e1, e2 (Fig. 2's law), sigma, seed (strings). Empty when the key
    is absent or empty, or ``simulate`` is false."""
    if not config.get("simulate", True):
        return []
    md = (config.get("md") or {}).get("fig2") or {}
    spec = md.get("stress")
    if spec is None or (isinstance(spec, list) and not spec):
        return []
    e1, e2 = fmt(config["fig2"]["e1"]), fmt(config["fig2"]["e2"])
    return [dict(engine=md.get("engine", "edmd"), e1=e1, e2=e2, sigma=fmt(sig),
                 seed=str(int(seed)))
            for sig in grid(spec) for seed in md.get("seeds", [0])]


def stress_settings(config: dict) -> dict:
    """Run settings of the stress-controlled runs: Fig. 2's, with ``stress_collisions_per_particle``
    (when given) in place of ``collisions_per_particle``."""
    md = md_settings(config, "fig2", config["md"]["fig2"].get("engine", "edmd"))
    if md.get("stress_collisions_per_particle") is not None:
        md["collisions_per_particle"] = md["stress_collisions_per_particle"]
    return md


def md_engines(config: dict) -> list[str]:
    """Engines named by figures that run simulations (for the JIT warm-up jobs)."""
    return sorted({e for f in MD_FIGURES if md_enabled(config, f)
                   for e in fig_engines(config["md"][f])})


# --------------------------------------------------------------------------------------------
# simulation start states
# --------------------------------------------------------------------------------------------
def start_temperature(e1: float, e2: float, gamma_dot: float, branch: str, phi: float = 0.01):
    """The initial temperature T* of a simulation at ``gamma_dot`` started on ``branch``.

    Returns ``(T_init, rule)`` where ``rule`` says in words how T_init was chosen (it goes into the
    result's provenance). With Grad's roots ``T_k`` of γ̇(T) = γ̇ (:func:`granshear.theory.temperatures_at`):

    * ``lower``  — the lowest root when there are three (inside the bistable window). Outside the
      window there is one root; a run that should probe the lower branch (whose position the
      simulation may shift by a few %) then starts from ``min(root, Bagnold T(e1))``, the
      low-shear Bagnold state, so that both starts stay distinct around the window.
    * ``upper``  — the highest root with three; else ``max(root, Bagnold T(e2))``.
    * ``unique`` — the single root; with three roots the middle (unstable) one, which lets the run
      choose its own branch (this is flagged in ``rule``).
    """
    from granshear import theory

    if branch not in BRANCHES:
        raise ValueError(f"branch must be one of {BRANCHES}, got {branch!r}")
    roots = np.sort(np.atleast_1d(np.asarray(theory.temperatures_at(e1, e2, gamma_dot, phi=phi),
                                             dtype=float)))
    if roots.size == 0:
        raise ValueError(f"no steady state of Grad's theory at gamma_dot*={gamma_dot} "
                         f"for (e1, e2)=({e1}, {e2})")
    three = roots.size >= 3
    if branch == "unique":
        if three:
            return float(roots[len(roots) // 2]), "middle (unstable) root of three: run picks its branch"
        return float(roots[0]), "unique root of Grad's theory"

    def bagnold_T(e):
        if e >= 1.0:
            return math.nan
        return float(np.atleast_1d(theory.bagnold(e, np.array([gamma_dot]), phi=phi).T)[0])

    if branch == "lower":
        if three:
            return float(roots[0]), "lowest of three roots (lower branch)"
        tb = bagnold_T(e1)
        if math.isfinite(tb) and tb < roots[0]:
            return tb, "one root; Bagnold T(e1) below it (continuation of the lower branch)"
        return float(roots[0]), "one root (at or below Bagnold T(e1))"
    if three:
        return float(roots[-1]), "highest of three roots (upper branch)"
    tb = bagnold_T(e2)
    if math.isfinite(tb) and tb > roots[-1]:
        return tb, "one root; Bagnold T(e2) above it (continuation of the upper branch)"
    return float(roots[-1]), "one root (at or above Bagnold T(e2))"


# --------------------------------------------------------------------------------------------
# job glue
# --------------------------------------------------------------------------------------------
def job_logging(log_path):
    """Send this job's log records (``granshear`` logger and warnings) and stderr to ``log_path``."""
    import logging
    import sys
    import warnings

    Path(log_path).parent.mkdir(parents=True, exist_ok=True)
    fh = open(log_path, "w", buffering=1)
    sys.stderr = fh
    logging.basicConfig(stream=fh, level=logging.WARNING, force=True,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    logging.getLogger("granshear").setLevel(logging.INFO)  # ours at INFO, libraries' at WARNING
    logging.captureWarnings(True)
    warnings.simplefilter("default")
    return logging.getLogger("granshear.workflow")


# --------------------------------------------------------------------------------------------
# finite density (config key 'density', rules/density.smk)
# --------------------------------------------------------------------------------------------
def density_enabled(config: dict) -> bool:
    """Whether the config has the finite-density section (supplementary Fig. 5, fig_density)."""
    return bool(config.get("density"))


def density_md_jobs(config: dict) -> list[dict]:
    """One dict per EDMD run of fig_density: phi, engine, e1, e2, gamma_dot, branch, seed
    (strings, formatted with :func:`fmt`); none when ``simulate`` is false. Duplicates dropped."""
    if not config.get("simulate", True) or not density_enabled(config):
        return []
    md = config["density"].get("md") or {}
    return point_jobs(md.get("sets", []), md.get("seeds", [0]), ["edmd"], with_phi=True)
