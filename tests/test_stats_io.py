"""Block averages, steady-state detection, atomic writes and provenance."""
import json
import math
import os

import numpy as np
import pandas as pd
import pytest

from granshear import io, stats


def _ar1(n, rho, rng):
    x = np.empty(n)
    x[0] = rng.standard_normal()
    for i in range(1, n):
        x[i] = rho * x[i - 1] + np.sqrt(1 - rho * rho) * rng.standard_normal()
    return x


def test_block_sem_of_white_noise():
    rng = np.random.default_rng(1)
    sems = [stats.block_average(rng.standard_normal(4000), 20).sem for _ in range(200)]
    assert np.mean(sems) == pytest.approx(1 / np.sqrt(4000), rel=0.05)


def test_blocking_recovers_correlated_error():
    """AR(1) with ρ = 0.9: the true SEM is √((1+ρ)/(1−ρ)/n); naive SEM underestimates it 4.4×."""
    rng = np.random.default_rng(2)
    n, rho = 2**15, 0.9
    true = np.sqrt((1 + rho) / (1 - rho) / n)
    est = [stats.blocking_sem(_ar1(n, rho, rng)) for _ in range(20)]
    vals = np.array([e[0] for e in est])
    assert np.mean(vals) == pytest.approx(true, rel=0.15)
    assert all(conv for _, conv in est)


def test_mean_sem_short_correlated_run_is_honest():
    """A run only ~20 relaxation times long (AR(1), ρ = 0.99, τ_int = 99.5 samples, n = 2000): blocking
    finds no plateau. With the relaxation time as the floor (slow observable) the error bar is honest
    in the median over seeds; without it (20 blocks of 100 samples ~ τ) it is ~0.6 of the truth."""
    rho, n = 0.99, 2000
    tau = (1 + rho) / (2 * (1 - rho))
    true = np.sqrt(2 * tau / n)
    rng = np.random.default_rng(5)
    with_floor, without = [], []
    for _ in range(40):
        x = _ar1(n, rho, rng)
        flags = []
        m, s = stats.mean_sem(x, flags, "T", tau_floor=tau, slow=True)
        assert m == pytest.approx(np.mean(x))
        assert flags == ["error_not_converged:T"]
        with_floor.append(s / true)
        without.append(stats.mean_sem(x, [], "T")[1] / true)
    assert 0.8 < np.median(with_floor) < 1.25
    assert np.median(without) < 0.7


def test_mean_sem_following_a_slow_variable_is_honest():
    """x = 2 y + fast noise, y slow (AR(1), ρ = 0.99, n = 2000 ~ 20 τ): regression on y plus the
    residual's error is honest in the median; long blocks alone underestimate, the σ√(2τ/n)
    bound (all variance treated as slow) overestimates (measured: 0.99, 0.71, 2.6)."""
    rho, n = 0.99, 2000
    tau = (1 + rho) / (2 * (1 - rho))
    true = np.sqrt(4 * 2 * tau / n + 25 / n)
    rng = np.random.default_rng(7)
    follow, blocks, bound = [], [], []
    for _ in range(40):
        y = _ar1(n, rho, rng)
        x = 2 * y + 5 * rng.standard_normal(n)
        ey = stats.mean_sem(y, [], "T", tau, slow=True)[1]
        m, e = stats.mean_sem_following(x, y, ey, [], "eta", tau)
        assert m == pytest.approx(np.mean(x))
        follow.append(e / true)
        blocks.append(stats.mean_sem(x, [], "eta", tau)[1] / true)
        bound.append(stats.mean_sem(x, [], "eta", tau, slow=True)[1] / true)
    assert 0.8 < np.median(follow) < 1.25
    assert np.median(blocks) < 0.85 and np.median(bound) > 1.5
    with pytest.raises(ValueError, match="shape"):
        stats.mean_sem_following(np.ones(40), np.ones(41), 0.1, [], "eta")


def test_mean_sem_few_samples_flagged():
    flags = []
    m, s = stats.mean_sem(np.arange(10.0), flags, "eta")
    assert m == 4.5 and np.isfinite(s) and flags == ["too_few_samples:eta"]
    flags = []
    assert np.isnan(stats.mean_sem([1.0, 2.0], flags, "eta")[1]) and flags


def test_ratio_sem_is_ratio_of_sums():
    num = np.array([1.0, 2.0, 3.0] * 20)
    den = np.array([1.0, 1.0, 2.0] * 20)
    r, e = stats.ratio_sem(num, den, [], "rate")
    assert r == pytest.approx(6.0 / 4.0) and e >= 0


def test_relaxation_floor_is_grads_slowest_eigenvalue():
    """τ = theory.relaxation_time at this T scaled by ζ_theory/ζ_measured; s reported as before."""
    from granshear import theory
    zeta = 1.03 * float(theory.zeta(0.8, 0.8, 1.3))
    floor, tau, s = stats.relaxation_floor(0.8, 0.8, 1.3, zeta, 0.5)
    want = float(theory.relaxation_time(0.8, 0.8, 1.3)) / 1.03
    assert tau == pytest.approx(want, rel=1e-12) and floor == pytest.approx(want / 0.5)
    assert s == pytest.approx(0.5)
    # at e = 0.8 the eigenvalue is ~1.28x the energy-balance estimate 1/(2 s zeta) = 1/zeta
    assert 1.2 < tau * zeta < 1.35
    # the EDMD passes its phi and chi: the same time at the same measured zeta
    z2 = float(theory.zeta(0.8, 0.99, 0.62, 0.01, chi=1.03))
    _, tau2, _ = stats.relaxation_floor(0.8, 0.99, 0.62, z2, 1.0, phi=0.01, chi=1.03)
    assert tau2 == pytest.approx(float(theory.relaxation_time(0.8, 0.99, 0.62, chi=1.03)))


def test_relaxation_floor_unstable_and_elastic_fall_back():
    """On the unstable middle branch the eigenvalue is a growth time (negative): 1/(2 s ζ) with s
    floored at 0.05; elastic: no cooling, the minimal floor."""
    from granshear import theory
    T_mid = 0.3                                    # (0.8, 0.99): between the folds' temperatures
    assert float(theory.relaxation_time(0.8, 0.99, T_mid)) < 0
    floor, tau, s = stats.relaxation_floor(0.8, 0.99, T_mid, 0.2, 0.5)
    assert s == 0.05 and tau == pytest.approx(1 / (2 * 0.05 * 0.2))
    assert stats.relaxation_floor(1.0, 1.0, 1.0, 0.0, 0.5)[0] == 0.5     # elastic: no cooling
    assert stats.relaxation_floor(0.8, 0.8, 1.0, float("nan"), 0.5)[0] == 0.5


def test_relaxation_floor_makes_short_run_bars_honest():
    """T of a run at e = 0.8 relaxes with Grad's slowest eigenvalue at the run's T (measured in
    DSMC and EDMD, benchmarks/bench_relaxation.py: integrated autocorrelation time 0.81-1.05 of
    it). A steady part of 10 such times (AR(1), 400 runs): blocking finds no plateau and the
    floor sets the bar. With this floor the mean squared bar is the exact variance of the mean
    within 10 %; the energy-balance floor 1/(2 s ζ) = 1/ζ makes it ~25 % small."""
    import math
    from granshear import theory
    T, dt = 1.3, 0.5
    zeta = 1.03 * float(theory.zeta(0.8, 0.8, T))
    floor, tau, _ = stats.relaxation_floor(0.8, 0.8, T, zeta, dt)
    rho = math.exp(-1.0 / floor)                   # the true correlation time, in samples
    n, K = int(10 * floor), 400
    X, var_true = _ar1_runs(rho, n, K, seed=11)

    def bar2(fl):
        return np.mean([stats.mean_sem(x, [], "T", fl, slow=True)[1] ** 2 for x in X]) / var_true

    assert 0.9 < bar2(floor) < 1.15
    assert bar2(1.0 / zeta / dt) < 0.82           # the former floor: too small


def test_temperature_bar_is_honest_where_blocking_finds_an_early_plateau():
    """T sampled once per relaxation time over a steady part of 150 of them (a short stopped run:
    AR(1), τ = 1 sample, 400 runs). Blocking reaches a plateau on ~98 % of them, too early: its
    mean bar² is ~0.78 of the exact variance of the mean. The error rule of T (steady_means, the
    relaxation bound applied always) gives 1.04-1.09 (seeds 12-14; the max with Sokal's τ_int
    errs on the safe side)."""
    import math
    tau_s, n, K = 1.0, 150, 400
    rho = math.exp(-1.0 / tau_s)
    X, var_true = _ar1_runs(rho, n, K, seed=12)
    converged = sum(not _flags_of(x, tau_s) for x in X) / K
    rule = np.mean([stats.steady_means([], x, [], tau_s)["T_err"] ** 2 for x in X]) / var_true
    blocking = np.mean([stats.mean_sem(x, [], "T", tau_s, slow=True)[1] ** 2
                        for x in X]) / var_true
    assert converged > 0.5
    assert blocking < 0.85
    assert 0.92 < rule < 1.15


def _ar1_runs(rho, n, K, seed):
    """K stationary AR(1) series of n unit-variance samples with lag-1 correlation rho, and the
    exact variance of their mean."""
    k = np.arange(1, n)
    var_true = (1 + 2 * np.sum((1 - k / n) * rho ** k)) / n
    rng = np.random.default_rng(seed)
    X = np.empty((K, n))
    X[:, 0] = rng.standard_normal(K)
    z = math.sqrt(1 - rho * rho) * rng.standard_normal((K, n))
    for i in range(1, n):
        X[:, i] = rho * X[:, i - 1] + z[:, i]
    return X, var_true


def _flags_of(x, tau_s):
    flags = []
    stats.mean_sem(x, flags, "T", tau_s, slow=True)
    return flags


def test_mean_sem_at_a_diverging_relaxation_time_stays_finite():
    """At a fold of the S-shape τ diverges (here ~1e17): the bar is at most ~√2 x the spread."""
    from granshear.sshape import fold_points
    fold = fold_points(0.8, 0.99)[1]
    floor, tau, _ = stats.relaxation_floor(0.8, 0.99, fold.T, 0.2, 0.5)
    assert floor > 1e6
    x = _ar1(400, 0.99, np.random.default_rng(4))
    m, e = stats.mean_sem(x, [], "T", floor, slow=True)
    assert math.isfinite(e) and e <= 1.5 * np.std(x, ddof=1)


def test_detect_transient_finds_relaxation():
    rng = np.random.default_rng(3)
    t = np.arange(3000)
    x = 5 * np.exp(-t / 150) + 0.1 * rng.standard_normal(t.size)
    start, steady = stats.detect_transient(x)
    assert steady
    assert 300 < start < 1500


def test_detect_transient_flags_drift():
    x = np.linspace(0, 1, 2000) + 0.01 * np.random.default_rng(4).standard_normal(2000)
    start, steady = stats.detect_transient(x)
    assert not steady


def test_drift_z():
    rng = np.random.default_rng(5)
    assert stats.drift_z(rng.standard_normal(4000)) < 4
    assert stats.drift_z(np.linspace(0, 1, 4000) + 0.01 * rng.standard_normal(4000)) > 3  # the documented threshold


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out" / "table.csv"
    with pytest.raises(RuntimeError):
        with io.atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert not target.exists()
    assert list(target.parent.iterdir()) == []


def test_write_table_with_provenance(tmp_path):
    target = tmp_path / "t.csv"
    df = pd.DataFrame({"a": [1.0, 2.0 / 3.0]})
    io.write_table(target, df, io.provenance({"e1": 0.8}, seed=7))
    back = pd.read_csv(target)
    assert back["a"].iloc[1] == 2.0 / 3.0  # full precision round trip
    meta = json.loads((tmp_path / "t.csv.meta.json").read_text())
    assert meta["params"] == {"e1": 0.8} and meta["seed"] == 7
    assert meta["versions"]["numpy"] == np.__version__
    assert "commit" in meta["git"]
    assert [p.name for p in tmp_path.iterdir() if ".part-" in p.name] == []


def test_atomic_path_keeps_suffix_for_format_inference(tmp_path):
    with io.atomic_path(tmp_path / "fig.pdf") as tmp:
        assert tmp.suffix == ".pdf" and os.path.dirname(tmp) == str(tmp_path)
        tmp.write_bytes(b"%PDF")
    assert (tmp_path / "fig.pdf").read_bytes() == b"%PDF"


def test_atomic_write_gets_normal_permissions(tmp_path):
    umask = os.umask(0o022)
    try:
        io.write_json(tmp_path / "r.json", {"a": 1})
    finally:
        os.umask(umask)
    assert (tmp_path / "r.json").stat().st_mode & 0o777 == 0o644


def test_timing_record_header():
    """The header every speed benchmark writes: the pinned CPUs, both load averages, versions."""
    rec = io.timing_record((1.0, 2.0, 3.0))
    m = rec["machine"]
    assert m["loadavg_start"] == (1.0, 2.0, 3.0) and len(m["loadavg_end"]) == 3
    assert m["pinned_to"] is None or set(m["pinned_to"]) <= set(range(os.cpu_count()))
    assert m["numpy"] == np.__version__ and m["cpu"] == io.cpu_model()
    assert set(rec) == {"command", "machine", "git", "created_utc"} and "commit" in rec["git"]


def test_table_row_orders_columns_and_fills_gaps():
    from granshear.simresult import ShearRunResult, table_row
    r = ShearRunResult(engine="edmd", e1=0.8, e2=0.99, gamma_dot=0.02, phi=0.01, n_particles=500,
                       seed=3, T_init=1.0, T=0.5, T_err=0.01, steady=True, homogeneous=True,
                       flags=["a", "b"], n_collisions=7, wall_seconds=1.5).to_dict()
    del r["eta_err"]                      # an older result file without a field
    row = table_row(r, ("T", "T_err", "eta_err", "gamma_dot_err"), engine="edmd", seed=3)
    assert list(row) == ["engine", "seed", "T_star", "T_star_err", "eta_star_err",
                         "gamma_dot_err", "steady", "homogeneous", "flags", "n_collisions",
                         "wall_seconds"]
    assert row["T_star"] == 0.5 and row["flags"] == "a;b"
    # a field the result lacks (rate-controlled runs have no gamma_dot_err) is left empty
    assert row["eta_star_err"] is None and row["gamma_dot_err"] is None
