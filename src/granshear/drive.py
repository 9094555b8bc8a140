"""What every steady-shear run does, whatever the engine: the sampling loop and when it stops, the
analysis, the assembly of a :class:`granshear.simresult.ShearRunResult`, the comparison with
Grad's theory, and the argument checks both engines share.

An engine (``edmd``, ``dsmc``) contributes the physics: how to advance its state, what one sample
holds, how its samples turn into steady averages with error bars. :func:`run` drives it::

    validate arguments -> build the engine -> sample loop (stop rule) -> finish -> result

The plug-in interface
---------------------
An engine object passed to :func:`run` (or :func:`sample`) has

``name``: str
    ``"edmd"`` or ``"dsmc"`` (the result's ``engine``).
``n_particles``: int, ``budget``: int, ``gamma_dot``: float
    N, the collision cap of the run (N * collisions_per_particle) and the shear rate.
``min_samples``: int
    the fewest samples ``analyse`` can take (fewer: ``result(None)``).
``min_steady_tau``: float
    a run with a requested error does not stop before its steady part spans this many
    relaxation times of T (:class:`ErrorTarget`; the engine's, from its measured honesty).
``n_collisions``: int, ``n_samples``: int
    collisions made and samples recorded so far.
``flags``: list[str]
    the run's flags so far; :func:`sample` appends the reason an engine stopped itself.
``advance() -> str | None``
    advance by at least one sample (an engine may record several at once, e.g. the DSMC's
    chunks); return ``None`` to go on, :data:`BUDGET` when the collision cap was reached (a
    partial sample is then the engine's business), or any other string, which becomes a flag
    (e.g. ``"stalled:..."``) and ends the run.
``finish()``
    bring the state to the end of the run (sync clocks, read the last counters, stop the clock).
``analyse(flags) -> dict``
    steady-state averages and one-standard-error bars of the samples recorded so far, with at
    least the keys ``T``, ``T_err``, ``eta``, ``eta_err``, ``steady`` (bool), ``i0`` (first
    steady sample), ``tau_floor_samples`` (relaxation time of T in samples) — the keys
    :class:`ErrorTarget` reads. It must not change the engine's state: the stop rule calls it
    during the run (on a scratch flag list), ``result`` again at the end.
``result(analysis) -> ShearRunResult``
    the run's result from the final analysis (``analysis`` is ``None`` when the run has fewer
    than ``min_samples`` samples).

Where the next features go
--------------------------
Everything that decides *when* to stop or *what to change between samples* lives in
:func:`sample`, once for both engines: the error target (:class:`ErrorTarget`) today; a stress
controller or a shear-rate ramp would be a second object consulted there after each sample (and
an engine method to set its shear rate); the checkpoint (:mod:`granshear.checkpoint`) is
written there at a wall-clock interval, from the ``state()`` of every object of the loop (the
engine's whole state, the error target's checks done and next check): a new loop object with
``state()``/``restore()`` goes into ``parts`` in :func:`sample` and is saved too.

An engine that supports checkpoints also has ``state() -> dict`` (its whole state: arrays and
plain values, see :func:`granshear.checkpoint.capture`) and ``restore(state)`` (into an engine
built with the same arguments).
"""
from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass

import numpy as np

BUDGET = "budget"                 # advance(): the collision cap was reached
TARGET = "error_target_reached"   # sample(): the error target was met
NOT_REACHED = "error_target_not_reached"


# ============================================================================ argument checks
def check_range(name, value, lo, hi, lo_open=True, hi_open=False):
    """``value`` as a finite float in the interval, else ValueError naming ``name`` and it."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise ValueError(f"{name} must be in {lb}{lo:g}, {hi:g}{rb}, got {value!r}")
    return v


def check_int(name, value, lo, hi=None):
    """``value`` as an int in [lo, hi] (integral floats accepted, bools not), else ValueError."""
    rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        try:
            fv = float(value)
        except (TypeError, ValueError):
            fv = math.nan
        if not (math.isfinite(fv) and fv == int(fv)):
            raise ValueError(f"{name} must be an integer {rng}, got {value!r}")
        value = int(fv)
    value = int(value)
    if value < lo or (hi is not None and value > hi):
        raise ValueError(f"{name} must be an integer {rng}, got {value!r}")
    return value


def check_keywords(extra: dict, allowed, who: str) -> None:
    """ValueError listing the keywords of ``extra`` that ``who`` does not take."""
    bad = sorted(set(extra) - set(allowed))
    if bad:
        raise ValueError(f"unknown keyword(s) {bad} for {who}; allowed: {list(allowed)}")


def check_rel_error(rel_error):
    """None (a fixed-length run) or the requested relative error as a float in (0, 1)."""
    if rel_error is None:
        return None
    return check_range("rel_error", rel_error, 0.0, 1.0, hi_open=True)


#: Finite-size bias of the steady T* in a box of N particles, dT/T ~ -c/N (phi = 0.01, e = 0.8,
#: gamma_dot* = 0.02): EDMD N = 250 runs 1-2 % cold (c = 2.5-5; the upper end is taken), the DSMC's
#: bias is -1.3/N (benchmarks/bench_trade_md.py, bench_dsmc.py; re-measured by
#: benchmarks/bench_finite_size.py).
FINITE_SIZE_C = {"edmd": 5.0, "dsmc": 1.3}
#: the share of the requested error the bias may take: at a third it adds at most 5.4 % to the
#: total error in quadrature
BIAS_SHARE = 1.0 / 3.0


def min_particles(engine: str, rel_error: float) -> int:
    """The smallest N whose finite-size bias c/N (:data:`FINITE_SIZE_C`) is at most a third of
    ``rel_error``: EDMD 15 / rel_error (1 %: 1500), DSMC 3.9 / rel_error (1 %: 390)."""
    if engine not in FINITE_SIZE_C:
        raise ValueError(f"engine must be one of {sorted(FINITE_SIZE_C)}, got {engine!r}")
    rel_error = check_rel_error(rel_error)
    if rel_error is None:
        raise ValueError("min_particles needs a rel_error in (0, 1), got None")
    return int(math.ceil(FINITE_SIZE_C[engine] / (BIAS_SHARE * rel_error) - 1e-9))


def budget_of(n_particles: int, collisions_per_particle: float) -> int:
    """The collision cap N * collisions_per_particle (rounded), at least 1, else ValueError."""
    budget = int(round(n_particles * collisions_per_particle))
    if budget < 1:
        raise ValueError(f"collisions_per_particle={collisions_per_particle!r} gives no collision "
                         f"for n_particles={n_particles}")
    return budget


# ============================================================================ the stop rule
@dataclass
class ErrorTarget:
    """Stop when the one-standard-error relative errors of T* and eta* are both <= ``rel_error``.

    The errors are the engine's own (``analyse``: the rules of :mod:`granshear.stats`, transient
    excluded). Checked at geometrically growing sample counts (every ``growth`` - 1 more samples,
    at least ``min_step``), so the analyses cost a fixed fraction of the run whatever its length.
    Never stops before the steady part holds ``min_steady`` samples and ``min_steady_tau``
    relaxation times of T (``tau_floor_samples`` of the analysis), nor while the analysis calls
    the run not steady or flags it ``short_run`` (the DSMC's own test, 50 integrated
    autocorrelation times of T, below which its bars can be up to 2x small). :func:`run` takes
    the minimum from the engine: 30 for the EDMD, 80 for the DSMC. The minimum is what keeps the
    stopped runs' bars honest: a short steady part has a noisy bar, and a rule that reads it
    stops where it happens to be low. At e = 0.8, gamma_dot* = 0.02, 1 %, 64 seeds
    (benchmarks/bench_stop_rule.py, docs/speed_accuracy.md) the stopped runs' deviation from the
    reference over their bar (T, eta) is EDMD 1.29/1.17 with a minimum of 20, 1.09/0.97 with 30
    (15 % more samples); DSMC see the table there. ``quantities``: whose errors count (T only at
    gamma_dot = 0, where there is no eta).
    """

    rel_error: float
    quantities: tuple = ("T", "eta")
    growth: float = 1.15
    min_step: int = 16
    min_steady: int = 128
    min_steady_tau: float = 50.0
    n_checks: int = 0
    next_check: int = 0

    def state(self) -> dict:
        return dict(vars(self))

    def restore(self, state: dict) -> None:
        vars(self).update(state)

    def due(self, n_samples: int) -> bool:
        return n_samples >= max(self.next_check, self.min_steady)

    def met(self, an: dict, n_samples: int, flags=()) -> bool:
        """Record one check of the analysis ``an`` of ``n_samples`` samples (``flags``: those the
        analysis raised); True to stop."""
        self.n_checks += 1
        self.next_check = max(int(math.ceil(n_samples * self.growth)), n_samples + self.min_step)
        return self.satisfied(an, n_samples, flags)

    def long_enough(self, an: dict | None, n_samples: int, flags=()) -> bool:
        """Whether the run may stop at all here: steady, not ``short_run``, and its steady part
        at least the minimum length (whatever its errors)."""
        if an is None or not an["steady"] or any(f.startswith("short_run") for f in flags):
            return False
        n_steady = n_samples - int(an["i0"])
        return n_steady >= max(self.min_steady, self.min_steady_tau * an["tau_floor_samples"])

    def satisfied(self, an: dict | None, n_samples: int, flags=()) -> bool:
        """Whether the analysis ``an`` of ``n_samples`` samples meets the target (no record)."""
        if not self.long_enough(an, n_samples, flags):
            return False
        rel = [relative_error(an, q) for q in self.quantities]
        return all(math.isfinite(r) and r <= self.rel_error for r in rel)


def relative_error(an: dict | None, q: str) -> float:
    """|q_err / q| of an analysis (NaN where undefined)."""
    if an is None:
        return math.nan
    v, e = an.get(q, math.nan), an.get(q + "_err", math.nan)
    return abs(e / v) if (math.isfinite(v) and v != 0.0) else math.nan


# ============================================================================ the loop
@dataclass
class Sampling:
    """How the sample loop ended: ``stop`` is :data:`BUDGET`, :data:`TARGET` or an engine's flag."""

    stop: str
    target: ErrorTarget | None = None


def sample(engine, target: ErrorTarget | None = None, control=None,
           checkpoint=None) -> Sampling:
    """Advance ``engine`` sample by sample until it stops itself or ``target`` is met; finish it.

    ``control`` (:mod:`granshear.control`: a stress controller, a shear-rate ramp) is consulted
    after every advance, ``control.update(engine)``; a string it returns ends the run (the
    sampling's ``stop``, not a flag). ``checkpoint`` (a :class:`granshear.checkpoint.Checkpoint`
    or None): restores the loop from its file first, if there is one, and saves it between
    samples at its interval, and at once after a SIGTERM, which then stops the run
    (:class:`granshear.checkpoint.Stopped`).
    """
    # the loop's objects a checkpoint saves and restores (each has state() and restore())
    parts = {"engine": engine, "target": target}
    if control is not None:
        parts["control"] = control
    if checkpoint is not None:
        checkpoint.resume(parts)
    # with a checkpoint, SIGTERM (a batch system's time limit) saves at the end of the current
    # step and stops the run (granshear.checkpoint.Stopped) instead of losing it
    with checkpoint.stop_on_signal() if checkpoint is not None else contextlib.nullcontext():
        while True:
            stop = engine.advance()
            if stop is not None:
                if stop != BUDGET:
                    engine.flags.append(stop)
                break
            if control is not None:
                stop = control.update(engine)
                if stop is not None:
                    break
            if target is not None and target.due(engine.n_samples):
                flags: list[str] = []
                if target.met(engine.analyse(flags), engine.n_samples, flags):
                    stop = TARGET
                    break
            if checkpoint is not None:      # last: the state after the whole step of the loop
                checkpoint.tick(parts)
    engine.finish()
    return Sampling(stop, target)


def run(engine, rel_error: float | None = None, control=None, checkpoint=None):
    """Drive ``engine`` (see the module docstring) to its :class:`ShearRunResult`.

    ``rel_error`` None: a fixed-length run to the engine's collision budget. Otherwise the run
    stops when the error target is met (:class:`ErrorTarget`) and the budget is the cap; a run
    that reaches the cap first is flagged :data:`NOT_REACHED`. ``control``, ``checkpoint``: see
    :func:`sample`; the checkpoint is removed once the result is complete.
    """
    target = None
    if rel_error is not None:
        target = ErrorTarget(rel_error, ("T", "eta") if engine.gamma_dot > 0 else ("T",),
                             min_steady_tau=engine.min_steady_tau)
    sampling = sample(engine, target, control, checkpoint)
    an = engine.analyse(engine.flags) if engine.n_samples >= engine.min_samples else None
    res = engine.result(an)
    if target is not None:
        record_target(res, sampling, an, engine.n_samples)
    if checkpoint is not None:
        checkpoint.remove()
    return res


def record_target(res, sampling: Sampling, an: dict | None, n_samples: int) -> None:
    """The error target's bookkeeping into ``res.extra`` (and the flag if it was not met: the
    cap came first and the final analysis does not meet it either)."""
    t = sampling.target
    reached = sampling.stop == TARGET or t.satisfied(an, n_samples, res.flags)
    res.extra.update(rel_error=t.rel_error, rel_error_T=relative_error(an, "T"),
                     rel_error_eta=relative_error(an, "eta"), error_target_reached=reached, n_error_checks=t.n_checks,
                     collisions_per_particle_used=res.n_collisions / res.n_particles)
    if not reached:
        res.flags.append(NOT_REACHED)


# ============================================================================ result assembly
def new_result(engine: str, law, gamma_dot, phi, n_particles, seed, T_init):
    from granshear.simresult import ShearRunResult
    return ShearRunResult(engine=engine, e1=law.e1, e2=law.e2, gamma_dot=gamma_dot, phi=phi,
                          n_particles=n_particles, seed=seed, T_init=T_init)


MEANS = ("T", "T_err", "dT", "dT_err", "eta", "eta_err", "P_xy", "P_xy_err",
         "P_yy_minus_P_zz", "P_yy_minus_P_zz_err", "collision_frequency",
         "collision_frequency_err", "fraction_above", "fraction_above_err", "zeta", "zeta_err")


def copy_means(res, an: dict, keys=MEANS) -> None:
    """The steady averages of the analysis onto the result (attributes of the same names)."""
    for k in keys:
        setattr(res, k, an[k])


def grad_comparison(e1, e2, gamma_dot, phi, measured, chi=1.0, ratios=("T", "eta", "dT"),
                    suffix=""):
    """Grad's steady state on the branch nearest the measured T, and measured / Grad ratios.

    ``measured``: mapping with T and, for each q in ``ratios``, q and q_err. Grad's theory at
    shear rate gamma_dot / chi with collision rates scaled by chi (chi = 1: Boltzmann). Returns
    (state dict, ratios dict with ratio_q<suffix> and ratio_q_err<suffix>). Raises what the
    theory raises.
    """
    from granshear import theory
    T = measured["T"]
    roots = np.asarray(theory.temperatures_at(e1, e2, gamma_dot / chi, phi), dtype=float)
    b = int(np.argmin(np.abs(np.log(roots / T))))
    g = theory.steady_state(e1, e2, float(roots[b]), phi, chi=chi)
    state = dict(T=float(g.T), dT=float(g.dT), eta=float(g.eta), P_xy=float(g.P_xy),
                 zeta=float(g.zeta), nu=float(g.nu), branch_index=b, n_branches=int(roots.size),
                 all_T=[float(r) for r in roots])
    out = {}
    for q in ratios:
        gv = state[q]
        out[f"ratio_{q}{suffix}"] = measured[q] / gv
        out[f"ratio_{q}_err{suffix}"] = measured[q + "_err"] / gv
    return state, out
