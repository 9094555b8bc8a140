"""EDMD at the extremes of its range: each case gives a correct result or a clear flag / error,
never a hang (every run is in a forked child with a timeout) and never a silent NaN or a transient
silently reported as steady.

Unmarked tests take ~20 s in total on one core; the ``slow`` ones (``pytest -m slow``) ~2 min.
The same cases, larger, are in benchmarks/extremes_edmd.py.

Bands (relative), justified in benchmarks/extremes_edmd.py:
* against Grad with chi near e = 1: 3% (Grad ~ Navier-Stokes at gamma_dot/nu ~ 0.03) + 3 sigma_eff;
* against DSMC with chi = chi_CS: 7% (Enskog collisional transfer at phi = 0.01 raises eta and
  T by ~3-5%) + 3 sigma_eff;
  sigma_eff = max(reported error, sqrt(2/(3N)) sqrt(2 tau / cpp_steady)), tau = 1/(1-e^2): the
  temperature mode of N particles relaxes over tau collisions per particle, so block errors of
  short near-elastic runs are not trusted.
"""
from __future__ import annotations

import math
import multiprocessing as mp
import traceback

import numpy as np
import pytest

from granshear import theory
from granshear.edmd import InelasticCollapseError, System, chi_cs, run_shear

PHI = 0.01


# ----------------------------------------------------------------------------- harness
def _child(fn, kw, conn):
    try:
        conn.send(("ok", fn(**kw)))
    except BaseException as exc:  # noqa: BLE001
        conn.send(("exc", (type(exc).__name__, str(exc), traceback.format_exc(limit=3))))
    finally:
        conn.close()


def in_child(fn, timeout=120, **kw):
    """Run fn(**kw) in a forked child; return its value, re-raise its exception, fail on hang."""
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    p = ctx.Process(target=_child, args=(fn, kw, child))
    p.start()
    child.close()
    if not parent.poll(timeout):
        p.kill()
        p.join()
        pytest.fail(f"{fn.__name__}({kw}) did not finish within {timeout} s (hang)")
    status, val = parent.recv()
    p.join(10)
    if status == "exc":
        name, msg, tb = val
        exc_type = {"InelasticCollapseError": InelasticCollapseError,
                    "ValueError": ValueError}.get(name, RuntimeError)
        raise exc_type(f"{msg}\n[child traceback]\n{tb}")
    return val


def _md(e1, e2, gamma_dot, N, cpp, T_init=None, seed=0):
    r = run_shear(e1, e2, gamma_dot, n_particles=N, collisions_per_particle=cpp, phi=PHI,
                  T_init=T_init, seed=seed, log_every=1e9)
    x = r.extra
    return dict(T=r.T, T_err=r.T_err, eta=r.eta, eta_err=r.eta_err, steady=bool(r.steady),
                homogeneous=r.homogeneous, flags=list(r.flags), N=r.n_particles,
                n_collisions=r.n_collisions, n_collisions_steady=r.n_collisions_steady,
                zeta=r.zeta, zeta_err=r.zeta_err, zeta_balance=x.get("zeta_balance"),
                ratio_T_chi=x.get("ratio_T_chi"), ratio_eta_chi=x.get("ratio_eta_chi"))


def md(*a, timeout=120, **kw):
    names = ("e1", "e2", "gamma_dot", "N", "cpp")
    return in_child(_md, timeout=timeout, **dict(zip(names, a)), **kw)


def _dsmc(e1, e2, gamma_dot, N, cpp):
    from granshear import dsmc
    r = dsmc.run_shear(e1, e2, gamma_dot, n_particles=N, collisions_per_particle=cpp, phi=PHI,
                       chi=chi_cs(PHI), log_every=1e9)
    return dict(T=r.T, T_err=r.T_err, eta=r.eta, eta_err=r.eta_err, steady=bool(r.steady))


def slow_mode_floor(r, e):
    cpp_st = max(r["n_collisions_steady"] / r["N"], 1.0)
    tau = 1.0 / (1.0 - min(e, 0.9999) ** 2)
    return math.sqrt(2.0 / (3.0 * r["N"])) * math.sqrt(min(1.0, 2.0 * tau / cpp_st))


def assert_no_silent_nan(r):
    finite = np.isfinite(r["T"]) and np.isfinite(r["eta"])
    if not finite:
        assert not r["steady"] and r["flags"], f"NaN result without a flag: {r}"


def assert_steady_means_within(r, checks):
    """The core invariant: a run reported steady (and homogeneous) must be right."""
    assert_no_silent_nan(r)
    if not r["steady"]:
        assert "not_steady" in r["flags"], r["flags"]
        return "flagged"
    if r["homogeneous"] is False:
        assert any(f.startswith("inhomogeneous") for f in r["flags"]), r["flags"]
        return "inhomogeneous"
    for name, dev, band in checks:
        assert abs(dev) <= band, (f"steady run outside its physical band: {name} = {dev:+.2%} "
                                  f"(band {band:.2%}); flags {r['flags']}")
    return "ok"


def grad_checks(r, e, model=0.03):
    fl = slow_mode_floor(r, e)
    return [("T/Grad_chi", r["ratio_T_chi"] - 1, model + 3 * max(r["T_err"] / r["T"], fl)),
            ("eta/Grad_chi", r["ratio_eta_chi"] - 1,
             2 * model + 3 * max(r["eta_err"] / r["eta"], fl))]


def dsmc_checks(r, ref, e, band=0.07):
    fl = slow_mode_floor(r, e)
    out = []
    for q in ("T", "eta"):
        sig = math.hypot(max(r[q + "_err"] / r[q], fl), ref[q + "_err"] / ref[q])
        out.append((f"{q}/DSMC_chi", r[q] / ref[q] - 1, band + 3 * sig))
    return out


T999 = float(theory.temperatures_at(0.999, 0.999, 0.02, PHI)[0])


# ----------------------------------------------------------------------------- e -> 1
@pytest.mark.parametrize("cpp", [300, 1000])
def test_near_elastic_cold_start_is_not_reported_steady(cpp):
    """e = 0.999 from T_grad/4: heating takes ~1/(1-e^2) ~ 500+ collisions per particle; a run
    this short is a transient and must say so."""
    r = md(0.999, 0.999, 0.02, 250, cpp, T_init=T999 / 4)
    assert np.isfinite(r["T"])
    assert r["T"] < 0.9 * T999            # still heating: a transient
    assert not r["steady"] and "not_steady" in r["flags"], r["flags"]


def test_near_elastic_from_grad_steady_or_flagged():
    r = md(0.999, 0.999, 0.02, 250, 1500)
    assert_steady_means_within(r, grad_checks(r, 0.999))


@pytest.mark.slow
@pytest.mark.parametrize("e1", [0.999, 0.8])
def test_near_elastic_long_agrees_with_boltzmann(e1):
    """(0.999, 0.999) and (0.8, 0.999) at gamma_dot = 0.02 (T ~ 27: collisions below v_c carry
    ~1e-3 of the loss, so both are constant-e = 0.999 physics), against DSMC with chi.

    The reference is the Boltzmann equation (DSMC), not Grad. Measured 2026-12-15 for (0.8, 0.999),
    N = 500, 4000 collisions per particle, seeds 0-5, with the engine before and after the
    calendar/scan changes (same distribution): MD/Grad_chi - 1 = +5.6 +- 0.7 % (T) and +8.6 +- 1.0 %
    (eta, range +4.9 ... +12.7 %), while DSMC/Grad_chi - 1 = +1 ... +2 % (T) and +2 ... +4 % (eta;
    4 runs, N = 2000-10^4; at N = 2000 DSMC is itself not steady within 4000 collisions per
    particle, hence N = 5000). Grad is right for the Boltzmann equation here; the MD's excess is MD
    physics at phi = 0.01 and not a finite-N effect (N = 500, 1000, 2000, 4000, 3 seeds each:
    +3.7 ... +8.4 % in T, no trend in N); collisional transfer, which Grad and DSMC leave out, is
    1.7 % of P_xy. The former Grad band (3 % / 6 % + 3 sigma) failed for 1 of the 11 runs (eta
    +12.7 % against a 12.5 % band).
    """
    ref = in_child(_dsmc, e1=e1, e2=0.999, gamma_dot=0.02, N=5000, cpp=4000, timeout=300)
    assert ref["steady"]
    # 4000 collisions per particle are ~8 relaxation times (1/(1 - e^2) ~ 500): some runs are
    # flagged not steady (measured for (0.999, 0.999), seeds 0-21: 1 of 22 without cell margins,
    # 4 of 22 with, drift z 4.0-4.5; mean T 27.26 +- 0.15 and 27.15 +- 0.11, the same gas). Every
    # run that says steady must be right, and one of three seeds must say so.
    outcomes = []
    for seed in (0, 1, 2):
        r = md(e1, 0.999, 0.02, 500, 4000, seed=seed, timeout=300)
        outcomes.append(assert_steady_means_within(r, dsmc_checks(r, ref, 0.999)))
        if outcomes[-1] == "ok":
            break
    assert outcomes[-1] == "ok", outcomes


# ----------------------------------------------------------------------------- strong dissipation
def test_strong_dissipation_e05_matches_dsmc_or_is_flagged():
    ref = in_child(_dsmc, e1=0.5, e2=0.5, gamma_dot=0.02, N=2000, cpp=500)
    assert ref["steady"]
    try:
        r = md(0.5, 0.5, 0.02, 250, 500)
    except InelasticCollapseError as exc:
        assert "inelastic collapse" in str(exc)
        return
    assert_steady_means_within(r, dsmc_checks(r, ref, 0.5))
    # energy balance: shear work = collisional loss
    assert abs(r["zeta"] / r["zeta_balance"] - 1) < 0.02


@pytest.mark.parametrize("e", [0.2, 0.1])
def test_very_strong_dissipation_result_or_collapse_error(e):
    try:
        r = md(e, e, 0.02, 250, 300)
    except InelasticCollapseError as exc:
        assert "inelastic collapse" in str(exc) and "particle" in str(exc)
        return
    assert_no_silent_nan(r)
    if r["steady"]:
        assert abs(r["zeta"] / r["zeta_balance"] - 1) < 0.05


@pytest.mark.slow
def test_strong_dissipation_large_box_homogeneous_or_flagged():
    """N = 10^4 at e = 0.5: L ~ 80 d ~ 7 mean free paths, where the homogeneous shear flow can go
    unstable (clustering): either homogeneous and right, or flagged."""
    ref = in_child(_dsmc, e1=0.5, e2=0.5, gamma_dot=0.02, N=4000, cpp=1000)
    r = md(0.5, 0.5, 0.02, 10_000, 100, timeout=300)
    assert_steady_means_within(r, dsmc_checks(r, ref, 0.5))


# ----------------------------------------------------------------------------- gamma_dot grid ends
@pytest.mark.parametrize("e1,e2,gd", [(0.99, 0.80, 0.001), (0.99, 0.80, 0.1),
                                      (0.80, 0.95, 0.003), (0.80, 0.95, 0.1)])
def test_gamma_dot_grid_extremes(e1, e2, gd):
    """Lowest and highest gamma_dot* of the config md grids, against DSMC with chi."""
    ref = in_child(_dsmc, e1=e1, e2=e2, gamma_dot=gd, N=1000, cpp=3000 if gd < 0.01 else 1000)
    r = md(e1, e2, gd, 250, 300)
    assert_steady_means_within(r, dsmc_checks(r, ref, max(e1, e2)))


# ----------------------------------------------------------------------------- strain, clock
def _free_stream(strain, chunk):
    L = 20.0
    gd = 1.0
    pos = np.array([[1.0, 0.6, 2.0], [5.0, 1.1, 7.0], [9.0, 1.7, 12.0], [13.0, 2.3, 17.0]])
    vel = np.zeros_like(pos)
    u = gd * (pos[:, 1] - 0.5 * L)          # the flow (mid-plane at rest, kernels.FRAME)
    vel[:, 0] = u
    s = System(4, gamma_dot=gd, e1=1.0, e2=1.0, box=L, positions=pos, velocities=vel,
               cell_size=4.0)
    if chunk is None:
        s.run(t=strain / gd)
    else:
        for _ in range(int(round(strain / gd / chunk))):
            s.run(t=chunk)
    p = s.positions()
    xexp = np.mod(pos[:, 0] + u * s.time, L)
    dx = np.abs(p[:, 0] - xexp)
    return dict(strain=s.strain, offset=s.offset, L=L, n_coll=s.n_collisions, p=p,
                max_dx=float(np.minimum(dx, L - dx).max()),
                max_dv=float(np.abs(s.velocities() - vel).max()),
                max_dyz=float(np.abs(p[:, 1:] - pos[:, 1:]).max()))


def _check_free_stream(o, S, tol):
    assert abs(o["strain"] - S) <= 1e-9 * S
    assert 0.0 <= o["offset"] < o["L"]
    assert np.isfinite(o["p"]).all() and (o["p"] >= 0).all() and (o["p"] < o["L"]).all()
    assert o["n_coll"] == 0 and o["max_dv"] == 0.0 and o["max_dyz"] == 0.0
    assert o["max_dx"] < tol, o["max_dx"]


@pytest.mark.parametrize("chunk,tol", [(None, 1e-4), (100.0, 1e-8)])
def test_free_streaming_strain_1e5(chunk, tol):
    """No collisions possible: x must follow x0 + u(y) t exactly (mod L), velocities must
    not change, the LE offset stays in [0, L). One long epoch loses clock precision (~1e-7 at
    t = 1e5), chunked epochs do not."""
    _check_free_stream(in_child(_free_stream, strain=1e5, chunk=chunk), 1e5, tol)


@pytest.mark.slow
@pytest.mark.parametrize("chunk,tol", [(None, 1e-3), (100.0, 1e-6)])
def test_free_streaming_strain_1e7(chunk, tol):
    _check_free_stream(in_child(_free_stream, timeout=300, strain=1e7, chunk=chunk), 1e7, tol)


def _strain_equiv():
    kw = dict(gamma_dot=0.02, e1=0.8, e2=0.99, T_init=0.1, seed=5)
    a = System(250, strain=0.25, **kw)
    b = System(250, strain=(10 ** 7, 0.25), **kw)
    c = System(250, strain=1e7 + 0.25, **kw)
    offs = []
    for s in (a, b, c):
        for _ in range(20):
            s.run(n_collisions=1000)
            offs.append((s.offset, s.L))
    same = [np.array_equal(a.positions(), s.positions())
            and np.array_equal(a.velocities(), s.velocities()) for s in (b, c)]
    return dict(same=same, offs=offs, strains=(a.strain, b.strain, c.strain))


def test_huge_initial_strain_is_bookkeeping_only():
    o = in_child(_strain_equiv)
    assert o["same"] == [True, True]
    assert all(0.0 <= d < L for d, L in o["offs"])
    assert abs(o["strains"][1] - 1e7 - o["strains"][0]) < 1e-6


def _elastic(N, n_coll):
    s = System(N, phi=PHI, gamma_dot=0.0, e1=1.0, e2=1.0, T_init=1.0, seed=3)
    E0, P0 = s.kinetic_energy(), s.momentum()
    s.run(n_collisions=n_coll)
    return dict(dE=abs(s.kinetic_energy() / E0 - 1), dP=float(np.abs(s.momentum() - P0).max()),
                dmin=s.min_distance(), n=s.n_collisions)


@pytest.mark.parametrize("n_coll", [200_000, pytest.param(5_000_000, marks=pytest.mark.slow)])
def test_elastic_long_run_conserves_energy_momentum(n_coll):
    o = in_child(_elastic, timeout=600, N=1000, n_coll=n_coll)
    assert o["n"] == n_coll
    assert o["dE"] < 1e-9 and o["dP"] < 1e-8
    assert o["dmin"] > 1.0 - 1e-9


@pytest.mark.slow
def test_long_sheared_run_energy_balance_and_stable_T():
    """2e6 collisions at (0.8, 0.8), gamma_dot = 0.02: shear work = loss; T stable."""
    r = md(0.8, 0.8, 0.02, 1000, 2000, timeout=300)
    assert r["steady"] and r["homogeneous"]
    assert abs(r["zeta"] / r["zeta_balance"] - 1) < 0.01 + 3 * r["zeta_err"] / r["zeta"]
    assert r["T_err"] / r["T"] < 0.01


# ----------------------------------------------------------------------------- N range
def test_too_few_particles_is_a_clear_error():
    with pytest.raises(ValueError, match=r"n_particles must be >= 3 at phi=0.01"):
        run_shear(0.8, 0.8, 0.02, n_particles=2, collisions_per_particle=10)


@pytest.mark.parametrize("N", [3, 10, 100])
def test_small_N_finite_or_flagged(N):
    r = md(0.8, 0.8, 0.02, N, 300)
    assert_no_silent_nan(r)
    if N >= 100:   # L >= 1.5 mean free paths: the dilute-gas state; smaller boxes are Knudsen gases
        assert_steady_means_within(r, [("T/(0.953 Grad_chi)", r["ratio_T_chi"] / 0.953 - 1,
                                        0.10)])


@pytest.mark.parametrize("cpp", [1, 2])
def test_too_short_run_is_flagged(cpp):
    r = md(0.8, 0.8, 0.02, 250, cpp)
    assert not r["steady"] and any("too_few_samples" in f for f in r["flags"])


@pytest.mark.slow
def test_N_1e5_short_run():
    r = md(0.8, 0.8, 0.02, 100_000, 10, timeout=300)
    assert_no_silent_nan(r)
    assert_steady_means_within(r, [("T/(0.953 Grad_chi)", r["ratio_T_chi"] / 0.953 - 1, 0.05)])


# Found by this file (formerly a strict xfail): System.run's chunk length was 1/ν(T), unbounded as
# T -> 0, so a cold sheared system ran one epoch whose clock grew to strain/γ̇ and x drifted by
# 1.4e-7 d at t = 1e5. Chunks are now capped at ten box-crossing times (System.chunk_dt).
def test_cold_sheared_run_keeps_clock_precision():
    o = in_child(_free_stream, strain=1e5, chunk=None)
    assert o["max_dx"] < 1e-8, o["max_dx"]


def test_box_smaller_than_mean_free_path_is_flagged():
    """N = 10 at φ = 0.01: L = 8.1 d < λ = 11.5 d, a Knudsen gas, 20–50 % off the dilute state."""
    from granshear import edmd

    r = edmd.run_shear(0.8, 0.8, 0.02, n_particles=10, collisions_per_particle=50, seed=1)
    assert any(f.startswith("box_smaller_than_mean_free_path") for f in r.flags), r.flags
    r = edmd.run_shear(0.8, 0.8, 0.02, n_particles=100, collisions_per_particle=20, seed=1)
    assert not any(f.startswith("box_smaller") for f in r.flags), r.flags
