"""Numba kernels of the event-driven MD: pair prediction, calendar, cells with Lees–Edwards, events.

Everything here works on plain typed arrays (float64 / int64) so each kernel can be called and
tested from Python. Units m = d = v_c = 1 (see :mod:`granshear`).

State layout (arrays owned by :class:`granshear.edmd.system.System`)
--------------------------------------------------------------------
pos[N,8]            one cache line per particle: x, y, z (at the particle's own time), lab-frame
                    vx, vy, vz, own time t, and the cell coordinates plus the direction of the
                    next crossing packed into one exact integer (pad_set / pad_cell). (The
                    ``vel`` and ``tloc`` arguments of the kernels are the same array, kept in the
                    signatures for readability.)
cells, link         cell contents as records of KC = 4 integers (int16 while N <= 32767: 8 bytes,
                    eight cells per cache line; int32 beyond, see cell_dtype):
                    cells[c*KC] = n, the number of particles in cell c (flat index
                    c = cx + nc*(cy + nc*cz), from the coordinates in pos[:, 7]), cells[c*KC + 1 :
                    c*KC + 1 + min(n, 3)] its first 3 members, the rest (n > 3: 0.2 % of cells
                    at the default ~0.5 particles per cell) in an overflow list with head
                    cells[OV + c], OV = KC nc^3 (-1 = none) and links link[k]. Removal finds i in
                    the record it loads anyway (or else in the overflow list) and moves a later
                    member into the hole. One cache line gives a cell's count and members, and a
                    face scan copies the 9 cells' members into one candidate list without a
                    branch per cell (measured: the linked lists' unpredictable "cell empty?"
                    branches cost ~1/3 of a scan). No per-particle cell index or slot array: at
                    N = 10^4 the working set sits at the 2 MB L2's edge, and each such array
                    was one more line per crossing
tcol, pcol, ccol    each particle's best collision candidate: time, partner, partner's collision
                    counter when it was predicted (the candidate is stale if count[partner] moved)
tcell               next cell-crossing time (its direction, 0:+x 1:-x 2:+y 3:-y 4:+z 5:-z, is
                    packed in pos[:, 7])
count[N]            collisions suffered by each particle (invalidation counters)
key, cqi, cqf, ci   the event calendar: key[e] (N+1 entries) = min(tcol[e], tcell[e]) for particle
                    e, entry N the global Lees–Edwards column-shift event; cqi, cqf, ci a Paul
                    calendar queue over key (granshear.edmd.calendar: O(1) reinsertion, the
                    minimum is cqi[CQ_TOP]; 2x faster than the 4-ary heap below, which is kept
                    as the tested reference and the benchmark baseline)
lastt, rapid        time of the last collision and the number of consecutive collisions closer than
                    COLLAPSE_DT (inelastic-collapse detector)
fp (float64)        see the F_* indices; ip (int64) see the I_*; acc (float64) the A_* accumulators

Times are relative to the current *epoch*; the driver rebases (all times -= t) between chunks, so
the clock never grows. The Lees–Edwards offset is delta(t) = L * frac(f0 + gamma_dot*t) where f0 in
[0, 1) is the fractional part of the strain at the epoch start (the integer part is kept by the
driver as a Python int): shifts are never accumulated.
"""
from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from granshear.restitution import e_step

from .calendar import CS as CQ_CS, F_W as CQ_W, I_NT as CQ_NT, I_TOP as CQ_TOP, LOC as CQ_LOC, \
    cq_build, cq_update, cq_update_inline

# fp indices
F_L, F_ELL, F_GD, F_F0, F_E1, F_E2, F_VC, F_GDL, F_TNOW, F_TEPOCH, F_S0, F_SMAX, F_MARGIN, \
    F_NCF = range(14)
N_FP = 14
# fp[F_EDGE + 2 c], fp[F_EDGE + 2 c + 1]: the faces a particle of cell row c leaves it through,
# downwards and upwards (c ell - margin, (c + 1) ell + margin; no margin on the box's faces),
# the same along every axis (edge_table): fp has N_FP + 2 nc entries
F_EDGE = N_FP
# ip indices
I_N, I_NC, I_J, I_SNEXT, I_NCOLL, I_NLOG, I_LOGCAP, I_BAD, I_TAG, I_CM, I_PF = range(11)
N_IP = 11
# acc indices: kinetic integrals sum m int V_a V_b dt; collisional virial sum m dv1_a r12_b
A_KXX, A_KYY, A_KZZ, A_KXY, A_CXX, A_CYY, A_CZZ, A_CXY, A_ELOST, A_NCOLL, A_NABOVE, \
    A_NCROSS, A_NSHIFT, A_NINVALID, A_KYZ, A_KXZ, A_NREGRID = range(17)
N_ACC = 17

# status codes returned by run_events
ST_TSTOP, ST_MAXCOLL, ST_MAXEVENTS, ST_COLLAPSE, ST_COINCIDENT = 0, 1, 2, -1, -2
OFF_ALL, OFF_FACE, OFF_UNION, N_OFFS = 0, 27, 81, 81 + 27 * 20   # see neighbour_offsets
NEAR_MIN_NC = 6       # interior fast path only if raw differences within 3 cells are < L/2
CM_MIN_NC = 9         # co-moving cells: raw differences 2 ell (1 + s_max) < L/2 (see cm_cells)
PADB = 1024           # cells per side must stay below this (pad_set packs 3 coordinates in 10 bits)
KC = 4                # integers per cell record: count + 3 members (see the module docstring)

# The lab frame: the flow is u = gd (y - FRAME L) e_x for y in [0, L), at rest on the mid-plane.
# The physics does not depend on it (Galilean invariance; the images move at +-gd L relative to
# the box either way), the cost does: with u = gd y the box streams at gd L / 2 on average, and
# at the Grad T of the benchmark case (gd L = 1.2 sqrt(T) at N = 10^4) that made 5 % more cell
# crossings in x than the centred flow (measured: 11.9 vs 11.3 crossings per collision).
FRAME = 0.5

COLLAPSE_DT = 1e-10   # two collisions of a particle closer than this (time units d/v_c) ...
COLLAPSE_N = 100      # ... this many times in a row = inelastic collapse
COLLAPSE_VN = 1e-12   # an impact speed this small counts COLLAPSE_N/5 (P ~ 1e-24/T legitimately)
INF = np.inf
U = np.uint64          # index cast: unsigned indices skip numba's negative-index wraparound code


# Helpers are compiled with _nrt=False: they never allocate, and without it every call that
# passes arrays pays NRT reference counting (two atomic operations per array argument, measured
# ~11 ns per array per call: 185 ns for a 16-array call vs 1.2 ns without). That was 4/5 of the
# event cost. Only the top-level kernels (run_events, predict_all, ...) allocate and keep the NRT.

# --------------------------------------------------------------------------- cache hints
def _prefetch_codegen(context, builder, sig, args):
    """Code of prefetch(arr, i[, j]): llvm.prefetch (read, keep in all levels: x86 prefetcht0)
    of the address of arr[i] (1-d; of row i's start for a 2-d arr) or arr[i, j]. A hint only:
    no load, no fault, nothing changes but the caches."""
    aryty = sig.args[0]
    ary = context.make_array(aryty)(context, builder, args[0])
    strides = cgutils.unpack_tuple(builder, ary.strides, aryty.ndim)
    off = None
    for q in range(len(args) - 1):
        idx = context.cast(builder, args[1 + q], sig.args[1 + q], types.intp)
        term = builder.mul(idx, strides[q])
        off = term if off is None else builder.add(off, term)
    base = builder.ptrtoint(ary.data, cgutils.intp_t)
    addr = builder.inttoptr(builder.add(base, off), cgutils.voidptr_t)
    i32 = ir.IntType(32)
    fnty = ir.FunctionType(ir.VoidType(), [cgutils.voidptr_t, i32, i32, i32])
    fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0")
    builder.call(fn, [addr, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
    return context.get_dummy_value()


@intrinsic
def prefetch(typingctx, arr, i):
    """A hint that arr[i] (1-d arr; row i of a 2-d one) is read soon: see _prefetch_codegen."""
    if isinstance(arr, types.Array) and arr.ndim in (1, 2) and isinstance(i, types.Integer):
        return types.void(arr, i), _prefetch_codegen
    return None


@intrinsic
def prefetch2(typingctx, arr, i, j):
    """prefetch for element (i, j) of a 2-d array."""
    if (isinstance(arr, types.Array) and arr.ndim == 2 and isinstance(i, types.Integer)
            and isinstance(j, types.Integer)):
        return types.void(arr, i, j), _prefetch_codegen
    return None


# --------------------------------------------------------------------------- pair prediction
@njit(cache=True, inline="always", _nrt=False)
def pair_time(i, k, t, delta, pos, vel, tloc, L, gdL):
    """Absolute time of the next contact of i and k after t (inf if none), Lees–Edwards image.

    Citardauq root t = c / (-b + sqrt(b^2 - a c)) of |dr + dv t|^2 = 1 (stable for small c). A pair
    that overlaps (c < 0) while approaching (b < 0) collides at once (returns t).
    """
    dti = t - pos[i, 6]
    dtk = t - pos[k, 6]
    dx = (pos[k, 0] + pos[k, 3] * dtk) - (pos[i, 0] + pos[i, 3] * dti)
    dy = (pos[k, 1] + pos[k, 4] * dtk) - (pos[i, 1] + pos[i, 4] * dti)
    dz = (pos[k, 2] + pos[k, 5] * dtk) - (pos[i, 2] + pos[i, 5] * dti)
    dvx = pos[k, 3] - pos[i, 3]
    dvy = pos[k, 4] - pos[i, 4]
    dvz = pos[k, 5] - pos[i, 5]
    half = 0.5 * L
    if dy > half:
        dy -= L
        dx -= delta
        dvx -= gdL
    elif dy < -half:
        dy += L
        dx += delta
        dvx += gdL
    if dx > half:
        dx -= L
        if dx > half:
            dx -= L
    elif dx < -half:
        dx += L
        if dx < -half:
            dx += L
    if dz > half:
        dz -= L
    elif dz < -half:
        dz += L
    b = dx * dvx + dy * dvy + dz * dvz
    if b >= 0.0:
        return INF
    c = dx * dx + dy * dy + dz * dz - 1.0
    a = dvx * dvx + dvy * dvy + dvz * dvz
    disc = b * b - a * c
    if disc < 0.0:
        return INF
    dt = c / (-b + math.sqrt(disc))
    if dt < 0.0:
        dt = 0.0
    return t + dt


@njit(cache=True, inline="always", _nrt=False)
def le_image(i, k, delta, pos, vel, L, gdL, out):
    """r_i - r_k and v_i - v_k (k's nearest Lees–Edwards image) into out[0:3], out[3:6].

    Both particles must be at the same time.
    """
    dx = pos[i, 0] - pos[k, 0]
    dy = pos[i, 1] - pos[k, 1]
    dz = pos[i, 2] - pos[k, 2]
    dvx = pos[i, 3] - pos[k, 3]
    half = 0.5 * L
    if dy > half:       # k's image above: (x + delta, y + L), v_x + gdL
        dy -= L
        dx -= delta
        dvx -= gdL
    elif dy < -half:
        dy += L
        dx += delta
        dvx += gdL
    dx -= L * np.rint(dx / L)
    dz -= L * np.rint(dz / L)
    out[0] = dx
    out[1] = dy
    out[2] = dz
    out[3] = dvx
    out[4] = pos[i, 4] - pos[k, 4]
    out[5] = pos[i, 5] - pos[k, 5]


# --------------------------------------------------------------------------- heap
@njit(cache=True, _nrt=False)
def heap_update(e, heap, hpos, key):
    """Restore the heap after key[e] changed (either direction).

    A 4-ary min-heap of the M = heap.shape[0] entries. key has 2M slots: key[e] is entry e's key,
    key[M + p] a copy of the key in heap slot p, so a sift compares neighbouring memory (the four
    children share a cache line) instead of chasing key[heap[c]].
    """
    M = heap.shape[0]
    p = hpos[e]
    ke = key[e]
    moved = False
    while p > 0:
        q = (p - 1) >> 2
        if key[M + q] <= ke:
            break
        f = heap[q]
        heap[p] = f
        key[M + p] = key[M + q]
        hpos[f] = p
        p = q
        moved = True
    if not moved:
        while True:
            c = 4 * p + 1
            if c >= M:
                break
            best = c
            kb = key[M + c]
            last = min(c + 4, M)
            for c2 in range(c + 1, last):
                k2 = key[M + c2]
                if k2 < kb:
                    kb = k2
                    best = c2
            if kb >= ke:
                break
            f = heap[best]
            heap[p] = f
            key[M + p] = kb
            hpos[f] = p
            p = best
    heap[p] = e
    key[M + p] = ke
    hpos[e] = p


@njit(cache=True)
def heap_build(heap, hpos, key):
    M = heap.shape[0]
    order = np.argsort(key[:M], kind="mergesort")  # a sorted array is a heap
    for p in range(M):
        heap[p] = order[p]
        hpos[order[p]] = p
        key[M + p] = key[order[p]]


@njit(cache=True, _nrt=False)
def heap_check(heap, hpos, key):
    """True if heap/hpos/key copies are consistent and satisfy the heap property (for tests)."""
    M = heap.shape[0]
    for p in range(M):
        if hpos[heap[p]] != p or key[M + p] != key[heap[p]]:
            return False
        if p > 0 and key[heap[(p - 1) >> 2]] > key[heap[p]]:
            return False
    return True


# --------------------------------------------------------------------------- cells
@njit(cache=True, inline="always", _nrt=False)
def cell_of(x, y, z, ell, nc):
    cx = int(x / ell)
    cy = int(y / ell)
    cz = int(z / ell)
    cx = min(max(cx, 0), nc - 1)
    cy = min(max(cy, 0), nc - 1)
    cz = min(max(cz, 0), nc - 1)
    return cx + nc * (cy + nc * cz)


@njit(cache=True, inline="always", _nrt=False)
def pad_cell(i, pos):
    """(cx, cy, cz, d) of particle i from its state row's last slot (see pad_set)."""
    p = np.int64(pos[U(i), 7])
    return p & (PADB - 1), (p >> 10) & (PADB - 1), (p >> 20) & (PADB - 1), (p >> 30) - 1


@njit(cache=True)
def cell_indices(pos, nc):
    """Flat cell index cx + nc (cy + nc cz) of every particle, decoded from pos[:, 7] (pad_cell):
    the engine keeps no separate cell array."""
    out = np.empty(pos.shape[0], np.int32)
    for i in range(pos.shape[0]):
        cx, cy, cz, _ = pad_cell(i, pos)
        out[i] = cx + nc * (cy + nc * cz)
    return out


@njit(cache=True, inline="always", _nrt=False)
def pad_set(i, cx, cy, cz, d, pos):
    """Store i's cell coordinates and next crossing direction d (-1: none) in pos[i, 7], an exact
    integer in a double: the row is loaded at every event anyway, so the crossing needs no
    dependent load of a cell table (the coordinates' table was 100 kB of the ~2 MB L2 at
    N = 10^4)."""
    pos[U(i), 7] = float(cx + PADB * (cy + PADB * (cz + PADB * (d + 1))))


def cell_dtype(N):
    """Integer type of the cell records for N particles: int16 while the ids (and counts) fit,
    int32 beyond (the kernels compile for either)."""
    return np.int16 if N <= np.iinfo(np.int16).max else np.int32


@njit(cache=True, inline="always", _nrt=False)
def overflow_slot(cells, c):
    """Index in ``cells`` of cell c's overflow-list head (after the nc^3 records of KC entries)."""
    return cells.shape[0] - cells.shape[0] // (KC + 1) + c


@njit(cache=True, inline="always", _nrt=False)
def cell_insert(i, c, cells, link):
    """Add i to cell c: in the record's next slot, or at the head of the overflow list."""
    b = c * KC
    n = cells[U(b)]
    if n < KC - 1:
        cells[U(b + 1 + n)] = i
    else:
        ov = overflow_slot(cells, c)
        link[i] = cells[ov]
        cells[ov] = i
    cells[U(b)] = n + 1


@njit(cache=True, inline="always", _nrt=False)
def cell_remove(i, c, cells, link):
    """Take i out of cell c; a later member (the overflow head, else the last) fills the hole.

    i's place is found in the record (one line, loaded for the count anyway; only the first
    min(n, 3) slots count, later ones hold stale ids); not there means the overflow list."""
    b = c * KC
    n = cells[U(b)]
    s = -1
    for p in range(KC - 2, -1, -1):
        s = p if ((cells[U(b + 1 + p)] == i) & (p < n)) else s
    ov = overflow_slot(cells, c)
    if s < 0:                                   # i is in the overflow list: unlink it
        k = cells[ov]
        if k == i:
            cells[ov] = link[i]
        else:
            while link[k] != i:
                k = link[k]
            link[k] = link[i]
    elif n > KC - 1:                            # refill the hole from the overflow list
        h = cells[ov]
        cells[ov] = link[h]
        cells[b + 1 + s] = h
    else:
        cells[U(b + 1 + s)] = cells[U(b + n)]
    cells[U(b)] = n - 1


@njit(cache=True, inline="always", _nrt=False)
def row_cols(cx, cy, dy, nc, j):
    """Neighbour row dy of cell (cx, cy): (row index, first column, number of columns).

    Across the y = L boundary the image box is shifted by delta = (j + f) ell, so 4 columns are
    needed (only 3 when the shear rate is zero, j = -1 signals that).
    """
    r = cy + dy
    if r >= nc:
        if j < 0:
            return 0, cx - 1, 3
        return 0, cx - j - 2, 4
    if r < 0:
        if j < 0:
            return nc - 1, cx - 1, 3
        return nc - 1, cx + j - 1, 4
    return r, cx - 1, 3


def edge_table(fp, nc, ell, mg):
    """Fill fp[F_EDGE:] (see F_EDGE): with mg = 0 the faces c ell and (c + 1) ell exactly as
    the plain formula computes them. mg: the cells' margin (System's cell_margin): a particle
    leaves its cell through an inner face only mg beyond it, so one that turns back after a
    crossing does not cross again before it has moved 2 mg back."""
    for c in range(nc):
        fp[F_EDGE + 2 * c] = c * ell - mg * (c > 0)
        fp[F_EDGE + 2 * c + 1] = (c + 1) * ell + mg * (c < nc - 1)


@njit(cache=True, inline="always", _nrt=False)
def crossing_time(i, t, pos, vel, cx, cy, cz, fp):
    """(absolute time, direction) of particle i's next cell-boundary crossing; pos[i] is at t,
    in cell (cx, cy, cz). Written with selects, not branches: the signs of the velocity
    components and which face comes first are coin flips for the branch predictor. The face
    is read from the edge table (F_EDGE, with the cells' margin) at the index 2 c + (v > 0)."""
    best = INF
    d = -1
    for a in range(3):
        ca = cx if a == 0 else (cy if a == 1 else cz)
        v = pos[U(i), 3 + a]
        up = v > 0.0
        edge = fp[U(F_EDGE + 2 * ca + np.int64(up))]
        dt = (edge - pos[U(i), a]) / v if v != 0.0 else INF
        da = 2 * a if up else 2 * a + 1
        if dt < best:
            d = da
        best = min(dt, best)
    if best < 0.0:
        best = 0.0
    return t + best, d


@njit(cache=True, inline="always", _nrt=False)
def crossing_time_cm(i, t, pos, cx, cy, cz, ell, s, gd, yc, fp):
    """crossing_time for co-moving cells (see cm_cells): the x faces are the planes
    xi = x - s(t) (y - yc) = cx ell, (cx + 1) ell of the sheared frame, s(t) = s + gd (t' - t),
    so xi(t + u) = xi + w u - gd v_y u^2 with w = v_x - gd (y - yc) - s v_y (the peculiar
    velocity less the tilt's share): one quadratic root, the first exit (xi leaving the cell
    through a face). xi is clamped into the cell first, so a particle that round-off left a
    hair outside the face it just crossed does not cross back at once (it does only when it
    moves back). y and z as in crossing_time; the faces with the margin as there (in xi for
    x)."""
    best = INF
    d = -1
    for a in range(1, 3):
        ca = cy if a == 1 else cz
        v = pos[U(i), 3 + a]
        up = v > 0.0
        edge = fp[U(F_EDGE + 2 * ca + np.int64(up))]
        dt = (edge - pos[U(i), a]) / v if v != 0.0 else INF
        da = 2 * a if up else 2 * a + 1
        if dt < best:
            d = da
        best = min(dt, best)
    vy = pos[U(i), 4]
    yr = pos[U(i), 1] - yc
    mg = fp[F_MARGIN]
    nc = np.int64(fp[F_NCF])
    lo0 = cx * ell
    lo = lo0 - mg * (cx > 0)
    hi = (lo0 + ell) + mg * (cx < nc - 1)
    xi = min(max(pos[U(i), 0] - s * yr, lo), hi)
    w = pos[U(i), 3] - gd * yr - s * vy
    a2 = -2.0 * gd * vy                   # d^2 xi / dt^2
    # the first exit: moving up, through hi if it gets there, else back through lo (a2 < 0);
    # moving down, through lo if it gets there, else back through hi (a2 > 0). One root,
    # chosen with selects (the cases are coin flips), citardauq where the sum cancels
    up = (w > 0.0) | ((w == 0.0) & (a2 > 0.0))
    dh = w * w + 2.0 * a2 * (hi - xi)
    dl = w * w - 2.0 * a2 * (xi - lo)
    reach = (dh >= 0.0) if up else (dl >= 0.0)
    face_hi = up == reach
    sq = math.sqrt(max(dh if face_hi else dl, 0.0))
    num_r = 2.0 * (hi - xi) if up else 2.0 * (lo - xi)
    den_r = w + sq if up else w - sq
    num_b = -(sq + w) if up else sq - w
    num = num_r if reach else num_b
    den = den_r if reach else a2
    th = num / den
    # at rest on a face (0/0): it leaves at once if accelerated (out of the face: the root
    # chosen), never if not; -inf: at rest in xi
    th = th if th >= 0.0 else (INF if (th < 0.0) | (a2 == 0.0) else 0.0)
    dx_ = 0 if face_hi else 1
    if th < best:
        d = dx_
    best = min(th, best)
    if best < 0.0:
        best = 0.0
    return t + best, d


@njit(cache=True, inline="always", _nrt=False)
def cross_time(i, t, pos, cx, cy, cz, ell, cm, fp):
    """The next crossing of particle i (at t): crossing_time, or crossing_time_cm if cm."""
    if cm:
        return crossing_time_cm(i, t, pos, cx, cy, cz, ell, fp[F_S0] + fp[F_GD] * t,
                                fp[F_GD], FRAME * fp[F_L], fp)
    return crossing_time(i, t, pos, pos, cx, cy, cz, fp)


# --------------------------------------------------------------------------- scans
# The neighbour cells to visit are first gathered into a small buffer (cheap integer work), then one
# loop predicts i against their particles. Few, fat calls: every call that passes arrays costs
# reference counting, so the inner loop must not call array-taking functions per cell.
@njit(cache=True, inline="always", _nrt=False)
def wrapc(x, nc):
    """x mod nc for x in [-2 nc, 3 nc) without an integer division."""
    if x < 0:
        x += nc
        if x < 0:
            x += nc
    elif x >= nc:
        x -= nc
        if x >= nc:
            x -= nc
    return x


@njit(cache=True, inline="always", _nrt=False)
def gather_block(row, xlo, nx, zlo, nz, nc, buf, nb):
    for ix in range(nx):
        x = wrapc(xlo + ix, nc)
        for iz in range(nz):
            buf[nb] = x + nc * (row + nc * wrapc(zlo + iz, nc))
            nb += 1
    return nb


@njit(cache=True, inline="always", _nrt=False)
def gather_all(cx, cy, cz, nc, j, buf, nb):
    """All neighbour cells of cell (cx, cy, cz) (27, or 30 in a row next to the sheared boundary)
    into buf[nb:]; returns the new end."""
    for dy in range(-1, 2):
        row, xlo, nx = row_cols(cx, cy, dy, nc, j)
        nb = gather_block(row, xlo, nx, cz - 1, 3, nc, buf, nb)
    return nb


@njit(cache=True, inline="always", _nrt=False)
def gather_new(cx, cy, cz, d, nc, j, buf):
    """Cells that became neighbours when a particle entered cell (cx, cy, cz) moving in direction d
    (not across the y boundary)."""
    nb = 0
    if d < 2:      # x move: in each row the extreme column on the side of motion is new
        for dy in range(-1, 2):
            row, xlo, nx = row_cols(cx, cy, dy, nc, j)
            xn = xlo + nx - 1 if d == 0 else xlo
            nb = gather_block(row, xn, 1, cz - 1, 3, nc, buf, nb)
    elif d < 4:    # y move: the far row is new
        row, xlo, nx = row_cols(cx, cy, 1 if d == 2 else -1, nc, j)
        nb = gather_block(row, xlo, nx, cz - 1, 3, nc, buf, nb)
    else:          # z move: the far plane is new
        zn = cz + 1 if d == 4 else cz - 1
        for dy in range(-1, 2):
            row, xlo, nx = row_cols(cx, cy, dy, nc, j)
            nb = gather_block(row, xlo, nx, zn, 1, nc, buf, nb)
    return nb


@njit(cache=True, inline="always", _nrt=False)
def contact_time(t, dx, dy, dz, dvx, dvy, dvz):
    """t + the time to contact of a pair at relative position dr and velocity dv (inf if none),
    without a branch: the root c / (sqrt(disc) - b) (citardauq), clamped at 0 for an overlapping
    approaching pair, is computed for every pair and the approach/miss test selects it (0/0 for a
    pair at rest, or a particle against itself, gives a NaN that the select discards; callers
    compile with error_model="numpy"). The one formula of contact_times and near_times."""
    b = dx * dvx + dy * dvy + dz * dvz
    c = dx * dx + dy * dy + dz * dz - 1.0
    a = dvx * dvx + dvy * dvy + dvz * dvz
    disc = b * b - a * c
    r = max(c / (math.sqrt(max(disc, 0.0)) - b), 0.0)
    return t + r if ((b < 0.0) & (disc >= 0.0)) else INF


@njit(cache=True, inline="always", _nrt=False)
def contact_times(i, m, cand, t, delta, pos, L, gdL, tb, row):
    """tb[row, q] = next contact time of i and cand[q] (inf if none).

    Two loops: the first only loads (each candidate's relative position at t and relative
    velocity into the staging rows tb[0:6], independent loads that overlap), the second only
    computes, without a branch (selects for the Lees–Edwards image and the periodic wrap, then
    contact_time). Same numbers as pair_time (tested); measured 13 % faster per face scan than
    one loop with its branches.
    """
    dti = t - pos[i, 6]
    vxi = pos[i, 3]
    vyi = pos[i, 4]
    vzi = pos[i, 5]
    xi = pos[i, 0] + vxi * dti
    yi = pos[i, 1] + vyi * dti
    zi = pos[i, 2] + vzi * dti
    for q in range(m):
        k = cand[q]
        dtk = t - pos[k, 6]
        tb[0, q] = (pos[k, 0] + pos[k, 3] * dtk) - xi
        tb[1, q] = (pos[k, 1] + pos[k, 4] * dtk) - yi
        tb[2, q] = (pos[k, 2] + pos[k, 5] * dtk) - zi
        tb[3, q] = pos[k, 3] - vxi
        tb[4, q] = pos[k, 4] - vyi
        tb[5, q] = pos[k, 5] - vzi
    half = 0.5 * L
    for q in range(m):
        dx = tb[0, q]
        dy = tb[1, q]
        dz = tb[2, q]
        dvx = tb[3, q]
        dvy = tb[4, q]
        dvz = tb[5, q]
        sy = (dy > half) * 1.0 - (dy < -half) * 1.0      # image across y = L (+1) or 0 (-1)
        dy -= sy * L
        dx -= sy * delta
        dvx -= sy * gdL
        dx -= L * ((dx > half) * 1.0 - (dx < -half) * 1.0)
        dx -= L * ((dx > half) * 1.0 - (dx < -half) * 1.0)
        dz -= L * ((dz > half) * 1.0 - (dz < -half) * 1.0)
        tb[row, q] = contact_time(t, dx, dy, dz, dvx, dvy, dvz)


@njit(cache=True, inline="always", _nrt=False)
def stage_near(m, cand, t, pos, tb):
    """tb[0:6, q] = cand[q]'s position at t and its velocity (loads only: the candidates' rows
    are independent loads that overlap), for near_times."""
    for q in range(m):
        c = cand[q]
        dtc = t - pos[U(c), 6]
        tb[0, q] = pos[U(c), 0] + pos[U(c), 3] * dtc
        tb[1, q] = pos[U(c), 1] + pos[U(c), 4] * dtc
        tb[2, q] = pos[U(c), 2] + pos[U(c), 5] * dtc
        tb[3, q] = pos[U(c), 3]
        tb[4, q] = pos[U(c), 4]
        tb[5, q] = pos[U(c), 5]


@njit(cache=True, inline="always", _nrt=False)
def near_times(i, m, t, pos, tb, row):
    """tb[row, q] = contact time of i and the candidate staged in tb[0:6, q] by stage_near, for
    candidates whose raw coordinate differences are already the nearest image (the interior
    fast path: no Lees–Edwards image, no periodic wrap). The same numbers as contact_times
    (tested): the same roundings, and there its image corrections subtract exact zeros. Staging
    once serves both partners of a collision (scan_two)."""
    dti = t - pos[U(i), 6]
    vxi = pos[U(i), 3]
    vyi = pos[U(i), 4]
    vzi = pos[U(i), 5]
    xi = pos[U(i), 0] + vxi * dti
    yi = pos[U(i), 1] + vyi * dti
    zi = pos[U(i), 2] + vzi * dti
    for q in range(m):
        dx = tb[0, q] - xi
        dy = tb[1, q] - yi
        dz = tb[2, q] - zi
        dvx = tb[3, q] - vxi
        dvy = tb[4, q] - vyi
        dvz = tb[5, q] - vzi
        tb[row, q] = contact_time(t, dx, dy, dz, dvx, dvy, dvz)


@njit(cache=True, inline="always", _nrt=False)
def interior(cx, cy, cz, nc):
    """True if cell (cx, cy, cz) is at least one cell away from every box face and the box is
    wide enough (NEAR_MIN_NC) for the interior fast path (see neighbour_offsets)."""
    top = nc - 2
    return ((nc >= NEAR_MIN_NC) & (cx >= 1) & (cx <= top) & (cy >= 1) & (cy <= top)
            & (cz >= 1) & (cz <= top))


@njit(cache=True, inline="always", _nrt=False)
def gather_members(c0, offs, o0, no, cells, link, cand, m):
    """Copy the members of cells c0 + offs[o0 : o0 + no] into cand[m:]; returns the new end.
    (A list of cells: c0 = 0, offs = the list; the interior fast path: c0 = the cell, offs =
    the neighbour_offsets table.)

    The KC - 1 member slots of each record are copied unconditionally, so a cell with up to
    KC - 1 particles costs no branch (cand has 8 >= KC - 1 spare entries at the end for that);
    only an overflowing cell walks its list.
    """
    for q in range(no):
        cc = c0 + offs[U(o0 + q)]
        base = cc * KC
        n = cells[U(base)]
        for p in range(KC - 1):
            cand[U(m + p)] = cells[U(base + 1 + p)]
        if n > KC - 1:
            k = cells[overflow_slot(cells, cc)]
            mm = m + KC - 1
            while k >= 0:
                cand[mm] = k
                mm += 1
                k = link[k]
        m += n
    return m


@njit(cache=True, inline="always", _nrt=False)
def take_hits(i, m, cand, tb, row, tcol, pcol, ccol, count, key, cqi, cqf, ci):
    """The rare finite contact times: i's best candidate, and each partner's if earlier than its
    own (the partner's calendar entry is updated at once; i's key is left to the caller)."""
    cnt_i = count[U(i)]
    best = tcol[U(i)]
    bk = -1
    for q in range(m):
        tk = tb[row, q]
        if tk < INF:
            k = cand[q]
            if k != i:
                if tk < best:
                    best = tk
                    bk = k
                if tk < tcol[U(k)]:
                    tcol[U(k)] = tk
                    pcol[U(k)] = i
                    ccol[U(k)] = cnt_i
                    if tk < key[U(k)]:
                        key[U(k)] = tk
                        cq_update(k, key, cqi, cqf, ci)
    if bk >= 0:
        tcol[i] = best
        pcol[i] = bk
        ccol[i] = count[bk]


@njit(cache=True, inline="always", _nrt=False, error_model="numpy")
def scan_list(i, buf, nb, t, delta, pos, cells, link, tcol, pcol, ccol, count, key, cqi,
              cqf, ci, L, gdL, cand, tb):
    """Predict i against every particle of cells buf[:nb]; update both candidates.

    Three passes: the cells' members into cand, all contact times into tb, then the rare hits.
    Inlined into its callers, as are gather_new and gather_all: numba passes each array argument
    as ~7 machine words, and the call per crossing cost ~7 % of the event loop (measured,
    N = 10^4, simultaneous A/B runs on the two cores). The callers therefore compile with
    error_model="numpy" too (see contact_times), and check their own divisions.
    """
    m = gather_members(0, buf, 0, nb, cells, link, cand, 0)
    contact_times(i, m, cand, t, delta, pos, L, gdL, tb, 6)
    take_hits(i, m, cand, tb, 6, tcol, pcol, ccol, count, key, cqi, cqf, ci)


@njit(cache=True, _nrt=False, error_model="numpy")
def scan_all(i, t, delta, pos, cells, link, tcol, pcol, ccol, count, key, cqi,
             cqf, ci, L, gdL, nc, j, buf, cand, tb, offs):
    """Predict i against all particles of its (sheared) neighbourhood (an interior cell: from
    the offsets table, without image corrections, see neighbour_offsets)."""
    cx, cy, cz, _ = pad_cell(i, pos)
    c = cx + nc * (cy + nc * cz)
    if interior(cx, cy, cz, nc):
        m = gather_members(c, offs, OFF_ALL, 27, cells, link, cand, 0)
        stage_near(m, cand, t, pos, tb)
        near_times(i, m, t, pos, tb, 6)
        take_hits(i, m, cand, tb, 6, tcol, pcol, ccol, count, key, cqi, cqf, ci)
        return
    nb = gather_all(cx, cy, cz, nc, j, buf, 0)
    scan_list(i, buf, nb, t, delta, pos, cells, link, tcol, pcol, ccol, count, key,
              cqi, cqf, ci, L, gdL, cand, tb)


@njit(cache=True, _nrt=False, error_model="numpy")
def scan_two(i, k, t, delta, pos, cells, link, tcol, pcol, ccol, count, key, cqi,
             cqf, ci, L, gdL, nc, j, buf, cand, tb, stamp, ip, offs):
    """scan_all(i) then scan_all(k) (same results), for the two partners of a collision: their
    neighbourhoods overlap (the particles touch), so the union of cells is gathered once (cells
    stamped with a per-call tag) and every member's row is read once from memory for both
    contact times (tb rows 6 and 7). Two interior cells take the union from the offs table
    (see neighbour_offsets) and skip the image corrections."""
    xi_, yi_, zi_, _ = pad_cell(i, pos)
    xk_, yk_, zk_, _ = pad_cell(k, pos)
    c_i = xi_ + nc * (yi_ + nc * zi_)
    c_k = xk_ + nc * (yk_ + nc * zk_)
    rx = xk_ - xi_
    ry = yk_ - yi_
    rz = zk_ - zi_
    if (interior(xi_, yi_, zi_, nc) & interior(xk_, yk_, zk_, nc) & (abs(rx) <= 1)
            & (abs(ry) <= 1) & (abs(rz) <= 1)):
        m = gather_members(c_i, offs, OFF_ALL, 27, cells, link, cand, 0)
        ob = OFF_UNION + 20 * ((rx + 1) + 3 * (ry + 1) + 9 * (rz + 1))
        m = gather_members(c_k, offs, ob + 1, offs[ob], cells, link, cand, m)
        stage_near(m, cand, t, pos, tb)
        near_times(i, m, t, pos, tb, 6)
        near_times(k, m, t, pos, tb, 7)
        take_hits(i, m, cand, tb, 6, tcol, pcol, ccol, count, key, cqi, cqf, ci)
        take_hits(k, m, cand, tb, 7, tcol, pcol, ccol, count, key, cqi, cqf, ci)
        return
    nb = gather_all(xi_, yi_, zi_, nc, j, buf, 0)
    if c_k != c_i:
        tag = (ip[I_TAG] + 1) & 0x7FFFFFFF
        ip[I_TAG] = tag
        for q in range(nb):
            stamp[buf[q]] = tag
        nb2 = gather_all(xk_, yk_, zk_, nc, j, buf, nb)
        n = nb
        for q in range(nb, nb2):
            c = buf[q]
            if stamp[c] != tag:
                buf[n] = c
                n += 1
        nb = n
    m = gather_members(0, buf, 0, nb, cells, link, cand, 0)
    contact_times(i, m, cand, t, delta, pos, L, gdL, tb, 6)
    contact_times(k, m, cand, t, delta, pos, L, gdL, tb, 7)
    take_hits(i, m, cand, tb, 6, tcol, pcol, ccol, count, key, cqi, cqf, ci)
    take_hits(k, m, cand, tb, 7, tcol, pcol, ccol, count, key, cqi, cqf, ci)


# --------------------------------------------------------------------------- streaming
@njit(cache=True, inline="always", _nrt=False)
def move(i, t, pos):
    """Move particle i to time t along its free flight (positions only; the flight's kinetic
    integrals are taken where it ends, flight_integrals)."""
    dt = t - pos[U(i), 6]
    if dt == 0.0:
        return
    pos[U(i), 0] += pos[U(i), 3] * dt
    pos[U(i), 1] += pos[U(i), 4] * dt
    pos[U(i), 2] += pos[U(i), 5] * dt
    pos[U(i), 6] = t


@njit(cache=True, inline="always", _nrt=False)
def flight_integrals(i, t, pos, lastt, gd, yc, acc):
    """Add particle i's exact kinetic-stress integrals m int V_a V_b dt over its free flight so
    far to acc: from its last collision or the epoch's start (the sync before took the flight
    up to there), max(lastt[i], 0), to t; i must be at t (pos[i, 6] == t). Called where a flight
    ends (a collision that changes its velocity, a sync), not at every cell crossing: the
    velocity is constant along the flight, and the peculiar V_x = v_x - gd (y - yc) is
    continuous through the Lees–Edwards re-imaging at y = 0, L (v_x and y jump together), so
    the integral follows from the state at t, V_x(t - u) = V_x(t) + gd v_y u.

    Peculiar velocity V = v - gd (y - yc) e_x: the lab frame is the one in which the mid-plane
    yc = L/2 is at rest (FRAME)."""
    D = t - max(lastt[U(i)], 0.0)
    if D <= 0.0:
        return
    vy = pos[U(i), 4]
    vz = pos[U(i), 5]
    Vx = pos[U(i), 3] - gd * (pos[U(i), 1] - yc)   # peculiar V_x at t
    D2 = D * D
    acc[A_KXX] += Vx * Vx * D + gd * Vx * vy * D2 + gd * gd * vy * vy * D2 * D / 3.0
    acc[A_KXY] += vy * (Vx * D + 0.5 * gd * vy * D2)
    acc[A_KXZ] += vz * (Vx * D + 0.5 * gd * vy * D2)
    acc[A_KYY] += vy * vy * D
    acc[A_KZZ] += vz * vz * D
    acc[A_KYZ] += vy * vz * D


@njit(cache=True, inline="always", _nrt=False)
def le_delta(t, fp):
    f = fp[F_F0] + fp[F_GD] * t
    return fp[F_L] * (f - math.floor(f))


# --------------------------------------------------------------------------- co-moving cells
# Cells that move with the flow (System(comoving=True)): the x faces are the planes of the
# sheared frame xi = x - s (y - yc), s(t) = fp[F_S0] + gd t the tilt, |s| <= fp[F_SMAX]. A
# particle then crosses x faces at the rate of xi' = V_x - s v_y, its peculiar velocity, instead
# of the lab v_x. The tilt is s = strain mod 1, so the Lees–Edwards image of the box above
# (x + delta, y + L) has xi + delta - s L = xi + (a multiple of L): in xi the box is plain
# periodic, every row's neighbour rows are 3 aligned columns (j = -1), there is no column-shift
# event, and a particle crossing y = L or 0 keeps its column. x is stored with xi in [0, L) (so
# within an interior cell's neighbourhood the raw differences are the nearest image, as in the
# lab-frame cells: |dx| < 2 ell (1 + s_max) < L/2 needs nc >= 9). When s reaches s_max the grid
# is rebuilt at s - 2 s_max (regrid: O(N) plus a scan of every neighbourhood).
@njit(cache=True, inline="always", _nrt=False)
def regrid_time(fp):
    """Epoch time at which the tilt s(t) = fp[F_S0] + gd t reaches +-s_max (the sign of gd)."""
    gd = fp[F_GD]
    sm = fp[F_SMAX] if gd > 0.0 else -fp[F_SMAX]
    return (sm - fp[F_S0]) / gd


@njit(cache=True, _nrt=False)
def cm_cells(pos, cells, link, fp, ip, t, keep_yz):
    """Co-moving cell records at time t (all particles at t): x moved by a multiple of L so that
    xi = x - s(t) (y - yc) is in [0, L), cx from xi; cy, cz from y, z (keep_yz: from the packed
    coordinates, which the y and z crossings keep exact). Direction -1 until the crossings are
    predicted."""
    L = fp[F_L]
    ell = fp[F_ELL]
    nc = ip[I_NC]
    yc = FRAME * L
    s_t = fp[F_S0] + fp[F_GD] * t
    ov = overflow_slot(cells, 0)
    cells[:ov] = 0
    cells[ov:] = -1
    for i in range(pos.shape[0]):
        xi = pos[i, 0] - s_t * (pos[i, 1] - yc)
        sh = L * math.floor(xi / L)
        pos[i, 0] -= sh
        xi -= sh
        cx = min(max(int(xi / ell), 0), nc - 1)
        if keep_yz:
            _, cy, cz, _ = pad_cell(i, pos)
        else:
            cy = min(max(int(pos[i, 1] / ell), 0), nc - 1)
            cz = min(max(int(pos[i, 2] / ell), 0), nc - 1)
        pad_set(i, cx, cy, cz, -1, pos)
        cell_insert(i, cx + nc * (cy + nc * cz), cells, link)


@njit(cache=True, _nrt=False, error_model="numpy")
def regrid(t, pos, cells, link, tcol, pcol, ccol, tcell, count, key, cqi, cqf, ci, fp, ip,
           acc, buf, cand, tb, offs):
    """The tilt reached s_max at t: every particle streamed to t, s -= 2 s_max (an integer: the
    box stays periodic in xi), cells rebuilt, crossings re-predicted, calendar rebuilt with its
    width, and every pair of particles in neighbouring new cells predicted once (each keeps its
    candidate: a predicted collision stays valid; the new pairs can only bring an earlier one)."""
    N = ip[I_N]
    nc = ip[I_NC]
    L = fp[F_L]
    gd = fp[F_GD]
    ell = fp[F_ELL]
    for i in range(N):
        move(i, t, pos)
    fp[F_S0] -= 2.0 * fp[F_SMAX] if gd > 0.0 else -2.0 * fp[F_SMAX]
    cm_cells(pos, cells, link, fp, ip, t, True)
    for i in range(N):
        cx, cy, cz, _ = pad_cell(i, pos)
        tc, dc = cross_time(i, t, pos, cx, cy, cz, ell, True, fp)
        tcell[i] = tc
        pad_set(i, cx, cy, cz, dc, pos)
        key[i] = min(tcol[i], tc)
    key[N] = max(regrid_time(fp), t)
    cq_build(key, cqi, cqf, ci, cqf[CQ_W])
    delta = le_delta(t, fp)
    gdL = fp[F_GDL]
    # every pair of neighbouring cells once: cell by cell, its members against the 13 cells of
    # a half neighbourhood and the members before them in the cell itself (take_hits updates
    # both partners, so each pair is computed once)
    for cz in range(nc):
        for cy in range(nc):
            for cx in range(nc):
                c = cx + nc * (cy + nc * cz)
                if cells[c * KC] == 0:
                    continue
                nh = 0
                for dy in range(2):
                    for dx in range(-1, 2):
                        for dz in range(-1, 2):
                            if (dy == 0) & ((dx < 0) | ((dx == 0) & (dz <= 0))):
                                continue
                            buf[nh] = wrapc(cx + dx, nc) + nc * (wrapc(cy + dy, nc)
                                                                 + nc * wrapc(cz + dz, nc))
                            nh += 1
                buf[nh] = c
                mh = gather_members(0, buf, 0, nh, cells, link, cand, 0)
                m = gather_members(0, buf, nh, 1, cells, link, cand, mh)
                for p in range(mh, m):
                    i = cand[p]
                    contact_times(i, p, cand, t, delta, pos, L, gdL, tb, 6)
                    take_hits(i, p, cand, tb, 6, tcol, pcol, ccol, count, key, cqi, cqf, ci)
                    if tcol[i] < key[i]:
                        key[i] = tcol[i]
                        cq_update(i, key, cqi, cqf, ci)
    acc[A_NREGRID] += 1.0


# --------------------------------------------------------------------------- event loop
@njit(cache=True, inline="always", _nrt=False)
def prefetch_ahead(N, nc, pos, cells, tcol, tcell, key, ci, cqi, offs):
    """Cache hints for the next events (System(prefetch=True), for states beyond the L2).

    The calendar's current set is sorted (calendar: the top is ci[CS, nt - 1]), so the next
    events are known before the current one is processed, unless it changes them (rare: only
    the particle itself and its new partners move). For the event after next, its state row and
    its times and key; for the next event, if it is an interior cell crossing, the record of the
    cell it enters and the 9 records of the new face it will scan (decoded from its row, which
    the hint of the previous event brought in), and its calendar place. The loads the event
    itself then makes find their lines on the way or there. (With the same flag a crossing
    also hints the rows of the candidates it gathers, in events.)"""
    nt = cqi[CQ_NT]
    if nt < 3:
        return
    e = ci[CQ_CS, U(nt - 3)]
    if e < N:
        prefetch(pos, e)
        prefetch(tcol, e)
        prefetch(tcell, e)
        prefetch(key, e)
    e = ci[CQ_CS, U(nt - 2)]
    if (e < N) and (tcell[U(e)] <= tcol[U(e)]):
        cx, cy, cz, d = pad_cell(e, pos)
        ax = d >> 1
        sg = 1 - 2 * (d & 1)
        cx += sg * (ax == 0)
        cy += sg * (ax == 1)
        cz += sg * (ax == 2)
        if interior(cx, cy, cz, nc) & (d >= 0):
            cn = cx + nc * (cy + nc * cz)
            prefetch(cells, cn * KC)
            prefetch2(ci, CQ_LOC, e)
            for q in range(9):
                prefetch(cells, (cn + offs[U(OFF_FACE + 9 * d + q)]) * KC)


@njit(cache=True, _nrt=False, error_model="numpy")
def run_events(pos, vel, tloc, cells, link, tcol, pcol, ccol, tcell, count,
               key, cqi, cqf, ci, lastt, rapid, fp, ip, acc, logbuf, img, buf, cand, tb,
               stamp, offs, t_stop, max_coll, max_events):
    """The event loop with lab-frame cells (see events)."""
    return events(pos, vel, cells, link, tcol, pcol, ccol, tcell, count, key, cqi, cqf,
                  ci, lastt, rapid, fp, ip, acc, logbuf, img, buf, cand, tb, stamp, offs,
                  t_stop, max_coll, max_events, False)


@njit(cache=True, _nrt=False, error_model="numpy")
def run_events_cm(pos, vel, tloc, cells, link, tcol, pcol, ccol, tcell, count,
                  key, cqi, cqf, ci, lastt, rapid, fp, ip, acc, logbuf, img, buf, cand, tb,
                  stamp, offs, t_stop, max_coll, max_events):
    """The event loop with co-moving cells (see events, cm_cells)."""
    return events(pos, vel, cells, link, tcol, pcol, ccol, tcell, count, key, cqi, cqf,
                  ci, lastt, rapid, fp, ip, acc, logbuf, img, buf, cand, tb, stamp, offs,
                  t_stop, max_coll, max_events, True)


@njit(inline="always", _nrt=False, error_model="numpy")
def events(pos, vel, cells, link, tcol, pcol, ccol, tcell, count,
           key, cqi, cqf, ci, lastt, rapid, fp, ip, acc, logbuf, img, buf, cand, tb,
           stamp, offs, t_stop, max_coll, max_events, cm):
    """Process events in time order until t_stop, max_coll collisions or max_events events.
    cm: co-moving cells (cm_cells), a constant of each of the two compiled loops run_events and
    run_events_cm, inlined there, so that neither carries the other's branches. (At most 30
    arguments: CPython 3.11 compiles a call with more as f(*args), which numba's inliner
    rejects: "Calling a closure with *args is unsupported". run_events' tloc is not passed on.)

    img (6 doubles), buf (64 ints), cand (N + 8 int32), tb (8 x (N + 8) doubles: staging rows and
    contact times, see contact_times) and stamp (one int32 per cell, see scan_two) are scratch
    space passed in by the caller, so the kernel allocates nothing and runs without NRT reference
    counting (which, left on in this large function, was 13% of the event loop's samples: numba
    could not prune the per-call increfs).
    Returns a status code ST_*; fp[F_TNOW] holds the time of the last event processed.
    """
    N = ip[I_N]
    nc = ip[I_NC]
    L = fp[F_L]
    ell = fp[F_ELL]
    gd = fp[F_GD]
    gdL = fp[F_GDL]
    yc = FRAME * L
    e1 = fp[F_E1]
    e2 = fp[F_E2]
    vc = fp[F_VC]
    sheared = gd != 0.0
    pf = ip[I_PF] != 0
    ncoll = 0
    nev = 0
    while True:
        e = cqi[CQ_TOP]
        t = key[U(e)]
        if t >= t_stop:
            return ST_TSTOP
        if ncoll >= max_coll:
            return ST_MAXCOLL
        if nev >= max_events:
            return ST_MAXEVENTS
        nev += 1
        fp[F_TNOW] = t
        if pf:
            prefetch_ahead(N, nc, pos, cells, tcol, tcell, key, ci, cqi, offs)
        j = ip[I_J] if (sheared and not cm) else -1
        if cm and e == N:
            regrid(t, pos, cells, link, tcol, pcol, ccol, tcell, count, key, cqi, cqf, ci,
                   fp, ip, acc, buf, cand, tb, offs)
            continue
        if e == N:
            # ---------------- Lees–Edwards column shift: new cross-boundary neighbour column
            j = (ip[I_J] + 1) % nc
            ip[I_J] = j
            ip[I_SNEXT] += 1
            tsh = (ip[I_SNEXT] - fp[F_F0] * nc) / (gd * nc)
            key[N] = tsh if tsh > t else t
            cq_update(N, key, cqi, cqf, ci)
            acc[A_NSHIFT] += 1.0
            delta = le_delta(t, fp)
            top = nc - 1
            for cz in range(nc):
                for cx in range(nc):
                    ct = cx + nc * (top + nc * cz)
                    nct = cells[ct * KC]
                    kov = cells[overflow_slot(cells, ct)]
                    for s_ in range(nct):
                        if s_ < KC - 1:
                            i = cells[ct * KC + 1 + s_]
                        else:
                            i = kov
                            kov = link[kov]
                        ti = tcol[i]
                        nb = gather_block(0, cx - j - 2, 1, cz - 1, 3, nc, buf, 0)
                        scan_list(i, buf, nb, t, delta, pos, cells, link, tcol, pcol,
                                  ccol, count, key, cqi, cqf, ci, L, gdL, cand, tb)
                        if tcol[i] < ti and tcol[i] < key[i]:
                            key[i] = tcol[i]
                            cq_update(i, key, cqi, cqf, ci)
            continue
        if tcell[U(e)] <= tcol[U(e)]:
            # ---------------- cell crossing (and Lees–Edwards re-imaging at the y edges)
            i = e
            acc[A_NCROSS] += 1.0
            move(i, t, pos)
            cx, cy, cz, d = pad_cell(i, pos)
            c_old = cx + nc * (cy + nc * cz)
            ax = d >> 1                      # axis of the move, and its sign
            neg = d & 1
            sg = 1 - 2 * neg
            ca = cx if ax == 0 else (cy if ax == 1 else cz)
            nca = ca + sg
            full = False
            if (nca >= 0) & (nca < nc):
                # the common move (no periodic wrap), written without a branch on d: the six
                # directions are coin flips for the branch predictor. (Co-moving cells: an x
                # face is no plane x = const, x stays.) An inner face: the particle is at the
                # face plus the margin (crossing_time), mg inside its new cell
                xe = fp[U(F_EDGE + 2 * ca + 1 - neg)]
                pos[U(i), U(ax)] = pos[U(i), U(ax)] if (cm & (ax == 0)) else xe
                cx += sg * (ax == 0)
                cy += sg * (ax == 1)
                cz += sg * (ax == 2)
            elif d == 0:
                cx = 0
                pos[i, 0] = pos[i, 0] - L if cm else 0.0
            elif d == 1:
                cx = nc - 1
                pos[i, 0] = pos[i, 0] + L if cm else L
            elif cm and d >= 2 and d <= 3:
                # co-moving cells across y = L or 0: the image's xi is the particle's xi up to a
                # multiple of L (cm_cells), so it keeps its column and the new face is a row
                s_t = fp[F_S0] + gd * t
                yold = pos[i, 1]
                xi_old = pos[i, 0] - s_t * (yold - yc)
                if d == 2:
                    cy = 0
                    ynew = 0.0
                    x = pos[i, 0] - le_delta(t, fp)
                    pos[i, 3] -= gdL
                else:
                    cy = nc - 1
                    ynew = L
                    x = pos[i, 0] + le_delta(t, fp)
                    pos[i, 3] += gdL
                pos[i, 1] = ynew
                x -= L * np.rint((x - s_t * (ynew - yc) - xi_old) / L)
                pos[i, 0] = x
            elif d == 4:
                cz = 0
                pos[i, 2] = 0.0
            elif d == 5:
                cz = nc - 1
                pos[i, 2] = L
            elif d == 2:                       # leaves through y = L, re-enters at y = 0
                cy = 0
                pos[i, 1] = 0.0
                x = pos[i, 0] - le_delta(t, fp)
                if x < 0.0:
                    x += L
                if x >= L:
                    x -= L
                pos[i, 0] = x
                pos[i, 3] -= gdL
                cx = min(max(int(x / ell), 0), nc - 1)
                full = True
            else:                              # leaves through y = 0, re-enters at y = L
                cy = nc - 1
                pos[i, 1] = L
                x = pos[i, 0] + le_delta(t, fp)
                if x >= L:
                    x -= L
                if x < 0.0:
                    x += L
                pos[i, 0] = x
                pos[i, 3] += gdL
                cx = min(max(int(x / ell), 0), nc - 1)
                full = True
            cn = cx + nc * (cy + nc * cz)
            inner = interior(cx, cy, cz, nc)
            m = 0
            if inner:
                # interior fast path: the new face from the offsets table, no image corrections
                # (gathered first: neither the old cell nor the new one is on the new face)
                m = gather_members(cn, offs, OFF_FACE + 9 * d, 9, cells, link, cand, 0)
                if pf:
                    for q in range(m):
                        prefetch(pos, cand[U(q)])
            cell_remove(i, c_old, cells, link)
            cell_insert(i, cn, cells, link)
            tc, dc = cross_time(i, t, pos, cx, cy, cz, ell, cm, fp)
            tcell[U(i)] = tc
            pad_set(i, cx, cy, cz, dc, pos)
            if inner:
                stage_near(m, cand, t, pos, tb)
                near_times(i, m, t, pos, tb, 6)
                take_hits(i, m, cand, tb, 6, tcol, pcol, ccol, count, key, cqi, cqf, ci)
            else:
                delta = le_delta(t, fp) if sheared else 0.0
                if full:
                    nb = gather_all(cx, cy, cz, nc, j, buf, 0)
                else:
                    nb = gather_new(cx, cy, cz, d, nc, j, buf)
                scan_list(i, buf, nb, t, delta, pos, cells, link, tcol, pcol, ccol, count,
                          key, cqi, cqf, ci, L, gdL, cand, tb)
            key[U(i)] = min(tcol[U(i)], tcell[U(i)])
            cq_update_inline(i, key, cqi, cqf, ci)
            continue
        # ---------------- collision candidate
        i = e
        k = np.int64(pcol[U(i)])
        delta = le_delta(t, fp) if sheared else 0.0
        if count[U(k)] != ccol[U(i)]:
            # stale: the partner collided since; predict i afresh
            acc[A_NINVALID] += 1.0
            tcol[U(i)] = INF
            scan_all(i, t, delta, pos, cells, link, tcol, pcol, ccol, count, key,
                     cqi, cqf, ci, L, gdL, nc, j, buf, cand, tb, offs)
            key[U(i)] = min(tcol[U(i)], tcell[U(i)])
            cq_update(i, key, cqi, cqf, ci)
            continue
        move(i, t, pos)
        move(k, t, pos)
        le_image(i, k, delta, pos, vel, L, gdL, img)
        rx = img[0]
        ry = img[1]
        rz = img[2]
        r = math.sqrt(rx * rx + ry * ry + rz * rz)
        if not (r > 0.0):
            # coincident centres (or NaN): no contact normal. This kernel runs with
            # error_model="numpy" (see scan_list), so a division would not raise: stop here
            ip[I_BAD] = i
            return ST_COINCIDENT
        nx_ = rx / r
        ny_ = ry / r
        nz_ = rz / r
        vn = img[3] * nx_ + img[4] * ny_ + img[5] * nz_   # (v_i - v_k) . k_hat, < 0 approaching
        if vn < 0.0:
            # both flights end here (a grazing pair's, vn >= 0, go on)
            flight_integrals(i, t, pos, lastt, gd, yc, acc)
            flight_integrals(k, t, pos, lastt, gd, yc, acc)
            imp = -vn
            ee = e_step(imp, e1, e2, vc)
            J = -0.5 * (1.0 + ee) * vn
            pos[U(i), 3] += J * nx_
            pos[U(i), 4] += J * ny_
            pos[U(i), 5] += J * nz_
            pos[U(k), 3] -= J * nx_
            pos[U(k), 4] -= J * ny_
            pos[U(k), 5] -= J * nz_
            # virial: m dv_i (x) r_ik, dv_i = J k_hat
            acc[A_CXX] += J * nx_ * rx
            acc[A_CYY] += J * ny_ * ry
            acc[A_CZZ] += J * nz_ * rz
            acc[A_CXY] += J * nx_ * ry
            acc[A_ELOST] += 0.25 * (1.0 - ee * ee) * vn * vn
            acc[A_NCOLL] += 1.0
            if imp > vc:
                acc[A_NABOVE] += 1.0
            ncoll += 1
            ip[I_NCOLL] += 1
            nl = ip[I_NLOG]
            if nl < ip[I_LOGCAP]:
                logbuf[nl, 0] = t + fp[F_TEPOCH]
                logbuf[nl, 1] = i
                logbuf[nl, 2] = k
                logbuf[nl, 3] = imp
                ip[I_NLOG] = nl + 1
            count[U(i)] += 1
            count[U(k)] += 1
            collapse = False
            for q in (i, k):
                if imp < COLLAPSE_VN:          # round-off-level impacts: the pair is sticking
                    rapid[U(q)] += COLLAPSE_N // 5
                elif t - lastt[U(q)] < COLLAPSE_DT:
                    rapid[U(q)] += 1
                else:
                    rapid[U(q)] = 0
                if rapid[U(q)] > COLLAPSE_N:
                    collapse = True
                lastt[U(q)] = t
            if collapse:
                ip[I_BAD] = i
                return ST_COLLAPSE
        else:
            ip[I_BAD] += 0   # grazing/round-off: nothing to do, just re-predict both
        tcol[U(i)] = INF
        tcol[U(k)] = INF
        cx, cy, cz, _ = pad_cell(i, pos)
        tc, dc = cross_time(i, t, pos, cx, cy, cz, ell, cm, fp)
        tcell[U(i)] = tc
        pad_set(i, cx, cy, cz, dc, pos)
        cx, cy, cz, _ = pad_cell(k, pos)
        tc, dc = cross_time(k, t, pos, cx, cy, cz, ell, cm, fp)
        tcell[U(k)] = tc
        pad_set(k, cx, cy, cz, dc, pos)
        scan_two(i, k, t, delta, pos, cells, link, tcol, pcol, ccol, count, key,
                 cqi, cqf, ci, L, gdL, nc, j, buf, cand, tb, stamp, ip, offs)
        key[U(i)] = min(tcol[U(i)], tcell[U(i)])
        cq_update(i, key, cqi, cqf, ci)
        key[U(k)] = min(tcol[U(k)], tcell[U(k)])
        cq_update(k, key, cqi, cqf, ci)


# --------------------------------------------------------------------------- setup / sync
def neighbour_offsets(nc):
    """Flat-index offsets of the interior fast path (cells at least one cell away from every box
    face: there no neighbour wraps and none is across the sheared boundary).

    offs[OFF_ALL + q], q < 27: the neighbourhood, in gather_all's order (dy, dx, dz);
    offs[OFF_FACE + 9 d + q]: the face that became neighbours after a move in direction d, in
    gather_new's order; offs[OFF_UNION + 20 r]: for a cell at relative position r = (dx + 1) +
    3 (dy + 1) + 9 (dz + 1) from another, the number of its neighbours that are not the other's,
    then their offsets (relative to it) in gather_all's order (scan_two's union, without stamps).
    The same cells in the same order as the general path, so the same candidate order and
    bit-identical trajectories.
    """
    def flat(dx, dy, dz):
        return dx + nc * (dy + nc * dz)
    nbh = [(dx, dy, dz) for dy in (-1, 0, 1) for dx in (-1, 0, 1) for dz in (-1, 0, 1)]
    offs = np.zeros(N_OFFS, np.int64)
    for q, (dx, dy, dz) in enumerate(nbh):
        offs[OFF_ALL + q] = flat(dx, dy, dz)
    faces = (
        [(1, dy, dz) for dy in (-1, 0, 1) for dz in (-1, 0, 1)],      # +x: (dy, dz)
        [(-1, dy, dz) for dy in (-1, 0, 1) for dz in (-1, 0, 1)],     # -x
        [(dx, 1, dz) for dx in (-1, 0, 1) for dz in (-1, 0, 1)],      # +y: (dx, dz)
        [(dx, -1, dz) for dx in (-1, 0, 1) for dz in (-1, 0, 1)],     # -y
        [(dx, dy, 1) for dy in (-1, 0, 1) for dx in (-1, 0, 1)],      # +z: (dy, dx)
        [(dx, dy, -1) for dy in (-1, 0, 1) for dx in (-1, 0, 1)],     # -z
    )
    for d, face in enumerate(faces):
        for q, o in enumerate(face):
            offs[OFF_FACE + 9 * d + q] = flat(*o)
    for rz in (-1, 0, 1):
        for ry in (-1, 0, 1):
            for rx in (-1, 0, 1):
                r = (rx + 1) + 3 * (ry + 1) + 9 * (rz + 1)
                extra = [o for o in nbh
                         if max(abs(o[0] + rx), abs(o[1] + ry), abs(o[2] + rz)) > 1]
                b = OFF_UNION + 20 * r
                offs[b] = len(extra)
                for q, o in enumerate(extra):
                    offs[b + 1 + q] = flat(*o)
    return offs


@njit(cache=True)
def fill_cells(cell, cells, link):
    """Cell records from the cell indices cell[i] (particles in index order within a cell)."""
    ov = overflow_slot(cells, 0)
    cells[:ov] = 0
    cells[ov:] = -1
    for i in range(cell.shape[0]):
        cell_insert(i, cell[i], cells, link)


@njit(cache=True, _nrt=False)
def _permute(arr, tmp, perm):
    """arr[s] = arr[perm[s]] for s < len(perm) (through tmp; arr may be a strided view)."""
    for s in range(perm.shape[0]):
        tmp[s] = arr[s]
    for s in range(perm.shape[0]):
        arr[s] = tmp[perm[s]]


@njit(cache=True)
def relabel(pos, cells, link, tcol, pcol, ccol, tcell, count, lastt, rapid, key, label,
            perm, inv, rtmp, ftmp, itmp, nc):
    """Renumber the particles in cell order (all at one time, between chunks): slot s gets the
    particle perm[s], where perm lists the members of cell 0, cell 1, ... (flat index, x
    fastest), so the particles of neighbouring cells sit next to each other in memory and a scan
    reads a few runs of rows instead of ~5 random lines. Every per-particle array moves with its
    particle, partners are renamed (pcol), label[s] keeps the particle's original id; the
    cell records are refilled in the new numbering. The caller rebuilds the calendar (key[:N]
    moves too). A particle's data, and hence every contact time, are unchanged: only the
    order of candidates within a scan and the calendar's tie-break among equal keys depend on
    the numbering. (Measured at N = 10^5: within noise of no renumbering, see docs/edmd.md; at
    ~0.5 particles per cell a scan's candidates are on different lines in any order.)"""
    N = pos.shape[0]
    nc3 = nc * nc * nc
    ov = overflow_slot(cells, 0)
    s = 0
    for c in range(nc3):
        n = cells[c * KC]
        for q in range(min(n, KC - 1)):
            perm[s] = cells[c * KC + 1 + q]
            s += 1
        k = cells[ov + c]
        while k >= 0:
            perm[s] = k
            s += 1
            k = link[k]
    for s in range(N):
        inv[perm[s]] = s
    rtmp[:, :] = pos
    for s in range(N):
        for a in range(8):
            pos[s, a] = rtmp[perm[s], a]
    _permute(tcol, ftmp, perm)
    _permute(tcell, ftmp, perm)
    _permute(lastt, ftmp, perm)
    _permute(key, ftmp, perm)          # key[:N] (entry N, the shift event, stays)
    _permute(ccol, itmp, perm)
    _permute(count, itmp, perm)
    _permute(rapid, itmp, perm)
    _permute(label, itmp, perm)
    for s in range(N):
        itmp[s] = pcol[s]
    for s in range(N):
        pcol[s] = inv[itmp[perm[s]]]
    cells[:ov] = 0
    cells[ov:] = -1
    for s in range(N):
        cx, cy, cz, _ = pad_cell(s, pos)
        cell_insert(s, cx + nc * (cy + nc * cz), cells, link)


@njit(cache=True)
def build_cells(pos, cells, link, ell, nc):
    """Cell records, and each particle's cell coordinates in pos[:, 7] (pad_set; direction -1
    until predict_all)."""
    cell = np.empty(pos.shape[0], np.int64)
    for i in range(pos.shape[0]):
        c = cell_of(pos[i, 0], pos[i, 1], pos[i, 2], ell, nc)
        cell[i] = c
        pad_set(i, c % nc, (c // nc) % nc, c // (nc * nc), -1, pos)
    fill_cells(cell, cells, link)


@njit(cache=True, error_model="numpy")
def predict_all(pos, vel, tloc, cells, link, tcol, pcol, ccol, tcell, count,
                key, cqi, cqf, ci, fp, ip, cand, tb, offs, t):
    """Fresh calendar at time t (all particles at t): crossings, all pair candidates, calendar."""
    N = ip[I_N]
    nc = ip[I_NC]
    L = fp[F_L]
    gd = fp[F_GD]
    sheared = gd != 0.0
    cm = ip[I_CM] != 0
    j = ip[I_J] if (sheared and not cm) else -1
    delta = le_delta(t, fp) if sheared else 0.0
    buf = np.empty(64, np.int64)
    for i in range(N):
        tcol[i] = INF
        cx, cy, cz, _ = pad_cell(i, pos)
        tc, dc = cross_time(i, t, pos, cx, cy, cz, fp[F_ELL], cm, fp)
        tcell[i] = tc
        pad_set(i, cx, cy, cz, dc, pos)
        key[i] = INF
    if cm:
        key[N] = max(regrid_time(fp), t)
    elif sheared:
        tsh = (ip[I_SNEXT] - fp[F_F0] * nc) / (gd * nc)
        key[N] = tsh if tsh > t else t
    else:
        key[N] = INF
    cq_build(key, cqi, cqf, ci, 0.0)
    for i in range(N):
        scan_all(i, t, delta, pos, cells, link, tcol, pcol, ccol, count, key,
                 cqi, cqf, ci, L, fp[F_GDL], nc, j, buf, cand, tb, offs)
    for i in range(N):
        key[i] = min(tcol[i], tcell[i])
    cq_build(key, cqi, cqf, ci, 0.0)


@njit(cache=True, _nrt=False)
def sync_all(pos, lastt, gd, L, acc, t):
    """Move every particle to time t and add its flight's kinetic integrals up to t (the next
    epoch's flights start at its time 0, see flight_integrals)."""
    for i in range(pos.shape[0]):
        move(i, t, pos)
        flight_integrals(i, t, pos, lastt, gd, FRAME * L, acc)


@njit(cache=True, _nrt=False)
def rebase(pos, tcol, tcell, key, lastt, t):
    """Shift the epoch: every stored time -= t (order-preserving: rounding is monotone)."""
    for i in range(pos.shape[0]):
        pos[i, 6] -= t
        tcol[i] -= t
        tcell[i] -= t
        lastt[i] -= t
    for i in range(key.shape[0]):
        key[i] -= t


@njit(cache=True, _nrt=False)
def min_pair_distance(pos, L, delta):
    """Smallest centre distance over all pairs, Lees–Edwards minimum image, O(N^2) (for tests)."""
    N = pos.shape[0]
    best = INF
    half = 0.5 * L
    for i in range(N):
        for k in range(i + 1, N):
            dx = pos[k, 0] - pos[i, 0]
            dy = pos[k, 1] - pos[i, 1]
            dz = pos[k, 2] - pos[i, 2]
            if dy > half:
                dy -= L
                dx -= delta
            elif dy < -half:
                dy += L
                dx += delta
            dx -= L * np.rint(dx / L)
            dz -= L * np.rint(dz / L)
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < best:
                best = r2
    return math.sqrt(best)


@njit(cache=True)
def insert_random(cand, L, pos, n_have, min_dist):
    """Random sequential insertion of non-overlapping spheres (plain periodic box).

    Tries candidates cand[m] in order, keeps those farther than min_dist from all kept ones
    (checked with a cell grid), fills pos from index n_have. Returns the new count.
    """
    N = pos.shape[0]
    nc = max(int(L / min_dist), 1)
    ell = L / nc
    head = -np.ones(nc * nc * nc, np.int64)
    nxt = -np.ones(N, np.int64)
    for i in range(n_have):
        c = cell_of(pos[i, 0], pos[i, 1], pos[i, 2], ell, nc)
        nxt[i] = head[c]
        head[c] = i
    n = n_have
    md2 = min_dist * min_dist
    for m in range(cand.shape[0]):
        if n >= N:
            break
        x = cand[m, 0]
        y = cand[m, 1]
        z = cand[m, 2]
        c = cell_of(x, y, z, ell, nc)
        cx = c % nc
        cy = (c // nc) % nc
        cz = c // (nc * nc)
        ok = True
        for ddx in range(-1, 2):
            if not ok:
                break
            for ddy in range(-1, 2):
                if not ok:
                    break
                for ddz in range(-1, 2):
                    cc = wrapc(cx + ddx, nc) + nc * (wrapc(cy + ddy, nc) + nc * wrapc(cz + ddz, nc))
                    k = head[cc]
                    while k >= 0:
                        dx = pos[k, 0] - x
                        dy = pos[k, 1] - y
                        dz = pos[k, 2] - z
                        dx -= L * np.rint(dx / L)
                        dy -= L * np.rint(dy / L)
                        dz -= L * np.rint(dz / L)
                        if dx * dx + dy * dy + dz * dz < md2:
                            ok = False
                            break
                        k = nxt[k]
                    if not ok:
                        break
        if ok:
            pos[n, 0] = x
            pos[n, 1] = y
            pos[n, 2] = z
            nxt[n] = head[c]
            head[c] = n
            n += 1
    return n


@njit(cache=True, _nrt=False)
def y_profile(pos, vel, gd, L, nbins, counts, vxsum):
    """Histogram of particles and of the peculiar V_x = v_x - gd (y - L/2) along y (all particles
    at the same time)."""
    for i in range(pos.shape[0]):
        y = pos[i, 1]
        y -= L * math.floor(y / L)
        b = int(y / L * nbins)
        if b >= nbins:
            b = nbins - 1
        counts[b] += 1.0
        vxsum[b] += vel[i, 0] - gd * (y - FRAME * L)


@njit(cache=True, _nrt=False)
def slab_flow(pos, vel, gd, L, nbins, counts, vsum, out):
    """Slab counts and the slabs' mean flows, in one pass over the particles (all at the same
    time, positions folded into the box). With slabs b of nbins along each axis a and the
    peculiar velocity V = v - gd (y - L/2) e_x: counts[a, b] = n_b (written);
    out[3 a + c] = sum_b (sum_{i in b} V_c,i)^2 / n_b (twice the kinetic energy of the slabs'
    mean flows in component c) and out[9] = sum_i |V_i|^2. vsum (3, nbins, 3) is scratch."""
    counts[:, :] = 0.0
    vsum[:, :, :] = 0.0
    tot = 0.0
    for i in range(pos.shape[0]):
        y = pos[i, 1] - L * math.floor(pos[i, 1] / L)
        v0 = vel[i, 0] - gd * (y - FRAME * L)
        v1 = vel[i, 1]
        v2 = vel[i, 2]
        tot += v0 * v0 + v1 * v1 + v2 * v2
        for a in range(3):
            q = pos[i, a] - L * math.floor(pos[i, a] / L)
            b = int(q / L * nbins)
            if b >= nbins:
                b = nbins - 1
            counts[a, b] += 1.0
            vsum[a, b, 0] += v0
            vsum[a, b, 1] += v1
            vsum[a, b, 2] += v2
    for a in range(3):
        for c in range(3):
            e = 0.0
            for b in range(nbins):
                if counts[a, b] > 0.0:
                    e += vsum[a, b, c] ** 2 / counts[a, b]
            out[3 * a + c] = e
    out[9] = tot


@njit(cache=True, _nrt=False)
def peculiar_temperature(pos, gd, L):
    """T = sum m V^2 / (3 N) with V = v - gd (y - L/2) e_x, y folded into [0, L) (all particles at
    the same time). One pass, no copies: System.chunk_dt needs T once per chunk, and the numpy form
    (System.temperature) cost ~0.35 ms at N = 10^4, 3 % of a chunk."""
    s = 0.0
    for i in range(pos.shape[0]):
        y = pos[i, 1]
        y -= L * math.floor(y / L)
        vx = pos[i, 3] - gd * (y - FRAME * L)
        s += vx * vx + pos[i, 4] * pos[i, 4] + pos[i, 5] * pos[i, 5]
    return s / (3.0 * pos.shape[0])
