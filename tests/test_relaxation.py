"""The integrated autocorrelation time of a relaxing mode, as the engines sample it.

benchmarks/bench_relaxation.py reads the relaxation time of T off the steady T series of DSMC
(snapshots) and EDMD (time averages over each sample): for a linear mode with autocorrelation
exp(-|t|/tau) that is tau_int * dt = (dt/2) coth(dt/(2 tau)) for snapshots and
tau * sigma^2/sigma_dt^2 for averages over dt. These tests check stats.integrated_autocorrelation_time
against those exact values on Ornstein-Uhlenbeck series (exact AR(1) discretisation), within
its own statistical error sqrt(2(2M+1)/n) tau_int (Sokal), M its window.
"""
import math

import numpy as np
from scipy.signal import lfilter

from granshear import stats


def ou_series(n, a, seed):
    """Stationary AR(1) x_{k+1} = a x_k + sqrt(1-a^2) xi: the OU process sampled at h, a = e^{-h/tau}."""
    rng = np.random.default_rng(seed)
    xi = rng.standard_normal(n) * math.sqrt(1.0 - a * a)
    xi[0] = rng.standard_normal()
    return lfilter([1.0], [1.0, -a], xi)


def sokal_error(tau_int, n, c=5.0):
    M = math.ceil(c * tau_int)
    return tau_int * math.sqrt(2.0 * (2 * M + 1) / n)


def test_snapshots_give_the_relaxation_time():
    tau, n = 20.0, 200_000                       # in samples
    a = math.exp(-1.0 / tau)
    x = ou_series(n, a, seed=1)
    est, found = stats.integrated_autocorrelation_time(x)
    exact = 0.5 / math.tanh(0.5 / tau)           # 1/2 + sum_k a^k = tau (1 + 1/(12 tau^2) + ...)
    assert found
    assert abs(est - exact) < 4.0 * sokal_error(exact, n)
    assert abs(exact - tau) < 1e-3 * tau


def test_time_averaged_samples_carry_the_variance_ratio():
    # fine OU steps h = 1, tau = 200; samples are averages over m = 100 steps (dt = tau/2)
    tau, m, n_samples = 200.0, 100, 100_000
    a = math.exp(-1.0 / tau)
    x = ou_series(m * n_samples, a, seed=2).reshape(n_samples, m).mean(axis=1)
    est, found = stats.integrated_autocorrelation_time(x)
    tau_fine = 0.5 / math.tanh(0.5 / tau)        # tau_int of the fine series, in fine steps
    var_ratio = (1.0 / m) * ((1 + a) / (1 - a) - 2 * a * (1 - a**m) / (m * (1 - a) ** 2))
    exact = tau_fine / (m * var_ratio)           # Var(grand mean) is the same either way
    naive = tau / m
    err = sokal_error(exact, n_samples)
    assert found
    assert abs(est - exact) < 4.0 * err
    # the variance correction (~ 1 + dt/(3 tau) = 1.17 here) is resolved: the naive tau/dt fails
    assert abs(est - naive) > 4.0 * err
    assert exact / naive == np.clip(exact / naive, 1.15, 1.19)


def test_a_fast_mode_shortens_the_integrated_time():
    # T of a simulation = slow mode + fast noise: tau_int is the variance-weighted mean of the
    # modes' times, so it is below the slow time by the slow mode's weight (here 1/2). Window
    # c = 10: with c = 5 the window (5 tau_int = 2.5 tau_slow) would cut ~8 % of the slow tail.
    n, tau_s, tau_f = 400_000, 40.0, 1.0
    x = ou_series(n, math.exp(-1 / tau_s), seed=3) + ou_series(n, math.exp(-1 / tau_f), seed=4)
    est, found = stats.integrated_autocorrelation_time(x, c=10.0)
    exact = 0.5 * (0.5 / math.tanh(0.5 / tau_s)) + 0.5 * (0.5 / math.tanh(0.5 / tau_f))
    assert found
    assert abs(est - exact) < 4.0 * sokal_error(exact, n, c=10.0)
    assert est < 0.6 * tau_s
