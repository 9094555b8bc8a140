"""One steady-shear EDMD run: :func:`run_shear` -> :class:`granshear.simresult.ShearRunResult`.

The run is split into samples of fixed simulated duration ``sample_dt`` (about N/4 collisions at
T_init). Each sample holds *exact time averages* over its interval: the kinetic stress
m <V_a V_b> is integrated analytically along every free flight (peculiar V_x changes linearly in
time under shear), the collisional stress is the virial sum over the sample's collisions
sum m dv_i (x) r_ij / (V dt). So T, dT, P_xy of a sample are not snapshots. At every sample end the
density and mean peculiar velocity profiles along y are histogrammed (snapshots).

Steady part: MSER-5 (:func:`granshear.stats.detect_transient`) on the T, eta and dT series; error
bars: the estimators of :mod:`granshear.stats` that the DSMC engine uses too.
:func:`granshear.stats.mean_sem` for T and the kinetic anisotropy: Flyvbjerg–Petersen blocking
when it reaches a plateau; otherwise (flagged) the larger of it, long blocks and σ √(2τ/n) with
the relaxation time of T at fixed γ̇ (:func:`granshear.stats.relaxation_floor`) as the floor of τ;
for T σ √(2τ/n) is a lower bound of the bar also where blocking has a plateau
(slow near the folds of the S-shape, where the former fixed 20-block estimate was measured to be 3.5-10x too small:
bench_trade_md.py). The stresses (η, P_xy, ...) follow T on the slow time scale under fast virial
noise: their error is that of their regression on T plus the residual's
(:func:`granshear.stats.mean_sem_following`).

The run's steps: :func:`check_args` and :func:`run_options` (validate), :class:`ShearRun` (build
the system; advance and record one sample; the per-sample series; :func:`analyse`; the result:
run information, steady averages, homogeneity, Gaussian and Grad references). The sample loop,
its stop rule (``rel_error``) and the common parts of the result are :mod:`granshear.drive`'s,
shared with the DSMC.
"""
from __future__ import annotations

import math
import time

import numpy as np

from granshear import checkpoint as ckpt
from granshear import drive, theory
from granshear.progress import Progress
from granshear.restitution import StepRestitution, check_positive
from granshear.simresult import ShearRunResult
from granshear.stats import (collision_rates, drift_check, mean_sem, relaxation_floor,
                             steady_means, steady_start)

from . import kernels as K
from .system import System, chi_cs, enskog_collision_frequency

_ALLOWED_EXTRA = ("cell_size", "sample_dt", "n_bins", "log_every", "keep_series", "progress_desc",
                  "max_samples", "comoving", "cell_margin")
MAX_PARTICLES = 10_000_000
MAX_CPP = 1e9


# ============================================================================ validation
def check_args(e1, e2, gamma_dot, n_particles, collisions_per_particle, phi, T_init, seed):
    law = StepRestitution(e1, e2)
    N = drive.check_int("n_particles", n_particles, 2, MAX_PARTICLES)
    phi = drive.check_range("phi", phi, 0.0, 0.3)
    gamma_dot = drive.check_range("gamma_dot", gamma_dot, 0.0, 1e6, lo_open=False)
    cpp = drive.check_range("collisions_per_particle", collisions_per_particle, 0.0, MAX_CPP)
    if T_init is not None:
        T_init = drive.check_range("T_init", T_init, 0.0, 1e12)
    seed = drive.check_int("seed", seed, 0)
    L = (N * math.pi / 6.0 / phi) ** (1.0 / 3.0)
    if L < 5.0:
        nmin = math.ceil(125.0 * 6.0 * phi / math.pi)
        raise ValueError(f"n_particles must be >= {nmin} at phi={phi}: the box side "
                         f"L = {L:.3g} d is below the 5 d the sheared cell lists need")
    budget = drive.budget_of(N, cpp)
    return law, N, cpp, phi, gamma_dot, T_init, seed, budget


def start_temperature(law, gamma_dot, phi, T_init):
    """(T_init, T_grad): the given T_init, or Grad's steady T at gamma_dot when it is unique
    (then also T_grad); ValueError when there is none to take (elastic, cooling, bistable)."""
    if T_init is not None:
        return T_init, None
    if law.is_elastic:
        raise ValueError("T_init is required for an elastic gas (e1 = e2 = 1): it has no "
                         "steady temperature under shear")
    if gamma_dot == 0.0:
        raise ValueError("T_init is required when gamma_dot = 0 (a cooling gas has no "
                         "steady temperature)")
    T = theory.unique_temperature(law.e1, law.e2, gamma_dot, phi)
    return T, T


def run_options(extra: dict, N: int, T_init: float, phi: float) -> dict:
    """The extra keywords of :func:`run_shear`, checked, with their defaults."""
    drive.check_keywords(extra, _ALLOWED_EXTRA, "edmd.run_shear")
    opt = dict(log_every=check_positive("log_every", extra.get("log_every", 10.0)),
               keep_series=bool(extra.get("keep_series", False)),
               progress_desc=extra.get("progress_desc"))
    cell_size = extra.get("cell_size", None)
    if cell_size is not None:
        cell_size = drive.check_range("cell_size", cell_size, 1.0, 1e6, lo_open=False)
    opt["cell_size"] = cell_size
    comoving = extra.get("comoving", None)
    if comoving not in (None, True, False):
        raise ValueError(f"comoving must be None (the System's default), True or False, "
                         f"got {comoving!r}")
    opt["comoving"] = comoving
    cell_margin = extra.get("cell_margin", None)
    if cell_margin is not None:     # the System checks it against its cells' bound
        cell_margin = drive.check_range("cell_margin", cell_margin, 0.0, 1e6, lo_open=False)
    opt["cell_margin"] = cell_margin
    n_bins = extra.get("n_bins", None)
    if n_bins is None:
        n_bins = int(max(4, min(16, N // 50)))
    opt["n_bins"] = int(drive.check_range("n_bins", n_bins, 1, 1000, lo_open=False))
    opt["max_samples"] = int(drive.check_range("max_samples", extra.get("max_samples", 2_000_000),
                                               10, 1e8, lo_open=False))
    sample_dt = extra.get("sample_dt", None)
    if sample_dt is None:
        sample_dt = 0.5 / enskog_collision_frequency(T_init, phi)
    opt["sample_dt"] = drive.check_range("sample_dt", sample_dt, 0.0, 1e12)
    return opt


# ============================================================================ theory
def grad_temperatures(e1, e2, gamma_dot, phi):
    """Grad's steady temperatures at gamma_dot (sorted), from granshear.theory."""
    return np.asarray(theory.temperatures_at(e1, e2, gamma_dot, phi), dtype=float)


# ============================================================================ analysis
def analyse(series: dict, N: int, V: float, gamma_dot: float, flags: list, e1: float = 1.0,
            e2: float = 1.0) -> dict:
    """Steady-state averages and error bars from the per-sample series (``gamma_dot``: the run's
    shear rate, or an array of the samples' rates in a stress-controlled run or a ramp).

    Error bars by the estimators of :mod:`granshear.stats` that the DSMC uses too, with the
    relaxation time of T at this (e1, e2, T) as the floor of the correlation time
    (:func:`granshear.stats.relaxation_floor`): :func:`~granshear.stats.mean_sem` for T and the
    kinetic anisotropy, :func:`~granshear.stats.mean_sem_following` (regression on T) for the
    stresses.
    """
    dt = series["dt"]
    T = series["T"]
    n = N / V
    Pk = series["Pk"]          # (ns, 4): xx yy zz xy, kinetic
    Pc = series["Pc"]          # collisional
    P = Pk + Pc
    dT = (Pk[:, 0] - Pk[:, 1]) / n
    pxy = P[:, 3]
    sheared = bool(np.all(np.asarray(gamma_dot) > 0))   # a number, or per sample (control)
    eta = -pxy / gamma_dot if sheared else np.zeros_like(pxy)
    res = {}
    names = (("T", T), ("eta", eta), ("dT", dT)) if sheared else (("T", T),)
    i0, steady = steady_start(names, flags)
    sl = slice(i0, None)
    el = float(np.sum(series["e_lost"][sl]))
    tdt = float(np.sum(T[sl] * dt[sl]))
    zeta_m = el / (1.5 * N * tdt) if tdt > 0 else math.nan
    phi = N * math.pi / (6.0 * V)
    tau_floor, tau_relax, _ = relaxation_floor(
        e1, e2, float(np.mean(T[sl])) if T[sl].size else math.nan, zeta_m,
        float(np.mean(dt[sl])) if dt[sl].size else 0.0, phi=phi, chi=chi_cs(phi))
    res["tau_relax_T"] = tau_relax
    res["tau_floor_samples"] = tau_floor
    # T and the kinetic anisotropy are integrals of the kinetic energy over each sample: smooth,
    # their variance is the slow relaxation mode, so they get the sigma sqrt(2 tau / n) bound.
    # The stresses carry the collisional virial's fast noise on top of a slow part that follows
    # T: that bound would count the noise as slow (at gamma_dot* = 0.0138, upper branch, 5 seeds:
    # eta's seed spread was 1/4 of it) and long blocks alone miss part of the slow mode (seed
    # spread ~2x the error at gamma_dot* = 0.0142, bench_trade_md.py), so their error is the
    # regression on T plus the residual's (stats.mean_sem_following).
    res.update(steady_means(
        ((name, x[sl]) for name, x in (
            ("dT", dT), ("eta", eta), ("P_xy", pxy),
            ("P_xy_kinetic", Pk[:, 3]), ("P_xy_collisional", Pc[:, 3]),
            ("P_yy_minus_P_zz", P[:, 1] - P[:, 2]),
            ("P_yy_minus_P_zz_kinetic", Pk[:, 1] - Pk[:, 2]),
            ("dT_total", (P[:, 0] - P[:, 1]) / n))),
        T[sl], flags, tau_floor, slow=("dT", "dT_total"),
        following=("eta", "P_xy", "P_xy_kinetic", "P_xy_collisional", "P_yy_minus_P_zz",
                   "P_yy_minus_P_zz_kinetic")))
    dz, no_drift = drift_check(T[sl], flags)
    if dz is not None:
        res["drift_z_T"] = dz
    steady = steady and no_drift
    res.update(collision_rates(series["n_coll"][sl], series["n_above"][sl], series["e_lost"][sl],
                               1.5 * N * T[sl] * dt[sl], dt[sl], N, flags, tau_floor))
    res["Pk_mean"] = Pk[sl].mean(axis=0)
    res["i0"] = i0
    res["steady"] = steady and T[sl].size >= 32
    res["t_transient"] = float(np.sum(dt[:i0]))
    res["n_collisions_steady"] = int(series["n_coll"][sl].sum())
    return res


def _sphere(m=4000):
    """Fibonacci points on the unit sphere (deterministic quadrature of direction averages)."""
    i = np.arange(m) + 0.5
    z = 1.0 - 2.0 * i / m
    r = np.sqrt(1.0 - z * z)
    ph = np.pi * (1.0 + 5.0 ** 0.5) * i
    return np.stack([r * np.cos(ph), r * np.sin(ph), z], axis=1)


def anisotropic_gaussian(theta, e1, e2, v_c=1.0):
    """Collision statistics of a Gaussian gas with temperature tensor theta (= P^k / n).

    For normal k the impact speed u = -g.k of a colliding pair has the rate density
    u exp(-u^2 / 4 theta_k), theta_k = k.theta.k. Returns (fraction of collisions above v_c,
    zeta / zeta_isotropic at the same T = tr(theta)/3): the second-order-in-anisotropy effects
    that Grad's linear theory drops (they vanish to first order).
    """
    k = _sphere()
    th = np.einsum("ia,ab,ib->i", k, theta, k)
    x = v_c * v_c / (4.0 * th)
    q = (1.0 + x) * np.exp(-x)
    frac = float(np.sum(np.sqrt(th) * np.exp(-x)) / np.sum(np.sqrt(th)))
    om = (1.0 - e1 * e1) * (1.0 - q) + (1.0 - e2 * e2) * q
    T = float(np.trace(theta)) / 3.0
    xT = v_c * v_c / (4.0 * T)
    qT = (1.0 + xT) * np.exp(-xT)
    omT = (1.0 - e1 * e1) * (1.0 - qT) + (1.0 - e2 * e2) * qT
    zr = float(np.mean(th ** 1.5 * om) / (T ** 1.5 * omT)) if omT > 0 else math.nan
    return frac, zr


def homogeneity(counts, vxsum, N, T, flags, zmax=5.0):
    """Density and mean-velocity profiles along y over the steady samples; flag if not uniform.

    counts, vxsum: (n_samples, n_bins). Returns (homogeneous, profile dict).
    """
    ns, nb = counts.shape
    expect = N / nb
    dens = counts / expect                                   # relative density per bin
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(counts > 0, vxsum / np.maximum(counts, 1), 0.0)  # mean peculiar V_x
    prof = {"n_bins": nb, "y_centres_over_L": ((np.arange(nb) + 0.5) / nb).tolist()}
    if ns < 20:
        flags.append("homogeneity:too_few_samples")
        prof.update(density=dens.mean(axis=0).tolist() if ns else [], u_peculiar=[])
        return None, prof
    dm, de, um, ue = [], [], [], []
    for b in range(nb):
        m, s = mean_sem(dens[:, b], [], "d")
        dm.append(m)
        de.append(s)
        m, s = mean_sem(u[:, b], [], "u")
        um.append(m)
        ue.append(s)
    dm, de, um, ue = map(np.asarray, (dm, de, um, ue))
    zd = np.abs(dm - 1.0) / np.where(de > 0, de, np.inf)
    zu = np.abs(um) / np.where(ue > 0, ue, np.inf)
    prof.update(density=dm.tolist(), density_err=de.tolist(), u_peculiar=um.tolist(),
                u_peculiar_err=ue.tolist(), z_density_max=float(zd.max()),
                z_velocity_max=float(zu.max()),
                u_peculiar_over_sqrtT_max=float(np.abs(um).max() / math.sqrt(max(T, 1e-300))))
    ok = bool(zd.max() <= zmax and zu.max() <= zmax)
    if not ok:
        flags.append(f"inhomogeneous(z_density={zd.max():.1f}, z_velocity={zu.max():.1f})")
    return ok, prof


#: A run whose slab-count variance along y or z (time average over the steady samples, in units
#: of a uniform fluid's, :func:`density_index`) exceeds this is flagged ``clustered`` and not
#: homogeneous. Measured with benchmarks/density_boxes.py (constant e = 0.5-0.9, φ = 0.05-0.3,
#: boxes of 12-44 d): uniform boxes 0.9-2.3 along y and z; where uniform shear broke (T rising
#: through the run) 3.7-50, above 6.5 in all but one slow onset. Along the flow x the index is
#: 2-3.8 in every dense sheared state, uniform or not, and does not grow with the box: reported,
#: not used. The dilute gas of the letter's figures gives 1.0-1.1. The benchmark divides by
#: mean S(0) without the multinomial 1 - 1/n_slabs (0.75-0.94 for its 4-15 slabs), so in this
#: index its figures are up to 1.33x larger: uniform boxes up to 2.6 along y and z, broken ones
#: from 4.0.
CLUSTER_INDEX_MAX = 5.0


def slab_bins(L: float) -> int:
    """Slabs of about 3 d for the density index (at least 4): thin slabs would measure the
    hard-sphere packing, not clusters or bands."""
    return max(4, int(round(L / 3.0)))


def density_index(counts, N: int, phi: float) -> np.ndarray:
    """Variance of slab counts over the variance of a uniform fluid's, per sample and axis.

    counts: (n_samples, 3, n_slabs). A uniform fluid's is mean (1 − 1/n_slabs) S(0), with S(0) the
    Carnahan–Starling structure factor at k = 0 (:func:`granshear.theory.structure_factor_cs`); of
    order 1 for uniform shear, growing with the box where clusters or bands form. Returns
    (n_samples, 3).
    """
    nb = counts.shape[-1]
    s0 = theory.structure_factor_cs(phi)
    mean = N / nb
    return counts.var(axis=-1) / (mean * (1.0 - 1.0 / nb) * s0)


def clustering(counts, N: int, phi: float, flags: list) -> tuple[bool | None, dict]:
    """Time-averaged density indices along x, y, z over the steady samples (``counts``:
    (n_samples, 3, n_slabs)); flags ``clustered`` when the index along y or z exceeds
    :data:`CLUSTER_INDEX_MAX`."""
    if counts.shape[0] < 20:
        return None, {}
    idx = density_index(counts, N, phi)
    m = idx.mean(axis=0)
    info = {"density_index": dict(zip("xyz", map(float, m))),
            "density_index_max": dict(zip("xyz", map(float, idx.max(axis=0)))),
            "density_index_threshold": CLUSTER_INDEX_MAX, "n_slabs": int(counts.shape[-1])}
    ok = bool(m[1:].max() <= CLUSTER_INDEX_MAX)
    if not ok:
        flags.append("clustered(" + ", ".join(f"index_{a}={v:.1f}" for a, v in zip("xyz", m))
                     + ")")
    return ok, info


#: A run in which, time-averaged over the steady samples, more than this share of the peculiar
#: kinetic energy (by two standard errors) sits in the mean flows of slabs along y or z
#: (:func:`secondary_flow`) is
#: flagged ``secondary_flow`` and not homogeneous: its T counts that flow's energy as heat, and
#: its shear is no longer uniform. Measured with benchmarks/density_boxes.py (e = 0.7, φ = 0.1,
#: 250 strain units): boxes of 17.4 d and 21.9 d 1.5-2.0 % (T* within 2 % of Enskog–Grad),
#: 27.6 d 13 % along z (T* +23 %, in a flow v_x(z) along the flow, varying along the vorticity
#: direction); the dilute gas of the letter's figures well below 1 %.
FLOW_SHARE_MAX = 0.05


def secondary_flow(E, N: int, n_slabs: int, flags: list) -> tuple[bool | None, dict]:
    """Coherent flow in slabs of ~3 d along x, y, z over the steady samples.

    E: (n_samples, 10) from :func:`granshear.edmd.kernels.slab_flow`: per axis a and velocity
    component c, sum_slabs (sum V_c)^2 / n_slab (summed over c: E_a), and sum |V|^2. Uncorrelated velocities of zero total
    momentum give E_a = 3 T (n_slabs - 1) on average (each slab mean is noise), so the share of
    the kinetic energy in the slabs' mean flows is (E_a - 3 T (n_slabs - 1)) / sum |V|^2, with
    3 T = sum |V|^2 / N: ~0 in a uniform state (its index E_a / (3 T (n_slabs - 1)) ~1).
    Flags ``secondary_flow`` when the time-averaged share along y or z exceeds
    :data:`FLOW_SHARE_MAX` by more than two of its standard errors (:func:`mean_sem`: in a box of
    a few dozen particles the noise alone moves a sample's share by ~10 %); x, the flow
    direction, is reported, not used (modes varying along x are sheared away)."""
    if E.shape[0] < 20:
        return None, {}
    tot = E[:, 9:10]
    noise = tot / N * (n_slabs - 1)
    series = (E[:, :9].reshape(-1, 3, 3).sum(axis=2) - noise) / tot
    share, err = np.array([mean_sem(series[:, a], [], f"flow_share_{ax}")
                           for a, ax in enumerate("xyz")]).T
    index = (E[:, :9].reshape(-1, 3, 3).sum(axis=2) / noise).mean(axis=0)
    info = {"flow_share": dict(zip("xyz", map(float, share))),
            "flow_share_err": dict(zip("xyz", map(float, err))),
            "flow_index": dict(zip("xyz", map(float, index))),
            "flow_share_threshold": FLOW_SHARE_MAX, "n_slabs": int(n_slabs)}
    ok = bool((share - 2.0 * err)[1:].max() <= FLOW_SHARE_MAX)
    if not ok:
        flags.append("secondary_flow(" + ", ".join(f"share_{a}={v:.3f}" for a, v in
                                                   zip("xyz", share)) + ")")
    return ok, info


# ============================================================================ the engine's part
_STEADY_KEYS = drive.MEANS + ("P_xy_kinetic", "P_xy_collisional", "t_transient",
                              "n_collisions_steady")


def sample_series(S: np.ndarray, N: int, V: float) -> dict:
    """The per-sample series from the sample table S (rows: dt, then the kernel's accumulators)."""
    return {
        "dt": S[:, 0],
        "T": (S[:, 1 + K.A_KXX] + S[:, 1 + K.A_KYY] + S[:, 1 + K.A_KZZ]) / (3.0 * N * S[:, 0]),
        "Pk": S[:, 1 + np.array([K.A_KXX, K.A_KYY, K.A_KZZ, K.A_KXY])] / (V * S[:, :1]),
        "Pc": S[:, 1 + np.array([K.A_CXX, K.A_CYY, K.A_CZZ, K.A_CXY])] / (V * S[:, :1]),
        "n_coll": S[:, 1 + K.A_NCOLL],
        "n_above": S[:, 1 + K.A_NABOVE],
        "e_lost": S[:, 1 + K.A_ELOST],
    }


class ShearRun:
    """An EDMD shear run as a :mod:`granshear.drive` engine: one ``advance`` is one sample of
    duration ``sample_dt`` (exact time averages over it, plus the y profiles at its end)."""

    name = "edmd"
    min_samples = 10           # fewer: no averages (flagged too_few_samples)
    # with rel_error: no stop before the steady part spans this many relaxation times of T.
    # At e = 0.8, gamma_dot* = 0.02, 1 %, 64 seeds (benchmarks/bench_stop_rule.py) the stopped
    # runs' deviation / bar for T, eta is 1.29/1.17 with 20 (runs stopping at the first check 20
    # allows: 1.75/1.61), 1.09/0.97 with 30 at 15 % more samples, 1.03/0.91 with 50 at twice them
    min_steady_tau = 30.0
    idle_limit = 1000          # samples without a collision before the run is called stalled

    def __init__(self, law, N, cpp, phi, gamma_dot, T_init, T_grad, seed, budget, opt):
        self.law, self.n_particles, self.cpp, self.phi = law, N, cpp, phi
        self.gamma_dot, self.T_init, self.T_grad, self.seed = gamma_dot, T_init, T_grad, seed
        self.budget, self.opt = budget, opt
        self.sample_dt, self.n_bins = opt["sample_dt"], opt["n_bins"]
        self.flags: list[str] = []
        self.t0 = time.perf_counter()
        self.sys = System(N, phi=phi, gamma_dot=gamma_dot, e1=law.e1, e2=law.e2, T_init=T_init,
                          seed=seed, cell_size=opt["cell_size"], comoving=opt["comoving"],
                          cell_margin=opt["cell_margin"])
        self.V = self.sys.L ** 3
        # a box smaller than a mean free path is a Knudsen gas, not the uniform dilute state of
        # the theory (at φ = 0.01: N below ~30); the run goes on, but says so
        mfp = 1.0 / (math.sqrt(2.0) * math.pi * (6.0 * phi / math.pi) * chi_cs(phi))
        if self.sys.L < mfp:
            self.flags.append(f"box_smaller_than_mean_free_path(L={self.sys.L:.3g}, "
                              f"mfp={mfp:.3g})")
        desc = opt["progress_desc"] or (f"edmd e=({law.e1:g},{law.e2:g}) gd={gamma_dot:g} "
                                        f"N={N}")
        self.prog = Progress(budget, desc, unit="coll", log_every=opt["log_every"])
        cap = 1024
        self.S = np.zeros((cap, 16))        # per-sample: dt, acc[0:15]
        self.prof_c = np.zeros((cap, self.n_bins))
        self.prof_v = np.zeros((cap, self.n_bins))
        self.n_slabs = slab_bins(self.sys.L)
        self.slabs = np.zeros((cap, 3, self.n_slabs))   # per-sample slab counts along x, y, z
        # (written with self.flow by kernels.slab_flow)
        self.flow = np.zeros((cap, 10))     # per-sample slab mean-flow energies (slab_flow)
        self._vsum = np.zeros((3, self.n_slabs, 3))     # slab_flow's scratch space
        self.n_samples = 0
        self.idle = 0
        self.n_events = 0.0
        self.st = K.ST_TSTOP
        self.wall_seconds = math.nan

    @property
    def n_collisions(self) -> int:
        return self.sys.n_collisions

    def _count_events(self, a) -> None:
        self.n_events += a[K.A_NCOLL] + a[K.A_NCROSS] + a[K.A_NINVALID] + a[K.A_NSHIFT]

    def _grow(self) -> None:
        self.S = np.concatenate([self.S, np.zeros_like(self.S)])
        self.prof_c = np.concatenate([self.prof_c, np.zeros_like(self.prof_c)])
        self.prof_v = np.concatenate([self.prof_v, np.zeros_like(self.prof_v)])
        self.slabs = np.concatenate([self.slabs, np.zeros_like(self.slabs)])
        self.flow = np.concatenate([self.flow, np.zeros_like(self.flow)])

    def advance(self):
        """One sample; a sample the budget ends inside is dropped (``finish`` syncs the rest)."""
        sysm, N, dt = self.sys, self.n_particles, self.sample_dt
        if sysm.n_collisions >= self.budget:
            return drive.BUDGET
        self.st = sysm.advance(dt, self.budget - sysm.n_collisions)
        if self.st != K.ST_TSTOP:
            return drive.BUDGET
        sysm.sync(dt)
        a = sysm.read_acc()
        self._count_events(a)
        ns = self.n_samples
        if ns >= self.S.shape[0]:
            self._grow()
        self.S[ns, 0] = dt
        self.S[ns, 1:] = a[:15]
        K.y_profile(sysm.pos, sysm.vel, self.gamma_dot, sysm.L, self.n_bins, self.prof_c[ns],
                    self.prof_v[ns])
        K.slab_flow(sysm.pos, sysm.vel, self.gamma_dot, sysm.L, self.n_slabs, self.slabs[ns],
                    self._vsum, self.flow[ns])
        self.n_samples = ns = ns + 1
        Tcur = (a[K.A_KXX] + a[K.A_KYY] + a[K.A_KZZ]) / (3.0 * N * dt)
        self.prog.update(sysm.n_collisions, T=float(Tcur), t=float(sysm.time))
        self.idle = self.idle + 1 if a[K.A_NCOLL] == 0 else 0
        if self.idle >= self.idle_limit:
            return f"stalled:no_collisions_in_{self.idle_limit}_samples"
        if ns >= self.opt["max_samples"]:
            return f"stopped:max_samples={self.opt['max_samples']}"
        return None

    def finish(self) -> None:
        if self.st != K.ST_TSTOP:         # stopped inside a sample: bring all to its end
            self.sys.sync()
            self._count_events(self.sys.read_acc())
        self.wall_seconds = time.perf_counter() - self.t0

    # ------------------------------------------------------------------ checkpoints
    _NOT_STATE = ("sys", "prog", "law", "opt", "t0", "_vsum")   # objects, arguments, the wall
    # clock, scratch space

    def state(self) -> dict:
        """The run's whole state (its per-sample tables and counters, and every array and
        number of the System: positions, velocities, cells, calendar, clocks, accumulators)."""
        return {"run": ckpt.capture(self, skip=self._NOT_STATE),
                "system": ckpt.capture(self.sys, skip=("law",)),
                "wall_elapsed": time.perf_counter() - self.t0}

    def restore(self, state: dict) -> None:
        """Continue from ``state`` (of a run with the same arguments)."""
        ckpt.apply(self, state["run"], skip=self._NOT_STATE)
        ckpt.apply(self.sys, state["system"], skip=("law",))
        self.t0 = self.prog.t0 = time.perf_counter() - state["wall_elapsed"]

    def series(self) -> dict:
        return sample_series(self.S[:self.n_samples], self.n_particles, self.V)

    def analyse(self, flags: list) -> dict:
        return analyse(self.series(), self.n_particles, self.V, self.gamma_dot, flags,
                       e1=self.law.e1, e2=self.law.e2)

    # ------------------------------------------------------------------ the result, step by step
    def result(self, an: dict | None) -> ShearRunResult:
        series = self.series()
        res = drive.new_result("edmd", self.law, self.gamma_dot, self.phi, self.n_particles,
                               self.seed, self.T_init)
        res.n_collisions = self.sys.n_collisions
        res.wall_seconds = self.wall_seconds
        res.t_total = self.sys.time
        ex = self.run_info(res)
        flags = self.flags
        if an is None:
            flags.append(f"too_few_samples:{self.n_samples}")
            res.flags = flags + ["not_steady"]
            res.steady = False
            if self.n_samples:
                res.T = float(np.mean(series["T"]))
            res.extra = ex
            self.prog.close(T=res.T)
            return res
        drive.copy_means(res, an, _STEADY_KEYS)
        if self.gamma_dot == 0.0:
            res.eta = res.eta_err = math.nan
        res.steady = bool(an["steady"])
        if not res.steady:
            flags.append("not_steady")
        i0 = an["i0"]
        res.homogeneous, prof = homogeneity(self.prof_c[i0:self.n_samples],
                                            self.prof_v[i0:self.n_samples], self.n_particles,
                                            res.T, flags)
        uniform, prof["clustering"] = clustering(self.slabs[i0:self.n_samples],
                                                 self.n_particles, self.phi, flags)
        if uniform is False:
            res.homogeneous = False
        uniform, prof["secondary_flow"] = secondary_flow(self.flow[i0:self.n_samples],
                                                         self.n_particles, self.n_slabs, flags)
        if uniform is False:
            res.homogeneous = False
        ex.update(self.steady_info(an, series, res, prof))
        ex.update(self.references(an, res))
        if self.opt["keep_series"]:
            ex["series"] = {k: (v.tolist()) for k, v in series.items()}
        res.flags = flags
        res.extra = ex
        self.prog.close(T=res.T, collisions=res.n_collisions)
        return res

    def run_info(self, res) -> dict:
        """Parameters and bookkeeping of the run (whatever its analysis)."""
        law, sysm = self.law, self.sys
        ex = dict(e1=law.e1, e2=law.e2, gamma_dot=self.gamma_dot, n_particles=self.n_particles,
                  collisions_per_particle=self.cpp, phi=self.phi, T_init=self.T_init,
                  seed=self.seed,
                  rng="numpy default_rng(seed): positions (random sequential insertion), "
                      "then Maxwellian velocities",
                  box_L=sysm.L, n_cells_per_side=sysm.nc, cell_side=sysm.ell,
                  sample_dt=self.sample_dt, n_samples=self.n_samples,
                  strain_total=float(sysm.strain),
                  collisions_per_second=res.n_collisions / max(res.wall_seconds, 1e-12),
                  events_per_collision=self.n_events / max(res.n_collisions, 1))
        if self.T_grad is not None:
            ex["T_grad_init"] = self.T_grad
        return ex

    def steady_info(self, an, series, res, prof) -> dict:
        """The steady part's further averages, profiles and the measured balances."""
        gamma_dot, phi = self.gamma_dot, self.phi
        nd = self.n_particles / self.V
        return dict(
            i_transient=an["i0"], drift_z_T=an.get("drift_z_T", math.nan), profiles=prof,
            tau_relax_T=an["tau_relax_T"], tau_floor_samples=an["tau_floor_samples"],
            P_xy_kinetic_err=an["P_xy_kinetic_err"],
            P_xy_collisional_err=an["P_xy_collisional_err"],
            P_yy_minus_P_zz_kinetic=an["P_yy_minus_P_zz_kinetic"],
            P_yy_minus_P_zz_kinetic_err=an["P_yy_minus_P_zz_kinetic_err"],
            dT_total=an["dT_total"], dT_total_err=an["dT_total_err"],
            eta_kinetic=(-an["P_xy_kinetic"] / gamma_dot) if gamma_dot > 0 else math.nan,
            n_density=nd, chi_cs=chi_cs(phi),
            fraction_above_maxwell=math.exp(-1.0 / (4.0 * res.T)) if res.T > 0 else math.nan,
            collision_frequency_enskog=enskog_collision_frequency(res.T, phi) if res.T > 0
            else math.nan,
            zeta_balance=(-2.0 * gamma_dot * res.P_xy / (3.0 * nd * res.T)) if res.T > 0
            else math.nan,
            series_summary=dict(T_first=float(series["T"][0]), T_last=float(series["T"][-1]),
                                T_min=float(series["T"].min()),
                                T_max=float(series["T"].max())),
        )

    def references(self, an, res) -> dict:
        """The anisotropic-Gaussian collision statistics at the measured stress and Grad's theory
        at the measured T (Boltzmann and with the Enskog factor), with measured/theory ratios."""
        law, gamma_dot, phi = self.law, self.gamma_dot, self.phi
        nd = self.n_particles / self.V
        chi = chi_cs(phi)
        ex = {}
        pk = an["Pk_mean"] / nd
        theta = np.array([[pk[0], pk[3], 0.0], [pk[3], pk[1], 0.0], [0.0, 0.0, pk[2]]])
        fr_an, zr_an = anisotropic_gaussian(theta, law.e1, law.e2, law.v_c)
        ex["fraction_above_anisotropic_gaussian"] = fr_an
        ex["zeta_anisotropy_factor"] = zr_an
        if law.is_elastic or not res.T > 0:
            return ex
        try:
            ex["zeta_theory_at_T"] = float(theory.zeta(law.e1, law.e2, res.T, phi))
            ex["zeta_theory_at_T_chi"] = float(theory.zeta(law.e1, law.e2, res.T, phi, chi=chi))
            ex["zeta_anisotropic_gaussian_chi"] = ex["zeta_theory_at_T_chi"] * zr_an
            if gamma_dot > 0:
                measured = {q: getattr(res, q) for q in ("T", "T_err", "dT", "dT_err", "eta",
                                                         "eta_err")}
                for tag, c, sfx in (("grad", 1.0, ""), ("grad_chi", chi, "_chi")):
                    state, ratios = drive.grad_comparison(law.e1, law.e2, gamma_dot, phi,
                                                          measured, chi=c, suffix=sfx)
                    ex[tag] = dict(chi=c, **state)
                    ex.update(ratios)
        except (ImportError, RuntimeError, ValueError, FloatingPointError) as exc:
            ex["theory_error"] = repr(exc)
        return ex


# ============================================================================ public
def run_shear(e1, e2, gamma_dot, *, n_particles, collisions_per_particle, phi=0.01, T_init=None,
              seed=0, rel_error=None, checkpoint=None, checkpoint_every=ckpt.DEFAULT_EVERY,
              **extra) -> ShearRunResult:
    """Event-driven MD of N hard spheres under Lees–Edwards shear with the step restitution law.

    Parameters (reduced units m = d = v_c = 1, see :mod:`granshear`)
    ----------
    e1, e2 : restitution below / above v_c, each in (0, 1]
    gamma_dot : shear rate in [0, 1e6]
    n_particles : N in [2, 1e7] (and a box side >= 5 d)
    collisions_per_particle : the run makes N * collisions_per_particle collisions in total,
        transient included; the cap when ``rel_error`` is set
    phi : volume fraction in (0, 0.3]
    T_init : initial temperature of the Maxwellian peculiar velocities; None -> Grad's steady T
        at gamma_dot when unique, otherwise ValueError (choose a branch)
    seed : non-negative int; same seed -> same result bit for bit
    rel_error : None (run to the budget) or a number in (0, 1): stop once the relative one-sigma
        errors of T* and eta* (T* alone at gamma_dot = 0) are both at or below it
        (:class:`granshear.drive.ErrorTarget`, checked between samples); flag
        ``error_target_not_reached`` if the cap comes first
    checkpoint : None or a file path: the run's whole state is written there (atomically) every
        ``checkpoint_every`` seconds of wall time (default 300; 0: after every sample); a run
        started with the same arguments while the file exists resumes from it and gives the
        same result bit for bit (but its wall-clock fields); the finished run removes it. A
        file from other arguments or another version of the package is refused
        (:class:`granshear.checkpoint.CheckpointMismatch`). See :mod:`granshear.checkpoint`
    extra keywords: cell_size (target cell side in d), sample_dt (time per sample), n_bins (y
        profile bins), log_every (s), keep_series (put the per-sample series in extra),
        progress_desc, max_samples, comoving (cells that move with the flow: None = the
        System's default, True, False), cell_margin (System's cell_margin in d: None = its
        default)

    Raises InelasticCollapseError (a RuntimeError) when the event rate diverges.
    """
    drive.check_keywords(extra, _ALLOWED_EXTRA, "edmd.run_shear")
    rel_error = drive.check_rel_error(rel_error)
    law, N, cpp, phi, gamma_dot, T_init, seed, budget = check_args(
        e1, e2, gamma_dot, n_particles, collisions_per_particle, phi, T_init, seed)
    T_init, T_grad = start_temperature(law, gamma_dot, phi, T_init)
    opt = run_options(extra, N, T_init, phi)
    cp = ckpt.open_run(checkpoint, checkpoint_every, dict(
        engine="edmd", function="run_shear", e1=law.e1, e2=law.e2, gamma_dot=gamma_dot,
        n_particles=N, collisions_per_particle=cpp, phi=phi, T_init=T_init, seed=seed,
        rel_error=rel_error,
        options={k: v for k, v in opt.items() if k not in ("log_every", "progress_desc")}))
    engine = ShearRun(law, N, cpp, phi, gamma_dot, T_init, T_grad, seed, budget, opt)
    return drive.run(engine, rel_error, checkpoint=cp)


# ============================================================================ controlled runs
def rebuilt_at_rate(sysm: System, gamma_dot: float, cell_size=None) -> System:
    """A :class:`System` continuing the synced ``sysm`` at the shear rate ``gamma_dot``: the same
    positions and peculiar velocities (the lab velocities re-expressed with the new rate), the
    strain carried on, the collision count, clock and the inelastic-collapse watch kept. The
    event-driven dynamics continues exactly (every prediction is redone with the new rate) at the
    cost of one cell and calendar build. The cell and memory options the System was built with
    (co-moving cells, their tilt, the cell margin, ..., :attr:`System.build_options`) are kept;
    ``cell_size`` None: the default cells."""
    L = sysm.L
    pos = sysm.positions()
    vel = sysm.velocities()
    y = pos[:, 1] - L * np.floor(pos[:, 1] / L)
    vel[:, 0] += (gamma_dot - sysm.gamma_dot) * (y - K.FRAME * L)
    new = System(sysm.N, phi=sysm.phi, gamma_dot=gamma_dot, e1=sysm.law.e1, e2=sysm.law.e2,
                 seed=sysm.seed, cell_size=cell_size,
                 strain=(sysm.strain_periods, float(sysm.fp[K.F_F0])), positions=pos,
                 velocities=vel, **sysm.build_options)
    new.ip[K.I_NCOLL] = sysm.ip[K.I_NCOLL]
    new.t_epoch = sysm.t_epoch
    new.fp[K.F_TEPOCH] = new.t_epoch
    new.lastt[:] = sysm.lastt
    new.rapid[:] = sysm.rapid
    return new


class ControlledRun(ShearRun):
    """A :class:`ShearRun` whose shear rate a :mod:`granshear.control` object changes between
    samples (``set_shear_rate`` rebuilds the System, :func:`rebuilt_at_rate`); records the rate
    of every sample and the time the rebuilds took."""

    _NOT_STATE = ShearRun._NOT_STATE + ("control",)   # the controller saves itself

    def __init__(self, *args, control=None, **kw):
        super().__init__(*args, **kw)
        self.control = control
        self.gd = np.zeros(self.S.shape[0])
        self.n_rebuilds = 0
        self.rebuild_seconds = 0.0

    def _grow(self) -> None:
        super()._grow()
        self.gd = np.concatenate([self.gd, np.zeros_like(self.gd)])

    def advance(self):
        ns = self.n_samples
        g = self.gamma_dot
        stop = super().advance()
        if self.n_samples > ns:
            self.gd[ns] = g
        return stop

    @property
    def time(self) -> float:
        return float(self.sys.time)

    def samples_since(self, i: int):
        se = sample_series(self.S[i:self.n_samples], self.n_particles, self.V)
        return se["dt"], -(se["Pk"][:, 3] + se["Pc"][:, 3]), se["T"]

    def min_control_dt(self, T: float) -> float:
        """The shortest time between two rate changes: ``control_every`` collisions per particle
        (each change rebuilds the cells and the calendar, ~0.2-0.3 collisions per particle)."""
        # N * control_every collisions take 2 control_every / omega (two particles each)
        return 2.0 * self.opt.get("control_every", 1.0) / enskog_collision_frequency(
            max(T, 1e-300), self.phi)

    def set_shear_rate(self, gamma_dot: float) -> None:
        t0 = time.perf_counter()
        self.sys = rebuilt_at_rate(self.sys, float(gamma_dot), self.opt["cell_size"])
        self.rebuild_seconds += time.perf_counter() - t0
        self.n_rebuilds += 1
        self.gamma_dot = float(gamma_dot)

    def series(self) -> dict:
        se = super().series()
        se["gamma_dot"] = self.gd[:self.n_samples].copy()
        return se

    def analyse(self, flags: list) -> dict:
        se = self.series()
        an = analyse(se, self.n_particles, self.V, se["gamma_dot"], flags, e1=self.law.e1,
                     e2=self.law.e2)
        from granshear.control import gamma_dot_stats
        gamma_dot_stats(an, se["gamma_dot"], se["T"], flags)
        return an

    def result(self, an):
        if an is not None:
            self.gamma_dot = float(an["gamma_dot"])   # the references at the mean rate
        res = super().result(an)
        res.extra.update(n_rebuilds=self.n_rebuilds, rebuild_seconds=self.rebuild_seconds,
                         rebuild_fraction=self.rebuild_seconds / max(res.wall_seconds, 1e-12))
        return res


_STRESS_EXTRA = ("tau_nu", "gamma_dot_init", "control_every")


def run_stress(e1, e2, sigma, *, n_particles, collisions_per_particle, phi=0.01, T_init=None,
               seed=0, rel_error=None, checkpoint=None, checkpoint_every=ckpt.DEFAULT_EVERY,
               **extra):
    """EDMD at an imposed shear stress: the Lees–Edwards rate follows the feedback of
    :class:`granshear.control.StressController` so that −P_xy* holds at ``sigma``.

    Arguments as :func:`run_shear` with ``sigma`` (the target −P_xy*, in (0, 1e6]) in place of
    gamma_dot; T_init None -> Grad's T at stress sigma; the run starts at gamma_dot_init (None ->
    Grad's steady rate at T_init, i.e. on T_init's branch). Further keywords: tau_nu (the
    controller's time constant in units of 1/ν, default 2), gamma_dot_init, control_every (the
    fewest collisions per particle between two rate changes, default 1: each change rebuilds the
    System, :func:`rebuilt_at_rate`), and run_shear's. ``checkpoint``, ``checkpoint_every`` as
    for :func:`run_shear` (the controller's state is saved with the run's).
    Returns a :class:`granshear.control.StressRunResult`: ``gamma_dot`` and ``gamma_dot_err``
    the steady mean and error of the controlled rate, ``eta`` the mean of −P_xy/γ̇ per sample,
    extra["grad_at_sigma"] Grad's state at this stress with measured/theory ratios.
    """
    from granshear import control
    drive.check_keywords(extra, _ALLOWED_EXTRA + _STRESS_EXTRA, "edmd.run_stress")
    rel_error = drive.check_rel_error(rel_error)
    law = StepRestitution(e1, e2)
    phi = drive.check_range("phi", phi, 0.0, 0.3)
    T_init, gd0, _ = control.stress_start(law, sigma, phi, T_init, extra.pop("gamma_dot_init",
                                                                          None))
    tau_nu = extra.pop("tau_nu", 2.0)
    ctrl = control.StressController(sigma, law.e1, law.e2, phi, tau_nu=tau_nu)
    law, N, cpp, phi, gd0, T_init, seed, budget = check_args(
        e1, e2, gd0, n_particles, collisions_per_particle, phi, T_init, seed)
    extra.setdefault("progress_desc", f"edmd stress e=({law.e1:g},{law.e2:g}) sigma={sigma:g} "
                                      f"N={N}")
    control_every = drive.check_range("control_every", extra.pop("control_every", 1.0), 0.0,
                                      1e6)
    opt = run_options(extra, N, T_init, phi)
    opt["control_every"] = control_every
    cp = ckpt.open_run(checkpoint, checkpoint_every, dict(
        engine="edmd", function="run_stress", e1=law.e1, e2=law.e2, sigma=ctrl.sigma,
        tau_nu=ctrl.tau_nu, gamma_dot_init=gd0, n_particles=N, collisions_per_particle=cpp,
        phi=phi, T_init=T_init, seed=seed, rel_error=rel_error,
        options={k: v for k, v in opt.items() if k not in ("log_every", "progress_desc")}))
    engine = ControlledRun(law, N, cpp, phi, gd0, T_init, None, seed, budget, opt, control=ctrl)
    res = drive.run(engine, rel_error, ctrl, checkpoint=cp)
    an = engine.analyse([]) if engine.n_samples >= engine.min_samples else None
    return control.as_stress_result(res, an, ctrl, engine.gd[:engine.n_samples], phi,
                                    chi_cs(phi))


_RAMP_EXTRA = ("window",)


def run_ramp(e1, e2, rate, *, gamma_dot_min, gamma_dot_max, n_particles, kind="log",
             t_settle=1000.0, step=1e-3, collisions_per_particle=None, phi=0.01, T_init=None,
             seed=0, **extra):
    """EDMD under a shear-rate ramp up and back down (:class:`granshear.control.RampProtocol`:
    ``t_settle`` at gamma_dot_min, then up to gamma_dot_max and back at d ln γ̇/dt = ``rate``
    (``kind="log"``) or dγ̇/dt (``"linear"``), the rate reset every ``step`` in ln γ̇).

    T_init None -> Grad's lower-branch T at gamma_dot_min. ``collisions_per_particle``: the cap
    (None: 1.5x the collisions of the ramp on Grad's hottest state in the range; a run that hits
    it is flagged ramp_incomplete). Keywords: run_shear's (sample_dt, n_bins, ...) and
    ``window`` (ln γ̇ width of the loop's blocks, 0.005). Returns a
    :class:`granshear.control.RampResult` (loop per sample and block-averaged, jump shear rates,
    the theory's ramp at the same rate).
    """
    from granshear import control
    drive.check_keywords(extra, _ALLOWED_EXTRA + _RAMP_EXTRA, "edmd.run_ramp")
    window = drive.check_range("window", extra.pop("window", 0.005), 0.0, 1.0)
    law = StepRestitution(e1, e2)
    phi = drive.check_range("phi", phi, 0.0, 0.3)
    proto, T_init, T_jump = control.ramp_start(law.e1, law.e2, rate, kind, gamma_dot_min,
                                               gamma_dot_max, phi, T_init, t_settle, step)
    if collisions_per_particle is None:
        collisions_per_particle = control.ramp_cap(law.e1, law.e2, proto, phi, chi_cs(phi))
    law, N, cpp, phi, gd0, T_init, seed, budget = check_args(
        e1, e2, proto.gamma_dot_at(0.0), n_particles, collisions_per_particle, phi, T_init, seed)
    extra.setdefault("progress_desc", f"edmd ramp e=({law.e1:g},{law.e2:g}) rate={rate:g} N={N}")
    opt = run_options(extra, N, T_init, phi)
    engine = ControlledRun(law, N, cpp, phi, gd0, T_init, None, seed, budget, opt, control=proto)
    sampling = drive.sample(engine, None, proto)
    se = engine.series()
    t = np.cumsum(se["dt"])
    Pxy = se["Pk"][:, 3] + se["Pc"][:, 3]
    flags = list(engine.flags)
    if sampling.stop != control.RAMP_COMPLETE:
        flags.append(f"stopped:{sampling.stop}")
    return control.make_ramp_result(
        "edmd", law.e1, law.e2, proto, N, seed, t, se["dt"], se["gamma_dot"], se["T"],
        -Pxy / se["gamma_dot"], T_jump, phi, engine.n_collisions, engine.wall_seconds, flags,
        dict(n_rebuilds=engine.n_rebuilds, rebuild_seconds=engine.rebuild_seconds,
             T_init=T_init, collisions_per_particle_cap=cpp, sample_dt=engine.sample_dt,
             box_L=engine.sys.L), window)
