"""numba kernels of the DSMC engine: random numbers (xoshiro256**), initial velocities, free flight
(streaming) and the collision steps (:func:`advance`). Pure number crunching on arrays; the state
that these arrays make up is :class:`granshear.dsmc.system.System`."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from granshear.restitution import e_step

STREAMING_MODES = {"lie": 0, "strang": 1, "exact": 2}


# columns of the sample table written by the kernel
C_T, C_DT, C_PXX, C_PYY, C_PZZ, C_PXY, C_NCOLL, C_NABOVE, C_ELOSS, C_NCAND, C_M4, C_TDT = range(12)
N_COLS = 12


# ============================================================================ random numbers
@njit(cache=True, inline="always")
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@njit(cache=True)
def next_u64(s):
    """xoshiro256** (Blackman & Vigna): next 64-bit output, state ``s`` (uint64[4]) updated."""
    s0 = s[0]
    s1 = s[1]
    s2 = s[2]
    s3 = s[3]
    result = _rotl(s1 * np.uint64(5), 7) * np.uint64(9)
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    s[0] = s0
    s[1] = s1
    s[2] = s2
    s[3] = s3
    return result


@njit(cache=True)
def uniform(s):
    """Uniform double in [0, 1) with 53 random bits."""
    return np.float64(next_u64(s) >> np.uint64(11)) * 1.1102230246251565e-16


@njit(cache=True)
def normal_pair(s):
    """Two independent standard normals (Box–Muller)."""
    u1 = 1.0 - uniform(s)  # (0, 1]
    u2 = uniform(s)
    r = math.sqrt(-2.0 * math.log(u1))
    return r * math.cos(2.0 * math.pi * u2), r * math.sin(2.0 * math.pi * u2)


@njit(cache=True)
def unit_vector(s):
    """Uniform on the unit sphere (Marsaglia 1972)."""
    while True:
        a = 2.0 * uniform(s) - 1.0
        b = 2.0 * uniform(s) - 1.0
        q = a * a + b * b
        if q < 1.0:
            break
    f = 2.0 * math.sqrt(1.0 - q)
    return a * f, b * f, 1.0 - 2.0 * q


def seed_state(seed: int, stream: int = 0) -> np.ndarray:
    st = np.random.SeedSequence([int(seed), int(stream)]).generate_state(4, dtype=np.uint64)
    if not st.any():  # the all-zero state is the one forbidden state of xoshiro
        st[0] = np.uint64(1)
    return st


# ============================================================================ kernels
@njit(cache=True)
def init_velocities(s, n_particles, chol):
    """Gaussian velocities with covariance L L^T (``chol`` lower-triangular 3x3), zero mean."""
    V = np.empty((n_particles, 3))
    z = np.empty(3)
    for i in range(n_particles):
        z[0], z[1] = normal_pair(s)
        z[2], _ = normal_pair(s)
        for a in range(3):
            acc = 0.0
            for b in range(a + 1):
                acc += chol[a, b] * z[b]
            V[i, a] = acc
    for a in range(3):
        m = 0.0
        for i in range(n_particles):
            m += V[i, a]
        m /= n_particles
        for i in range(n_particles):
            V[i, a] -= m
    return V


@njit(cache=True)
def stream_all(V, tl, tau, gd, bound_tau, lazy, mom):
    """One pass over the particles: exact free flight V_x −= γ̇ τ_i V_y with τ_i = ``tau`` (or
    ``tau − tl[i]`` and then tl[i] = 0 when ``lazy``), the moments of the streamed velocities into
    ``mom`` (<Vx>, <Vy>, <Vz>, central <VxVx>, <VyVy>, <VzVz>, <VxVy>, <V^4>; the mean is zero
    but for rounding, so <V^4> is taken about 0), and the return value
    max_i [(|V_x| + γ̇ bound_tau |V_y|)² + V_y² + V_z²], the squared speed bound over the next
    ``bound_tau`` of streaming."""
    n = V.shape[0]
    vmax2 = 0.0
    gb = abs(gd) * bound_tau
    sx = 0.0
    sy = 0.0
    sz = 0.0
    sxx = 0.0
    syy = 0.0
    szz = 0.0
    sxy = 0.0
    s4 = 0.0
    for i in range(n):
        vy = V[i, 1]
        vz = V[i, 2]
        if lazy:
            vx = V[i, 0] - gd * (tau - tl[i]) * vy
            tl[i] = 0.0
        else:
            vx = V[i, 0] - gd * tau * vy
        V[i, 0] = vx
        b = abs(vx) + gb * abs(vy)
        b2 = b * b + vy * vy + vz * vz
        if b2 > vmax2:
            vmax2 = b2
        sx += vx
        sy += vy
        sz += vz
        sxx += vx * vx
        syy += vy * vy
        szz += vz * vz
        sxy += vx * vy
        v2 = vx * vx + vy * vy + vz * vz
        s4 += v2 * v2
    mx = sx / n
    my = sy / n
    mz = sz / n
    mom[0] = mx
    mom[1] = my
    mom[2] = mz
    mom[3] = sxx / n - mx * mx
    mom[4] = syy / n - my * my
    mom[5] = szz / n - mz * mz
    mom[6] = sxy / n - mx * my
    mom[7] = s4 / n
    return vmax2


@njit(cache=True)
def advance(V, tl, s, law, gd, rate_pref, nu_pref, dt_factor, mode, coll_stop, coll_chunk,
             sample_every, fst, ist, out, k_out):
    """Run steps until ``coll_chunk`` collisions (return at a step end) or ``coll_stop`` (stop at
    that very collision; the last step is shortened to it), or until ``out`` is full.

    fst (float64[8]): t, tau (time counter of the next candidate within the step), T (current),
        acc_dt, acc_eloss, acc_Tdt, vmax2 (majorant², used between calls), unused
    ist (int64[8]): n_coll, n_steps, acc_ncoll, acc_nabove, acc_ncand, acc_steps, done, unused
    out (float64[N_COLS, cap]): samples; k_out the next free column. Returns the new k_out.
    """
    e1 = law[0]
    e2 = law[1]
    vc = law[2]
    n = V.shape[0]
    cap = out.shape[1]
    mom = np.empty(8)
    t = fst[0]
    tau = fst[1]
    T = fst[2]
    while ist[6] == 0 and ist[0] < coll_chunk and k_out < cap:
        dt = dt_factor / (nu_pref * math.sqrt(T))
        T_start = T
        # --- free flight before the collisions (and the majorant for them)
        if mode == 0:
            vmax2 = stream_all(V, tl, dt, gd, 0.0, False, mom)
        elif mode == 1:
            vmax2 = stream_all(V, tl, 0.5 * dt, gd, 0.0, False, mom)
        else:  # particles are synchronised at the step start (tl = 0)
            vmax2 = stream_all(V, tl, 0.0, gd, dt, False, mom)
        gmax = 2.0 * math.sqrt(vmax2)
        gmax2 = gmax * gmax
        # --- collisions: Bird's time counter, tau runs over [0, dt)
        ncoll = 0
        nabove = 0
        ncand = 0
        eloss = 0.0
        t_cut = -1.0
        while tau < dt:
            i = int(uniform(s) * n)
            j = int(uniform(s) * (n - 1))
            if j >= i:
                j += 1
            ncand += 1
            tau_c = tau
            tau += 1.0 / (rate_pref * gmax)
            if mode == 2:  # lazy exact streaming of the two candidates to the candidate time
                V[i, 0] -= gd * (tau_c - tl[i]) * V[i, 1]
                tl[i] = tau_c
                V[j, 0] -= gd * (tau_c - tl[j]) * V[j, 1]
                tl[j] = tau_c
            gx = V[i, 0] - V[j, 0]
            gy = V[i, 1] - V[j, 1]
            gz = V[i, 2] - V[j, 2]
            g2 = gx * gx + gy * gy + gz * gz
            u = uniform(s)
            if u * u * gmax2 >= g2:
                continue
            # accepted: k with density ∝ (ĝ·k)Θ(ĝ·k)
            g = math.sqrt(g2)
            while True:
                wx, wy, wz = unit_vector(s)
                kx = gx / g + wx
                ky = gy / g + wy
                kz = gz / g + wz
                kk = kx * kx + ky * ky + kz * kz
                if kk > 1e-24:
                    break
            kn = 1.0 / math.sqrt(kk)
            kx *= kn
            ky *= kn
            kz *= kn
            vn = gx * kx + gy * ky + gz * kz
            if vn < 0.0:  # only by rounding, for w ≈ −ĝ
                vn = 0.0
            e = e_step(vn, e1, e2, vc)
            a = 0.5 * (1.0 + e) * vn
            V[i, 0] -= a * kx
            V[i, 1] -= a * ky
            V[i, 2] -= a * kz
            V[j, 0] += a * kx
            V[j, 1] += a * ky
            V[j, 2] += a * kz
            ncoll += 1
            if vn > vc:
                nabove += 1
            eloss += 0.25 * (1.0 - e * e) * vn * vn
            # raise the majorant if a post-collisional speed exceeds it
            gb = abs(gd) * dt if mode == 2 else 0.0
            for p in (i, j):
                b = abs(V[p, 0]) + gb * abs(V[p, 1])
                b2 = b * b + V[p, 1] * V[p, 1] + V[p, 2] * V[p, 2]
                if b2 > vmax2:
                    vmax2 = b2
                    gmax = 2.0 * math.sqrt(vmax2)
                    gmax2 = gmax * gmax
            if ist[0] + ncoll >= coll_stop:
                t_cut = tau  # the step ends with the time this collision's candidate consumed
                break
        if t_cut >= 0.0:
            dt_eff = t_cut
            tau = 0.0
            ist[6] = 1
        else:
            dt_eff = dt
            tau -= dt
        # --- free flight after the collisions: the total streaming of the step is dt_eff
        if mode == 0:
            stream_all(V, tl, dt_eff - dt, gd, 0.0, False, mom)
        elif mode == 1:
            stream_all(V, tl, dt_eff - 0.5 * dt, gd, 0.0, False, mom)
        else:
            stream_all(V, tl, dt_eff, gd, 0.0, True, mom)
        T = (mom[3] + mom[4] + mom[5]) / 3.0
        t += dt_eff
        ist[0] += ncoll
        ist[1] += 1
        ist[2] += ncoll
        ist[3] += nabove
        ist[4] += ncand
        ist[5] += 1
        fst[3] += dt_eff
        fst[4] += eloss
        fst[5] += 0.5 * (T_start + T) * dt_eff
        if ist[5] >= sample_every or ist[6] == 1:
            out[C_T, k_out] = t
            out[C_DT, k_out] = fst[3]
            out[C_PXX, k_out] = mom[3]
            out[C_PYY, k_out] = mom[4]
            out[C_PZZ, k_out] = mom[5]
            out[C_PXY, k_out] = mom[6]
            out[C_NCOLL, k_out] = ist[2]
            out[C_NABOVE, k_out] = ist[3]
            out[C_ELOSS, k_out] = fst[4]
            out[C_NCAND, k_out] = ist[4]
            out[C_M4, k_out] = mom[7]
            out[C_TDT, k_out] = fst[5]
            k_out += 1
            ist[2] = 0
            ist[3] = 0
            ist[4] = 0
            ist[5] = 0
            fst[3] = 0.0
            fst[4] = 0.0
            fst[5] = 0.0
    fst[0] = t
    fst[1] = tau
    fst[2] = T
    return k_out
