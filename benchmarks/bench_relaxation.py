"""Relaxation time of T in DSMC and EDMD near the folds of (0.80, 0.99), against the theory.

    taskset -c 1 nice .venv/bin/python benchmarks/bench_relaxation.py            # full
    taskset -c 1 nice .venv/bin/python benchmarks/bench_relaxation.py --quick    # script check

Under an imposed shear rate T relaxes on the slowest eigenvalue of the moment equations,
tau_eig = theory.relaxation_time (rate control), which diverges at the folds of the S-shape
(critical slowing down). The energy-balance estimate tau_rule = 1/(2 s zeta) with
s = d ln gamma_dot/d ln T of Grad's curve, floored at s >= 0.05, was the error rule's floor before
stats.relaxation_floor took tau_eig at the run's T (scaled to the measured zeta). Both are
compared here with two independent measurements in the simulations, per state point:

(a) relaxation from a perturbed start: T_init 10-25 % off the steady T, on the side away from the
    unstable middle branch (so the run stays on its branch). The seeds' T(t) are averaged on a
    common time grid, and T_ss + A exp(-(t - t0)/tau) is fitted from t0, the first time the mean is
    within 6 % of T_ss and at least 5/nu after the start (the fast stress modes have decayed), to
    t0 + 3 tau (iterated). Error: jackknife over seeds. The same window rule applied to Grad's
    own nonlinear trajectory from the same relative offset (granshear.dynamics.integrate_rate)
    gives tau_fit/tau_eig of the theory: the bias of this estimator from the nonlinearity.
(b) the steady T series after the relaxation (t > t0 + 4 tau): for a linear mode driven by noise
    (Langevin) the autocorrelation of T is exp(-|t|/tau). Two estimators from the seed-pooled
    autocorrelation: Sokal's integrated time (stats.integrated_autocorrelation_time's window rule;
    error sqrt(2(2M+1)/n) tau_int), which also counts the weight of faster modes and so is <= the
    slow time, and a log-linear fit of the autocorrelation tail (lags from 5/nu to where it drops
    below 0.3; error: jackknife over seeds). Sampling: DSMC samples are snapshots, so
    tau_int * dt_sample = (dt/2) coth(dt/2tau) ~ tau (1 + dt^2/(12 tau^2)); EDMD samples are time
    averages over dt, so tau_int * dt = tau sigma^2/sigma_dt^2 ~ tau (1 + dt/(3 tau)). Both
    corrections are < 0.5 % here (dt ~ 2-20 << tau ~ 10^3) and are not applied.

Theory at the simulation's own steady T (the engines' T differs from Grad's by up to ~15 % at
the lower branch's end, and s changes fast there): tau_eig(T_sim), its sensitivity
d ln tau_eig/d ln T, tau_eig at Grad's T of the same shear rate, and the rule's value with the
measured zeta (what the engine used). EDMD: theory with chi = chi_CS(phi) (its collision rates).

Finally, the rule against tau_eig at the Fig. 2 points of config/config.yaml (Grad's T), and what
replacing the rule by tau_eig would change in the T error bars of these runs (stats.mean_sem on
their steady series with each floor).

Writes benchmarks/out/relaxation[_quick].json (provenance and timing header).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy.optimize import curve_fit  # noqa: E402

from granshear import dsmc, dynamics, edmd, stats, theory  # noqa: E402
from granshear.io import provenance, timing_record, write_json  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"
PHI = 0.01
CHI_MD = float(theory.chi_carnahan_starling(PHI))

# (engine, e1, e2, gamma_dot, branch, T_init / T_grad, guess for tau [time units], seeds,
#  run length in units of the guess). The guess only sets the run length; the lower branch's
# allows for the engines' T lying closer to the fold than Grad's (~15 % above it at
# gamma_dot* = 0.0145). The order is that of importance (the JSON is written after each point).
# N = 10^4 (DSMC), 2000 (EDMD); the upper branch costs ~3x more per unit time (higher T).
POINTS = [
    ("dsmc", 0.8, 0.8, 0.02, "unique", 0.85, 220, 8, 30),
    ("dsmc", 0.8, 0.99, 0.0140, "lower", 0.85, 1200, 8, 30),
    ("dsmc", 0.8, 0.99, 0.0145, "lower", 0.85, 3000, 8, 20),
    ("dsmc", 0.8, 0.99, 0.0138, "upper", 1.15, 5200, 3, 12),
    ("edmd", 0.8, 0.99, 0.0145, "lower", 0.85, 3000, 3, 20),
    ("dsmc", 0.8, 0.99, 0.0142, "lower", 0.85, 1600, 8, 30),
    ("dsmc", 0.8, 0.99, 0.0142, "upper", 1.15, 2500, 4, 15),
    ("edmd", 0.8, 0.99, 0.0138, "upper", 1.15, 5200, 2, 10),
]


def grad_T(e1, e2, gd, branch):
    roots = theory.temperatures_at(e1, e2, gd, PHI)
    return float(min(roots) if branch in ("lower", "unique") else max(roots))


def tau_eig(e1, e2, T, chi=1.0):
    return float(theory.relaxation_time(e1, e2, float(T), phi=PHI, chi=chi))


def rule_tau(e1, e2, T, zeta):
    """(energy-balance 1/(2 s zeta) with s >= 0.05, the same without the floor, s)."""
    s = float(theory.dlog_gamma_dot_dlog_T(e1, e2, float(T)))
    return 1.0 / (2.0 * max(s, 0.05) * zeta), 1.0 / (2.0 * s * zeta), s


# ============================================================================ runs
def one_run(engine, e1, e2, gd, T0, seed, t_len, N, cache=None, dsmc_init="grad"):
    """(t, T, dt_sample, steady mean T, zeta, flags, cpu s, collisions) of one run from T0;
    with ``cache`` (a directory) the raw series are stored there and re-read on the next call."""
    key = None
    if cache is not None:
        tag = "" if engine == "edmd" or dsmc_init == "grad" else f"_{dsmc_init}"
        key = Path(cache) / f"{engine}_{e1}_{e2}_{gd}_{T0:.6f}_{seed}_{t_len:.0f}_{N}{tag}.npz"
        if key.exists():
            z = np.load(key, allow_pickle=False)
            return dict(t=z["t"], T=z["T"], dt=z["dt"], T_mean=float(z["T_mean"]),
                        T_err=float(z["T_err"]), zeta=float(z["zeta"]),
                        flags=[str(f) for f in z["flags"]], cpu=float(z["cpu"]),
                        collisions=int(z["collisions"]))
    nu_c = float(theory.collision_frequency(T0, PHI, CHI_MD if engine == "edmd" else 1.0))
    cpp = t_len * nu_c / 2.0            # pair collisions per particle over t_len
    c0 = time.process_time()
    if engine == "dsmc":
        r = dsmc.run_shear(e1, e2, gd, n_particles=N, collisions_per_particle=cpp, phi=PHI,
                           T_init=T0, seed=seed, keep_trace=True, log_every=1e9, init=dsmc_init)
        tr = r.extra.pop("trace")
        t, T, dt = np.asarray(tr.t), np.asarray(tr.T), np.asarray(tr.dt)
        ncoll = int(tr.n_collisions)
    else:
        r = edmd.run_shear(e1, e2, gd, n_particles=N, collisions_per_particle=cpp, phi=PHI,
                           T_init=T0, seed=seed, keep_series=True, log_every=1e9)
        s = r.extra["series"]
        dt = np.asarray(s["dt"], dtype=float)
        T = np.asarray(s["T"], dtype=float)
        t = np.cumsum(dt) - 0.5 * dt      # a sample is the time average over its interval
        ncoll = int(r.n_collisions)
    out = dict(t=t, T=T, dt=dt, T_mean=float(r.T), T_err=float(r.T_err), zeta=float(r.zeta),
               flags=list(r.flags), cpu=time.process_time() - c0, collisions=ncoll)
    if key is not None:
        key.parent.mkdir(parents=True, exist_ok=True)
        tmp = key.with_suffix(".tmp.npz")
        np.savez(tmp, **{k: (np.asarray(v) if k != "flags" else np.asarray(v, dtype=str))
                         for k, v in out.items()})
        os.replace(tmp, key)
    return out


# ============================================================================ (a) relaxation fit
def fit_relaxation(t, y, T_ss, tau0, t_min, offset=0.06):
    """Window rule and fit of T_ss + A exp(-(t - t0)/tau), T_ss given (the steady mean: a free
    T_ss correlates with tau and triples its scatter); returns (tau, t0, t1) or NaNs."""
    tau = tau0

    def _model(t, a, tau):
        return T_ss + a * np.exp(-t / tau)

    for _ in range(3):
        near = np.nonzero((np.abs(y - T_ss) <= offset * T_ss) & (t >= t_min))[0]
        if near.size == 0:
            return math.nan, math.nan, math.nan
        t0 = t[near[0]]
        t1 = t0 + 3.0 * tau
        w = (t >= t0) & (t <= t1)
        if w.sum() < 8:
            return math.nan, t0, t1
        try:
            p, _ = curve_fit(_model, t[w] - t0, y[w], p0=(y[w][0] - T_ss, tau), maxfev=20000)
        except RuntimeError:
            return math.nan, t0, t1
        if not (p[1] > 0 and math.isfinite(p[1])):
            return math.nan, t0, t1
        tau = float(p[1])
    return tau, t0, t1


def relaxation_measurement(runs, tau_guess, t_min, T_ss):
    """Fit of the seed-mean T(t) towards the steady mean T_ss and its jackknife error over
    seeds (T_ss held: its own error, < 0.3 %, is small against the 6 % start of the window)."""
    t_end = min(r["t"][-1] for r in runs)
    grid = np.linspace(0.0, t_end, 4000)
    Y = np.array([np.interp(grid, r["t"], r["T"]) for r in runs])

    def fit(rows):
        y = Y[rows].mean(axis=0)
        return fit_relaxation(grid, y, T_ss, tau_guess, t_min)

    tau, t0, t1 = fit(np.arange(len(runs)))
    n = len(runs)
    jk = np.array([fit(np.delete(np.arange(n), i))[0] for i in range(n)]) if n > 2 else []
    err = float(np.sqrt((n - 1) / n * np.sum((jk - jk.mean()) ** 2))) \
        if len(jk) and np.all(np.isfinite(jk)) else math.nan
    return dict(tau=tau, tau_err=err, t0=t0, t1=t1, T_ss_tail=T_ss,
                grid=grid[::20].tolist(), T_mean=Y.mean(axis=0)[::20].tolist())


def theory_fit_bias(e1, e2, gd, branch, rel_offset, tau_guess, t_min, chi):
    """tau_fit / tau_eig of Grad's own trajectory from the same relative offset, same window."""
    Tg = grad_T(e1, e2, gd, branch)
    T0 = Tg * rel_offset
    ss = theory.steady_state(e1, e2, T0, PHI, chi=chi)   # the Grad stress at T0 (DSMC's start)
    t_end = 12.0 * tau_eig(e1, e2, Tg, chi)
    grid = np.linspace(0.0, t_end, 4000)
    tr = dynamics.integrate_rate(e1, e2, gd, t_end, T0=T0, dT0=float(ss.dT),
                                 P_xy0=float(ss.P_xy), t_eval=grid, phi=PHI, chi=chi)
    tau, _, _ = fit_relaxation(grid, np.asarray(tr.T), Tg, tau_guess, t_min)
    return tau / tau_eig(e1, e2, Tg, chi)


# ============================================================================ (b) autocorrelation
def pooled_acf(series, max_lag):
    """Autocorrelation pooled over seeds, lags 0..max_lag-1, about the mean of all seeds (a
    per-seed mean would bias it by ~ -2 tau/L_seed, ~ -0.1 for runs of 20 tau)."""
    num = np.zeros(max_lag)
    cnt = np.zeros(max_lag)
    mu = float(np.mean(np.concatenate([np.asarray(x, float) for x in series])))
    for x in series:
        x = np.asarray(x, float) - mu
        n = x.size
        m = 1 << int(math.ceil(math.log2(2 * n)))
        f = np.fft.rfft(x, m)
        c = np.fft.irfft(f * np.conj(f), m)[:max_lag]
        k = min(max_lag, n)
        num[:k] += c[:k]
        cnt[:k] += n - np.arange(k)
    good = cnt > 0
    acf = np.full(max_lag, np.nan)
    acf[good] = num[good] / cnt[good]
    return acf / acf[0]


def sokal(acf, c=5.0):
    tau = np.cumsum(acf) - 0.5        # 1/2 + sum_{k>=1} rho_k
    ok = np.nonzero(np.arange(acf.size) >= c * tau)[0]
    if ok.size == 0:
        return float(tau[-1]), acf.size - 1, False
    return float(tau[ok[0]]), int(ok[0]), True


def acf_tail_fit(acf, dt, lag_min):
    k0 = max(1, int(math.ceil(lag_min / dt)))
    below = np.nonzero(acf < 0.3)[0]
    k1 = int(below[0]) if below.size else acf.size
    if k1 - k0 < 5:
        return math.nan, math.nan
    k = np.arange(k0, k1)
    slope, icpt = np.polyfit(k * dt, np.log(acf[k0:k1]), 1)
    return (-1.0 / slope if slope < 0 else math.nan), float(math.exp(icpt))


def autocorrelation_measurement(runs, t_start, lag_min):
    segs, dts = [], []
    for r in runs:
        w = r["t"] > t_start
        if w.sum() >= 64:
            segs.append(r["T"][w])
            dts.append(float(np.mean(r["dt"][w])))
    if not segs:
        return dict(tau_int=math.nan, tau_int_err=math.nan, tau_fit=math.nan,
                    tau_fit_err=math.nan, steady_length=0.0)
    dt = float(np.mean(dts))
    n_tot = sum(s.size for s in segs)
    max_lag = min(min(s.size for s in segs) // 2, 20000)
    acf = pooled_acf(segs, max_lag)
    t_int, M, found = sokal(acf)
    t_int_err = t_int * math.sqrt(2.0 * (2 * M + 1) / n_tot)
    tau_fit, amp = acf_tail_fit(acf, dt, lag_min)
    jk = []
    if len(segs) > 2:
        for i in range(len(segs)):
            a = pooled_acf(segs[:i] + segs[i + 1:], max_lag)
            jk.append(acf_tail_fit(a, dt, lag_min)[0])
    jk = np.array(jk)
    n = jk.size
    fit_err = float(np.sqrt((n - 1) / n * np.sum((jk - jk.mean()) ** 2))) \
        if n and np.all(np.isfinite(jk)) else math.nan
    per_seed = [stats.integrated_autocorrelation_time(s)[0] * d for s, d in zip(segs, dts)]
    return dict(tau_int=t_int * dt, tau_int_err=t_int_err * dt, sokal_window_found=found,
                tau_int_per_seed=per_seed, tau_fit=tau_fit, tau_fit_err=fit_err,
                slow_amplitude=amp, steady_length=n_tot * dt, dt_sample=dt,
                acf_lag=(np.arange(0, max_lag, max(1, max_lag // 200)) * dt).tolist(),
                acf=acf[::max(1, max_lag // 200)].tolist())


def error_bar_change(runs, t_start, e1, e2, tau_new):
    """T error bar of each run's steady part (after t_start) by stats.mean_sem with the
    energy-balance floor 1/(2 s zeta) and with tau_new (time units) as the floor: the mean ratio
    new/old and flags."""
    ratios, binding = [], 0
    for r in runs:
        w = r["t"] > t_start
        x, dt = r["T"][w], float(np.mean(r["dt"][w]))
        if x.size < 64:
            continue
        fl_old = max(0.5, rule_tau(e1, e2, float(x.mean()), r["zeta"])[0] / dt)
        f1, f2 = [], []
        _, s_old = stats.mean_sem(x, f1, "T", fl_old, slow=True)
        _, s_new = stats.mean_sem(x, f2, "T", max(0.5, tau_new / dt), slow=True)
        ratios.append(s_new / s_old)
        binding += int(s_new != s_old)
    return dict(err_ratio_new_over_rule=float(np.mean(ratios)) if ratios else math.nan,
                n_runs_changed=binding, n_runs=len(ratios))


# ============================================================================ one point
def measure(engine, e1, e2, gd, branch, rel, tau_guess, n_seeds, n_tau, N, cache=None,
            dsmc_init="grad"):
    chi = CHI_MD if engine == "edmd" else 1.0
    Tg = grad_T(e1, e2, gd, branch)
    T0 = Tg * rel
    runs = [one_run(engine, e1, e2, gd, T0, seed, n_tau * tau_guess, N, cache, dsmc_init)
            for seed in range(n_seeds)]
    nu_visc = float(theory.nu(e1, e2, Tg, PHI, chi=chi))
    t_min = 5.0 / nu_visc
    # steady part: after the fit window's start + 4 tau (iterated from the guess)
    t_start, tau_a = 6.0 * tau_guess, tau_guess
    for _ in range(3):
        T_sim = float(np.concatenate([r["T"][r["t"] > t_start] for r in runs]).mean())
        a = relaxation_measurement(runs, tau_a, t_min, T_sim)
        tau_a = a["tau"] if math.isfinite(a["tau"]) else tau_guess
        t_start = (a["t0"] if math.isfinite(a["t0"]) else 0.0) + 4.0 * tau_a
    b = autocorrelation_measurement(runs, t_start, t_min)
    zeta_sim = float(np.mean([r["zeta"] for r in runs]))
    te_sim = tau_eig(e1, e2, T_sim, chi)
    h = 1e-3
    sens = (math.log(abs(tau_eig(e1, e2, T_sim * (1 + h), chi)))
            - math.log(abs(tau_eig(e1, e2, T_sim * (1 - h), chi)))) / (2 * h)
    rule, rule_unfloored, s_sim = rule_tau(e1, e2, T_sim, zeta_sim)
    bias = theory_fit_bias(e1, e2, gd, branch, T0 / T_sim, tau_guess, t_min, chi)
    left = [seed for seed, r in enumerate(runs)
            if branch != "unique" and _left_branch(e1, e2, gd, branch, r)]
    ebar = error_bar_change(runs, t_start, e1, e2, te_sim)
    row = dict(engine=engine, e1=e1, e2=e2, gamma_dot=gd, branch=branch, N=N, n_seeds=n_seeds,
               T_init=T0, T_grad=Tg, T_sim=T_sim, T_sim_over_grad=T_sim / Tg, zeta_sim=zeta_sim,
               zeta_theory_at_T_sim=float(theory.zeta(e1, e2, T_sim, PHI, chi=chi)),
               s_at_T_sim=s_sim, s_at_T_grad=float(theory.dlog_gamma_dot_dlog_T(e1, e2, Tg)),
               tau_relax=a["tau"], tau_relax_err=a["tau_err"], fit_window=(a["t0"], a["t1"]),
               tau_acf_fit=b["tau_fit"], tau_acf_fit_err=b["tau_fit_err"],
               tau_int=b["tau_int"], tau_int_err=b["tau_int_err"],
               slow_amplitude=b.get("slow_amplitude", math.nan),
               steady_length=b["steady_length"],
               tau_eig_at_T_sim=te_sim, dlntau_dlnT_at_T_sim=sens,
               tau_eig_at_T_grad=tau_eig(e1, e2, Tg, chi),
               tau_rule=rule, tau_rule_unfloored=rule_unfloored,
               theory_fit_bias=bias, runs_left_branch=left,
               cpu_seconds=sum(r["cpu"] for r in runs),
               collisions=sum(r["collisions"] for r in runs),
               flags=sorted({f for r in runs for f in r["flags"]}),
               relaxation_curve=dict(t=a["grid"], T=a["T_mean"]),
               acf=dict(lag=b.get("acf_lag", []), rho=b.get("acf", [])),
               tau_int_per_seed=b.get("tau_int_per_seed", []), **ebar)
    return row


def _left_branch(e1, e2, gd, branch, r):
    """A run left its branch if its late T is beyond Grad's middle root (the basin boundary)."""
    roots = theory.temperatures_at(e1, e2, gd, PHI)
    if len(roots) < 3:
        return False
    late = float(np.mean(r["T"][-max(1, r["T"].size // 5):]))
    return late > roots[1] if branch == "lower" else late < roots[1]


def fig2_points():
    """The rule against tau_eig at the Fig. 2 MD points of the default config (Grad's T)."""
    import yaml
    cfg = yaml.safe_load((Path(__file__).resolve().parents[1] / "config" / "config.yaml")
                         .read_text())
    out = []
    for st in cfg["md"]["fig2"]["sets"]:
        e1, e2 = st["e1"], st["e2"]
        for gd in st["gamma_dot"]:
            roots = np.asarray(theory.temperatures_at(e1, e2, gd, PHI))
            folds = theory.fold_temperatures(e1, e2, PHI)
            for br in st["branches"]:
                on = {"unique": roots, "lower": roots[roots < min(folds, default=np.inf)],
                      "upper": roots[roots > max(folds, default=0.0)]}[br]
                if on.size == 0:
                    continue        # that branch does not exist at this rate in Grad's theory
                T = float(on[0])
                z = float(theory.zeta(e1, e2, T, PHI, chi=CHI_MD))
                rule, unf, s = rule_tau(e1, e2, T, z)
                te = tau_eig(e1, e2, T, CHI_MD)
                out.append(dict(gamma_dot=gd, branch=br, T_grad=T, s=s, tau_rule=rule,
                                tau_eig=te, ratio=te / rule,
                                sigma_sqrt_tau_change=math.sqrt(te / rule)))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two points, 2 seeds, short runs")
    ap.add_argument("--only", default=None, help="comma-separated indices into POINTS")
    ap.add_argument("--dsmc-init", default="grad", choices=("grad", "maxwell"),
                    help="DSMC start: Grad's stress at T_init (default) or isotropic")
    ap.add_argument("--seeds", type=int, default=None, help="seeds per point (default: table)")
    ap.add_argument("--cache", default=None,
                    help="directory for the raw T series of each run (re-read when present)")
    args = ap.parse_args()
    q = args.quick
    load0 = os.getloadavg()
    pts = POINTS if args.only is None else [POINTS[int(i)] for i in args.only.split(",")]
    if q:
        pts = [POINTS[0], POINTS[1]]
    name = "relaxation" + ("_quick" if q else "")
    if args.only is not None or args.dsmc_init != "grad" or args.seeds is not None:
        name += f"_points{args.only or 'all'}_{args.dsmc_init}_seeds{args.seeds or 'table'}"
    path = OUT / (name + ".json")
    prov = {"quick": q, "points": pts, "dsmc_init": args.dsmc_init, "seeds": args.seeds}
    rows = []
    t_wall = time.time()
    for engine, e1, e2, gd, br, rel, tg, n_seeds, n_tau in pts:
        N = 10_000 if engine == "dsmc" else 2000
        if q:
            n_seeds, n_tau = 2, 8
        if args.seeds is not None:
            n_seeds = args.seeds
        row = measure(engine, e1, e2, gd, br, rel, tg, n_seeds, n_tau, N, args.cache,
                      args.dsmc_init)
        rows.append(row)
        print(f"{engine:4} ({e1},{e2}) gd*={gd:<6} {br:6} T_sim/T_grad={row['T_sim_over_grad']:.3f}"
              f" s={row['s_at_T_sim']:.3f} | relax {row['tau_relax']:7.0f}+-{row['tau_relax_err']:5.0f}"
              f" acf {row['tau_acf_fit']:7.0f}+-{row['tau_acf_fit_err']:5.0f}"
              f" int {row['tau_int']:7.0f}+-{row['tau_int_err']:5.0f} | eig(T_sim)"
              f" {row['tau_eig_at_T_sim']:7.0f} eig(T_grad) {row['tau_eig_at_T_grad']:7.0f}"
              f" rule {row['tau_rule']:6.0f} | {row['cpu_seconds']:.0f} cpu s", flush=True)
        write_json(path, dict(timing_record(load0), description=__doc__, quick=q, points=rows,
                              provenance=provenance(prov),
                              wall_seconds=time.time() - t_wall))
    f2 = fig2_points()
    write_json(path, dict(timing_record(load0), description=__doc__, quick=q, points=rows,
                          fig2=f2, provenance=provenance(prov),
                          wall_seconds=time.time() - t_wall))
    print("\nFig. 2 points (default config, EDMD chi): gd* branch T_grad s tau_rule tau_eig ratio")
    for r in f2:
        print(f"  {r['gamma_dot']:<7} {r['branch']:6} {r['T_grad']:.4f} {r['s']:.3f} "
              f"{r['tau_rule']:8.0f} {r['tau_eig']:8.0f} {r['ratio']:.3f}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
