"""Load latency of this machine against working-set size: what a random access costs the EDMD.

    taskset -c 1 .venv/bin/python benchmarks/bench_memory_latency.py     # ~10 s

A pointer chase (each load's address is the previous load's value, so nothing overlaps) through a
random cyclic permutation of the 64-byte lines of a buffer, one load per line. The EDMD's random
accesses (a candidate's state row, a cell record, a calendar link) cost about this when they miss
the caches, less when several are in flight at once. Reference points for the EDMD's working set:
N = 10^3 ~0.2 MB, N = 10^4 ~2 MB, N = 10^5 ~22 MB (docs/edmd.md, Speed). Best of 3 repetitions per
size. Writes benchmarks/out/memory_latency.json.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
from numba import njit

from granshear.io import timing_record, write_json

OUT = Path(__file__).resolve().parent / "out" / "memory_latency.json"
SIZES_KB = (16, 32, 128, 256, 512, 1024, 1536, 2048, 3072, 4096, 8192, 32768, 131072)
LINE = 8                 # int64 per 64-byte line


@njit(cache=True)
def chase(nxt, steps):
    p = 0
    for _ in range(steps):
        p = nxt[p]
    return p


def ring(kb: int, seed: int = 0) -> np.ndarray:
    n = kb * 1024 // 64
    order = np.random.default_rng(seed).permutation(n)
    nxt = np.zeros(n * LINE, np.int64)
    nxt[order * LINE] = np.roll(order, -1) * LINE
    return nxt


def main():
    load0 = os.getloadavg()
    chase(ring(16), 10)                          # compile
    rows = []
    print(f"{'working set':>12} {'ns/load':>8}")
    for kb in SIZES_KB:
        nxt = ring(kb)
        steps = 2_000_000
        chase(nxt, steps // 10)                  # warm the lines and the TLB
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            chase(nxt, steps)
            best = min(best, time.perf_counter() - t0)
        ns = best / steps * 1e9
        rows.append(dict(kb=kb, ns_per_load=ns))
        print(f"{kb:>9} kB {ns:8.1f}", flush=True)
    write_json(OUT, dict(timing_record(load0), rows=rows))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
