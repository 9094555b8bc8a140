"""Brute-force reference engine: O(N^2) event search over all 27 Lees–Edwards images, no cells,
no calendar, no lazy streaming. Slow and simple on purpose; tests compare the production engine's
collision sequence against it (every sorter checked against a reference, as DynamO does).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from granshear.restitution import e_step


@njit(cache=True)
def reference_run(pos, vel, L, gd, strain_frac, e1, e2, vc, n_coll, log):
    """Run n_coll collisions from the state (pos, vel) at time 0; log[c] = (t, i, k, v_n).

    pos, vel are modified in place (all particles end at the time of the last collision).
    Returns that time.
    """
    N = pos.shape[0]
    gdL = gd * L
    t = 0.0
    c = 0
    while c < n_coll:
        f = strain_frac + gd * t
        delta = L * (f - math.floor(f))
        best = np.inf
        bi = -1
        bk = -1
        bsx = 0
        bsy = 0
        bsz = 0
        for i in range(N):
            for k in range(i + 1, N):
                for sy in range(-1, 2):
                    for sx in range(-1, 2):
                        for sz in range(-1, 2):
                            dx = pos[k, 0] + sx * L + sy * delta - pos[i, 0]
                            dy = pos[k, 1] + sy * L - pos[i, 1]
                            dz = pos[k, 2] + sz * L - pos[i, 2]
                            dvx = vel[k, 0] + sy * gdL - vel[i, 0]
                            dvy = vel[k, 1] - vel[i, 1]
                            dvz = vel[k, 2] - vel[i, 2]
                            b = dx * dvx + dy * dvy + dz * dvz
                            if b >= 0.0:
                                continue
                            a = dvx * dvx + dvy * dvy + dvz * dvz
                            cc = dx * dx + dy * dy + dz * dz - 1.0
                            disc = b * b - a * cc
                            if disc < 0.0:
                                continue
                            s = (-b - math.sqrt(disc)) / a
                            if s < 0.0:
                                s = 0.0
                            if s < best:
                                best = s
                                bi = i
                                bk = k
                                bsx = sx
                                bsy = sy
                                bsz = sz
        # box-boundary crossings
        wbest = np.inf
        wi = -1
        wa = -1
        for i in range(N):
            for a_ in range(3):
                v = vel[i, a_]
                if v > 0.0:
                    s = (L - pos[i, a_]) / v
                elif v < 0.0:
                    s = -pos[i, a_] / v
                else:
                    continue
                if s < wbest:
                    wbest = s
                    wi = i
                    wa = a_
        if wbest < best:
            s = wbest
        else:
            s = best
        for i in range(N):
            for a_ in range(3):
                pos[i, a_] += vel[i, a_] * s
        t += s
        if wbest < best:
            i = wi
            f = strain_frac + gd * t
            delta = L * (f - math.floor(f))
            if vel[i, wa] > 0.0:
                pos[i, wa] = 0.0
                if wa == 1:
                    pos[i, 0] -= delta
                    vel[i, 0] -= gdL
            else:
                pos[i, wa] = L
                if wa == 1:
                    pos[i, 0] += delta
                    vel[i, 0] += gdL
            if wa == 1:
                pos[i, 0] -= L * math.floor(pos[i, 0] / L)
            continue
        i = bi
        k = bk
        f = strain_frac + gd * t
        delta = L * (f - math.floor(f))
        rx = pos[i, 0] - (pos[k, 0] + bsx * L + bsy * delta)
        ry = pos[i, 1] - (pos[k, 1] + bsy * L)
        rz = pos[i, 2] - (pos[k, 2] + bsz * L)
        rx -= L * np.rint(rx / L)       # delta(t) may have wrapped by L since the prediction
        r = math.sqrt(rx * rx + ry * ry + rz * rz)
        nx = rx / r
        ny = ry / r
        nz = rz / r
        vn = ((vel[i, 0] - vel[k, 0] - bsy * gdL) * nx + (vel[i, 1] - vel[k, 1]) * ny
              + (vel[i, 2] - vel[k, 2]) * nz)
        ee = e_step(-vn, e1, e2, vc)
        J = -0.5 * (1.0 + ee) * vn
        vel[i, 0] += J * nx
        vel[i, 1] += J * ny
        vel[i, 2] += J * nz
        vel[k, 0] -= J * nx
        vel[k, 1] -= J * ny
        vel[k, 2] -= J * nz
        log[c, 0] = t
        log[c, 1] = i
        log[c, 2] = k
        log[c, 3] = -vn
        c += 1
    return t
