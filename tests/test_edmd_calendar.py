"""Calendar queue (granshear.edmd.calendar): the top is argmin(key) (ties to the smallest id) after
every update, rebuilds, bucket-year changes and overflow, the all-inf state, width adaptation,
determinism, the same event order as the 4-ary heap, and cq_check catching corruption."""
import numpy as np
import pytest
from numba import njit

from granshear.edmd import calendar as C
from granshear.edmd import kernels as K

INF = np.inf


def new_queue(key, M=None, w=0.0, **opts):
    M = len(key) if M is None else M
    q = C.cq_alloc(M, **opts)
    C.cq_build(key, *q, w)
    return q


def argmin_id(key, M):
    """Reference: smallest key, smallest id among ties (np.argmin takes the first)."""
    return int(np.argmin(key[:M]))


def check(key, q, M=None):
    M = len(key) if M is None else M
    assert C.cq_check(key, *q)
    assert C.cq_top(q[0]) == argmin_id(key, M)


# ----------------------------------------------------------------------------- random sequences
@njit
def _drive(key, cqi, cqf, ci, ops, x, ks, nchk):
    """Replay ops on the queue; after every step compare the top with a brute-force argmin.

    ops: 0 pop the minimum and give it t + x (increase), 1 decrease a random entry to between t
    and its key, 2 set a random entry to inf, 3 set a random entry to exactly t (tie with the top),
    4 copy another entry's key (tie), 5 pop to inf, 6 far beyond the horizon, 7 random increase.
    Returns the first failing step or -1; checks the full structure every nchk steps.
    """
    M = cqi[C.I_M]
    for s in range(ops.shape[0]):
        e = C.cq_top(cqi)
        t = key[e]
        if t == INF:
            # all inf: revive one entry
            k = ks[s] % M
            key[k] = x[s]
            C.cq_update(k, key, cqi, cqf, ci)
        else:
            op = ops[s]
            k = ks[s] % M
            if op == 0:
                key[e] = t + x[s]
                C.cq_update(e, key, cqi, cqf, ci)
            elif op == 1:
                if key[k] == INF:
                    key[k] = t + 10.0 * x[s]
                else:
                    key[k] = t + (x[s] - np.floor(x[s])) * (key[k] - t)
                C.cq_update(k, key, cqi, cqf, ci)
            elif op == 2:
                key[k] = INF
                C.cq_update(k, key, cqi, cqf, ci)
            elif op == 3:
                key[k] = t
                C.cq_update(k, key, cqi, cqf, ci)
            elif op == 4:
                k2 = (ks[s] // M) % M
                if key[k2] >= t:
                    key[k] = key[k2]
                    C.cq_update(k, key, cqi, cqf, ci)
            elif op == 5:
                key[e] = INF
                C.cq_update(e, key, cqi, cqf, ci)
            elif op == 6:
                key[k] = t + 1e6 * (1.0 + x[s])
                C.cq_update(k, key, cqi, cqf, ci)
            else:
                key[k] = max(key[k], t) + x[s]
                C.cq_update(k, key, cqi, cqf, ci)
        # brute force: smallest key, smallest id
        best = 0
        for j in range(1, M):
            if key[j] < key[best]:
                best = j
        if C.cq_top(cqi) != best:
            return s
        if s % nchk == 0 and not C.cq_check(key, cqi, cqf, ci):
            return s
    return -1


def _ops(rng, n, M, p):
    ops = rng.choice(len(p), size=n, p=np.asarray(p) / np.sum(p)).astype(np.int64)
    x = rng.exponential(2.0, n)
    ks = rng.integers(0, M * M, n)
    return ops, x, ks


@pytest.mark.parametrize("M", [1, 2, 3, 7, 64, 301])
@pytest.mark.parametrize("seed", [0, 1])
def test_random_updates_match_argmin(M, seed):
    rng = np.random.default_rng(seed)
    key = rng.exponential(2.0, M)
    q = new_queue(key)
    check(key, q)
    ops, x, ks = _ops(rng, 20_000, M, [50, 15, 3, 4, 4, 2, 2, 5])
    assert _drive(key, *q, ops, x, ks, 1) == -1
    check(key, q)


def test_random_updates_long_many_years_and_rebuilds():
    rng = np.random.default_rng(5)
    M = 500
    key = rng.exponential(2.0, M)
    q = new_queue(key, buckets_per_entry=0.5, target=2.0)   # short years: many year changes
    ops, x, ks = _ops(rng, 300_000, M, [60, 20, 1, 2, 2, 1, 1, 3])
    nreb0 = q[0][C.I_NREB]
    assert _drive(key, *q, ops, x, ks, 997) == -1
    check(key, q)
    assert q[0][C.I_NREB] - nreb0 > 20            # crossed many bucket-years


def test_keys_equal_to_now_and_below_origin():
    """Keys equal to the current time (and, robustly, even below it) join the current set."""
    key = np.array([5.0, 6.0, 7.0, 8.0, 100.0])
    q = new_queue(key)
    key[3] = 5.0                                  # tie with the top, larger id
    C.cq_update(3, key, *q)
    check(key, q)
    assert C.cq_top(q[0]) == 0
    key[4] = 5.0
    C.cq_update(4, key, *q)
    key[0] = 9.0                                  # pop the top: next tie in id order
    C.cq_update(0, key, *q)
    check(key, q)
    assert C.cq_top(q[0]) == 3
    key[2] = 1.0                                  # below the origin of the calendar
    C.cq_update(2, key, *q)
    check(key, q)
    assert C.cq_top(q[0]) == 2


# ----------------------------------------------------------------------------- pop order
def _pop_all(key, q, M):
    """Pop every finite entry (setting it to inf); return the order."""
    out = []
    while True:
        e = C.cq_top(q[0])
        if key[e] == INF:
            break
        out.append(e)
        key[e] = INF
        C.cq_update(e, key, *q)
    assert C.cq_check(key, *q)
    return out


def test_pop_order_spread_over_many_years_and_beyond_horizon():
    rng = np.random.default_rng(3)
    M = 2000
    key = 10.0 ** rng.uniform(-6, 6, M)           # 12 decades: many years, deep overflow
    key[rng.integers(0, M, 50)] = INF
    key[rng.integers(0, M, 40)] = key[7]          # ties
    ref = [int(i) for i in np.lexsort((np.arange(M), key)) if key[i] < INF]
    q = new_queue(key)
    assert q[1][C.F_W] * q[0][C.I_NB] < 1e5        # most keys start in overflow
    assert _pop_all(key, q, M) == ref


def test_ties_pop_in_id_order():
    M = 300
    key = np.full(M, 3.0)
    key[::7] = 2.0
    q = new_queue(key)
    check(key, q)
    ref = [int(i) for i in np.lexsort((np.arange(M), key))]
    assert _pop_all(key, q, M) == ref


# ----------------------------------------------------------------------------- rebuild / rebase
def test_rebuild_after_rebase():
    rng = np.random.default_rng(11)
    M = 400
    key = rng.exponential(2.0, M)
    q = new_queue(key)
    ops, x, ks = _ops(rng, 5000, M, [60, 20, 1, 2, 2, 1, 1, 3])
    for r in range(6):
        assert _drive(key, *q, ops, x, ks, 499) == -1
        t = key[C.cq_top(q[0])]
        key -= t                                  # the epoch rebase of System.sync
        key[M - 1] = max(key[M - 1], 0.0)
        C.cq_build(key, *q, q[1][C.F_W] if r % 2 else 0.0)   # keep the width or re-estimate
        check(key, q)
        assert key[C.cq_top(q[0])] == 0.0


def test_build_from_arbitrary_keys_and_longer_key_array():
    """key may be longer than M (System keeps 2(N+1) slots); only key[:M] matters."""
    rng = np.random.default_rng(2)
    M = 50
    key = np.concatenate([rng.exponential(1.0, M), np.full(M, -7.0)])
    q = new_queue(key, M=M)
    check(key, q, M)
    for _ in range(200):
        e = C.cq_top(q[0])
        key[e] += rng.exponential(1.0)
        C.cq_update(e, key, *q)
        check(key, q, M)


def test_all_inf_state():
    M = 10
    key = np.full(M, INF)
    q = new_queue(key)
    check(key, q)
    assert C.cq_top(q[0]) == 0
    key[4] = INF
    C.cq_update(4, key, *q)                       # still all inf
    check(key, q)
    key[6] = 2.5
    C.cq_update(6, key, *q)
    check(key, q)
    assert C.cq_top(q[0]) == 6
    key[3] = 1e300                                # finite, far beyond any horizon
    C.cq_update(3, key, *q)
    check(key, q)
    key[6] = INF
    C.cq_update(6, key, *q)
    check(key, q)
    assert C.cq_top(q[0]) == 3
    key[3] = INF
    C.cq_update(3, key, *q)
    check(key, q)
    assert C.cq_top(q[0]) == 0


def test_single_entry():
    key = np.array([1.0])
    q = new_queue(key)
    for v in (2.0, 2.0, INF, 0.5, 1e9):
        key[0] = v
        C.cq_update(0, key, *q)
        check(key, q)


def test_width_adapts_to_the_event_rate():
    """Rate up 100x, then down: the width follows (feedback and crowded-bucket rebuilds)."""
    rng = np.random.default_rng(4)
    M = 1000
    key = rng.exponential(2.0, M)
    q = new_queue(key, buckets_per_entry=1.0)
    n = 200_000
    ops = np.zeros(n, np.int64)
    ks = np.zeros(n, np.int64)
    assert _drive(key, *q, ops, rng.exponential(2.0, n), ks, 9973) == -1
    w1 = q[1][C.F_W]
    assert _drive(key, *q, ops, rng.exponential(0.02, n), ks, 9973) == -1
    w2 = q[1][C.F_W]
    assert _drive(key, *q, ops, rng.exponential(2.0, n), ks, 9973) == -1
    w3 = q[1][C.F_W]
    check(key, q)
    assert w2 < w1 / 20 and w3 > w2 * 20
    # the width matches the events per bucket asked for, within a factor 2
    rate = M / 2.0
    assert 0.5 < w3 * rate / q[1][C.F_TARGET] < 2.0


def test_bad_width_recovers():
    """A width far too large (everything in one bucket) is replaced by an estimate at build, and
    a bucket that crowds later (many keys moved into it) forces a re-estimate."""
    rng = np.random.default_rng(6)
    M = 2000
    key = rng.exponential(2.0, M)
    q = new_queue(key, w=1e6)
    check(key, q)
    assert q[0][C.I_NFORCE] == 1 and q[1][C.F_W] < 1e-2 and q[0][C.I_NT] < 64
    t = key[C.cq_top(q[0])]
    n0 = q[0][C.I_NFORCE]
    for i in range(500):                          # crowd the current bucket
        k = int(rng.integers(M))
        key[k] = t + 1e-9 * (i + 1)
        C.cq_update(k, key, *q)
        assert C.cq_top(q[0]) == argmin_id(key, M)
    check(key, q)
    assert q[0][C.I_NFORCE] > n0 and q[0][C.I_NT] < 64
    n = 20_000
    assert _drive(key, *q, np.zeros(n, np.int64), rng.exponential(2.0, n),
                  np.zeros(n, np.int64), 997) == -1


def test_same_order_as_the_heap():
    """Drop-in: the same key sequence pops the same entries as kernels.heap_update (no ties)."""
    rng = np.random.default_rng(9)
    M = 257
    k0 = rng.exponential(2.0, M)
    kc = k0.copy()
    q = new_queue(kc)
    kh = np.concatenate([k0, np.full(M, INF)])
    heap = np.arange(M, dtype=np.int64)
    hpos = np.arange(M, dtype=np.int64)
    K.heap_build(heap, hpos, kh)
    for s in range(20_000):
        e = C.cq_top(q[0])
        assert heap[0] == e and kh[e] == kc[e]
        t = kc[e]
        if rng.random() < 0.3:
            k = int(rng.integers(M))
            if k != e:
                v = t + rng.random() * (kc[k] - t)
                kc[k] = kh[k] = v
                C.cq_update(k, kc, *q)
                K.heap_update(k, heap, hpos, kh)
        v = t + rng.exponential(2.0)
        kc[e] = kh[e] = v
        C.cq_update(e, kc, *q)
        K.heap_update(e, heap, hpos, kh)
    assert C.cq_check(kc, *q)


def test_deterministic_bit_for_bit():
    def run():
        rng = np.random.default_rng(21)
        M = 300
        key = rng.exponential(2.0, M)
        q = new_queue(key)
        ops, x, ks = _ops(rng, 30_000, M, [60, 20, 1, 2, 2, 1, 1, 3])
        assert _drive(key, *q, ops, x, ks, 10**9) == -1
        return key, q
    a, qa = run()
    b, qb = run()
    assert np.array_equal(a, b)
    for x, y in zip(qa, qb):
        assert np.array_equal(x, y)


# ----------------------------------------------------------------------------- corruption
def _fresh():
    rng = np.random.default_rng(8)
    M = 200
    key = rng.exponential(2.0, M)
    q = new_queue(key)
    ops, x, ks = _ops(rng, 3000, M, [60, 20, 1, 2, 2, 1, 1, 3])
    assert _drive(key, *q, ops, x, ks, 10**9) == -1
    assert C.cq_check(key, *q)
    return key, q


def _in_bucket(q, M):
    ci = q[2]
    return [e for e in range(M) if ci[C.LOC, e] >= 0]


def test_check_fails_on_corruption():
    key, q = _fresh()
    M = len(key)
    cqi, cqf, ci = q
    cases = []

    def case(f):
        k2, (a, b, c) = key.copy(), (cqi.copy(), cqf.copy(), ci.copy())
        f(k2, a, b, c)
        cases.append(C.cq_check(k2, a, b, c))

    e_top = int(cqi[C.I_TOP])
    eb = _in_bucket(q, M)[0]
    eb2 = _in_bucket(q, M)[1]
    case(lambda k, a, b, c: k.__setitem__(e_top, k[e_top] + 1.0))       # key changed, no update
    case(lambda k, a, b, c: k.__setitem__(eb, k[eb] + 50.0))            # bucketed key moved
    case(lambda k, a, b, c: k.__setitem__(eb, 0.9 * k[e_top]))          # below the current set
    case(lambda k, a, b, c: c.__setitem__((C.LOC, eb), C.OVF))          # lost from its bucket
    case(lambda k, a, b, c: c.__setitem__((C.LOC, eb), C.TREE))
    case(lambda k, a, b, c: c.__setitem__((C.NX, eb), eb2))             # broken link
    case(lambda k, a, b, c: c.__setitem__((C.NX, M + c[C.LOC, eb]), a[C.I_NIL]))  # bucket lost
    case(lambda k, a, b, c: b.__setitem__(C.CK, b[C.CK] + 1e-3))        # key copy
    case(lambda k, a, b, c: a.__setitem__(C.I_TOP, (e_top + 1) % M))    # wrong top
    case(lambda k, a, b, c: a.__setitem__(C.I_NT, a[C.I_NT] + 1))
    case(lambda k, a, b, c: a.__setitem__(C.I_CUR, a[C.I_CUR] + 1))
    case(lambda k, a, b, c: b.__setitem__(C.F_W, 2 * b[C.F_W]))
    assert not any(cases), cases
    assert C.cq_check(key, *q)                    # the original is untouched


def test_check_fails_on_unsorted_current_set():
    key = np.array([1.0, 1.1, 1.2, 1.3, 50.0])
    q = C.cq_alloc(5)
    C.cq_build(key, *q, 10.0)                     # wide buckets: 4 entries in the current set
    assert C.cq_check(key, *q) and q[0][C.I_NT] == 4
    cqi, cqf, ci = q
    ci[C.CS, 0], ci[C.CS, 1] = ci[C.CS, 1], ci[C.CS, 0]
    cqf[C.CK], cqf[C.CK + 1] = cqf[C.CK + 1], cqf[C.CK]
    assert not C.cq_check(key, *q)


def test_alloc_rejects_bad_sizes():
    with pytest.raises(ValueError):
        C.cq_alloc(0)
    with pytest.raises(ValueError):
        C.cq_alloc(5, target=0.0)
