"""EDMD engine: conservation, Maxwell/Enskog, Lees–Edwards, cells vs brute force, calendar,
reproducibility, collapse and bad input. Fast (seconds); physics-vs-theory runs are in
test_edmd_physics.py (marked slow where long)."""
import math
import platform

import numpy as np
import pytest
from numba import njit
from scipy import stats

from granshear import edmd
from granshear.edmd import InelasticCollapseError, System, enskog_collision_frequency
from granshear.edmd import kernels as K
from granshear.edmd.reference import reference_run
from granshear.edmd.system import DEFAULT_CELL_MARGIN, cell_margin_bound


# ----------------------------------------------------------------------------- helpers
def _energy_momentum(s):
    return s.kinetic_energy(), s.momentum()


def _matching_prefix(log, ref, rtol=1e-7):
    """Number of leading collisions with the same pair, time and impact speed (to rtol)."""
    n = 0
    for a, b in zip(log, ref):
        if {int(a[1]), int(a[2])} != {int(b[1]), int(b[2])}:
            break
        if abs(a[0] - b[0]) > rtol * (1.0 + abs(b[0])) or abs(a[3] - b[3]) > rtol * (1 + b[3]):
            break
        n += 1
    return n


# ----------------------------------------------------------------------------- elastic box
def test_elastic_unsheared_conservation_and_no_overlap():
    s = System(500, T_init=1.0, seed=11)
    E0, P0 = _energy_momentum(s)
    s.run(n_collisions=100_000)
    E1, P1 = _energy_momentum(s)
    assert s.n_collisions == 100_000
    assert abs(E1 - E0) / E0 < 1e-12
    assert np.all(np.abs(P1 - P0) < 1e-10 * math.sqrt(2 * E0 * s.N))
    assert s.min_distance() > 1.0 - 1e-9            # all pairs, periodic minimum image
    assert s.check_calendar()
    pos = s.positions()
    assert pos.min() >= 0.0 and pos.max() <= s.L


def test_maxwell_distribution_from_monoenergetic_start():
    """Start with |v| = const (far from Maxwell); after ~20 collisions/particle v_x is Gaussian."""
    N = 1000
    rng = np.random.default_rng(5)
    u = rng.standard_normal((N, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    u -= u.mean(axis=0)
    u *= math.sqrt(3.0 / np.mean(np.sum(u * u, axis=1)))     # T = 1
    s = System(N, T_init=1.0, seed=5, velocities=u)
    assert stats.kstest(s.velocities().ravel(), "norm").pvalue < 1e-6   # not Maxwellian at start
    s.run(n_collisions=20 * N)
    T = s.temperature()
    v = s.velocities().ravel() / math.sqrt(T)
    assert stats.kstest(v, "norm").pvalue > 1e-3
    # kurtosis of a Maxwellian component: 3 (the start's is 1.8). One snapshot's 3N components
    # give it only to +-0.09 (sqrt(24/3N)), so a 0.15 band would fail one correct run in ten:
    # pool 8 snapshots 5 collisions per particle apart (+-0.03; the band is then ~5 errors wide)
    snaps = [v]
    for _ in range(7):
        s.run(n_collisions=5 * N)
        snaps.append(s.velocities().ravel() / math.sqrt(s.temperature()))
    assert abs(stats.kurtosis(np.concatenate(snaps), fisher=False) - 3.0) < 0.15


def test_enskog_collision_frequency_1_percent():
    """omega = 4 n chi sqrt(pi T) with n -> (N-1)/V for a tagged particle, chi Carnahan–Starling."""
    N = 2000
    s = System(N, T_init=1.0, seed=2)
    s.run(n_collisions=10 * N)            # equilibrate
    t0, c0 = s.time, s.n_collisions
    s.run(n_collisions=150_000)
    omega = 2.0 * (s.n_collisions - c0) / (N * (s.time - t0))
    expect = enskog_collision_frequency(1.0, s.phi) * (N - 1) / N
    print(f"collision frequency MD/Enskog = {omega / expect:.4f}")
    assert abs(omega / expect - 1.0) < 0.01


# ----------------------------------------------------------------------------- Lees–Edwards
@pytest.mark.parametrize("strain0", [0.0, (10**6, 0.3), (10**15, 0.3), 123456.75])
@pytest.mark.parametrize("direction", [+1, -1])
def test_lees_edwards_reimaging(strain0, direction):
    """A particle crossing y = L (y = 0) re-enters at y = 0 (L) with x -/+ delta and v_x -/+ gd L."""
    L, gd = 10.0, 0.3
    y0 = 9.9 if direction > 0 else 0.1
    pos = [[5.0, y0, 5.0], [1.0, 5.0, 1.0]]
    vel = [[0.2, direction * 1.0, 0.0], [0.0, 0.0, 0.0]]
    s = System(2, box=L, gamma_dot=gd, e1=1.0, e2=1.0, strain=strain0, positions=pos,
               velocities=vel)
    frac0 = strain0[1] if isinstance(strain0, tuple) else strain0 - math.floor(strain0)
    s.run(t=0.2)
    assert s.time == pytest.approx(0.2, abs=1e-15)
    tc = 0.1                                   # crossing time
    delta = L * ((frac0 + gd * tc) % 1.0)
    x = pos[0][0] + 0.2 * tc - direction * delta + (0.2 - direction * gd * L) * (0.2 - tc)
    x %= L
    p = s.positions()[0]
    v = s.velocities()[0]
    assert p[1] == pytest.approx(0.1 if direction > 0 else L - 0.1, abs=1e-12)
    assert p[0] == pytest.approx(x, abs=1e-9)
    assert v[0] == pytest.approx(0.2 - direction * gd * L, abs=1e-12)
    # peculiar velocity is continuous across the boundary (V_x = V_x0 - gd v_y t in free flight)
    V = s.peculiar_velocities()[0]
    assert V[0] == pytest.approx(0.2 - gd * (y0 - L / 2) - gd * direction * 0.2, abs=1e-12)
    # strain bookkeeping: the integer part is exact, the fraction moved by gd * t
    periods = strain0[0] if isinstance(strain0, tuple) else math.floor(strain0)
    assert s.strain_periods == periods
    assert s.fp[K.F_F0] == pytest.approx((frac0 + gd * 0.2) % 1.0, abs=1e-14)


def test_offset_after_strain_1e6():
    """Strain 10^6 reached through many rebased chunks: delta = L frac(gd t) to ~1e-9 L."""
    L = 10.0
    s = System(2, box=L, gamma_dot=1.0, positions=[[1, 2, 3], [6, 7, 8]],
               velocities=[[0, 0, 0.0], [0, 0, 0.0]])
    n = 0
    total = 0.0
    import fractions
    exact = fractions.Fraction(0)
    while n < 2000:                      # 2000 chunks of 500.123 time units = strain 1.0e6
        dt = 500.123
        s.advance(dt, 1)
        s.sync(dt)
        exact += fractions.Fraction(dt)
        total += dt
        n += 1
    frac_exact = float(exact - math.floor(exact))
    assert s.strain_periods == math.floor(exact)
    assert abs(s.offset - L * frac_exact) < 1e-8 * L
    assert s.strain == pytest.approx(float(exact), rel=1e-15)


# ----------------------------------------------------------------------------- cells vs brute force
@pytest.mark.parametrize("cell_size,comoving", [(None, False), (1.0, False), (1.0, True)])
@pytest.mark.parametrize("gd,e1,e2,strain", [(0.0, 1.0, 1.0, 0.0), (0.5, 1.0, 1.0, 0.37),
                                              (0.6, 0.8, 0.95, (10**9, 0.9)),
                                              (1.5, 0.9, 0.9, 0.0)])
def test_cells_match_brute_force_reference(gd, e1, e2, strain, cell_size, comoving):
    """Same collision sequence (pairs, times, impact speeds) as the O(N^2 * 27 images) reference,
    until chaos amplifies round-off (differences grow from 1e-16 exponentially). cell_size=1:
    14 cells per side, so most scans take the interior fast path (offsets table, no images);
    also with co-moving cells (8-13 regrids in these runs)."""
    N, M = 60, 150
    s = System(N, gamma_dot=gd, e1=e1, e2=e2, T_init=1.0, seed=3, log_collisions=M,
               strain=strain, cell_size=cell_size, comoving=comoving)
    assert (s.nc >= K.NEAR_MIN_NC) == (cell_size is not None)
    assert s.comoving == (comoving and gd != 0.0)
    pos0, vel0, f0 = s.positions(), s.vel.copy(), float(s.fp[K.F_F0])
    s.run(n_collisions=M)
    log = s.collision_log()
    ref = np.zeros((M, 4))
    reference_run(pos0, vel0, s.L, gd, f0, e1, e2, 1.0, M, ref)
    n = _matching_prefix(log, ref)
    print(f"gd={gd}: {n} of {M} collisions identical; LE column shifts {s.acc[K.A_NSHIFT]:.0f}")
    assert n >= 50


def _next_collision_is_brute_force(s, gd, e1, e2):
    """One collision of s (synced, collision log on) is the brute-force earliest one from its
    state over all pairs and 27 images: the same pair, time and impact speed."""
    ref = np.zeros((1, 4))
    t_ref = s.time + reference_run(s.positions(), s.velocities(), s.L, gd, float(s.fp[K.F_F0]),
                                   e1, e2, 1.0, 1, ref)
    s.run(n_collisions=1)
    last = s.collision_log()[-1]
    assert {int(last[1]), int(last[2])} == {int(ref[0, 1]), int(ref[0, 2])}
    assert last[0] == pytest.approx(t_ref, rel=1e-11, abs=1e-11)
    assert last[3] == pytest.approx(ref[0, 3], rel=1e-9)


@pytest.mark.parametrize("cell_size", [None, 1.0])
@pytest.mark.parametrize("gd,e1,e2", [(0.0, 1.0, 1.0), (0.8, 0.8, 0.95)])
def test_next_collision_equals_brute_force_along_run(gd, e1, e2, cell_size):
    """Chaos-free check of the calendar: from 300 successive states of one run, the engine's next
    collision (pair and time) is the brute-force earliest one over all pairs and 27 images
    (cell_size=1: with the interior fast path, see test_cells_match_brute_force_reference)."""
    s = System(60, gamma_dot=gd, e1=e1, e2=e2, T_init=1.0, seed=8, log_collisions=400,
               cell_size=cell_size)
    s.run(n_collisions=50)
    for _ in range(300):
        _next_collision_is_brute_force(s, gd, e1, e2)


def test_cell_size_does_not_change_dynamics():
    """Different cell sizes give the same trajectory (to round-off, before chaos)."""
    logs = []
    for cs in (1.0, 2.3, 4.0):
        s = System(300, gamma_dot=0.4, e1=0.9, e2=0.7, T_init=1.0, seed=9, cell_size=cs,
                   log_collisions=200)
        s.run(n_collisions=200)
        logs.append(s.collision_log())
    assert _matching_prefix(logs[0], logs[1]) >= 100
    assert _matching_prefix(logs[0], logs[2]) >= 100


def test_calendar_consistent_during_sheared_run():
    s = System(400, gamma_dot=0.3, e1=0.8, e2=0.99, T_init=1.0, seed=4)
    for _ in range(5):
        s.run(n_collisions=2000)
        assert s.check_calendar()
        assert s.min_distance() > 1.0 - 1e-9
        p = s.positions()
        assert p.min() >= 0.0 and p.max() <= s.L     # y folded into the box at all times


def test_heap_update_random():
    rng = np.random.default_rng(0)
    n = 257
    key = np.concatenate([rng.random(n), np.zeros(n)])
    heap = np.zeros(n, np.int64)
    hpos = np.zeros(n, np.int64)
    K.heap_build(heap, hpos, key)
    for _ in range(5000):
        e = int(rng.integers(n))
        key[e] = rng.random() if rng.random() < 0.9 else np.inf
        K.heap_update(e, heap, hpos, key)
    assert K.heap_check(heap, hpos, key)
    assert key[heap[0]] == key[:n].min()


def _rows(pos, vel, t=(0.0, 0.0)):
    R = np.zeros((len(pos), 8))
    R[:, 0:3] = pos
    R[:, 3:6] = vel
    R[:, 6] = t
    return R


def test_pair_time_citardauq_and_overlap():
    def pt(pos, vel, t=0.0, tl=(0.0, 0.0), L=100.0):
        R = _rows(pos, vel, tl)
        return K.pair_time(0, 1, t, 0.0, R, R, R, L, 0.0)

    vel = [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    assert pt([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]], vel) == pytest.approx(2.0, rel=1e-15)
    # grazing approach far away: stable root (no cancellation)
    pos = [[0.0, 0.0, 0.0], [1e6, 1.0 - 1e-9, 0.0]]
    t = pt(pos, vel, L=1e7)
    r = np.array(pos[1]) - np.array(vel[0]) * t
    assert abs(np.linalg.norm(r) - 1.0) < 1e-9
    # overlapping and approaching: collide at once; overlapping and separating: never
    pos = [[0.0, 0.0, 0.0], [0.9, 0.0, 0.0]]
    assert pt(pos, vel, t=0.5, tl=(0.5, 0.5)) == 0.5
    assert pt(pos, [[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]) == np.inf


@njit(error_model="numpy")
def _contact_times_all(i, t, delta, R, L, gdL):
    N = R.shape[0]
    cand = np.arange(N + 8).astype(np.int32)
    tb = np.zeros((8, N + 8))
    K.contact_times(i, N, cand, t, delta, R, L, gdL, tb, 6)
    ref = np.empty(N)
    for k in range(N):
        ref[k] = K.pair_time(i, k, t, delta, R, R, R, L, gdL)
    return tb[6, :N].copy(), ref


def test_branch_free_contact_times_equal_pair_time():
    """The scans' two-loop, select-based contact times are the branchy pair_time, bit for bit:
    a dense sheared box with particles at their own times, every Lees–Edwards image case,
    overlapping pairs (approaching and separating) and i itself. Particle 1 overlaps particle 0
    and approaches it; particle 2 hits particle 0 through the image below, where the offset
    delta ~ L needs the second periodic wrap in x."""
    rng = np.random.default_rng(5)
    N, L, gd = 400, 12.0, 0.7
    delta_max = L - 1e-9
    pos = rng.random((N, 3)) * L
    vel = rng.standard_normal((N, 3)) * 2.0
    pos[0], vel[0] = [L - 0.1, 1.0, 5.0], [0.0, 0.0, 0.0]
    pos[1], vel[1] = pos[0] + [-0.6, 0.1, 0.0], [1.0, 0.0, 0.0]
    pos[2] = [pos[0, 0] + 0.8 + delta_max - 2 * L, pos[0, 1] + L - 2.0, pos[0, 2]]
    vel[2] = [gd * L - 0.8, 2.0, 0.0]
    R = _rows(pos, vel, 0.0)
    R[3:, 6] = -rng.random(N - 3)                      # own times before t = 0
    found = 0
    for i in (0, 7, 123, 250, 399):
        for delta in (0.0, 0.3, delta_max):
            got, ref = _contact_times_all(i, 0.0, delta, R, L, gd * L)
            np.testing.assert_array_equal(got, ref)
            found += np.isfinite(ref).sum()
    assert found > 50                                  # many finite times compared, not only inf
    t0 = _contact_times_all(0, 0.0, delta_max, R, L, gd * L)[0]
    assert t0[1] == 0.0                                # overlapping and approaching: at once
    assert t0[2] == pytest.approx((math.hypot(0.8, 2.0) - 1.0) / math.hypot(0.8, 2.0), rel=1e-6)
    assert t0[0] == np.inf                             # i itself


@njit(error_model="numpy")
def _contact_times_near_vs_general(i, t, R, L, cand):
    m = cand.shape[0]
    c8 = np.zeros(m + 8, np.int32)
    c8[:m] = cand
    tb = np.zeros((8, m + 8))
    K.contact_times(i, m, c8, t, 0.0, R, L, 0.0, tb, 6)
    K.stage_near(m, c8, t, R, tb)
    K.near_times(i, m, t, R, tb, 7)
    return tb[6, :m].copy(), tb[7, :m].copy()


def test_near_contact_times_equal_general_ones_inside_the_box():
    """The interior fast path's contact times (stage_near + near_times, no image corrections)
    are contact_times' bit for
    bit for pairs whose raw differences are the nearest image: candidates within three cells
    of i in a box of at least NEAR_MIN_NC cells, particles at their own times, overlapping pairs."""
    rng = np.random.default_rng(12)
    N, L = 600, 24.0                     # cells of side 4: the region +-3 cells is < L/2 wide
    pos = 6.0 + rng.random((N, 3)) * 11.0
    vel = rng.standard_normal((N, 3)) * 1.5
    pos[1] = pos[0] + [0.7, 0.2, -0.3]    # overlapping and approaching
    vel[1] = vel[0] + [-1.0, 0.0, 0.0]
    R = _rows(pos, vel, 0.0)
    R[2:, 6] = -0.2 * rng.random(N - 2)
    found = 0
    for i in (0, 5, 77, 300):
        near = np.flatnonzero(np.max(np.abs(pos - pos[i]), axis=1) < 3 * 4.0).astype(np.int32)
        a, b = _contact_times_near_vs_general(i, 0.0, R, L, near)
        np.testing.assert_array_equal(a, b)
        found += np.isfinite(a).sum()
    assert found > 20


@pytest.mark.parametrize("j", [-1, 3])
def test_neighbour_offsets_match_the_general_gathers(j):
    """The offsets table of the interior fast path lists the same cells in the same order as
    gather_all / gather_new, and its union table gives scan_two's stamp-deduplicated union (same
    candidate order, hence bit-identical trajectories)."""
    nc = 9
    offs = K.neighbour_offsets(nc)
    buf = np.zeros(128, np.int64)
    for cx, cy, cz in [(1, 1, 1), (4, 2, 7), (7, 7, 7), (3, 5, 1)]:
        c = cx + nc * (cy + nc * cz)
        nb = K.gather_all(cx, cy, cz, nc, j, buf, 0)
        assert list(buf[:nb]) == [c + o for o in offs[K.OFF_ALL:K.OFF_ALL + 27]]
        for d in range(6):
            nb = K.gather_new(cx, cy, cz, d, nc, j, buf)
            face = offs[K.OFF_FACE + 9 * d:K.OFF_FACE + 9 * d + 9]
            assert list(buf[:nb]) == [c + o for o in face]
    cx, cy, cz = 4, 4, 4
    c = cx + nc * (cy + nc * cz)
    mine = K.gather_all(cx, cy, cz, nc, j, buf, 0)
    own = list(buf[:mine])
    for rz in (-1, 0, 1):
        for ry in (-1, 0, 1):
            for rx in (-1, 0, 1):
                ck = c + rx + nc * (ry + nc * rz)
                nb = K.gather_all(cx + rx, cy + ry, cz + rz, nc, j, buf, 0)
                expect = [q for q in buf[:nb] if q not in own]
                b = K.OFF_UNION + 20 * ((rx + 1) + 3 * (ry + 1) + 9 * (rz + 1))
                assert [ck + o for o in offs[b + 1:b + 1 + offs[b]]] == expect


def test_packed_cell_coordinates_follow_the_cells():
    """pos[:, 7] holds each particle's cell coordinates and next crossing direction (pad_set);
    after a sheared run with many boundary crossings it still decodes to the cell the particle
    is filed under and that contains it."""
    s = System(400, gamma_dot=0.5, e1=0.9, e2=0.95, T_init=1.0, seed=6)
    s.run(n_collisions=5000)
    assert s.acc[K.A_NCROSS] > 5000
    p = s.R[:, 7].astype(np.int64)
    cx, cy, cz, d = p & 1023, (p >> 10) & 1023, (p >> 20) & 1023, (p >> 30) - 1
    nc = s.nc
    # filed under: every particle is a member of the record of the cell its row names (the
    # engine keeps no other cell index; System.cell decodes the same rows)
    c = cx + nc * (cy + nc * cz)
    KC, ov = K.KC, K.KC * nc ** 3
    for i in range(s.N):
        b = int(c[i]) * KC
        members = list(s.cells[b + 1:b + 1 + min(int(s.cells[b]), KC - 1)])
        k = int(s.cells[ov + c[i]])
        while k >= 0:
            members.append(k)
            k = int(s.link[k])
        assert i in members
    np.testing.assert_array_equal(c, s.cell)
    x = s.positions()
    mg = s.cell_margin          # a particle may be up to the margin beyond an inner face
    assert mg > 0.5
    for a, ca in enumerate((cx, cy, cz)):
        lo = ca * s.ell - mg * (ca > 0) - 1e-9
        hi = (ca + 1) * s.ell + mg * (ca < nc - 1) + 1e-9
        assert np.all((x[:, a] >= lo) & (x[:, a] <= hi))
    assert set(np.unique(d)) <= set(range(6))


@pytest.mark.slow
def test_int32_cell_records_give_the_int16_trajectory():
    """Cell records are int16 while the ids fit and int32 beyond (N > 32767): the kernels compile
    for both, and a run with the records widened to int32 is the int16 run bit for bit (the
    int32 path, otherwise only taken at N > 32767, is exercised at a testable size)."""
    assert K.cell_dtype(32767) == np.int16 and K.cell_dtype(32768) == np.int32
    kw = dict(gamma_dot=0.3, e1=0.8, e2=0.95, T_init=1.0, seed=7, phi=0.05)
    a, b = System(600, **kw), System(600, **kw)
    assert a.cells.dtype == np.int16
    b.cells = b.cells.astype(np.int32)
    for s in (a, b):
        s.run(n_collisions=20000)
    assert b.cells.dtype == np.int32 and b.check_calendar()
    np.testing.assert_array_equal(a.R, b.R)
    np.testing.assert_array_equal(a.cells, b.cells)


def test_peculiar_temperature_kernel_equals_numpy_form():
    s = System(500, gamma_dot=0.3, e1=0.9, e2=0.9, T_init=1.7, seed=2)
    s.run(n_collisions=3000)
    assert K.peculiar_temperature(s.R, s.gamma_dot, s.L) == pytest.approx(s.temperature(),
                                                                          rel=1e-12)


# ----------------------------------------------------------------------------- sheared energy balance
def test_elastic_sheared_energy_balance():
    """Elastic gas under shear heats: dK = -gd V (int P^k_xy dt + P^c_xy dt), exactly per chunk."""
    s = System(500, gamma_dot=0.1, e1=1.0, e2=1.0, T_init=1.0, seed=7)
    T = [s.temperature()]
    s.read_acc()
    K0 = s.kinetic_energy(peculiar=True)
    balance = 0.0
    pxy = []
    ts = [0.0]
    for _ in range(30):
        dt = 2.0
        s.advance(dt, 10**9)
        s.sync(dt)
        a = s.read_acc()
        balance += -0.1 * (a[K.A_KXY] + a[K.A_CXY])
        pxy.append((a[K.A_KXY] + a[K.A_CXY]) / (s.L ** 3 * dt))
        T.append(s.temperature())
        ts.append(s.time)
    K1 = s.kinetic_energy(peculiar=True)
    assert abs((K1 - K0) - balance) < 1e-9 * K1
    T = np.array(T)
    assert T[-1] > T[0] * 1.2                         # it heats
    # dT/dt = -(2/3n) gd P_xy along the run (time-averaged P_xy over each interval)
    n = s.N / s.L ** 3
    dTdt = np.diff(T) / np.diff(ts)
    pred = -(2.0 / (3.0 * n)) * 0.1 * np.array(pxy)
    assert np.allclose(dTdt, pred, rtol=1e-8, atol=1e-12)
    assert np.all(np.array(pxy) < 0)


def test_kinetic_stress_integral_matches_free_flight():
    """The analytic stream integral of V_x V_y equals the quadrature of snapshots (no collisions)."""
    L, gd = 20.0, 0.5
    pos = [[3.0, 4.0, 5.0], [15.0, 12.0, 15.0]]
    vel = [[0.3 + gd * (4.0 - L / 2), 0.7, 0.1], [-0.3 + gd * (12.0 - L / 2), 0.2, 0.4]]
    s = System(2, box=L, gamma_dot=gd, positions=pos, velocities=vel)
    s.read_acc()
    ts = np.linspace(0.0, 3.0, 3001)
    vals = []
    for i in range(len(ts)):
        if i:
            s.advance(ts[i] - ts[i - 1], 10)
            s.sync(ts[i] - ts[i - 1])
            a = s.acc.copy()
        V = s.peculiar_velocities()
        vals.append(np.sum(V[:, 0] * V[:, 1]))
    quad = np.trapezoid(vals, ts)
    assert s.acc[K.A_KXY] == pytest.approx(quad, rel=1e-6)


@pytest.mark.parametrize("cell_size,comoving", [(None, False), (1.0, True)])
@pytest.mark.parametrize("gd,e1,e2,strain", [(0.6, 0.8, 0.95, 0.37), (1.5, 0.9, 0.9, 0.0)])
def test_kinetic_integrals_match_brute_force_flights(gd, e1, e2, strain, cell_size, comoving):
    """All six kinetic-stress integrals m int V_a V_b dt over a run of collisions, cell
    crossings and Lees–Edwards re-imaging (the engine takes each flight's integral where it
    ends) equal the free flights of the brute-force reference between its successive
    collisions, each integrated from its start (V_x(s) = V_x0 - gd v_y s)."""
    N, M = 60, 40
    s = System(N, gamma_dot=gd, e1=e1, e2=e2, T_init=1.0, seed=3, log_collisions=M,
               strain=strain, cell_size=cell_size, comoving=comoving)
    pos, vel, f = s.positions(), s.vel.copy(), float(s.fp[K.F_F0])
    s.read_acc()
    s.run(n_collisions=M)
    L, yc = s.L, K.FRAME * s.L
    ref, want = np.zeros((M, 4)), np.zeros(6)
    for c in range(M):
        y, vx, vy, vz = pos[:, 1].copy(), vel[:, 0].copy(), vel[:, 1].copy(), vel[:, 2].copy()
        D = reference_run(pos, vel, L, gd, f, e1, e2, 1.0, 1, ref[c:c + 1])
        ref[c, 0] += ref[c - 1, 0] if c else 0.0
        f = (f + gd * D) % 1.0
        V0 = vx - gd * (y - yc)
        A = V0 * D - 0.5 * gd * vy * D ** 2
        want += [np.sum(V0 ** 2 * D - gd * V0 * vy * D ** 2 + gd ** 2 * vy ** 2 * D ** 3 / 3),
                 np.sum(vy ** 2) * D, np.sum(vz ** 2) * D, np.sum(vy * A), np.sum(vz * A),
                 np.sum(vy * vz) * D]
    assert _matching_prefix(s.collision_log(), ref) == M      # the same run
    got = s.read_acc()[[K.A_KXX, K.A_KYY, K.A_KZZ, K.A_KXY, K.A_KXZ, K.A_KYZ]]
    scale = want[:3].sum()
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * scale)


# ----------------------------------------------------------------------------- collapse, input, repro
def test_inelastic_collapse_raises_not_hangs():
    """Three collinear spheres with e < 7 - 4 sqrt(3): infinitely many collisions in finite time."""
    pos = [[3.0, 5.0, 5.0], [5.0, 5.0, 5.0], [7.0, 5.0, 5.0]]
    vel = [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]
    s = System(3, box=12.0, e1=0.05, e2=0.05, positions=pos, velocities=vel)
    with pytest.raises(InelasticCollapseError, match="inelastic collapse"):
        s.run(n_collisions=10**7)
    # asymmetric start (not simultaneous triple contacts): the same
    vel = [[1.0, 0.0, 0.0], [0.1, 0.0, 0.0], [-1.0, 0.0, 0.0]]
    s = System(3, box=12.0, e1=0.05, e2=0.05, positions=pos, velocities=vel)
    with pytest.raises(InelasticCollapseError, match="inelastic collapse"):
        s.run(n_collisions=10**7)
    # and through the public API: a dense, very inelastic gas
    with pytest.raises(InelasticCollapseError):
        edmd.run_shear(0.05, 0.05, 1e-3, n_particles=200, phi=0.3, T_init=1.0,
                       collisions_per_particle=10**5)


def test_coincident_centres_raise_not_nan():
    """The event loop runs with error_model="numpy" (divisions do not raise), so a collision
    between particles whose centres coincide (a corrupt state: dynamics cannot produce it)
    must stop with an error instead of writing NaN velocities."""
    pos = [[4.25, 5.0, 5.0], [5.75, 5.0, 5.0]]       # head-on, contact predicted at t = 0.5
    vel = [[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]]
    s = System(2, box=12.0, e1=1.0, e2=1.0, positions=pos, velocities=vel)
    assert s.tcol[0] == 0.5
    s.R[1, 0] = 4.75                                 # corrupt: both centres at x = 4.5 at t = 0.5
    with pytest.raises(RuntimeError, match="coincident centres"):
        s.run(t=1.0)
    assert np.isfinite(s.R[:, 3:6]).all()


def test_run_shear_reproducible_bit_for_bit():
    kw = dict(n_particles=200, collisions_per_particle=30, seed=42)
    a = edmd.run_shear(0.8, 0.99, 0.02, T_init=0.05, **kw).to_dict()
    b = edmd.run_shear(0.8, 0.99, 0.02, T_init=0.05, **kw).to_dict()
    c = edmd.run_shear(0.8, 0.99, 0.02, T_init=0.05, **{**kw, "seed": 43}).to_dict()
    for d in (a, b, c):
        d.pop("wall_seconds")
        d["extra"].pop("collisions_per_second")
    assert a == b
    assert a["T"] != c["T"]


def test_run_shear_fields_filled():
    r = edmd.run_shear(0.9, 0.9, 0.05, n_particles=300, collisions_per_particle=100, seed=1)
    for k in ("T", "T_err", "dT", "eta", "eta_err", "P_xy_kinetic", "P_xy_collisional",
              "P_yy_minus_P_zz", "collision_frequency", "fraction_above", "zeta"):
        assert np.isfinite(getattr(r, k)), k
    assert r.n_collisions == 300 * 100
    assert r.wall_seconds > 0
    assert r.P_xy_kinetic < 0 and r.P_xy_collisional < 0 and r.eta > 0
    assert r.homogeneous in (True, False)
    assert "profiles" in r.extra and len(r.extra["profiles"]["density"]) == r.extra["profiles"]["n_bins"]
    assert r.T_init == pytest.approx(r.extra["T_grad_init"])


def test_run_shear_flags_unsteady_run():
    """An elastic gas under shear heats forever: the run must say it never became steady."""
    r = edmd.run_shear(1.0, 1.0, 0.1, n_particles=300, collisions_per_particle=60, T_init=0.2,
                       seed=0)
    assert r.steady is False
    assert any(f.startswith("not_steady") or f.startswith("drift") for f in r.flags)


@pytest.mark.parametrize("kw,match", [
    (dict(n_particles=1), "n_particles"),
    (dict(n_particles=10**9), "n_particles"),
    (dict(n_particles=2.5), "n_particles"),
    (dict(phi=0.0), "phi"),
    (dict(phi=0.35), "phi"),
    (dict(phi=float("nan")), "phi"),
    (dict(gamma_dot=-0.1), "gamma_dot"),
    (dict(gamma_dot=float("inf")), "gamma_dot"),
    (dict(collisions_per_particle=0), "collisions_per_particle"),
    (dict(collisions_per_particle=-3), "collisions_per_particle"),
    (dict(e1=1.2), "e1"),
    (dict(e2=0.0), "e2"),
    (dict(e1=float("nan")), "e1"),
    (dict(T_init=-1.0), "T_init"),
    (dict(seed=-1), "seed"),
    (dict(bogus=1), "bogus"),
    (dict(n_particles=20, phi=0.3), "n_particles"),
])
def test_run_shear_bad_input(kw, match):
    args = dict(e1=0.9, e2=0.9, gamma_dot=0.05, n_particles=100, collisions_per_particle=10)
    args.update(kw)
    e1, e2, gd = args.pop("e1"), args.pop("e2"), args.pop("gamma_dot")
    with pytest.raises(ValueError, match=match):
        edmd.run_shear(e1, e2, gd, **args)


def test_run_shear_needs_T_init_when_ambiguous_or_elastic():
    with pytest.raises(ValueError, match="T_init"):
        edmd.run_shear(1.0, 1.0, 0.1, n_particles=100, collisions_per_particle=1)
    from granshear import theory
    from granshear.sshape import fold_points
    f = fold_points(0.8, 0.99, 0.01)
    if len(f) == 2:
        gd = float(np.sqrt(f[0].gamma_dot * f[1].gamma_dot))
        assert theory.temperatures_at(0.8, 0.99, gd).size == 3
        with pytest.raises(ValueError, match="bistable"):
            edmd.run_shear(0.8, 0.99, gd, n_particles=100, collisions_per_particle=1)


def test_homogeneity_flag_on_synthetic_profiles():
    """Uniform profiles pass; a density step or a velocity shear band is flagged."""
    from granshear.edmd.shear import homogeneity
    rng = np.random.default_rng(1)
    ns, nb, N = 400, 8, 4000
    counts = rng.multinomial(N, np.full(nb, 1.0 / nb), size=ns).astype(float)
    vx = rng.standard_normal((ns, nb)) * np.sqrt(counts)          # sum of N(0,1) peculiar V_x
    flags = []
    ok, prof = homogeneity(counts, vx, N, 1.0, flags)
    assert ok and not flags
    w = np.linspace(0.8, 1.2, nb)
    dense = rng.multinomial(N, w / w.sum(), size=ns).astype(float)
    flags = []
    ok, _ = homogeneity(dense, vx, N, 1.0, flags)
    assert ok is False and any(f.startswith("inhomogeneous") for f in flags)
    band = vx + counts * np.where(np.arange(nb) < nb // 2, 0.1, -0.1)   # mean V_x != 0 in bins
    flags = []
    ok, _ = homogeneity(counts, band, N, 1.0, flags)
    assert ok is False


def test_cell_overflow_lists():
    """A cell holds KC - 1 particles in its record and the rest in an overflow list: a box with
    ~12 particles per cell keeps a consistent calendar and gives the same collision sequence as
    small cells (overflow nearly unused), to round-off."""
    logs = []
    for cs in (1.25, 4.9):
        s = System(1500, phi=0.1, gamma_dot=0.5, e1=0.9, e2=0.7, T_init=1.0, seed=2,
                   cell_size=cs, log_collisions=300)
        counts = s.cells[:K.KC * s.nc ** 3:K.KC]
        if cs > 4:
            assert (counts > K.KC - 1).mean() > 0.5          # overflow lists in use
        else:
            assert (counts > K.KC - 1).mean() < 0.01
        for _ in range(3):
            s.run(n_collisions=100)
            assert s.check_calendar()
            assert s.min_distance() > 1.0 - 1e-9
        logs.append(s.collision_log())
    assert _matching_prefix(logs[0], logs[1]) >= 150


def test_check_calendar_detects_a_corrupted_cell():
    s = System(300, gamma_dot=0.3, e1=0.9, e2=0.9, T_init=1.0, seed=1)
    assert s.check_calendar()
    c = int(s.cell[0])
    s.cells[c * K.KC] += 1                                  # a phantom member
    assert not s.check_calendar()


def test_state_rows_are_cache_line_aligned():
    """One 64-byte row per particle, starting on a cache-line boundary (numpy's own allocations
    start at 16 mod 64 here, which split every row over two lines)."""
    for N in (300, 5000):
        s = System(N, gamma_dot=0.1, e1=0.9, e2=0.9, T_init=1.0, seed=1)
        assert s.R.shape == (N, 8) and s.R.flags["C_CONTIGUOUS"]
        assert s.R.ctypes.data % 64 == 0


def _step_fixed(s, n, dt=5.0):
    """Advance by n epochs of fixed length (sync times independent of the numbering: System.run's
    chunk length comes from a sum over the particles, whose rounding follows their order)."""
    for _ in range(n):
        s.advance(dt, 2 ** 40)
        s.sync(dt)


@pytest.mark.parametrize("gd, e1, e2", [(0.0, 1.0, 1.0), (0.06, 0.8, 0.99)])
def test_relabelling_in_cell_order_keeps_the_trajectory(gd, e1, e2):
    """Renumbering the particles in cell order (kernels.relabel) moves every per-particle array
    with its particle: the same trajectory bit for bit (in the original order), a consistent
    calendar and cell records, and the slots in cell order right after a renumbering."""
    kw = dict(gamma_dot=gd, e1=e1, e2=e2, T_init=1.0, seed=2)
    a = System(800, relabel=0, **kw)
    b = System(800, relabel=0.3, **kw)
    assert b.relabel_every == 0.3 and a.relabel_every == 0.0
    _step_fixed(a, 30)
    _step_fixed(b, 30)
    assert b._relabelled and not np.array_equal(b.label, np.arange(b.N))
    assert np.array_equal(np.sort(b.label), np.arange(b.N))
    assert a.n_collisions == b.n_collisions > 5000
    np.testing.assert_array_equal(a.positions(), b.positions())
    np.testing.assert_array_equal(a.velocities(), b.velocities())
    np.testing.assert_array_equal(a.peculiar_velocities(), b.peculiar_velocities())
    assert b.check_calendar()
    b._relabel()
    b.sync()
    assert np.all(np.diff(b.cell) >= 0)
    assert b.check_calendar()
    np.testing.assert_array_equal(a.positions(), b.positions())


def test_relabel_default_and_bad_input():
    assert System(300, seed=1).relabel_every == 0.0
    assert System(300, seed=1, relabel=1.0, log_collisions=10).relabel_every == 0.0
    with pytest.raises(ValueError, match="relabel"):
        System(300, seed=1, relabel=-1.0)


def test_hugepage_arena_gives_the_same_trajectory():
    """The state's arrays moved into one huge-page arena (System(hugepages=True)): same dtypes,
    shapes and 64-byte aligned rows, and the same trajectory bit for bit."""
    kw = dict(gamma_dot=0.05, e1=0.8, e2=0.99, T_init=1.0, seed=1)
    a, b = System(1500, hugepages=False, **kw), System(1500, hugepages=True, **kw)
    assert b.hugepages and not a.hugepages and not System(300, seed=1).hugepages
    assert b.R.ctypes.data % 64 == 0 and b.R.dtype == a.R.dtype and b.cells.dtype == a.cells.dtype
    for s in (a, b):
        s.run(n_collisions=30000)
    np.testing.assert_array_equal(a.R, b.R)
    np.testing.assert_array_equal(a.cells, b.cells)
    assert b.check_calendar()
    np.testing.assert_array_equal(a.positions(), b.positions())


def test_interleaved_scalars_give_the_same_trajectory():
    """Per-particle scalars interleaved in records (System(interleave=True), the default from
    INTERLEAVE_MIN_N on: tcol, tcell, lastt, key and pcol, ccol, count, rapid as strided views)
    give the run of separate arrays bit for bit, with a consistent calendar; bad combinations
    are refused before any work."""
    from granshear.edmd.system import INTERLEAVE_MIN_N
    kw = dict(gamma_dot=0.05, e1=0.8, e2=0.99, T_init=1.0, seed=1)
    a, b = System(1500, **kw), System(1500, interleave=True, **kw)
    assert b.interleave and not a.interleave and b.tcol.strides == (32,)
    assert b.key.shape == (b.N + 1,) and b.pcol.strides == (16,)
    assert System(INTERLEAVE_MIN_N, seed=1).interleave
    for s in (a, b):
        s.run(n_collisions=30000)
    np.testing.assert_array_equal(a.R, b.R)
    np.testing.assert_array_equal(a.cells, b.cells)
    np.testing.assert_array_equal(a.count, b.count)
    np.testing.assert_array_equal(a.key, b.key)
    assert b.check_calendar()
    with pytest.raises(ValueError, match="interleave"):
        System(300, seed=1, hugepages=True, interleave=True)
    c = System(800, relabel=0.3, interleave=True, **kw)        # renumbering through the views
    d = System(800, relabel=0.3, **kw)
    _step_fixed(c, 20)
    _step_fixed(d, 20)
    assert c._relabelled and c.check_calendar()
    np.testing.assert_array_equal(c.positions(), d.positions())


def test_prefetch_hints_leave_the_trajectory_unchanged():
    """System(prefetch=True) (the default from PREFETCH_MIN_N on) only adds cache hints for the
    next events: the same run bit for bit, lab-frame and co-moving cells; the hints compile to
    x86 prefetch instructions."""
    from granshear.edmd.system import PREFETCH_MIN_N
    kw = dict(gamma_dot=0.05, e1=0.8, e2=0.99, T_init=1.0, seed=1)
    for N, extra in ((1500, {}), (2000, dict(comoving=True))):
        a = System(N, prefetch=False, **kw, **extra)
        b = System(N, prefetch=True, **kw, **extra)
        assert b.prefetch and not a.prefetch and b.ip[K.I_PF] == 1
        for s in (a, b):
            s.run(n_collisions=15 * N)
        np.testing.assert_array_equal(a.R, b.R)
        np.testing.assert_array_equal(a.cells, b.cells)
        np.testing.assert_array_equal(a.count, b.count)
        np.testing.assert_array_equal(a.key, b.key)
        assert b.check_calendar()
    assert System(PREFETCH_MIN_N, seed=1).prefetch and not System(1000, seed=1).prefetch

    @njit
    def hinted(x, m, i):
        K.prefetch(x, i)
        K.prefetch2(m, 1, i)
        return x[i] + m[1, i]

    x, m = np.arange(10.0), np.arange(30, dtype=np.int32).reshape(3, 10)
    assert hinted(x, m, 7) == 7.0 + 17
    if platform.machine() in ("x86_64", "AMD64"):
        assert hinted.inspect_asm(hinted.signatures[0]).count("prefetcht0") == 2


# ----------------------------------------------------------------------------- co-moving cells
@pytest.mark.parametrize("gd,tilt,cell_size", [(0.8, 1.0, 1.0), (0.8, 0.5, 1.6), (-0.7, 1.0, 1.6)])
def test_comoving_cells_next_collision_equals_brute_force(gd, tilt, cell_size):
    """Co-moving cells (System(comoving=True)): from 300 successive states of a strongly sheared
    inelastic run (γ̇L/√T ~ 10, some 30 regrids of the tilted grid on the way), the engine's next
    collision is the brute-force earliest one over all pairs and 27 images; 14 and 9 cells per
    side (interior fast path), both tilt bounds, both signs of the shear rate."""
    e1, e2 = 0.8, 0.95
    s = System(60, gamma_dot=gd, e1=e1, e2=e2, T_init=1.0, seed=8, log_collisions=400,
               cell_size=cell_size, comoving=True, comoving_tilt=tilt)
    assert s.comoving and s.nc >= K.CM_MIN_NC
    s.run(n_collisions=50)
    regrids = 0.0
    for _ in range(300):
        pos0 = s.positions()
        assert np.all((pos0[:, 0] >= 0.0) & (pos0[:, 0] < s.L))
        _next_collision_is_brute_force(s, gd, e1, e2)
        regrids += s.acc[K.A_NREGRID]
    assert abs(float(s.fp[K.F_S0])) <= tilt + 1e-12
    assert regrids >= 10
    assert s.acc[K.A_NSHIFT] == 0


def test_comoving_cells_follow_the_sheared_frame():
    """In a long run with regrids, every particle sits in the co-moving cell of its
    xi = x - s (y - L/2) (up to round-off at a face; with margins, within its cell's margin), the calendar and cell records stay
    consistent, no pair overlaps, and there are fewer cell crossings per collision than with
    the lab-frame cells of the same state."""
    kw = dict(gamma_dot=0.12, e1=0.8, e2=0.8, T_init=1.0, seed=2)   # γ̇L/√T ~ 6
    a, b = System(3000, **kw), System(3000, comoving=True, **kw)
    cross, regrids = [], []
    for s in (a, b):
        s.run(n_collisions=3000)
        s.read_acc()
        for _ in range(4):
            s.run(n_collisions=6000)
            assert s.check_calendar() and s.min_distance() > 1.0 - 1e-9
        acc = s.read_acc()
        cross.append(acc[K.A_NCROSS] / acc[K.A_NCOLL])
        regrids.append(acc[K.A_NREGRID])
    assert regrids[0] == 0 and regrids[1] >= 2
    s_t = float(b.fp[K.F_S0])
    xi = b.pos[:, 0] - s_t * (b.pos[:, 1] - 0.5 * b.L)
    assert np.all((xi > -1e-9) & (xi < b.L + 1e-9))
    assert b.cell_margin == min(DEFAULT_CELL_MARGIN, cell_margin_bound(b.nc, b.ell, True, 0.5))
    assert b.cell_margin > 0.9
    _outside_proper_cell(b)        # each within its cell's margin (asserted there)
    m = System(3000, comoving=True, cell_margin=0.0, **kw)
    m.run(n_collisions=20000)
    xi = m.pos[:, 0] - float(m.fp[K.F_S0]) * (m.pos[:, 1] - 0.5 * m.L)
    far = np.abs(xi / m.ell - np.rint(xi / m.ell)) > 1e-9
    np.testing.assert_array_equal(np.floor(xi / m.ell)[far].astype(int), (m.cell % m.nc)[far])
    print(f"crossings per collision: lab cells {cross[0]:.2f}, co-moving {cross[1]:.2f}")
    assert cross[1] < 0.9 * cross[0]


def test_comoving_bad_input_and_unsheared():
    with pytest.raises(ValueError, match="comoving=True needs at least 9 cells"):
        System(100, gamma_dot=0.1, comoving=True)
    with pytest.raises(ValueError, match="comoving_tilt"):
        System(2000, gamma_dot=0.1, comoving=True, comoving_tilt=0.7)
    assert not System(2000, gamma_dot=0.0, comoving=True).comoving
    from granshear.edmd.system import COMOVING_MIN_N
    assert System(COMOVING_MIN_N, gamma_dot=0.05, seed=1).comoving      # the default
    assert not System(COMOVING_MIN_N - 1, gamma_dot=0.05, seed=1).comoving
    assert not System(COMOVING_MIN_N, gamma_dot=0.0, seed=1).comoving


def test_density_index_uniform_near_one_and_clusters_flagged():
    from granshear.edmd.shear import CLUSTER_INDEX_MAX, clustering, density_index
    rng = np.random.default_rng(5)
    N, nb, ns = 4000, 12, 200
    # ideal-gas positions (phi -> 0, S(0) = 1): multinomial slab counts, index 1 on average
    uni = np.stack([rng.multinomial(N, np.full(nb, 1.0 / nb), size=(ns, 3))], 0)[0].astype(float)
    idx = density_index(uni, N, 1e-12)
    assert idx.shape == (ns, 3) and abs(idx.mean() - 1.0) < 0.05
    flags = []
    ok, info = clustering(uni, N, 1e-12, flags)
    assert ok and not flags and set(info["density_index"]) == {"x", "y", "z"}
    # a band: along z every particle in a third of the slabs
    band = uni.copy()
    band[:, 2] = 0.0
    band[:, 2, : nb // 3] = N / (nb // 3)
    flags = []
    ok, info = clustering(band, N, 1e-12, flags)
    assert ok is False and info["density_index"]["z"] > CLUSTER_INDEX_MAX
    assert flags and flags[0].startswith("clustered(")
    # along the flow x the index is raised in every dense sheared state: not a clustering signal
    flags = []
    streak = uni.copy()
    streak[:, 0] = band[:, 2]
    assert clustering(streak, N, 1e-12, flags)[0] and not flags


def test_run_shear_reports_density_index():
    r = edmd.run_shear(0.8, 0.8, 0.05, n_particles=300, collisions_per_particle=60, seed=2)
    cl = r.extra["profiles"]["clustering"]
    # a dilute sheared gas in a small box is uniform: indices of order 1
    assert all(0.5 < v < 2.0 for v in cl["density_index"].values()), cl
    assert cl["n_slabs"] >= 4 and not any(f.startswith("clustered") for f in r.flags)


def test_slab_flow_share_zero_for_noise_and_measures_a_secondary_flow():
    from granshear.edmd import kernels as K
    from granshear.edmd.shear import FLOW_SHARE_MAX, secondary_flow
    rng = np.random.default_rng(7)
    N, L, nb, ns, gd, T = 4000, 30.0, 10, 60, 0.02, 0.1
    E, Ew = np.zeros((ns, 10)), np.zeros((ns, 10))
    counts, vsum = np.zeros((3, nb)), np.zeros((3, nb, 3))
    A = 0.8 * np.sqrt(T)                      # a flow v_x = A sin(2 pi z / L): share A^2/2 / 3T
    for s in range(ns):
        pos = rng.uniform(0.0, L, (N, 3))
        V = rng.normal(0.0, np.sqrt(T), (N, 3))
        V -= V.mean(axis=0)                   # zero total momentum, as in the box
        vel = V.copy()
        vel[:, 0] += gd * (pos[:, 1] - K.FRAME * L)     # the lab frame: shear flow + V
        K.slab_flow(pos, vel, gd, L, nb, counts, vsum, E[s])
        vel[:, 0] += A * np.sin(2.0 * np.pi * pos[:, 2] / L)
        K.slab_flow(pos, vel, gd, L, nb, counts, vsum, Ew[s])
        # the slab counts of the same pass (run_shear's density index reads them)
        for a in range(3):
            np.testing.assert_array_equal(
                counts[a], np.bincount((pos[:, a] / L * nb).astype(int), minlength=nb))
    assert E[:, 9] == pytest.approx(np.full(ns, 3.0 * N * T), rel=0.05)
    # the planted flow changes v_x alone: the v_y and v_z energies are the same numbers, and
    # the slabs along z carry it in their v_x means (N A^2/2, 97 % resolved by L/10 slabs)
    np.testing.assert_array_equal(Ew[:, [1, 2, 4, 5, 7, 8]], E[:, [1, 2, 4, 5, 7, 8]])
    assert (Ew[:, 6] - E[:, 6]).mean() == pytest.approx(0.967 * N * A * A / 2.0, rel=0.05)
    flags = []
    ok, info = secondary_flow(E, N, nb, flags)
    # noise alone: index 1 within its scatter (60 samples of a chi^2 with 3 (nb - 1) dof)
    assert ok and not flags
    assert all(abs(v - 1.0) < 0.1 for v in info["flow_index"].values()), info
    assert all(abs(v) < 3e-3 for v in info["flow_share"].values()), info
    flags = []
    ok, info = secondary_flow(Ew, N, nb, flags)
    want = (A * A / 2.0) / (3.0 * T + A * A / 2.0)     # slabs of L/10 resolve 97 % of it
    assert ok is False and flags[0].startswith("secondary_flow(")
    assert info["flow_share"]["z"] == pytest.approx(want, rel=0.05)
    assert info["flow_share"]["z"] > FLOW_SHARE_MAX
    assert abs(info["flow_share"]["x"]) < 3e-3 and abs(info["flow_share"]["y"]) < 3e-3
    assert secondary_flow(E[:10], N, nb, [])[0] is None       # too few samples: no verdict
    # a box of a dozen particles: each sample's share is noise of ~10 %; no flag from it
    small = np.zeros((40, 10))
    for s in range(40):
        pos = rng.uniform(0.0, 8.0, (12, 3))
        V = rng.normal(0.0, np.sqrt(T), (12, 3))
        V -= V.mean(axis=0)
        K.slab_flow(pos, V, 0.0, 8.0, 4, np.zeros((3, 4)), np.zeros((3, 4, 3)), small[s])
    flags = []
    ok, info = secondary_flow(small, 12, 4, flags)
    assert ok and not flags, info
    assert max(info["flow_share_err"].values()) > 0.01         # the noise it allowed for


def test_run_shear_reports_secondary_flow():
    r = edmd.run_shear(0.8, 0.8, 0.05, n_particles=300, collisions_per_particle=60, seed=2)
    sf = r.extra["profiles"]["secondary_flow"]
    # a dilute sheared gas in a small box: no coherent flow beyond noise
    assert all(abs(v) < 0.02 for v in sf["flow_share"].values()), sf
    assert not any(f.startswith("secondary_flow") for f in r.flags)


# ----------------------------------------------------------------------------- cell margins
@pytest.mark.parametrize("gd,comoving,tilt", [(0.6, False, 0.5), (0.6, True, 0.5),
                                              (-0.55, True, 1.0), (0.0, False, 0.5)])
def test_cell_margin_next_collision_equals_brute_force(gd, comoving, tilt):
    """Cells with the default margin (a particle leaves its cell only 1 d beyond an inner face;
    0.41 d, the largest allowed, for 9 cells of tilt <= 1): from 300 successive states of a
    strongly sheared inelastic run (γ̇L/√T ~ 20; lab-frame cells with their column shifts,
    co-moving cells with regrids at both tilt bounds), the
    engine's next collision is the brute-force earliest one over all pairs and 27 images, while
    many particles sit outside their cell proper, within the margin."""
    e1, e2 = 0.8, 0.95
    s = System(500, gamma_dot=gd, e1=e1, e2=e2, T_init=1.0, seed=5, log_collisions=400,
               comoving=comoving, comoving_tilt=tilt, cell_margin=None)
    bound = cell_margin_bound(s.nc, s.ell, s.comoving, tilt)
    assert s.comoving == comoving and s.cell_margin == min(DEFAULT_CELL_MARGIN, bound)
    assert s.cell_margin > (0.4 if tilt == 1.0 else 0.99)      # 9 cells of 3.3 d per side
    s.run(n_collisions=100)
    outside = 0
    for _ in range(300):
        outside += int(np.sum(_outside_proper_cell(s)))
        _next_collision_is_brute_force(s, gd, e1, e2)
    assert outside > 300 * 500 * 0.05
    assert s.check_calendar()


def _outside_proper_cell(s):
    """Per particle: outside its cell proper (cell coordinates packed in its state row), and an
    AssertionError if it is farther out than the margin or beyond the box (synced state)."""
    mg, ell, nc = s.cell_margin, s.ell, s.nc
    c = s.cell
    cc = np.stack([c % nc, (c // nc) % nc, c // (nc * nc)], axis=1)
    x = s.pos.copy()
    if s.comoving:
        x[:, 0] -= float(s.fp[K.F_S0]) * (x[:, 1] - K.FRAME * s.L)   # xi
    lo = cc * ell - mg * (cc > 0)
    hi = (cc + 1) * ell + mg * (cc < nc - 1)
    tol = 1e-9 * s.L
    assert np.all((x >= lo - tol) & (x <= hi + tol))
    return np.any((x < cc * ell - tol) | (x > (cc + 1) * ell + tol), axis=1)


def test_cell_margin_same_physics_and_fewer_crossings():
    """Margins change the trajectory only at round-off (same collisions until chaos), cost fewer
    crossings per collision, and keep every particle within its cell's margin in a long run."""
    kw = dict(gamma_dot=0.12, e1=0.8, e2=0.8, T_init=1.0, seed=2, log_collisions=200)
    logs, cross = [], []
    for mg in (0.0, 1.0):
        s = System(3000, cell_margin=mg, **kw)
        s.run(n_collisions=200)
        logs.append(s.collision_log())
        s.read_acc()
        for _ in range(3):
            s.run(n_collisions=6000)
            assert s.check_calendar() and s.min_distance() > 1.0 - 1e-9
            _outside_proper_cell(s)
        acc = s.read_acc()
        cross.append(acc[K.A_NCROSS] / acc[K.A_NCOLL])
    assert _matching_prefix(logs[0], logs[1]) >= 100
    print(f"crossings per collision: margin 0 {cross[0]:.2f}, margin 1 {cross[1]:.2f}")
    assert cross[1] < 0.95 * cross[0]


def test_cell_margin_bad_input():
    with pytest.raises(ValueError, match=r"cell_margin must be in \[0, "):
        System(2000, gamma_dot=0.1, cell_margin=1.5)
    with pytest.raises(ValueError, match="cell_margin"):
        System(2000, gamma_dot=0.1, cell_margin=-0.1)
    # tilted co-moving cells are kept at least sqrt(1 + tilt^2) wide whatever cell_size asks
    s = System(60, gamma_dot=0.5, comoving=True, comoving_tilt=1.0, cell_size=1.0)
    assert s.ell >= math.sqrt(2.0)
    assert (s.ell - 2.0 * s.cell_margin) / math.sqrt(2.0) >= 1.0 - 1e-12


def test_calendar_width_follows_the_event_rate():
    """The calendar's buckets hold ~target events (6) in steady runs: each sync adapts the width
    to the rate of the chunk that ended (calendar.cq_rate_width). Without that, the first
    estimate from a fresh state's keys stayed for the whole run: 23-27 events per bucket. The
    width changes no trajectory."""
    from granshear.edmd import calendar as CQ
    s = System(2000, gamma_dot=0.0142, e1=0.8, e2=0.99, T_init=0.088, seed=1)
    s.run(n_collisions=4000)
    s.read_acc()
    t0 = s.time
    s.run(n_collisions=4000)
    a = s.read_acc()
    events = a[K.A_NCOLL] + a[K.A_NCROSS] + a[K.A_NINVALID] + a[K.A_NSHIFT]
    per_bucket = events / (s.time - t0) * float(s.cqf[CQ.F_W])
    target = float(s.cqf[CQ.F_TARGET])
    assert 0.5 * target < per_bucket < 2.0 * target, per_bucket
    assert s.check_calendar()
