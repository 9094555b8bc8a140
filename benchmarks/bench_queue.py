"""Event-queue speed: the calendar queue (edmd/calendar.py) against the 4-ary heap (kernels.py).

    .venv/bin/python benchmarks/bench_queue.py            # N = 1e3, 1e4, 1e5 (about 10 s)
    .venv/bin/python benchmarks/bench_queue.py --quick    # fewer events
    .venv/bin/python benchmarks/bench_queue.py --scan     # also scan target / buckets per entry

A synthetic replay of the EDMD access pattern at phi = 0.01, T = 1 (M = N + 1 entries): take the
minimum e (t = key[e]); then, as scan_list does, with probability 0.3 lower the key of a random
other particle k to t + u (key[k] - t) (u = 0, i.e. exactly "now", in 3 % of them; t + Exp(12) if
key[k] was inf); then give e its new key: t + Exp(2) (cell crossing, 85 %) or t + Exp(12)
(collision, 15 %; a good part of those lie beyond the calendar year), inf with probability 1e-3.
Entry N is a periodic global event (t + 0.3). Every 6N events (one chunk of ~N/2 collisions)
the clock is rebased (all keys -= t): the heap needs nothing, the calendar is rebuilt (cq_build,
width re-estimated from the keys); that cost is included. Both queues replay the same precomputed
random streams; the sequences of popped entries are compared (hash: "same seq").

Reported: ns per event with 0.3 decrease-keys per pop (ns/ev); ns per pop+reinsert (ns/pop: the
same run with the partner updates off and no inf keys); ns per decrease-key = the difference per
decrease-key done (ns/dec, includes the caller's unpredictable "is there a partner" branch).
Times include the driver loop and reading the random streams (~2.5 ns per event). Each number is
the fastest of 9 repetitions, interleaving the queues, from copies of the same warmed-up state
(another process may share the machine). The process is pinned to CPU 0. Writes
benchmarks/out/queue_speed.json.
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

from granshear.edmd import calendar as C  # noqa: E402
from granshear.edmd import kernels as K  # noqa: E402
from granshear.io import timing_record, write_json  # noqa: E402

OUT = Path(__file__).resolve().parent / "out" / "queue_speed.json"
INF = np.inf
PERIOD_N = 0.3        # entry N: the Lees–Edwards column shift, a periodic global event
P_PARTNER = 0.3
P_INF = 1e-3          # popped entry gets key inf (revived when picked as a partner)


def streams(N, n, seed):
    """Random streams for n events: new-key offsets (with and without inf), partner ids (-1 =
    none), fractions u, Exp(12) draws."""
    rng = np.random.default_rng(seed)
    u = rng.random(n)
    off = np.where(u < 0.85, rng.exponential(2.0, n), rng.exponential(12.0, n))
    off_pop = off.copy()                 # no inf: nothing would revive those entries
    off[u > 1.0 - P_INF] = INF
    pk = np.where(rng.random(n) < P_PARTNER, rng.integers(0, N, n), -1).astype(np.int64)
    pu = rng.random(n)
    pu[rng.random(n) < 0.03] = 0.0
    px = rng.exponential(12.0, n)
    return off, off_pop, pk, pu, px


def initial_keys(N, seed):
    rng = np.random.default_rng(seed + 1)
    key = rng.exponential(2.0, N + 1)
    key[N] = PERIOD_N
    return key


@njit(cache=True)
def run_heap(s0, n, key, heap, hpos, off, pk, pu, px, nreb):
    M = heap.shape[0]
    N = M - 1
    h = 0
    ndec = 0
    for s in range(s0, s0 + n):
        e = heap[0]
        t = key[e]
        h = (h * 1000003 + e) & 0x1FFFFFFFFFFFFFFF
        k = pk[s]
        if k >= 0 and k != e:
            old = key[k]
            new = t + pu[s] * (old - t) if old < INF else t + px[s]
            if new < old:
                key[k] = new
                K.heap_update(k, heap, hpos, key)
                ndec += 1
        key[e] = t + (PERIOD_N if e == N else off[s])
        K.heap_update(e, heap, hpos, key)
        if (s + 1) % nreb == 0:
            t = key[heap[0]]
            for i in range(key.shape[0]):
                key[i] -= t
    return h, ndec


@njit(cache=True)
def run_cal(s0, n, key, cqi, cqf, ci, off, pk, pu, px, nreb):
    M = key.shape[0]
    N = M - 1
    h = 0
    ndec = 0
    for s in range(s0, s0 + n):
        e = C.cq_top(cqi)
        t = key[e]
        h = (h * 1000003 + e) & 0x1FFFFFFFFFFFFFFF
        k = pk[s]
        if k >= 0 and k != e:
            old = key[k]
            new = t + pu[s] * (old - t) if old < INF else t + px[s]
            if new < old:
                key[k] = new
                C.cq_update(k, key, cqi, cqf, ci)
                ndec += 1
        key[e] = t + (PERIOD_N if e == N else off[s])
        C.cq_update(e, key, cqi, cqf, ci)
        if (s + 1) % nreb == 0:
            t = key[C.cq_top(cqi)]
            for i in range(M):
                key[i] -= t
            C.cq_build(key, cqi, cqf, ci, 0.0)
    return h, ndec


class HeapQ:
    """The 4-ary heap of kernels.py, driven like run_events drives it."""
    name = "heap"

    def __init__(self, N, key):
        M = N + 1
        self.key = np.concatenate([key, np.full(M, INF)])     # entry keys, then heap copies
        self.heap = np.arange(M, dtype=np.int64)
        self.hpos = np.arange(M, dtype=np.int64)
        K.heap_build(self.heap, self.hpos, self.key)

    def copy(self):
        c = object.__new__(HeapQ)
        c.key, c.heap, c.hpos = self.key.copy(), self.heap.copy(), self.hpos.copy()
        return c

    def run(self, s0, n, off, pk, pu, px, nreb):
        return run_heap(s0, n, self.key, self.heap, self.hpos, off, pk, pu, px, nreb)

    def stats(self):
        return {}


class CalQ:
    """The calendar queue of edmd/calendar.py."""
    name = "cal"

    def __init__(self, N, key, **opts):
        self.key = key.copy()
        self.q = C.cq_alloc(N + 1, **opts)
        C.cq_build(self.key, *self.q, 0.0)

    def copy(self):
        c = object.__new__(CalQ)
        c.key, c.q = self.key.copy(), tuple(a.copy() for a in self.q)
        return c

    def run(self, s0, n, off, pk, pu, px, nreb):
        r = run_cal(s0, n, self.key, *self.q, off, pk, pu, px, nreb)
        assert C.cq_check(self.key, *self.q)
        return r

    def stats(self):
        cqi, cqf = self.q[0], self.q[1]
        return dict(width=float(cqf[C.F_W]), year=float(cqf[C.F_W] * cqi[C.I_NB]),
                    target=float(cqf[C.F_TARGET]),
                    nb=int(cqi[C.I_NB]), rebuilds=int(cqi[C.I_NREB]),
                    forced_rebuilds=int(cqi[C.I_NFORCE]))


def bench(N, n, reps=9, seed=0, queues=("heap", "cal"), **calopts):
    """Warm each queue up on the same streams, then time n events from copies of the warmed-up
    state, alternating queues and modes, reps times; keep the fastest of each."""
    nwarm = max(20 * N, 200_000)
    off, off_pop, pk, pu, px = streams(N, nwarm + n, seed)
    nopk = np.full_like(pk, -1)
    nreb = 6 * N
    key = initial_keys(N, seed)
    qs = {}
    for name in queues:
        q = HeapQ(N, key) if name == "heap" else CalQ(N, key, **calopts)
        q.run(0, nwarm, off, pk, pu, px, nreb)
        qs[name] = q
    best = {}
    out = {}
    for _ in range(reps):
        for mode, o, p in (("mixed", off, pk), ("pop", off_pop, nopk)):
            for name, q0 in qs.items():
                q = q0.copy()
                t0 = time.perf_counter()
                h, nd = q.run(nwarm, n, o, p, pu, px, nreb)
                dt = time.perf_counter() - t0
                kk = (name, mode)
                best[kk] = min(best.get(kk, INF), dt)
                out[kk] = (int(h), int(nd), q.stats())
    res = dict(N=N, M=N + 1, events=n, warmup_events=nwarm, rebase_every=nreb, reps=reps)
    for name in qs:
        mixed, pop = best[(name, "mixed")], best[(name, "pop")]
        ndec = out[(name, "mixed")][1]
        res[name] = dict(ns_event=mixed / n * 1e9, ns_pop=pop / n * 1e9,
                         ns_dec=(mixed - pop) / ndec * 1e9, decrease_keys=ndec,
                         hash_mixed=out[(name, "mixed")][0], hash_pop=out[(name, "pop")][0],
                         **out[(name, "mixed")][2])
    if len(qs) == 2:
        res["same_sequence"] = all(res["heap"][h] == res["cal"][h]
                                   for h in ("hash_mixed", "hash_pop"))
        res["speedup_event"] = res["heap"]["ns_event"] / res["cal"]["ns_event"]
        res["speedup_pop"] = res["heap"]["ns_pop"] / res["cal"]["ns_pop"]
    res.update(calopts)
    return res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--scan", action="store_true", help="scan target and buckets per entry")
    args = ap.parse_args()
    try:
        os.sched_setaffinity(0, {0})
    except (AttributeError, OSError):
        pass

    load0 = os.getloadavg()
    n = 200_000 if args.quick else 500_000
    bench(1000, 10_000, reps=1)                      # compile
    rows = []
    print(f"{'N':>7} | {'heap ns/pop':>11} {'ns/dec':>7} {'ns/ev':>7} | {'cal ns/pop':>10} "
          f"{'ns/dec':>7} {'ns/ev':>7} | {'speed-up':>8} {'same seq':>8}")
    for N in (1_000, 10_000, 100_000):
        r = bench(N, n)
        rows.append(r)
        h, c = r["heap"], r["cal"]
        print(f"{N:>7} | {h['ns_pop']:>11.1f} {h['ns_dec']:>7.1f} {h['ns_event']:>7.1f} | "
              f"{c['ns_pop']:>10.1f} {c['ns_dec']:>7.1f} {c['ns_event']:>7.1f} | "
              f"{r['speedup_event']:>8.2f} {str(r['same_sequence']):>8}", flush=True)
    scan = []
    if args.scan:
        print("\nscan at N = 1e4 (calendar only): ns/pop ns/event")
        for bpe in (0.5, 1.0, 2.0, 4.0):
            for tg in (2.0, 4.0, 6.0, 8.0, 12.0):
                r = bench(10_000, n // 2, reps=5, queues=("cal",), buckets_per_entry=bpe,
                          target=tg)
                scan.append(r)
                c = r["cal"]
                print(f"  buckets/entry {bpe:>4} target {tg:>4}: {c['ns_pop']:6.1f} "
                      f"{c['ns_event']:6.1f}", flush=True)
    info = dict(
        timing_record(load0),
        pattern=dict(p_partner=P_PARTNER, period_entry_N=PERIOD_N,
                     offsets=f"0.85 Exp(2), 0.15 Exp(12), of which {P_INF} inf",
                     partner="t + u (key - t), u=0 in 3 %; t + Exp(12) if key inf"),
        rows=rows, scan=scan)
    write_json(OUT, info)
    print(f"load average start {load0[0]:.2f}, end {info['machine']['loadavg_end'][0]:.2f}; "
          f"wrote {OUT}")


if __name__ == "__main__":
    main()
