"""Checkpoint and resume of a simulation run: the whole state on disk, written atomically.

A run given ``checkpoint=PATH`` (``run_shear`` of both engines) writes its state to PATH every
``checkpoint_every`` seconds of wall time, between two samples; a run started with the same
arguments while PATH exists resumes from it, and its result is bit for bit the one the run would
have given had it never stopped (the wall-clock fields ``wall_seconds`` and
``collisions_per_second`` aside: they count the time of the segments that produced the saved
state, not the time lost after the last checkpoint). A finished run removes PATH.

What is saved
-------------
Every object of the sample loop with ``state()`` and ``restore(state)`` (:func:`granshear.drive.sample`:
the engine, the error target, any later loop object). The engines capture their attributes
generically (:func:`capture`): every numpy array and every plain value (numbers, strings, lists,
dicts of them), so an array added to an engine later is saved without anyone listing it; an
attribute of any other type that is not skipped by name is an error, never silently dropped.
Arrays that are views of a saved array (``System.pos`` of ``System.R``) are recorded as aliases
and restored through their base, in place, so they stay views.

Format
------
One ``.npz`` file (numpy's zip of ``.npy`` members, read with ``allow_pickle=False``): the arrays
as members ``a0``, ``a1``, ... and a JSON header (member ``header``, UTF-8 bytes) holding the
format name, the run's identity (engine, function, every argument that decides the trajectory),
the digest of the package's sources, numpy and numba versions, the progress at saving time, and
the state as a JSON tree whose array leaves point to the members. Floats in JSON round-trip
exactly (shortest repr); numpy scalars are stored as 0-d members to keep their type. The zip's
CRC of every member is checked on reading.

Refusal
-------
A checkpoint whose format, run identity, source digest or library versions differ from the
run's is refused (:class:`CheckpointMismatch`, naming every difference), before any work; an
unreadable one raises :class:`CheckpointError`. Neither is ever mixed into a run.

Atomicity
---------
Written to a temporary file beside PATH (``.NAME.part-*``), flushed and fsynced, renamed onto
PATH, then the directory is fsynced: a crash at any moment leaves either the previous checkpoint
or the new one, never a torn file. Temporary files a killed writer left behind are removed when
the next run opens the checkpoint.

Termination
-----------
While a run with a checkpoint samples (in the main thread), SIGTERM — what a batch system sends
before SIGKILL at a time limit or on preemption, and what ``kill`` sends by default — does not end
the process at once: the current step of the loop is completed, the state saved, and
:class:`Stopped` raised (a ``SystemExit`` with status 128 + SIGTERM = 143, so the process ends
as if killed by the signal, with its checkpoint on disk whatever ``checkpoint_every``). A SIGTERM
in the loop's last step, after which there is nothing left to save, lets the run finish.
"""
from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import signal
import threading
import time
import zipfile
from pathlib import Path

import numpy as np

FORMAT = "granshear-checkpoint/1"
DEFAULT_EVERY = 300.0          # seconds of wall time between checkpoints
MAX_EVERY = 1e7
SUFFIX = ".ckpt"               # the workflow's checkpoint of result X is X + SUFFIX

log = logging.getLogger("granshear")


class CheckpointError(ValueError):
    """A checkpoint file that cannot be used (unreadable, or not a checkpoint of this format)."""


class Stopped(SystemExit):
    """A run stopped by a signal after saving its checkpoint (exit status 128 + the signal)."""

    def __init__(self, signum: int, path: Path, progress: dict):
        super().__init__(128 + signum)
        self.signum, self.path, self.progress = signum, path, progress

    def __str__(self) -> str:
        return (f"stopped by {signal.Signals(self.signum).name}: state saved to {self.path} "
                f"({self.progress}); run again to continue")


class CheckpointMismatch(CheckpointError):
    """A checkpoint written by another run (other arguments, engine sources or versions)."""


# ============================================================================ generic capture
def capture(obj, skip=()) -> dict:
    """The state of ``obj``: every attribute of its ``__dict__`` not named in ``skip``.

    Arrays that share memory with a larger attribute array are recorded as aliases of it (they
    are restored through it). The values are checked when the checkpoint is written: an
    attribute that is neither an array, a numpy scalar nor a plain value is an error naming it.
    """
    attrs = {k: v for k, v in vars(obj).items() if k not in skip}
    arrays = sorted(((k, v) for k, v in attrs.items() if isinstance(v, np.ndarray)),
                    key=lambda kv: -kv[1].nbytes)
    kept, aliases = [], {}
    for k, v in arrays:
        base = next((b for b, bv in kept if np.may_share_memory(v, bv)), None)
        if base is None:
            kept.append((k, v))
        else:
            aliases[k] = base
            del attrs[k]
    return {"class": type(obj).__name__, "attrs": attrs, "aliases": aliases}


def apply(obj, state: dict, skip=()) -> None:
    """Restore what :func:`capture` took into ``obj`` (built with the same arguments).

    Arrays of the same shape and dtype are copied in place (views of them stay views); others
    replace the attribute. The attribute names must be the same on both sides.
    """
    attrs, aliases = state["attrs"], state["aliases"]
    have = set(vars(obj)) - set(skip)
    saved = set(attrs) | set(aliases)
    if state.get("class") != type(obj).__name__ or have != saved:
        raise CheckpointMismatch(
            f"checkpoint holds a {state.get('class')} with attributes the {type(obj).__name__} "
            f"of this run does not have ({sorted(saved - have)}) or lacks ({sorted(have - saved)})")
    bases = set(aliases.values())
    for k, v in attrs.items():
        cur = getattr(obj, k)
        if (isinstance(v, np.ndarray) and isinstance(cur, np.ndarray) and cur.shape == v.shape
                and cur.dtype == v.dtype and cur.flags.writeable):
            cur[...] = v
        elif k in bases:
            raise CheckpointMismatch(f"checkpoint array {type(obj).__name__}.{k} has shape "
                                     f"{np.shape(v)}, this run's {np.shape(cur)}")
        else:
            setattr(obj, k, v)
    for k, b in aliases.items():
        if not np.may_share_memory(getattr(obj, k), getattr(obj, b)):
            raise CheckpointMismatch(f"{type(obj).__name__}.{k} is no view of .{b} in this run")


# ============================================================================ encoding
_ARRAY, _SCALAR, _TUPLE = "__array__", "__scalar__", "__tuple__"


def _encode(node, arrays: dict, where: str):
    """A JSON tree of ``node`` with its arrays moved to ``arrays`` (member name -> array)."""
    if isinstance(node, np.ndarray):
        if node.dtype.hasobject:
            raise TypeError(f"checkpoint: {where} is an object array")
        key = f"a{len(arrays)}"
        arrays[key] = node
        return {_ARRAY: key}
    if isinstance(node, np.generic):           # before float: np.float64 is a float
        key = f"a{len(arrays)}"
        arrays[key] = np.asarray(node)
        return {_SCALAR: key}
    if node is None or isinstance(node, (bool, int, float, str)):
        return node
    if isinstance(node, tuple):
        return {_TUPLE: [_encode(v, arrays, f"{where}[{i}]") for i, v in enumerate(node)]}
    if isinstance(node, list):
        return [_encode(v, arrays, f"{where}[{i}]") for i, v in enumerate(node)]
    if isinstance(node, dict):
        bad = [k for k in node if not isinstance(k, str)]
        if bad:
            raise TypeError(f"checkpoint: {where} has non-string keys {bad!r}")
        return {k: _encode(v, arrays, f"{where}.{k}") for k, v in node.items()}
    raise TypeError(f"checkpoint: cannot save {where} of type {type(node).__name__}: give its "
                    f"owner a state()/restore() that handles it, or skip it by name")


def _decode(node, arrays):
    if isinstance(node, list):
        return [_decode(v, arrays) for v in node]
    if isinstance(node, dict):
        if len(node) == 1:
            (k, v), = node.items()
            if k == _ARRAY:
                return arrays[v]
            if k == _SCALAR:
                return arrays[v][()]
            if k == _TUPLE:
                return tuple(_decode(x, arrays) for x in v)
        return {k: _decode(v, arrays) for k, v in node.items()}
    return node


# ============================================================================ the file
def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write(path, header: dict, state: dict) -> None:
    """Write ``state`` (a tree of plain values and arrays) with ``header`` to ``path``, atomically
    and durably (temporary file, fsync, rename, fsync of the directory)."""
    from granshear.io import atomic_path
    path = Path(path)
    arrays: dict = {}
    tree = _encode(state, arrays, "state")
    head = json.dumps(dict(header, state=tree), allow_nan=True).encode()
    arrays["header"] = np.frombuffer(head, dtype=np.uint8)
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
    _fsync_dir(path.parent)


def _open(path):
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise CheckpointError(f"checkpoint {path} is unreadable ({exc}); delete it to start "
                              f"the run afresh") from None


def _header(npz, path) -> dict:
    try:
        head = json.loads(bytes(npz["header"]).decode())
    except Exception as exc:  # noqa: BLE001 - any damage: zip CRC, missing member, bad JSON
        raise CheckpointError(f"checkpoint {path} has no readable header ({exc}); delete it to "
                              f"start the run afresh") from None
    if not isinstance(head, dict) or head.get("format") != FORMAT:
        raise CheckpointMismatch(f"{path} is not a checkpoint of format {FORMAT} "
                                 f"(format {head.get('format') if isinstance(head, dict) else None!r})")
    return head


def read_header(path) -> dict:
    """The header of the checkpoint at ``path`` (the state tree is left out)."""
    with _open(path) as npz:
        head = _header(npz, path)
    head.pop("state", None)
    return head


def read(path) -> tuple[dict, dict]:
    """(header, state) of the checkpoint at ``path``; every member's CRC is checked."""
    with _open(path) as npz:
        head = _header(npz, path)
        try:
            arrays = {k: npz[k] for k in npz.files if k != "header"}
        except Exception as exc:  # noqa: BLE001 - zipfile raises BadZipFile on a CRC error
            raise CheckpointError(f"checkpoint {path} is damaged ({exc}); delete it to start "
                                  f"the run afresh") from None
    state = _decode(head.pop("state"), arrays)
    return head, state


def _plain(x):
    """``x`` as JSON would give it back (tuples as lists, numpy numbers as Python's)."""
    from granshear.io import _jsonable
    return json.loads(json.dumps(x, default=_jsonable, allow_nan=True))


def identity(run: dict) -> dict:
    """What a checkpoint must share with a run to resume it: the format, the run's identity
    (engine, function, arguments), the package's source digest, numpy and numba versions."""
    from importlib import metadata

    from granshear.config import source_digest
    versions = {}
    for p in ("numpy", "numba"):
        try:
            versions[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            versions[p] = None
    return {"format": FORMAT, "run": _plain(run), "source_digest": source_digest(),
            "versions": versions}


def differences(saved: dict, wanted: dict) -> list[str]:
    """What differs between a checkpoint's identity and a run's, one line per key."""
    out = []

    def walk(a, b, where):
        if isinstance(a, dict) and isinstance(b, dict):
            for k in sorted(set(a) | set(b)):
                walk(a.get(k, "<absent>"), b.get(k, "<absent>"), f"{where}.{k}" if where else k)
        elif not (a == b or (isinstance(a, float) and isinstance(b, float)
                             and math.isnan(a) and math.isnan(b))):
            out.append(f"{where}: {a!r} in the checkpoint, {b!r} in this run")

    walk({k: saved.get(k) for k in wanted}, wanted, "")
    return out


def check_every(checkpoint_every) -> float:
    from granshear.drive import check_range
    return check_range("checkpoint_every", checkpoint_every, 0.0, MAX_EVERY, lo_open=False)


# ============================================================================ the run's side
class Checkpoint:
    """The checkpoint of one run at ``path``: written every ``every`` seconds of wall time by
    :meth:`tick`, resumed by :meth:`resume`, removed by :meth:`remove`.

    ``run``: the run's identity (engine, function and every argument that decides the
    trajectory; not the logging options nor the checkpoint's own). An existing file at ``path``
    is checked against it at once: :class:`CheckpointMismatch` names every difference.
    """

    def __init__(self, path, every: float, run: dict):
        self.path = Path(path)
        self.every = check_every(every)
        self.ident = identity(run)
        self.n_saved = 0
        self.last = time.monotonic()
        self.signal: int | None = None      # a stop signal received (see stop_on_signal)
        self.stopped = False                # ... and the run stopped on it, state saved
        self._clean_parts()
        if self.path.exists():
            saved = read_header(self.path)
            diff = differences(saved, self.ident)
            if diff:
                raise CheckpointMismatch(
                    f"checkpoint {self.path} was written by another run and is not resumed: "
                    + "; ".join(diff) + ". Delete it to start this run afresh")

    def _clean_parts(self) -> None:
        """Temporary files of this checkpoint a killed writer left behind."""
        for p in self.path.parent.glob(f".{self.path.name}.part-*"):
            try:
                p.unlink()
            except OSError:
                pass

    @staticmethod
    def _live(parts: dict) -> dict:
        return {k: v for k, v in parts.items() if v is not None}

    def resume(self, parts: dict) -> bool:
        """Restore every part from the file, if there is one; True if it did."""
        if not self.path.exists():
            return False
        head, state = read(self.path)
        diff = differences(head, self.ident)      # the file may have changed since __init__
        if diff:
            raise CheckpointMismatch(f"checkpoint {self.path} was written by another run: "
                                     + "; ".join(diff))
        live = self._live(parts)
        if set(state) != set(live):
            raise CheckpointMismatch(f"checkpoint {self.path} holds the loop parts "
                                     f"{sorted(state)}, this run has {sorted(live)}")
        for name, part in live.items():
            part.restore(state[name])
        log.info("resumed from checkpoint %s: %s", self.path, head.get("progress"))
        self.last = time.monotonic()
        return True

    def due(self) -> bool:
        return time.monotonic() - self.last >= self.every

    def tick(self, parts: dict) -> None:
        """Save if ``every`` seconds have passed since the last save (or the start); after a stop
        signal (:meth:`stop_on_signal`) save and raise :class:`Stopped`."""
        if self.signal is not None:
            progress = self.save(parts)
            stop = Stopped(self.signal, self.path, progress)
            self.stopped = True
            log.warning("%s", stop)
            raise stop
        if self.due():
            self.save(parts)

    @contextlib.contextmanager
    def stop_on_signal(self, signals=(signal.SIGTERM,)):
        """Within this block a signal of ``signals`` only marks the run for stopping; the next
        :meth:`tick` (the end of the loop's current step) saves and raises :class:`Stopped`. The
        previous handlers are back afterwards. Outside the main thread (where Python cannot
        handle signals) the block does nothing."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return

        def mark(signum, frame):
            self.signal = signum

        old = {s: signal.signal(s, mark) for s in signals}
        try:
            yield
        finally:
            for s, h in old.items():
                signal.signal(s, h)
            if self.signal is not None and not self.stopped:
                log.warning("%s received in the run's last step: the run finishes",
                            signal.Signals(self.signal).name)

    def save(self, parts: dict) -> dict:
        live = self._live(parts)
        missing = [k for k, v in live.items() if not callable(getattr(v, "state", None))
                   or not callable(getattr(v, "restore", None))]
        if missing:
            raise TypeError(f"checkpoint: loop part(s) {missing} have no state()/restore()")
        state = {k: v.state() for k, v in live.items()}
        eng = live.get("engine")
        progress = {k: int(getattr(eng, k)) for k in ("n_samples", "n_collisions")
                    if hasattr(eng, k)}
        progress["saved_unix"] = time.time()
        write(self.path, dict(self.ident, progress=progress), state)
        self.n_saved += 1
        self.last = time.monotonic()
        return progress

    def remove(self) -> None:
        """The run is finished: its checkpoint goes."""
        try:
            self.path.unlink()
        except FileNotFoundError:
            pass
        self._clean_parts()


def open_run(checkpoint, checkpoint_every, run: dict) -> Checkpoint | None:
    """The :class:`Checkpoint` a ``run_*`` function was given (None: none), checked before any
    work: ``checkpoint_every`` in [0, 1e7] seconds (0: after every sample), an existing file
    from the same run."""
    every = check_every(checkpoint_every)
    if checkpoint is None:
        return None
    if not isinstance(checkpoint, (str, os.PathLike)) or not str(checkpoint):
        raise ValueError(f"checkpoint must be a file path or None, got {checkpoint!r}")
    return Checkpoint(checkpoint, every, run)


def run_resumable(run, *args, path, every, **kw):
    """``run(*args, **kw)`` continued from the checkpoint ``path`` (written every ``every``
    seconds; ``every`` None: no checkpoint). For a workflow job, whose result must never mix two
    runs: a checkpoint that cannot be continued (other settings, another version of the package,
    damaged) is logged, removed, and the run starts afresh."""
    if every is None:
        return run(*args, **kw)
    try:
        return run(*args, **kw, checkpoint=path, checkpoint_every=every)
    except CheckpointError as err:
        log.warning("%s: discarding it, the run starts afresh", err)
        os.remove(path)
        return run(*args, **kw, checkpoint=path, checkpoint_every=every)
