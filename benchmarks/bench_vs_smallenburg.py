"""granshear's EDMD side by side with Smallenburg's Cell EDMD (C; F. Smallenburg, EPJE 45, 22 (2022)).

    taskset -c 0 .venv/bin/python benchmarks/bench_vs_smallenburg.py /work/ext/smallenburg_cell_N10976 \
        [--scan /work/ext/smallenburg_cell_N864 /work/ext/smallenburg_cell_N108000] [--rounds 3]

The reference is an external binary of Smallenburg's ``Cell/mdCell.c`` built with its own Makefile
flags, N = 4 k^3 FCC start, packfrac 0.01, elastic, no shear, a maxtime of ~3 x 10^5 collisions
(how to build it: docs/edmd.md, Speed; no code of it is in this repository). It runs as a whole process in an
empty temporary folder; its collision count is the last ``Collisions:`` line it prints, its N is
read from the name of the ``press.n<N>...`` file it writes, its rate is collisions / wall time of
the process (start-up included: ~1.5 % of a run at N = 10976, ~5 % at 108000).

granshear runs :class:`granshear.edmd.System` at the same N and phi = 0.01 in these states:

- elastic, unsheared (T = 1): the reference's own state;
- sheared, e = 0.9 (constant), Bagnold state at T = 1 (gamma_dot from Grad's theory);
- sheared, e = 0.8 (constant), Bagnold state at T = 1;
- (e1, e2) = (0.80, 0.99), gamma_dot* = 0.0142, lower branch (Grad's lower T): the paper's
  strongly sheared state, gamma_dot L / sqrt(T) ~ 4 at N = 10976.

Each System is warmed up (compile, 4 N collisions from the Maxwellian at its T). Then, in every
round, each granshear state runs next to its own reference run (reference first in even rounds,
granshear first in odd ones; states and N-groups in reversed order in odd rounds), as many
collisions as the reference makes, all on this process's CPU (the script pins itself to the
last CPU it may use: run it under ``taskset -c 0``). A pair's ratio is granshear's collisions/s
over the reference's in the run next to it (this VM's speed drifts by factors within minutes:
only adjacent runs compare); the table gives the median over rounds and the range. ev/coll and
cross/coll are events and cell crossings per collision, "stream" the share of the crossings due
to the flow, (<|v_x|> - <|V_x|>) / sum_a <|v_a|> (lab v, peculiar V: what cells co-moving with
the flow would save). ``--scan`` adds the N-scan: the scan state at each extra binary's N,
against that binary, and its cost per collision relative to N = 10976 (granshear's time per
collision at N over that at 10976, rounds paired).

Writes benchmarks/out/vs_smallenburg.json (machine header, per-round rates, events per collision).
"""
from __future__ import annotations

import argparse
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

OUT = Path(__file__).resolve().parent / "out" / "vs_smallenburg.json"
PHI = 0.01
STATES = ("elastic", "e0.9_bagnold", "e0.8_bagnold", "lower_0.0142")
LABEL = {
    "elastic": "elastic, unsheared",
    "e0.9_bagnold": "sheared, e = 0.9, Bagnold",
    "e0.8_bagnold": "sheared, e = 0.8, Bagnold",
    "lower_0.0142": "(0.80, 0.99) lower, gd* = 0.0142",
}


def state_params(name):
    """(e1, e2, gamma_dot, T) of a named state."""
    from granshear import theory
    if name == "elastic":
        return 1.0, 1.0, 0.0, 1.0
    if name.startswith("e0."):
        e = float(name[1:4])
        return e, e, float(theory.steady_state(e, e, 1.0, PHI).gamma_dot), 1.0
    if name == "lower_0.0142":
        Ts = sorted(float(T) for T in theory.temperatures_at(0.80, 0.99, 0.0142, PHI))
        return 0.80, 0.99, 0.0142, Ts[0]
    raise ValueError(name)


def run_reference(binary):
    """(N, collisions, wall seconds, cpu seconds) of one whole run of the reference binary."""
    with tempfile.TemporaryDirectory() as d:
        r0 = os.times()
        t0 = time.perf_counter()
        p = subprocess.run([binary], cwd=d, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        r1 = os.times()
        if p.returncode != 0:
            raise RuntimeError(f"{binary} exited with {p.returncode}: {p.stdout[-500:]}")
        coll = [int(m) for m in re.findall(r"Collisions: (\d+)", p.stdout)]
        names = [f for f in os.listdir(d) if re.match(r"press\.n\d+\.", f)]
        if not coll or not names:
            raise RuntimeError(f"{binary}: no 'Collisions:' line or press.n<N> file; is it "
                               "Smallenburg's Cell/mdCell.c with writeinterval <= maxtime?")
        N = int(re.match(r"press\.n(\d+)\.", names[0]).group(1))
    cpu = (r1.children_user - r0.children_user) + (r1.children_system - r0.children_system)
    return N, coll[-1], wall, cpu


class Engine:
    """A warmed-up granshear System in one state."""

    def __init__(self, name, N, seed=1):
        from granshear.edmd import System
        from granshear.edmd.system import box_side
        self.name, self.N = name, N
        self.e1, self.e2, self.gd, self.T = state_params(name)
        self.s = System(N, phi=PHI, gamma_dot=self.gd, e1=self.e1, e2=self.e2, T_init=self.T,
                        seed=seed)
        self.s.run(n_collisions=4 * N)
        self.s.read_acc()
        self.gdL_sqrtT = self.gd * box_side(N, PHI) / math.sqrt(self.T)

    def timed(self, M):
        t0 = time.perf_counter()
        self.s.run(n_collisions=M)
        return M / (time.perf_counter() - t0)

    def counts(self):
        from granshear.edmd import kernels as K
        a = self.s.acc
        nc = a[K.A_NCOLL]
        # crossings come at rate sum_a <|v_a|> / ell; cells co-moving with the flow see the
        # peculiar <|V_x|> instead of the lab <|v_x|>: the streaming share of the lab cells'
        # crossings (System(comoving=...), on by default from N = 10^4, removes it)
        lab = np.abs(self.s.velocities()).mean(axis=0)
        pec = np.abs(self.s.peculiar_velocities()).mean(axis=0)
        return dict(streaming_share_of_crossings=float((lab[0] - pec[0]) / lab.sum()),
                    events_per_collision=(a[K.A_NCOLL] + a[K.A_NCROSS] + a[K.A_NINVALID]
                                          + a[K.A_NSHIFT]) / nc,
                    crossings_per_collision=a[K.A_NCROSS] / nc,
                    stale_per_collision=a[K.A_NINVALID] / nc, T_end=self.s.temperature(),
                    comoving_cells=bool(getattr(self.s, "comoving", False)))


def median_range(xs):
    return statistics.median(xs), min(xs), max(xs)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("reference", help="Smallenburg Cell binary built with N = 10976")
    ap.add_argument("--scan", nargs="*", default=[], help="binaries at other N (N-scan)")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--collisions", type=float, default=0,
                    help="granshear collisions per measurement (default: as many as the "
                         "reference binary runs)")
    ap.add_argument("--states", nargs="*", default=list(STATES), choices=STATES)
    ap.add_argument("--scan-state", default="lower_0.0142", choices=STATES[1:])
    args = ap.parse_args(argv)
    for b in [args.reference] + args.scan:
        if not (os.path.isfile(b) and os.access(b, os.X_OK)):
            raise SystemExit(f"reference binary {b!r}: not an executable file")
    if args.rounds < 1:
        raise SystemExit(f"--rounds must be >= 1, got {args.rounds}")
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[-1]})
    except (AttributeError, OSError):
        pass
    from granshear.io import timing_record, write_json
    load0 = os.getloadavg()

    # each binary's N is read from its first run (which also warms the page cache)
    groups = [dict(binary=args.reference, states=list(args.states))]
    for b in args.scan:
        groups.append(dict(binary=b, states=[args.scan_state]))
    for g in groups:
        g["engines"] = None
        g["ref"] = {st: [] for st in g["states"]}
        g["ref_cpu"] = {st: [] for st in g["states"]}
        g["rates"] = {st: [] for st in g["states"]}
    # every granshear measurement is paired with a reference run next to it (alternately
    # before and after): this VM's speed drifts by factors within minutes, so only adjacent
    # runs compare
    for r in range(args.rounds):
        order = groups if r % 2 == 0 else groups[::-1]
        for g in order:
            if g["engines"] is None:
                N, c, w, cpu = run_reference(g["binary"])
                g["N"], g["ref_collisions"] = N, c
                print(f"# {g['binary']}: N = {N}, {c} collisions; warming up granshear",
                      file=sys.stderr, flush=True)
                g["engines"] = {st: Engine(st, N) for st in g["states"]}
                g["M"] = int(args.collisions) if args.collisions else c
            for st in (g["states"] if r % 2 == 0 else g["states"][::-1]):
                for item in (("ref", st) if r % 2 == 0 else (st, "ref")):
                    if item == "ref":
                        N, c, w, cpu = run_reference(g["binary"])
                        g["ref"][st].append(c / w)
                        g["ref_cpu"][st].append(c / cpu if cpu > 0 else float("nan"))
                    else:
                        g["rates"][st].append(g["engines"][st].timed(g["M"]))
            print(f"# round {r + 1}/{args.rounds} N = {g['N']} done", file=sys.stderr,
                  flush=True)

    rows = []
    base10 = next((g for g in groups if g["N"] == 10976), None)
    print(f"{'state':<36}{'N':>7}{'gdL/sqrtT':>10}{'granshear/s':>12}{'ref/s':>11}"
          f"{'ratio (median [min, max])':>28}{'ev/coll':>8}{'cross/coll':>11}{'stream':>7}")
    for g in groups:
        for s in g["states"]:
            rr = [a / b for a, b in zip(g["rates"][s], g["ref"][s])]
            m, lo, hi = median_range(rr)
            eng = g["engines"][s]
            row = dict(state=s, label=LABEL[s], N=g["N"], e1=eng.e1, e2=eng.e2,
                       gamma_dot=eng.gd, T_init=eng.T, gdL_sqrtT=eng.gdL_sqrtT,
                       reference=g["binary"], reference_collisions=g["ref_collisions"],
                       reference_rates=g["ref"][s], reference_rates_cpu_time=g["ref_cpu"][s],
                       granshear_rates=g["rates"][s], collisions_per_round=g["M"],
                       ratio_median=m, ratio_min=lo, ratio_max=hi, ratios=rr, **eng.counts())
            if base10 is not None and s in base10["rates"] and g is not base10:
                # cost per collision at this N over that at 10976, round by round
                cr = [b / a for a, b in zip(g["rates"][s], base10["rates"][s])]
                row["cost_per_collision_vs_N10976"] = statistics.median(cr)
            rows.append(row)
            print(f"{LABEL[s]:<36}{g['N']:>7}{eng.gdL_sqrtT:>10.2f}"
                  f"{statistics.median(g['rates'][s]):>12.3e}{statistics.median(g['ref'][s]):>11.3e}"
                  f"{m:>10.2f} [{lo:.2f}, {hi:.2f}]{'':>6}{row['events_per_collision']:>8.2f}"
                  f"{row['crossings_per_collision']:>11.2f}"
                  f"{row['streaming_share_of_crossings']:>7.2f}"
                  + (f"   cost/coll vs N=10976: {row['cost_per_collision_vs_N10976']:.2f}"
                     if "cost_per_collision_vs_N10976" in row else ""), flush=True)
    info = dict(timing_record(load0), rounds=args.rounds, phi=PHI,
                reference="Smallenburg Cell EDMD (C), elastic, FCC start, phi = 0.01",
                rows=rows)
    write_json(OUT, info)
    print(f"load average start {load0[0]:.2f}, end {info['machine']['loadavg_end'][0]:.2f}; "
          f"wrote {OUT}")


if __name__ == "__main__":
    main()
