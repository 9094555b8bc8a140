"""Atomic writes and provenance.

Every result file is written to a temporary name in the same directory and renamed into place, so
a killed run never leaves a half-written file that looks like a result. Every result records how it
was made (:func:`provenance`): parameters, seed, package versions, git commit.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import socket
import subprocess
import sys
import tempfile
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path

import numpy as np

PACKAGES = ("granshear", "numpy", "numba", "llvmlite", "scipy", "pandas", "matplotlib", "snakemake")


@contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path next to ``path``; rename it onto ``path`` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # the temporary name keeps the real suffix last, so writers that infer the format from the
    # file name (matplotlib, pandas) do the right thing; the ".part-" prefix marks it unfinished
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.part-",
                               suffix=path.suffix if suffix is None else suffix, dir=path.parent)
    os.close(fd)
    # mkstemp makes the file 0600; a result should get the permissions of any other new file
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def _jsonable(o):
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    if hasattr(o, "to_dict"):
        return o.to_dict()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_json(path, obj) -> None:
    """Write ``obj`` as indented JSON, atomically. NaN is written as null only if you put None."""
    with atomic_path(path) as tmp:
        with open(tmp, "w") as fh:
            json.dump(obj, fh, indent=2, default=_jsonable, allow_nan=True)
            fh.write("\n")


def read_json(path):
    with open(path) as fh:
        return json.load(fh)


def write_table(path, df, meta: dict | None = None) -> None:
    """Write a pandas DataFrame as CSV, atomically; ``meta`` goes to ``<path>.meta.json`` (also atomic).

    The metadata file is written first, so a table on disk always has its provenance beside it.
    """
    path = Path(path)
    if meta is not None:
        write_json(path.with_name(path.name + ".meta.json"), meta)
    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False)  # shortest repr: round-trips exactly, 0.8 stays 0.8


def git_commit(start: Path | None = None) -> dict:
    """The git commit of the source tree (and whether it had uncommitted changes), or 'unknown'."""
    start = Path(start) if start else Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=start, capture_output=True,
                             text=True, timeout=10)
        if rev.returncode != 0:
            return {"commit": "unknown", "dirty": None}
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=start,
                               capture_output=True, text=True, timeout=10)
        return {"commit": rev.stdout.strip(), "dirty": bool(dirty.stdout.strip())}
    except (OSError, subprocess.SubprocessError):
        return {"commit": "unknown", "dirty": None}


def package_versions() -> dict:
    out = {"python": platform.python_version()}
    for p in PACKAGES:
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = None
    return out


def cpu_model() -> str:
    """The CPU's model name (from /proc/cpuinfo; platform's guess elsewhere)."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def timing_record(load_start) -> dict:
    """The header of a speed benchmark's JSON: command, the machine as the timing saw it (CPU,
    the CPUs the process is pinned to, load averages at ``load_start = os.getloadavg()`` and now),
    versions, git commit, time."""
    try:
        pinned = sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        pinned = None
    v = package_versions()
    return dict(
        command=" ".join([Path(sys.executable).name] + sys.argv),
        machine=dict(cpu=cpu_model(), cpus=os.cpu_count(), pinned_to=pinned,
                     platform=platform.platform(), python=v["python"], numba=v.get("numba"),
                     numpy=v.get("numpy"), loadavg_start=tuple(load_start),
                     loadavg_end=os.getloadavg()),
        git=git_commit(),
        created_utc=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    )


def provenance(params: dict | None = None, seed=None) -> dict:
    """A record of how a result was made: parameters, seed, versions, git commit, machine, time."""
    return {
        "params": params or {},
        "seed": seed,
        "versions": package_versions(),
        "git": git_commit(),
        "machine": {"host": socket.gethostname(), "platform": platform.platform(),
                    "processor": platform.processor() or platform.machine(),
                    "cpu": cpu_model(), "cpus": os.cpu_count()},
        "argv": sys.argv,
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
