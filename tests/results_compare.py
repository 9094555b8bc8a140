"""Helpers for the workflow tests that run the pipeline twice and compare what it wrote.

Two runs of the same config are compared file by file under ``results/``: every CSV table cell by
cell, every JSON (simulation results, provenance ``*.meta.json``) field by field. Excluded, because
they say when or how fast a run went or how it was started rather than what it computed:

- ``wall_seconds`` (JSON result field and md table column): the run's wall-clock time;
- ``collisions_per_second`` (JSON result ``extra``): the engine's speed in that run;
- ``rebuild_seconds``, ``rebuild_fraction`` (JSON result ``extra`` of a stress-controlled EDMD
  run): the wall time its System rebuilds took, alone and as a fraction of ``wall_seconds``;
- ``created_utc`` (provenance): when the file was written;
- ``argv`` (provenance): the command line of the process that wrote the file, which for a job run
  by a SLURM job step or a restarted Snakemake differs (temporary script paths) while the
  parameters, seed, versions and commit recorded beside it do not.

Figures (PDF/PNG) and the JIT warm-up flags (`md/warmup/*.done`: compile time, cache path) are
only checked to exist, non-empty, in both; a figure's bytes may differ (embedded dates).
"""
from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))
EXCLUDED_FIELDS = frozenset({"wall_seconds", "collisions_per_second", "rebuild_seconds",
                             "rebuild_fraction", "created_utc", "argv"})


def copy_workflow(dest: Path) -> Path:
    """A copy of the workflow and configs in ``dest``, so runs never touch the repository's
    results/."""
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy2(ROOT / "Snakefile", dest / "Snakefile")
    shutil.copytree(ROOT / "profiles", dest / "profiles")      # the default workflow profile
    shutil.copytree(ROOT / "workflow", dest / "workflow")
    shutil.copytree(ROOT / "config", dest / "config")
    return dest


def numba_cache_dir() -> str:
    """One numba cache for all the test runs of one pytest run (the workflow keys it by a hash of the
    package's sources), so each engine compiles once instead of once per temporary work tree."""
    d = Path(os.environ.get("GRANSHEAR_TEST_NUMBA_CACHE", ROOT / ".numba_cache"))
    return str(d.resolve())


def snakemake_cmd(*args) -> list[str]:
    return [SNAKEMAKE, *args]


def result_files(results: Path) -> dict[str, Path]:
    """Result files under ``results`` by relative path: tables, JSON, figures (logs, the
    unfinished ``.*.part-*`` temporaries and a ``snakemake --report`` page built from the run,
    ``report.html``, excluded)."""
    out = {}
    for p in results.rglob("*"):
        rel = p.relative_to(results)
        if (p.is_file() and rel.parts[0] != "logs" and not p.name.startswith(".")
                and str(rel) != "report.html"):
            out[str(rel)] = p
    return out


def _diff_json(a, b, where: str, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in EXCLUDED_FIELDS:
                continue
            if k not in a or k not in b:
                out.append(f"{where}.{k}: only in {'second' if k not in a else 'first'}")
            else:
                _diff_json(a[k], b[k], f"{where}.{k}", out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{where}: length {len(a)} != {len(b)}")
        else:
            for i, (x, y) in enumerate(zip(a, b)):
                _diff_json(x, y, f"{where}[{i}]", out)
    elif isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return
    elif a != b or type(a) is not type(b):
        out.append(f"{where}: {a!r} != {b!r}")


def diff_file(a: Path, b: Path, rel: str) -> list[str]:
    """Differences between two result files of the same name (empty list: identical content)."""
    out: list[str] = []
    if rel.endswith(".json"):
        _diff_json(json.loads(a.read_text()), json.loads(b.read_text()), rel, out)
    elif rel.endswith(".csv"):
        da, db = pd.read_csv(a), pd.read_csv(b)
        if list(da.columns) != list(db.columns):
            return [f"{rel}: columns {list(da.columns)} != {list(db.columns)}"]
        cols = [c for c in da.columns if c not in EXCLUDED_FIELDS]
        if len(da) != len(db):
            return [f"{rel}: {len(da)} rows != {len(db)}"]
        try:
            pd.testing.assert_frame_equal(da[cols], db[cols], check_exact=True)
        except AssertionError as err:
            out.append(f"{rel}: {err}")
    elif a.stat().st_size == 0 or b.stat().st_size == 0:
        out.append(f"{rel}: empty file")
    return out


def compare_results(ref: Path, other: Path, only_in_other_ok: bool = False) -> list[str]:
    """All differences between two results/ trees. With ``only_in_other_ok`` the second tree may
    lack files (a run stopped part-way): then every file it has must equal the reference's."""
    fa, fb = result_files(ref), result_files(other)
    problems = []
    missing = sorted(set(fa) - set(fb))
    if missing and not only_in_other_ok:
        problems.append(f"missing in {other}: {missing}")
    extra = sorted(set(fb) - set(fa))
    if extra:
        problems.append(f"not in the reference {ref}: {extra}")
    for rel in sorted(set(fa) & set(fb)):
        problems.extend(diff_file(fa[rel], fb[rel], rel))
    return problems


def run(cmd, cwd, timeout, env=None, log: Path | None = None) -> subprocess.CompletedProcess:
    """Run a command, its output kept (and written to ``log`` if given, for a failed test)."""
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                       env=env)
    if log is not None:
        log.write_text(r.stdout + "\n--- stderr ---\n" + r.stderr)
    return r
