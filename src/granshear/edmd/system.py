"""The MD state and its low-level driver: :class:`System`.

A System holds N hard spheres (m = d = 1) in a cubic periodic box of side L with Lees–Edwards
boundaries in y at shear rate gamma_dot (flow x). It advances by chunks of events with the numba
kernel :func:`granshear.edmd.kernels.run_events`; between chunks every particle is streamed to the
common time, accumulators are read out and the clock is rebased to zero (so times never grow).

Strain bookkeeping: the total strain gamma_dot * t is kept as ``strain_periods`` (a Python int: whole
box periods) + ``f0`` (fraction in [0, 1) at the current epoch start); the LE offset is
delta = L * frac(f0 + gamma_dot * t_epoch). Shifts are never accumulated.
"""
from __future__ import annotations

import math
import mmap

import numpy as np

from granshear import theory
from granshear.restitution import StepRestitution

from . import calendar as CQ
from . import kernels as K

#: default target cell side in diameters (measured optimum at phi = 0.01, see benchmarks/bench_edmd.py:
#: 3 d beats 2, 2.5, 3.5, 4, 5, 6 d by 5-40% at N = 10^4)
DEFAULT_CELL_SIZE = 3.0


def aligned_zeros(shape, dtype, align=64):
    """np.zeros whose data start on an `align`-byte boundary (numpy's own start at 16 mod 64 here,
    so every 64-byte particle row straddled two cache lines)."""
    n = int(np.prod(shape))
    size = np.dtype(dtype).itemsize
    buf = np.zeros(n + align // size, dtype)
    off = (-buf.ctypes.data % align) // size
    return buf[off:off + n].reshape(shape)


_HP = 2 << 20          # bytes of a transparent huge page

#: System(interleave=None) interleaves the per-particle scalars from this N on (measured: 1.12
#: at N = 108000, 1.015 at 10976 on the lower branch, see docs/edmd.md)
INTERLEAVE_MIN_N = 20_000

#: System(prefetch=None) gives the event loop cache hints for the next events from this N on
#: (kernels.prefetch_ahead; measured at N = 108000 and 10976, see docs/edmd.md)
PREFETCH_MIN_N = 20_000

#: System(comoving=None) uses co-moving cells from this N on (measured: 1.0-1.1 at N = 10976,
#: 1.38-1.45 at 108000 on strongly sheared states; 0.98 [0.90, 1.08] at 2000, see docs/edmd.md)
COMOVING_MIN_N = 10_000


#: System(cell_margin=None): the cells' margin in d, capped by cell_margin_bound (measured,
#: see docs/edmd.md)
DEFAULT_CELL_MARGIN = 1.0


def cell_margin_bound(nc: int, ell: float, comoving: bool, tilt: float) -> float:
    """The largest cell margin m (in d) the cell lists allow (0 if none).

    A particle stays in its cell until it is m beyond an inner face (kernels.crossing_time), so
    particles of cells two apart are at least ell - 2m apart (ell / sqrt(1 + s^2) - 2m ... in
    the tilted co-moving cells: (ell - 2m) / sqrt(1 + s^2)), which must stay >= d; and the raw
    coordinate difference of two neighbours, at most 3 ell + 2m in x across the sheared boundary
    (2 (ell + m)(1 + s) with co-moving cells), must stay below L / 2 so that the nearest image is
    the one that can collide (as the interior fast path assumes)."""
    L = nc * ell
    if comoving:
        gap = ell - math.sqrt(1.0 + tilt * tilt)
        room = L / (2.0 * (1.0 + tilt)) - 2.0 * ell
    else:
        gap = ell - 1.0
        room = 0.5 * L - 3.0 * ell
    return max(min(0.5 * gap, 0.5 * room - 1e-9 * L), 0.0)


def hugepage_arena(arrays):
    """Copies of ``arrays`` in one anonymous mapping advised MADV_HUGEPAGE (each 64-byte aligned),
    or the arrays themselves if the platform lacks it. The mapping lives as long as the views."""
    if not hasattr(mmap, "MADV_HUGEPAGE"):
        return list(arrays)
    offs, n = [], 0
    for a in arrays:
        offs.append(n)
        n += -(-a.nbytes // 64) * 64
    size = -(-n // _HP) * _HP + _HP
    m = mmap.mmap(-1, size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    m.madvise(mmap.MADV_HUGEPAGE)
    buf = np.frombuffer(m, np.uint8)
    base = (-buf.ctypes.data) % _HP           # start on a huge-page boundary
    out = []
    for a, o in zip(arrays, offs):
        v = buf[base + o: base + o + a.nbytes].view(a.dtype).reshape(a.shape)
        v[...] = a
        out.append(v)
    return out


class InelasticCollapseError(RuntimeError):
    """The event rate diverged: a particle collided > COLLAPSE_N times within COLLAPSE_DT each."""


def box_side(n_particles: int, phi: float) -> float:
    return (n_particles * math.pi / 6.0 / phi) ** (1.0 / 3.0)


def chi_cs(phi: float) -> float:
    """Carnahan–Starling contact value of the pair correlation (granshear.theory)."""
    return theory.chi_carnahan_starling(phi)


def enskog_collision_frequency(T: float, phi: float) -> float:
    """Collisions per particle per unit time of an equilibrium hard-sphere gas: 4 n chi sqrt(pi T)."""
    return float(theory.collision_frequency(T, phi, chi_cs(phi)))


class System:
    """N hard spheres under Lees–Edwards shear; elastic or with the step restitution law.

    Parameters
    ----------
    n_particles, phi : box of side L = (N pi / 6 / phi)^(1/3)
    gamma_dot        : shear rate (0: plain periodic box)
    e1, e2           : restitution law, built as ``StepRestitution(e1, e2)``
    T_init           : temperature of the initial Maxwellian peculiar velocities (exactly rescaled)
    seed             : seed of the numpy Generator (positions, then velocities)
    cell_size        : target cell side in d (nc = floor(L / cell_size) cells per side, >= 5)
    strain           : initial strain as float, or (periods:int, fraction:float)
    positions, velocities : optional explicit state (lab-frame velocities: the frame in which the
                     mid-plane y = L/2 is at rest, peculiar V = v - gamma_dot (y - L/2) e_x);
                     skips the random set-up
    log_collisions   : capacity of the collision log (t, i, k, v_n), 0 = off
    interleave       : keep each particle's candidate time, crossing time, last collision time
                     and calendar key in one 32-byte record, and its partner, partner's
                     counter, counter and collapse count in one 16-byte record (the arrays
                     tcol, tcell, lastt, key, pcol, ccol, count, rapid are strided views): an
                     event then loads 2 lines instead of ~7 for them. Same trajectory bit for
                     bit. Default (None): on from N = INTERLEAVE_MIN_N (measured 1.12 at
                     N = 10^5, 1.015 at 10^4; docs/edmd.md)
    prefetch         : the event loop hints the caches about the next events' lines
                     (kernels.prefetch_ahead): their state rows, times and keys, and the cell
                     records the next crossing will scan. Same trajectory bit for bit. Default
                     (None): on from N = PREFETCH_MIN_N, where the state is beyond the L2
                     (docs/edmd.md)
    hugepages        : keep the state's arrays in one transparent-huge-page arena
                     (hugepage_arena; the trajectory is the same bit for bit). Off by default:
                     measured at N = 10^5, 1.09 and 1.33 elastic, 0.99 on the lower branch;
                     0.98 at N = 10^4 (docs/edmd.md)
    comoving         : cells that move with the shear flow (kernels.cm_cells): their x faces
                     are planes of the sheared frame xi = x - s (y - L/2), tilt s = strain mod 1
                     kept within +-comoving_tilt, so cell crossings come from the peculiar
                     velocities only; the grid is rebuilt whenever the tilt reaches
                     comoving_tilt (every 2 comoving_tilt of strain). Needs >= 9 cells per side;
                     off when gamma_dot = 0. The trajectory differs from the lab-frame cells'
                     at round-off (same physics). Default (None): on from N = COMOVING_MIN_N
                     (measured 1.0-1.1 at N = 10976, 1.38-1.45 at 108000 on strongly sheared
                     states, within noise of the lab-frame cells at 2000; docs/edmd.md)
    comoving_tilt    : 0.5 (default) or 1.0, see comoving (the tilted cells are kept at least
                     sqrt(1 + tilt^2) d wide: fewer cells if cell_size asks for smaller ones)
    cell_margin      : a particle leaves its cell through an inner face only this far (in d)
                     beyond it, so one that turns back after a crossing (a collision near the
                     face) does not cross again at once; faces on the box boundary have none.
                     0 <= cell_margin <= cell_margin_bound(...) (about (ell - 1)/2; the error
                     names the bound). Default (None): DEFAULT_CELL_MARGIN, capped by the bound.
                     0 gives the trajectory of the engine without margins bit for bit
    relabel          : collisions per particle between renumberings of the particles in cell
                     order (at a sync; kernels.relabel), 0 = never (default: measured, it does
                     not pay on this machine even at N = 10^5, see docs/edmd.md). Off while
                     the collision log is on (its ids are slots). positions(), velocities(),
                     peculiar_velocities() are in the original particle order whatever the
                     renumbering; the storage (R, pos, vel, cells, cell) is in slot order,
                     ``label[s]`` is the original id of the particle in slot s.
    """

    def __init__(self, n_particles: int, phi: float = 0.01, gamma_dot: float = 0.0,
                 e1: float = 1.0, e2: float = 1.0, T_init: float = 1.0, seed: int = 0,
                 cell_size: float | None = None, strain=0.0, positions=None, velocities=None,
                 box: float | None = None, log_collisions: int = 0,
                 relabel: float = 0.0, hugepages: bool = False,
                 interleave: bool | None = None, comoving: bool | None = None,
                 comoving_tilt: float = 0.5, cell_margin: float | None = None,
                 prefetch: bool | None = None):
        # the cell and memory options as asked for (None = the default for the System's size
        # and rate): a System rebuilt at another shear rate (shear.rebuilt_at_rate) takes them
        self.build_options = dict(box=box, relabel=relabel, hugepages=hugepages,
                                  interleave=interleave, comoving=comoving,
                                  comoving_tilt=comoving_tilt, cell_margin=cell_margin,
                                  prefetch=prefetch)
        if not (float(relabel) >= 0.0):
            raise ValueError(f"relabel must be >= 0 (collisions per particle between "
                             f"renumberings; 0 = never), got {relabel!r}")
        if comoving_tilt not in (0.5, 1.0):
            raise ValueError(f"comoving_tilt must be 0.5 or 1.0 (the largest tilt of the "
                             f"co-moving cells), got {comoving_tilt!r}")
        if hugepages and interleave:
            raise ValueError("hugepages=True and interleave=True cannot be combined "
                             "(the arena copies contiguous arrays only)")
        self.law = StepRestitution(e1, e2)
        N = int(n_particles)
        if interleave is None:
            interleave = N >= INTERLEAVE_MIN_N and not hugepages
        if prefetch is None:
            prefetch = N >= PREFETCH_MIN_N
        if N < 2:
            raise ValueError(f"n_particles must be >= 2, got {n_particles!r}")
        self.N = N
        self.phi = float(phi)
        self.L = float(box) if box is not None else box_side(N, self.phi)
        if box is not None:
            self.phi = N * math.pi / 6.0 / self.L ** 3
        self.gamma_dot = float(gamma_dot)
        L = self.L
        if L < 5.0:
            raise ValueError(f"box side L = {L:.3g} d is below the 5 d the cell lists need; "
                             f"use more particles (n_particles = {N}) or a lower phi")
        target = DEFAULT_CELL_SIZE if cell_size is None else float(cell_size)
        if not (target >= 1.0):
            raise ValueError(f"cell_size must be >= 1 (in diameters), got {cell_size!r}")
        nc = max(5, int(L / target))
        nc = min(nc, int(L))            # cells may not be smaller than d
        nc = min(nc, K.PADB - 1)        # the packed cell coordinates (kernels.pad_set)
        if comoving is None:
            comoving = N >= COMOVING_MIN_N and nc >= K.CM_MIN_NC
        self.comoving = bool(comoving) and float(gamma_dot) != 0.0
        if self.comoving:
            # tilted cells: two particles of x columns two apart are at least
            # ell / sqrt(1 + s^2) apart, which must not be below d (cell_margin_bound)
            nc = min(nc, int(L / math.sqrt(1.0 + float(comoving_tilt) ** 2)))
        if self.comoving and nc < K.CM_MIN_NC:
            raise ValueError(f"comoving=True needs at least {K.CM_MIN_NC} cells per side "
                             f"(L / cell_size), got {nc} (n_particles = {N}, phi = {phi}, "
                             f"cell_size = {target}): use more particles or smaller cells")
        self.nc = nc
        self.ell = L / nc
        m_max = cell_margin_bound(nc, self.ell, self.comoving, float(comoving_tilt))
        if cell_margin is None:
            margin = min(DEFAULT_CELL_MARGIN, m_max)
        else:
            margin = float(cell_margin)
            if not (0.0 <= margin <= m_max):
                cells = f"{nc} cells of side {self.ell:.6g} d"
                if self.comoving:
                    cells += f" (co-moving, tilt <= {comoving_tilt:g})"
                raise ValueError(f"cell_margin must be in [0, {m_max:.6g}] (in d) for {cells}, "
                                 f"got {cell_margin!r}")
        self.cell_margin = margin
        self.seed = seed
        rng = np.random.default_rng(seed)

        if isinstance(strain, tuple):
            periods, frac = int(strain[0]), float(strain[1])
        else:
            periods = int(math.floor(strain))
            frac = float(strain) - periods
        extra = math.floor(frac)
        self.strain_periods = periods + int(extra)
        f0 = frac - extra

        # ---- state
        if positions is None:
            pos = self._random_positions(rng)
            # label particles in cell order (z, then y, then x): neighbours in space are
            # neighbours in memory, which keeps the cell scans in cache for large N
            # (a fixed 3 d grid, so the initial state does not depend on the cell size chosen)
            ng = max(1, int(L / 3.0))
            c = np.minimum((pos * (ng / L)).astype(np.int64), ng - 1)
            pos = pos[np.argsort(c[:, 0] + ng * (c[:, 1] + ng * c[:, 2]), kind="stable")]
        else:
            pos = np.array(positions, dtype=np.float64).reshape(N, 3)
            pos[:, 1] -= L * np.floor(pos[:, 1] / L)
            pos[:, 0] -= L * np.floor(pos[:, 0] / L)
            pos[:, 2] -= L * np.floor(pos[:, 2] / L)
        if velocities is None:
            V = rng.standard_normal((N, 3))
            V -= V.mean(axis=0)
            T0 = float(np.sum(V * V)) / (3.0 * N)
            V *= math.sqrt(float(T_init) / T0)
            vel = V.copy()
            vel[:, 0] += self.gamma_dot * (pos[:, 1] - K.FRAME * L)   # flow at rest mid-box
        else:
            vel = np.array(velocities, dtype=np.float64).reshape(N, 3)
        # one row of 8 doubles per particle (x y z vx vy vz t pad): one cache line per particle
        self.R = aligned_zeros((N, 8), np.float64)
        self.R[:, 0:3] = pos
        self.R[:, 3:6] = vel
        self.pos = self.R[:, 0:3]       # views
        self.vel = self.R[:, 3:6]
        self.tloc = self.R[:, 6]
        # cell contents: records of K.KC integers + overflow heads (self.cells); overflow links
        self.link = np.zeros(N, np.int32)
        self._cand = np.zeros(N + 8, np.int32)   # scratch of the scans: candidates, times
        self._tb = np.zeros((8, N + 8))
        if interleave:
            # a particle's times and key in one 32-byte record, its partner, counters in one
            # 16-byte record (strided views): an event reads 2 lines instead of ~7
            self._F = aligned_zeros((N + 1, 4), np.float64)
            self._I = aligned_zeros((N, 4), np.int32)
            self.tcol, self.tcell, self.lastt = self._F[:N, 0], self._F[:N, 1], self._F[:N, 2]
            self.key = self._F[:, 3]
            self.pcol, self.ccol, self.count, self.rapid = (self._I[:, q] for q in range(4))
            self.tcol[:] = np.inf
            self.tcell[:] = np.inf
            self.key[:] = np.inf
        else:
            self.tcol = np.full(N, np.inf)
            self.pcol = np.zeros(N, np.int32)
            self.ccol = np.zeros(N, np.int32)
            self.tcell = np.full(N, np.inf)
            self.count = np.zeros(N, np.int32)
            self.key = np.full(N + 1, np.inf)          # event calendar: keys + a calendar queue
        self.cqi, self.cqf, self.ci = CQ.cq_alloc(N + 1)
        if interleave:
            self.lastt[:] = -np.inf
        else:
            self.lastt = np.full(N, -np.inf)
            self.rapid = np.zeros(N, np.int32)
        self.fp = np.zeros(K.N_FP + 2 * nc)        # scalars, then the cells' edge table
        self.ip = np.zeros(K.N_IP, np.int64)
        self.acc = np.zeros(K.N_ACC)
        self.logbuf = np.zeros((max(int(log_collisions), 1), 4))
        fp, ip = self.fp, self.ip
        fp[K.F_L] = L
        fp[K.F_ELL] = self.ell
        fp[K.F_GD] = self.gamma_dot
        fp[K.F_F0] = f0
        fp[K.F_E1], fp[K.F_E2], fp[K.F_VC] = self.law.params
        fp[K.F_GDL] = self.gamma_dot * L
        fp[K.F_MARGIN] = self.cell_margin
        fp[K.F_NCF] = nc
        K.edge_table(fp, nc, self.ell, self.cell_margin)
        ip[K.I_N] = N
        ip[K.I_NC] = nc
        jc = min(int(math.floor(f0 * nc)), nc - 1)
        ip[K.I_J] = jc
        ip[K.I_SNEXT] = jc + 1
        ip[K.I_LOGCAP] = int(log_collisions)
        ip[K.I_PF] = int(bool(prefetch))
        self.prefetch = bool(prefetch)
        if self.comoving:
            ip[K.I_CM] = 1
            fp[K.F_SMAX] = float(comoving_tilt)
            fp[K.F_S0] = f0 - round(f0)          # the tilt: strain mod 1, in [-1/2, 1/2]
        self._img = np.zeros(6)                  # scratch of run_events (allocates nothing)
        self._buf = np.zeros(64, np.int64)
        self._stamp = np.zeros(nc ** 3, np.int32)
        self._offs = K.neighbour_offsets(nc)
        self.t_epoch = 0.0          # absolute time at the current epoch start
        # int16 records (8 bytes: eight cells per cache line) while ids fit, else int32: at
        # N = 10^4 that is 140 kB less of a working set at the L2's edge
        self.cells = np.zeros(nc ** 3 * (K.KC + 1), K.cell_dtype(N))
        if self.comoving:
            K.cm_cells(self.R, self.cells, self.link, self.fp, self.ip, 0.0, False)
        else:
            K.build_cells(self.R, self.cells, self.link, self.ell, nc)
        self.relabel_every = 0.0 if log_collisions else float(relabel)
        self.label = np.arange(N, dtype=np.int32)
        self._relabelled = False
        self._next_relabel = self.relabel_every * N
        self.hugepages = bool(hugepages)
        self.interleave = bool(interleave)
        if self.hugepages:
            names = ["R", "link", "_cand", "_tb", "tcol", "pcol", "ccol", "tcell", "count",
                     "key", "cqi", "cqf", "ci", "lastt", "rapid", "_stamp", "cells"]
            for nm, v in zip(names, hugepage_arena([getattr(self, nm) for nm in names])):
                setattr(self, nm, v)
            self.pos = self.R[:, 0:3]
            self.vel = self.R[:, 3:6]
            self.tloc = self.R[:, 6]
        self._predict_all()

    # ------------------------------------------------------------------ set-up helpers
    def _random_positions(self, rng):
        N, L = self.N, self.L
        pos = np.zeros((N, 3))
        n = 0
        for _ in range(1000):
            cand = rng.random((max(4 * (N - n), 64), 3)) * L
            n = K.insert_random(cand, L, pos, n, 1.0)
            if n >= N:
                return pos
        raise RuntimeError(f"could not place {N} non-overlapping spheres at phi={self.phi}")

    def _predict_all(self):
        K.predict_all(self.R, self.R, self.R, self.cells, self.link,
                      self.tcol, self.pcol, self.ccol, self.tcell, self.count,
                      self.key, self.cqi, self.cqf, self.ci, self.fp, self.ip,
                      self._cand, self._tb, self._offs, 0.0)

    # ------------------------------------------------------------------ driving
    def advance(self, t_stop: float, max_coll: int, max_events: int = 2 ** 62) -> int:
        """Run events until epoch time t_stop or max_coll collisions; no sync. Returns status."""
        st = (K.run_events_cm if self.comoving else K.run_events)(self.R, self.R, self.R, self.cells, self.link, self.tcol,
                          self.pcol, self.ccol, self.tcell, self.count, self.key,
                          self.cqi, self.cqf, self.ci, self.lastt, self.rapid, self.fp, self.ip,
                          self.acc, self.logbuf, self._img, self._buf, self._cand,
                          self._tb, self._stamp, self._offs, float(t_stop), int(max_coll),
                          int(max_events))
        if st == K.ST_COLLAPSE:
            i = int(self.ip[K.I_BAD])
            raise InelasticCollapseError(
                f"inelastic collapse: particle {i} collided more than {K.COLLAPSE_N} times in a "
                f"row with less than {K.COLLAPSE_DT:g} time units between collisions, or with "
                f"impact speeds below {K.COLLAPSE_VN:g} "
                f"(t = {self.time:.6g}, {self.n_collisions} collisions); the event rate diverges, "
                f"the run is stopped (use a larger restitution coefficient)")
        if st == K.ST_COINCIDENT:
            i = int(self.ip[K.I_BAD])
            raise RuntimeError(
                f"particle {i} and its collision partner have coincident centres "
                f"(t = {self.time:.6g}, {self.n_collisions} collisions): the state is corrupt")
        return st

    def sync(self, t: float | None = None) -> float:
        """Stream all particles to epoch time t (default: the last event), then rebase the clock.

        Returns the epoch duration that ended. Kinetic integrals up to t are in ``acc``.
        """
        if t is None:
            t = float(self.fp[K.F_TNOW])
            t = max(t, float(self.tloc.max()))
        K.sync_all(self.R, self.lastt, self.gamma_dot, self.L, self.acc, t)
        w = float(CQ.cq_rate_width(self.cqi, self.cqf, t))   # before the rebase: same clock
        K.rebase(self.R, self.tcol, self.tcell, self.key, self.lastt, t)
        if self.relabel_every > 0.0 and self.n_collisions >= self._next_relabel:
            self._relabel()
        f = self.fp[K.F_F0] + self.gamma_dot * t
        fl = math.floor(f)
        self.fp[K.F_F0] = f - fl
        self.strain_periods += int(fl)
        self.ip[K.I_SNEXT] -= int(fl) * self.nc
        if self.comoving:
            self.fp[K.F_S0] += self.gamma_dot * t
            self.key[self.N] = max(float(K.regrid_time(self.fp)), 0.0)
        elif self.gamma_dot != 0.0:
            nc = self.nc
            tsh = (self.ip[K.I_SNEXT] - self.fp[K.F_F0] * nc) / (self.gamma_dot * nc)
            self.key[self.N] = max(tsh, 0.0)
        # every key moved by -t: the calendar's buckets are rebuilt (O(N), once per chunk), with
        # the width for the event rate of the chunk that ended (CQ.cq_rate_width: a chunk is
        # far shorter than a calendar year, whose end would adapt it otherwise; re-estimating
        # it from the keys took 2/3 of a sync). The order of events is a function of the keys
        # alone, so the width changes no trajectory
        CQ.cq_build(self.key, self.cqi, self.cqf, self.ci, w)
        self.fp[K.F_TNOW] = 0.0
        self.t_epoch += t
        self.fp[K.F_TEPOCH] = self.t_epoch
        return t

    def _relabel(self):
        """Renumber the particles in cell order (kernels.relabel); the caller rebuilds the
        calendar."""
        N = self.N
        if not hasattr(self, "_rtmp"):
            self._rtmp = np.empty((N, 8))
            self._perm = np.empty(N, np.int32)
            self._inv = np.empty(N, np.int32)
            self._ftmp = np.empty(N)
            self._itmp = np.empty(N, np.int32)
        K.relabel(self.R, self.cells, self.link, self.tcol, self.pcol, self.ccol, self.tcell,
                  self.count, self.lastt, self.rapid, self.key, self.label, self._perm,
                  self._inv, self._rtmp, self._ftmp, self._itmp, self.nc)
        self._relabelled = True
        self._next_relabel = self.n_collisions + self.relabel_every * N

    def _original_order(self, a):
        """Rows of a per-slot array in the original particle order (see ``label``)."""
        if not self._relabelled:
            return a
        out = np.empty_like(a)
        out[self.label] = a
        return out

    def read_acc(self) -> np.ndarray:
        """Return and reset the accumulators (see kernels.A_*)."""
        a = self.acc.copy()
        self.acc[:] = 0.0
        return a

    def chunk_dt(self) -> float:
        """A time interval of about 2N collisions (four mean free times) at the current
        temperature, and at most ten box-crossing times: every chunk ends with a sync that
        rebases the clock, so even a cold, nearly collisionless sheared gas (1/ν → ∞) never runs
        one epoch whose clock grows with the strain (which costs the positions their precision).
        A sync costs ~0.1 ms plus the refill of the caches at N = 10^4 (measured ~0.3 ms in all):
        2.6 % of a chunk of N/2 collisions, 0.7 % of one of 2N."""
        T = max(K.peculiar_temperature(self.R, self.gamma_dot, self.L), 1e-300)
        dt = 4.0 / enskog_collision_frequency(T, self.phi)
        v = math.sqrt(T) + abs(self.gamma_dot) * self.L
        return min(dt, 10.0 * self.L / v)

    def run(self, n_collisions: int | None = None, t: float | None = None) -> "System":
        """Advance by n_collisions collisions or by time t (whichever given; both: first reached).

        Ends synced (all particles at the common current time).
        """
        if n_collisions is None and t is None:
            raise ValueError("give n_collisions or t")
        target = self.n_collisions + (int(n_collisions) if n_collisions is not None else 2 ** 62)
        t_end = self.time + (float(t) if t is not None else math.inf)
        while self.n_collisions < target:
            dt = min(self.chunk_dt(), t_end - self.time)
            st = self.advance(dt, target - self.n_collisions)
            if st == K.ST_TSTOP:
                self.sync(dt)
                if self.time >= t_end:
                    break
                if not np.isfinite(self.key[self.cqi[CQ.I_TOP]]):
                    break               # nothing will ever happen again (all at rest)
            else:
                self.sync()
        return self

    # ------------------------------------------------------------------ state access
    @property
    def time(self) -> float:
        """Absolute simulated time of the last sync."""
        return self.t_epoch

    @property
    def n_collisions(self) -> int:
        return int(self.ip[K.I_NCOLL])

    @property
    def strain(self) -> float:
        return self.strain_periods + float(self.fp[K.F_F0])

    @property
    def offset(self) -> float:
        """Lees–Edwards x offset of the image box above, delta = L * frac(strain), at sync time."""
        return self.L * float(self.fp[K.F_F0])

    @property
    def cell(self) -> np.ndarray:
        """Flat cell index cx + nc (cy + nc cz) of every particle, from the coordinates packed in
        the state row (the engine keeps no separate cell array)."""
        return K.cell_indices(self.R, self.nc)

    def _check_synced(self):
        if not np.all(self.tloc == self.tloc[0]):
            raise RuntimeError("state not synced: call sync() first")

    def positions(self) -> np.ndarray:
        """Positions in the original particle order (x folded into [0, L))."""
        self._check_synced()
        p = self._original_order(self.pos).copy()
        if self.comoving:           # co-moving cells store x with xi = x - s (y - L/2) in [0, L)
            p[:, 0] -= self.L * np.floor(p[:, 0] / self.L)
        return p

    def velocities(self) -> np.ndarray:
        """Lab-frame velocities in the original particle order."""
        self._check_synced()
        return self._original_order(self.vel).copy()

    def peculiar_velocities(self) -> np.ndarray:
        """V = v - gamma_dot * (y - L/2) e_x with y folded into [0, L) (the lab frame has the
        mid-plane at rest, kernels.FRAME)."""
        self._check_synced()
        y = self.pos[:, 1] - self.L * np.floor(self.pos[:, 1] / self.L)
        V = self.vel.copy()
        V[:, 0] -= self.gamma_dot * (y - K.FRAME * self.L)
        return self._original_order(V)

    def temperature(self) -> float:
        V = self.peculiar_velocities()
        return float(np.sum(V * V)) / (3.0 * self.N)

    def kinetic_energy(self, peculiar: bool = False) -> float:
        v = self.peculiar_velocities() if peculiar else self.velocities()
        return 0.5 * float(np.sum(v * v))

    def momentum(self, peculiar: bool = False) -> np.ndarray:
        v = self.peculiar_velocities() if peculiar else self.velocities()
        return v.sum(axis=0)

    def min_distance(self) -> float:
        """Smallest pair distance (periodic / Lees–Edwards minimum image, all pairs)."""
        self._check_synced()
        return float(K.min_pair_distance(self.pos, self.L, self.offset))

    def collision_log(self) -> np.ndarray:
        n = int(self.ip[K.I_NLOG])
        return self.logbuf[:n].copy()

    def check_calendar(self) -> bool:
        """Heap property, cell lists and key = min(tcol, tcell) consistency (for tests)."""
        if not CQ.cq_check(self.key, self.cqi, self.cqf, self.ci):
            return False
        if not np.array_equal(self.key[:self.N], np.minimum(self.tcol, self.tcell)):
            return False
        seen = np.zeros(self.N, bool)
        KC, N, nc3 = K.KC, self.N, self.nc ** 3
        cell = self.cell
        for c in range(nc3):
            n = int(self.cells[c * KC])
            members = [int(k) for k in self.cells[c * KC + 1: c * KC + 1 + min(n, KC - 1)]]
            k = int(self.cells[KC * nc3 + c])
            while k >= 0 and len(members) <= N:
                members.append(k)
                k = int(self.link[k])
            if len(members) != n:
                return False
            for k in members:
                if not 0 <= k < N or cell[k] != c or seen[k]:
                    return False
                seen[k] = True
        return bool(seen.all())
