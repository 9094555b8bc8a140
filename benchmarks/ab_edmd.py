"""Paired A/B of EDMD engine versions in one process: how the speed figures of docs/edmd.md were
compared. This VM's speed drifts by up to +-30 % over seconds (other tenants), so timing A, then B,
in separate processes compares noise; here every variant runs in short alternating chunks and each
chunk's rate is divided by the first variant's chunk next to it.

    git worktree add /tmp/base <commit>
    taskset -c 0 .venv/bin/python benchmarks/ab_edmd.py /tmp/base/src src          # ~4 min
    taskset -c 0 .venv/bin/python benchmarks/ab_edmd.py src src@cell=2.5 src@N=5000

A variant is a source tree (its ``granshear`` is imported from there and compiled in this
process into a numba cache of its own, ~1 min per variant, removed at the end) with optional
``@key=value`` settings: ``cell`` (cell side in
d), ``N``, ``bpe`` and ``target`` (calendar buckets per entry, events per bucket), ``relabel``
(System's collisions per particle between renumberings in cell order, 0 = off), ``hugepages``
(0/1: System's huge-page arena), ``interleave`` (0/1), ``prefetch`` (0/1: the event loop's
cache hints), ``comoving`` (0/1: cells that move
with the flow), ``tilt`` (their largest tilt, 0.5 or 1), ``margin`` (System's cell_margin, in
d) and ``state``:
``bench`` (default: sheared (0.8, 0.99) at Grad's T = 1), ``e0.8``, ``e0.9`` (constant e, Bagnold
state at T = 1), ``lower`` ((0.8, 0.99), gamma_dot* = 0.0142, Grad's lower-branch T: the paper's
strongly sheared state), ``elastic`` (unsheared); phi = 0.01, N = 10^4 unless ``N`` is set. Prints, per variant,
the max / 75th percentile / median rate and the median ratio to the first variant with its
quartiles; writes benchmarks/out/ab_edmd.json. Environment: ROUNDS (default 20), M (collisions
per chunk, default 2 x 10^5).
"""
from __future__ import annotations

import importlib
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

OUT = Path(__file__).resolve().parent / "out" / "ab_edmd.json"
KEYS = {"cell": float, "N": int, "bpe": float, "target": float, "relabel": float, "state": str,
        "hugepages": int, "interleave": int, "comoving": int, "tilt": float, "margin": float,
        "prefetch": int}
#: (e1, e2, gamma_dot or None = Grad's at T, T or "lower" = Grad's lower-branch T at gamma_dot)
STATES = {"bench": (0.8, 0.99, None, 1.0), "e0.8": (0.8, 0.8, None, 1.0),
          "e0.9": (0.9, 0.9, None, 1.0), "lower": (0.8, 0.99, 0.0142, "lower"),
          "elastic": (1.0, 1.0, 0.0, 1.0)}


def parse(spec):
    src, *opts = spec.split("@")
    kw = {}
    for o in opts:
        k, _, v = o.partition("=")
        if k not in KEYS:
            raise SystemExit(f"variant {spec!r}: unknown setting {k!r} (allowed: {sorted(KEYS)})")
        kw[k] = KEYS[k](v)
        if k == "state" and v not in STATES:
            raise SystemExit(f"variant {spec!r}: unknown state {v!r} (allowed: {sorted(STATES)})")
    if not (Path(src) / "granshear" / "edmd").is_dir():
        raise SystemExit(f"variant {spec!r}: {src}/granshear/edmd is not a source tree")
    return str(Path(src).resolve()), kw


def load(src, kw, cache_root):
    """A warmed-up System built by the granshear found in src (modules re-imported per variant),
    compiled into a new numba cache under cache_root."""
    for k in [k for k in sys.modules if k == "granshear" or k.startswith("granshear.")]:
        del sys.modules[k]
    # every variant compiles in this process, into a cache of its own: two trees whose kernels
    # differ in their non-inlined functions' set and signatures (a tree with a float32 cell
    # mirror against main) crashed in one process when both were loaded from the shared cache,
    # and ran when each compiled here. (Trees that differ inside functions of the same names
    # bind correctly from the shared cache: checked with a marker written by one tree's
    # scan_two.)
    import numba
    numba.config.CACHE_DIR = tempfile.mkdtemp(prefix="ab_edmd_cache_", dir=cache_root)
    sys.path.insert(0, src)
    try:
        edmd = importlib.import_module("granshear.edmd")
        theory = importlib.import_module("granshear.theory")
        system = importlib.import_module("granshear.edmd.system")
    finally:
        sys.path.remove(src)
    N = kw.get("N", 10_000)
    e1, e2, gd, T = STATES[kw.get("state", "bench")]
    if T == "lower":
        T = float(min(theory.temperatures_at(e1, e2, gd)))
    if gd is None:
        gd = float(theory.steady_state(e1, e2, T).gamma_dot)
    extra_sys = {"relabel": kw["relabel"]} if "relabel" in kw else {}
    for k in ("hugepages", "interleave", "comoving", "prefetch"):
        if k in kw:
            extra_sys[k] = bool(kw[k])
    if "tilt" in kw:
        extra_sys["comoving_tilt"] = kw["tilt"]
    if "margin" in kw:
        extra_sys["cell_margin"] = kw["margin"]
    alloc = system.CQ.cq_alloc
    if "bpe" in kw or "target" in kw:
        extra = {a: kw[b] for a, b in (("buckets_per_entry", "bpe"), ("target", "target"))
                 if b in kw}
        system.CQ.cq_alloc = lambda M, **k: alloc(M, **{**k, **extra})
    try:
        s = edmd.System(N, gamma_dot=gd, e1=e1, e2=e2, T_init=T, seed=1,
                        cell_size=kw.get("cell"), **extra_sys)
    finally:
        system.CQ.cq_alloc = alloc
    s.run(n_collisions=2 * N)
    return s


def main(argv):
    variants = [parse(a) for a in argv]
    if len(variants) < 2:
        raise SystemExit("give at least two variants (the first is the reference)\n\n" + __doc__)
    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="ab_edmd_") as cache_root:
        systems = [load(src, kw, cache_root) for src, kw in variants]
        measure(argv, systems, load_start)


def measure(specs, systems, load_start):
    """Alternate the systems in chunks of M collisions for ROUNDS rounds; print, write JSON."""
    rounds = int(os.environ.get("ROUNDS", 20))
    M = int(os.environ.get("M", 200_000))
    rates = [[] for _ in systems]
    for r in range(rounds):
        order = range(len(systems)) if r % 2 == 0 else reversed(range(len(systems)))
        for v in order:
            t0 = time.perf_counter()
            systems[v].run(n_collisions=M)
            rates[v].append(M / (time.perf_counter() - t0))
        print(f"round {r + 1}/{rounds}", file=sys.stderr, flush=True)

    def q(a, p):
        a = sorted(a)
        return a[int(p * (len(a) - 1))]

    rows = []
    for v, spec in enumerate(specs):
        ratio = [b / a for a, b in zip(rates[0], rates[v])]
        rows.append(dict(variant=spec, max=max(rates[v]), p75=q(rates[v], 0.75),
                         median=statistics.median(rates[v]), ratio_median=statistics.median(ratio),
                         ratio_q25=q(ratio, 0.25), ratio_q75=q(ratio, 0.75), rates=rates[v]))
        print(f"{spec:40s} max {rows[-1]['max']:.3e} p75 {rows[-1]['p75']:.3e} "
              f"median {rows[-1]['median']:.3e} | ratio to first {rows[-1]['ratio_median']:.4f} "
              f"[{rows[-1]['ratio_q25']:.4f}, {rows[-1]['ratio_q75']:.4f}]")
    from granshear.io import timing_record, write_json
    write_json(OUT, dict(timing_record(load_start), rounds=rounds, collisions_per_chunk=M,
                         rows=rows))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main(sys.argv[1:])
