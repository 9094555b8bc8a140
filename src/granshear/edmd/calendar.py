"""Calendar queue for the event-driven MD: a drop-in alternative to the 4-ary heap of kernels.py.

After R. Paul, J. Comput. Phys. 221, 615 (2007): time is cut into ``nb`` buckets of width ``w``
from ``origin`` (one "year" of length nb*w). Only the bucket being worked on is kept ordered;
every later bucket is an unsorted singly linked list, so moving a popped entry to its new time is
O(1) (two stores) instead of a sift through log4(M) heap levels.

Entries e = 0..M-1 (particles 0..N-1 and the global event N). ``key[e]`` is owned by the caller
and always holds the entry's key; the queue only reads it (``key`` may be longer than M). Each
entry is in exactly one of three places, ``ci[LOC, e]``:

- ``TREE`` (-1): the *current set*, every entry whose bucket index is <= the cursor ``cur``,
  kept sorted by (key, id) in descending order in ``ci[CS, 0:nt]`` with copies of the keys in
  ``cqf[CK:CK+nt]``: the minimum is the last one, so removing it (the usual update) is O(1).
  Its id is also kept in ``cqi[I_TOP]``: the peek is one load, like ``heap[0]``.
- a bucket b > cur: an unsorted singly linked list. Nodes 0..M-1 are the entries, node M + b is
  the head of bucket b, node nil = M + nb ends every list: ``ci[NX, node]`` next. Only entries
  that leave a bucket before it comes up (a collision partner, a partner whose prediction got
  earlier: ~2 per collision, ~0.15 per event) walk their bucket to find the predecessor (a few
  nodes); the popped entry, the usual update, needs no unlink. A doubly linked list made every
  insertion store into the old head's node too (a random cache line per event) and its
  back links were 1/3 of the queue's memory.
- ``OVF`` (-2): beyond the year (including +inf). Not linked at all: overflow entries are only
  looked at by a rebuild, which scans key[0:M] sequentially.

Bucket of a key: ``d = (key - origin) * (1/w)``; overflow if d >= nb, else b = int(max(d, 0)).
That map is monotone in the key (a rounded subtraction and a product with a positive constant are
monotone), so every key of the current set is strictly below every key in a later bucket or in
overflow, and equal keys always share a place. Hence the top is exactly ``argmin(key[:M])`` with
ties to the smallest entry id (the rule of ``np.argmin``): a function of the keys alone, never of
the history, bit-for-bit reproducible. Keys below the cursor's bucket (equal to the current time,
or even earlier) simply join the current set.

When an update empties the current set, the cursor moves to the next non-empty bucket and its
list is sorted into the current set (``target`` events on average, by the choice of w). When the
cursor runs off the end of the year every finite key is in overflow, so the year change is a
rebuild: origin = the smallest key, every entry re-bucketed in one sequential pass (O(M + nb),
about once per target*nb events). The width adapts there to the measured rate:
``w = target * (t_now - origin) / n_in`` (n_in = entries that went through the current set during
the year ~ events processed). A bucket that grows past ``cap`` entries (a width far too large, e.g.
after a heating burst, or a poor first estimate) forces a rebuild with the width re-estimated from
the keys, unless its keys all tie; a year taking more than ~4*target*nb events forces one too.

Several keys may be changed before their updates, as long as each then gets one.
:func:`cq_build` rebuilds from arbitrary keys: needed after keys were changed with no updates,
e.g. the epoch rebase ``key -= t`` (a uniform shift moves bucket boundaries by rounding, so the
old structure is not reusable). With ``w <= 0`` it estimates the width from
the keys: the spacing of the smallest ~1/32 of the finite keys is the event rate at the front
(in steady state that matches the measured rate within ~10-20 %). O(M + nb).

If every key is +inf the queue is in an "all-inf" state (cur = nb, empty current set, top = 0 =
argmin of all-inf); the first finite key rebuilds it.

Arrays (made by :func:`cq_alloc`; pass them as ``cqi, cqf, ci``):
``cqi`` int64[16] scalars (I_*); ``cqf`` float64[CK + M]: scalars (F_*) then the current set's key
copies; ``ci`` int32[3, M + nb + 1]: rows NX (links, per node), LOC (per entry), CS (current
set ids). Keys must not be NaN or -inf. Helpers that take arrays are compiled with _nrt=False (see
kernels.py): call them from a kernel, not inlined into one (inlining into an NRT function brings
the reference counting back on the inner calls).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

INF = np.inf
U = np.uint64          # unsigned indices: no negative-index wraparound code on every access

# ci rows
NX, LOC, CS = 0, 1, 2
# ci[LOC, e] values besides bucket indices
TREE, OVF = -1, -2
# cqi indices
I_TOP, I_NT, I_CUR, I_NB, I_M, I_NIL, I_NIN, I_LIM, I_CAP, I_NREB, I_NFORCE = range(11)
N_I = 16
# cqf indices; the current set's key copies start at CK
F_ORG, F_INVW, F_W, F_NBF, F_TARGET = range(5)
CK = 8

CAP0 = 64                 # current-set size that triggers a re-estimate of the width
W_MIN, W_MAX = 1e-280, 1e280


def cq_alloc(M, buckets_per_entry=2.0, target=6.0):
    """Allocate a calendar queue for M entries: the tuple (cqi, cqf, ci).

    nb = max(16, buckets_per_entry * M) buckets; ``target`` = mean events per bucket the width
    adapts to. Call :func:`cq_build` before use.
    """
    M = int(M)
    if M < 1:
        raise ValueError("need at least one entry")
    if not (buckets_per_entry > 0 and target > 0):
        raise ValueError("buckets_per_entry and target must be positive")
    nb = max(16, int(math.ceil(buckets_per_entry * M)))
    nil = M + nb
    if nil >= 2 ** 31 - 1:
        raise ValueError("too many entries/buckets for int32 links")
    cqi = np.zeros(N_I, np.int64)
    cqi[I_NB] = nb
    cqi[I_M] = M
    cqi[I_NIL] = nil
    cqi[I_CUR] = nb          # all-inf state until built
    cqi[I_LIM] = -1
    cqi[I_CAP] = 0
    cqf = np.zeros(CK + M, np.float64)
    cqf[F_NBF] = float(nb)
    cqf[F_TARGET] = float(target)
    cqf[F_W] = 1.0
    cqf[F_INVW] = 1.0
    cqf[CK:] = INF
    ci = np.empty((3, nil + 1), np.int32)
    ci[NX] = nil
    ci[LOC] = OVF
    ci[CS] = 0
    return cqi, cqf, ci


# --------------------------------------------------------------------------- current set
@njit(cache=True, inline="always", _nrt=False)
def _cs_insert(e, k, nt, cqf, ci):
    """Insert (k, e) into the descending current set of nt entries (minimum on top, at nt-1)."""
    p = nt
    while p > 0:
        kq = cqf[CK + p - 1]
        f = ci[CS, U(p - 1)]
        if kq > k or (kq == k and f > e):
            break
        ci[CS, U(p)] = f
        cqf[CK + p] = kq
        p -= 1
    ci[CS, U(p)] = e
    cqf[CK + p] = k


@njit(cache=True, _nrt=False)
def _cs_remove(e, nt, cqf, ci):
    """Remove e, which is not on top, from the current set of nt entries."""
    p = nt - 2
    while ci[CS, U(p)] != e:
        p -= 1
    for q in range(p, nt - 1):
        ci[CS, U(q)] = ci[CS, U(q + 1)]
        cqf[CK + q] = cqf[CK + q + 1]


# --------------------------------------------------------------------------- placement
@njit(cache=True, inline="always", _nrt=False)
def _place(e, k, cqi, cqf, ci):
    """Put entry e (key k, currently nowhere) in the current set, a bucket or overflow."""
    d = (k - cqf[F_ORG]) * cqf[F_INVW]
    if d < cqf[F_NBF]:
        b = int(max(d, 0.0))
        if b <= cqi[I_CUR]:
            nt = cqi[I_NT]
            _cs_insert(e, k, nt, cqf, ci)
            cqi[I_NT] = nt + 1
            cqi[I_NIN] += 1
            ci[LOC, U(e)] = TREE
        else:
            hb = cqi[I_M] + b
            ci[NX, U(e)] = ci[NX, U(hb)]
            ci[NX, U(hb)] = e
            ci[LOC, U(e)] = b
    else:
        ci[LOC, U(e)] = OVF


@njit(cache=True, _nrt=False)
def _estimate_w(key, M, target, cqf):
    """Bucket width from the keys: target / (event rate at the front).

    The rate is the density of the J ~ nf/32 smallest finite keys; the J-th smallest is found
    with a bounded max-heap in cqf[CK:CK+J] (free scratch during a rebuild).
    """
    nf = 0
    kmin = INF
    for e in range(M):
        k = key[e]
        if k < INF:
            nf += 1
            if k < kmin:
                kmin = k
    if nf < 2:
        return 1.0
    J = min(max(nf // 32, 2), 1024)
    n = 0
    for e in range(M):
        k = key[e]
        if k == INF:
            continue
        if n < J:
            p = n
            n += 1
            while p > 0:
                q = (p - 1) >> 1
                if cqf[CK + q] >= k:
                    break
                cqf[CK + p] = cqf[CK + q]
                p = q
            cqf[CK + p] = k
        elif k < cqf[CK]:
            p = 0
            while True:
                c = 2 * p + 1
                if c >= J:
                    break
                if c + 1 < J and cqf[CK + c + 1] > cqf[CK + c]:
                    c += 1
                if cqf[CK + c] <= k:
                    break
                cqf[CK + p] = cqf[CK + c]
                p = c
            cqf[CK + p] = k
    span = cqf[CK] - kmin            # J-th smallest - smallest: J-1 gaps
    if span > 0.0:
        w = target * span / (J - 1)
    else:
        # the J smallest keys tie (they share a bucket whatever w): use the gap to the next
        # distinct key; if all finite keys are equal any width works
        k2 = INF
        for e in range(M):
            k = key[e]
            if kmin < k < k2:
                k2 = k
        w = (k2 - kmin) if k2 < INF else 1.0
    if not (w >= W_MIN):
        w = W_MIN
    if w > W_MAX:
        w = W_MAX
    return w


@njit(cache=True, _nrt=False)
def _rebuild(key, cqi, cqf, ci, w):
    """Re-bucket every entry from key[:M]: origin = smallest key, width w (<= 0: estimate).

    A given width that crowds the first bucket (keys not all tied) is replaced by an estimate.
    """
    _rebuild_pass(key, cqi, cqf, ci, w)
    nt = cqi[I_NT]
    if w > 0.0 and nt > CAP0 and cqf[CK] > cqf[CK + nt - 1]:
        cqi[I_NFORCE] += 1
        _rebuild_pass(key, cqi, cqf, ci, 0.0)


@njit(cache=True, _nrt=False)
def _rebuild_pass(key, cqi, cqf, ci, w):
    M = cqi[I_M]
    nb = cqi[I_NB]
    nil = cqi[I_NIL]
    cqi[I_NREB] += 1
    for b in range(M, nil + 1):
        ci[NX, U(b)] = nil
    cqi[I_NT] = 0
    cqi[I_NIN] = 0
    kmin = INF
    for e in range(M):
        k = key[e]
        if k < kmin:
            kmin = k
    if kmin == INF:
        # all-inf state: nothing will ever happen; the top is entry 0 (= argmin of all-inf)
        for e in range(M):
            ci[LOC, U(e)] = OVF
        cqi[I_CUR] = nb
        cqi[I_LIM] = -1
        cqi[I_CAP] = 0             # every update takes the slow path (to notice a finite key)
        cqi[I_TOP] = 0
        return
    if w <= 0.0:
        w = _estimate_w(key, M, cqf[F_TARGET], cqf)
    w = min(max(w, W_MIN), W_MAX)
    cqf[F_W] = w
    cqf[F_INVW] = 1.0 / w
    cqf[F_ORG] = kmin
    cqi[I_CUR] = 0
    cqi[I_LIM] = int(4.0 * cqf[F_TARGET] * nb) + M
    for e in range(M - 1, -1, -1):     # descending ids: ties go on top of the current set, O(1)
        _place(e, key[e], cqi, cqf, ci)
    nt = cqi[I_NT]
    cqi[I_TOP] = ci[CS, U(nt - 1)]
    cqi[I_CAP] = max(CAP0, 2 * nt)
    cqi[I_NIN] = 0


@njit(cache=True, _nrt=False)
def _slow(e, key, cqi, cqf, ci):
    """The current set is empty or crowded, or the all-inf state: advance, adapt or rebuild."""
    nb = cqi[I_NB]
    cur = cqi[I_CUR]
    nt = cqi[I_NT]
    if cur >= nb:                  # all-inf state
        if key[e] < INF:           # a finite key arrived
            _rebuild(key, cqi, cqf, ci, 0.0)
        else:
            cqi[I_TOP] = 0
        return
    if nt > 0:
        # crowded current set: re-estimate the width from the keys, unless they all tie
        if cqf[CK] > cqf[CK + nt - 1]:
            cqi[I_NFORCE] += 1
            _rebuild(key, cqi, cqf, ci, 0.0)
        else:
            cqi[I_CAP] = 2 * nt
            cqi[I_TOP] = ci[CS, U(nt - 1)]
        return
    M = cqi[I_M]
    if cqi[I_NIN] <= cqi[I_LIM]:
        nil = cqi[I_NIL]
        cur += 1
        while cur < nb and ci[NX, U(M + cur)] == nil:
            cur += 1
        if cur < nb:
            # load the next bucket into the current set
            cqi[I_CUR] = cur
            # two passes: walk the list copying ids and keys (the walk is a chain of dependent
            # loads; the key loads overlap it), then sort the copies in place (keys in L1)
            g = ci[NX, U(M + cur)]
            ci[NX, U(M + cur)] = nil
            while g != nil:
                ci[CS, U(nt)] = g
                cqf[CK + nt] = key[U(g)]
                ci[LOC, U(g)] = TREE
                nt += 1
                g = ci[NX, U(g)]
            for p in range(1, nt):
                _cs_insert(ci[CS, U(p)], cqf[CK + p], p, cqf, ci)
            cqi[I_NT] = nt
            cqi[I_NIN] += nt
            cqi[I_TOP] = ci[CS, U(nt - 1)]
            if nt > cqi[I_CAP] and cqf[CK] > cqf[CK + nt - 1]:
                cqi[I_NFORCE] += 1
                _rebuild(key, cqi, cqf, ci, 0.0)
            return
    else:
        cqi[I_NFORCE] += 1         # far more events in this year than planned: rebuild early
    # end of the year: every finite key is in overflow; the new origin is the smallest key
    t = INF
    for f in range(M):
        if key[f] < t:
            t = key[f]
    # adapt the width to the measured rate: n_in events over (t - origin)
    w = cqf[F_W]
    el = t - cqf[F_ORG]
    nin = cqi[I_NIN]
    if el > 0.0 and el < INF and nin > 0:
        w = _rate_width(cqi, cqf, el)
    elif nin == 0 and el > 0.0:
        w = w * 64.0
    _rebuild(key, cqi, cqf, ci, w)


@njit(cache=True, inline="always", _nrt=False)
def _rate_width(cqi, cqf, el):
    """target * el / n_in (the width for n_in entries through the current set in a time el),
    within [w/64, 64 w] of the width w so far; el > 0, n_in > 0."""
    w = cqf[F_W]
    return min(max(cqf[F_TARGET] * el / cqi[I_NIN], w / 64.0), w * 64.0)


# --------------------------------------------------------------------------- public API
@njit(cache=True, inline="always", _nrt=False)
def cq_update_inline(e, key, cqi, cqf, ci):
    """cq_update, inlined into its caller (for the event loop's once-per-event update: the call
    passes 4 arrays, ~30 machine words). Only from a kernel compiled with _nrt=False."""
    le = ci[LOC, U(e)]
    if le == TREE:
        nt = cqi[I_NT] - 1
        if ci[CS, U(nt)] != e:
            _cs_remove(e, nt + 1, cqf, ci)
        cqi[I_NT] = nt
    elif le >= 0:
        p = cqi[I_M] + le                  # walk bucket le from its head to e's predecessor
        nil = cqi[I_NIL]
        while (ci[NX, U(p)] != e) & (p != nil):   # (nil ends the walk: never a hang)
            p = ci[NX, U(p)]
        if p != nil:
            ci[NX, U(p)] = ci[NX, U(e)]
    _place(e, key[e], cqi, cqf, ci)
    nt = cqi[I_NT]
    if nt == 0 or nt > cqi[I_CAP]:
        _slow(e, key, cqi, cqf, ci)
    else:
        cqi[I_TOP] = ci[CS, U(nt - 1)]


@njit(cache=True, _nrt=False)
def cq_update(e, key, cqi, cqf, ci):
    """Restore the queue after key[e] changed (either direction, any value >= now, or +inf)."""
    cq_update_inline(e, key, cqi, cqf, ci)


@njit(cache=True, _nrt=False)
def cq_rate_width(cqi, cqf, t):
    """The bucket width for the event rate measured since the last (re)build, at time t (in
    the keys' clock): target * (t - origin) / n_in, the rule of a year's end, within [w/64,
    64 w] of the width w so far; w itself when fewer than CAP0 entries went through the
    current set. For a caller that rebuilds more often than a year lasts (the MD's sync, every
    chunk): without it the width of the first estimate stays for the whole run, and the
    estimate from the keys of a fresh state is 4-5x too wide (measured: 23-27 events per
    bucket instead of 6, each bucket's insertion sort O(n^2)). The order of events does not
    depend on the width (a function of the keys alone)."""
    el = t - cqf[F_ORG]
    if cqi[I_CUR] >= cqi[I_NB] or cqi[I_NIN] < CAP0 or not (el > 0.0) or not (el < INF):
        return cqf[F_W]
    return _rate_width(cqi, cqf, el)


@njit(cache=True, _nrt=False)
def cq_build(key, cqi, cqf, ci, w):
    """Build from arbitrary keys key[:M] (e.g. after the rebase key -= t). O(M + nb).

    w > 0: use that bucket width (e.g. cqf[F_W], the width so far); w <= 0: estimate it from the
    keys (recommended: it follows a changing event rate).
    """
    _rebuild(key, cqi, cqf, ci, w)


@njit(cache=True, inline="always", _nrt=False)
def cq_top(cqi):
    """The entry with the smallest key (the smallest id among ties)."""
    return cqi[I_TOP]


@njit(cache=True, _nrt=False)
def cq_check(key, cqi, cqf, ci):
    """True if the queue is consistent with key[:M] (for tests). O(M + nb)."""
    M = cqi[I_M]
    nb = cqi[I_NB]
    nil = cqi[I_NIL]
    cur = cqi[I_CUR]
    nt = cqi[I_NT]
    org = cqf[F_ORG]
    invw = cqf[F_INVW]
    nbf = cqf[F_NBF]
    if (nbf != float(nb) or nil != M + nb or ci.shape[0] != 3 or ci.shape[1] != nil + 1
            or cqf.shape[0] != CK + M or key.shape[0] < M):
        return False
    if nt < 0 or nt > M or cur < 0 or cur > nb or ci[NX, U(nil)] != nil:
        return False
    if cur == nb:                                  # all-inf state
        if nt != 0 or cqi[I_TOP] != 0:
            return False
        for e in range(M):
            if key[e] != INF or ci[LOC, U(e)] != OVF:
                return False
        for b in range(nb):
            if ci[NX, U(M + b)] != nil:
                return False
        return True
    if not (cqf[F_W] > 0.0) or invw != 1.0 / cqf[F_W]:
        return False
    # the current set: strictly descending by (key, id), copies match, all at buckets <= cur
    if nt == 0 or cqi[I_TOP] != ci[CS, U(nt - 1)]:
        return False
    for p in range(nt):
        e = ci[CS, U(p)]
        if e < 0 or e >= M or ci[LOC, U(e)] != TREE or cqf[CK + p] != key[e]:
            return False
        d = (key[e] - org) * invw
        if not (d < nbf) or int(max(d, 0.0)) > cur:
            return False
        if p > 0:
            kq = cqf[CK + p - 1]
            if kq < cqf[CK + p] or (kq == cqf[CK + p] and ci[CS, U(p - 1)] <= e):
                return False
    # buckets: passed ones empty, the others doubly linked, each entry in its own bucket
    nlinked = 0
    for b in range(nb):
        hb = M + b
        e = ci[NX, U(hb)]
        if b <= cur:
            if e != nil:
                return False
            continue
        while e != nil:
            if e < 0 or e >= M or nlinked >= M:
                return False
            if ci[LOC, U(e)] != b:
                return False
            d = (key[e] - org) * invw
            if not (d < nbf) or int(max(d, 0.0)) != b:
                return False
            nlinked += 1
            e = ci[NX, U(e)]
    # every entry accounted for exactly once; overflow entries really beyond the year
    ntree = 0
    nbuck = 0
    for e in range(M):
        le = ci[LOC, U(e)]
        if le == TREE:
            ntree += 1
        elif le == OVF:
            if (key[e] - org) * invw < nbf:
                return False
        elif 0 <= le < nb:
            nbuck += 1
        else:
            return False
    return ntree == nt and nbuck == nlinked
