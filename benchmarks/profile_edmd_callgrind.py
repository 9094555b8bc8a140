"""Instructions per EDMD event, by compiled function, counted by valgrind's callgrind.

    taskset -c 0 .venv/bin/python benchmarks/profile_edmd_callgrind.py        # ~6 min

This VM's perf has no hardware counters, so the instruction counts come from callgrind (exact
counts, not samples; a different machine gives the same counts for the same machine code). The
script runs itself under valgrind: a System on the lower branch of (0.80, 0.99) at
gamma_dot* = 0.0142 (N = 10976, phi = 0.01, co-moving cells), 20000 collisions to warm up with
the counting off, then --collisions counted (callgrind_control switches the counting on and off
around them). Prints the instructions per event (collision, crossing, stale rescan or regrid)
of the event loop's own code and of each function it calls (numba compiles scan_two, scan_all,
regrid, cq_update and the calendar's bucket load as separate functions; the rest is inlined),
and writes benchmarks/out/profile_edmd_callgrind.json. Needs valgrind (Debian: apt-get install
valgrind).
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

OUT = Path(__file__).resolve().parent / "out" / "profile_edmd_callgrind.json"
SRC = Path(__file__).resolve().parent.parent / "src"


def child(n, marks):
    sys.path.insert(0, str(SRC))
    from granshear import edmd, theory
    from granshear.edmd import kernels as K
    gd = 0.0142
    T = float(min(theory.temperatures_at(0.8, 0.99, gd)))
    s = edmd.System(10976, gamma_dot=gd, e1=0.8, e2=0.99, T_init=T, seed=1)
    s.run(n_collisions=20000)
    s.read_acc()
    (marks / "start").write_text("x")
    time.sleep(8)                       # the parent switches the counting on
    s.run(n_collisions=n)
    a = s.read_acc()
    (marks / "stop").write_text(" ".join(str(float(a[q])) for q in (
        K.A_NCOLL, K.A_NCROSS, K.A_NINVALID, K.A_NREGRID, K.A_NSHIFT)))
    time.sleep(8)                       # ... and off
    for cres in K.run_events_cm.overloads.values():
        print("LOOP", hex(cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)))


def wait_for(path, timeout):
    t0 = time.time()
    while not path.exists():
        if time.time() - t0 > timeout:
            raise SystemExit(f"timed out waiting for {path}")
        time.sleep(0.5)


def parse(out_file):
    """Self cost (Ir) per function, and (calls, inclusive Ir) of each callee of each function."""
    self_ir, calls, names = {}, {}, {}
    fn, pending = None, None
    lines = Path(out_file).read_text().splitlines()
    for i, s in enumerate(lines):
        if s.startswith("fn="):
            fn = s.split()[0][3:]
            if len(s.split()) > 1:
                names[fn] = s.split(None, 1)[1]
        elif s.startswith("cfn="):
            c = s.split()[0][4:]
            if len(s.split()) > 1:
                names[c] = s.split(None, 1)[1]
            n = int(lines[i + 1].split("=")[1].split()[0])
            cost = int(lines[i + 2].split()[1])
            v = calls.setdefault((fn, c), [0, 0])
            v[0] += n
            v[1] += cost
            pending = i + 2
        elif s and s[0] in "0123456789+-*" and i != pending:
            p = s.split()
            if len(p) > 1:
                self_ir[fn] = self_ir.get(fn, 0) + int(p[1])
    return self_ir, calls, names


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--collisions", type=int, default=100_000)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        return child(a.collisions, Path(a.child))
    if a.collisions < 1000:
        ap.error("--collisions must be >= 1000")
    for tool in ("valgrind", "callgrind_control"):
        if shutil.which(tool) is None:
            raise SystemExit(f"{tool} not found (Debian: apt-get install valgrind)")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        out_file = tmp / "callgrind.out"
        env = dict(os.environ, NUMBA_NUM_THREADS="1")
        p = subprocess.Popen(["valgrind", "--tool=callgrind", "--instr-atstart=no",
                              f"--callgrind-out-file={out_file}", sys.executable, __file__,
                              "--collisions", str(a.collisions), "--child", str(tmp)],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                             env=env)
        print("# under valgrind: importing and warming up (~3 min)", file=sys.stderr, flush=True)
        wait_for(tmp / "start", 1800)
        subprocess.run(["callgrind_control", "-i", "on", str(p.pid)], check=True,
                       capture_output=True)
        print(f"# counting {a.collisions} collisions (~1 min per 10^5)", file=sys.stderr,
              flush=True)
        wait_for(tmp / "stop", 3600)
        subprocess.run(["callgrind_control", "-i", "off", str(p.pid)], check=True,
                       capture_output=True)
        stdout, _ = p.communicate(timeout=600)
        ncoll, ncross, nstale, nregrid, nshift = map(float, (tmp / "stop").read_text().split())
        self_ir, calls, names = parse(out_file)
    loop_addr = next(line.split()[1] for line in stdout.splitlines() if line.startswith("LOOP"))
    events = ncoll + ncross + nstale + nregrid + nshift
    total = sum(self_ir.values())
    loop = next((f for f, nm in names.items() if nm.endswith(loop_addr[2:])), None)
    if loop is None:
        loop = max(self_ir, key=self_ir.get)
    rows = [dict(what="everything counted", calls=None, ir_per_call=None,
                 ir_per_event=total / events),
            dict(what="event loop, own code (crossings, collision updates, calendar inline)",
                 calls=None, ir_per_call=None, ir_per_event=self_ir.get(loop, 0) / events)]
    known = {int(ncoll): "scan_two (the collision's scan, once per collision)",
             int(nstale): "scan_all (stale-candidate rescans)",
             int(nregrid): "regrid (co-moving cells)"}
    for (f, c), (n, ir) in sorted(calls.items(), key=lambda kv: -kv[1][1]):
        if f == loop and ir > 0.005 * total:
            what = known.get(n, "calendar: bucket load (_slow)" if 3 < events / n < 12 else
                             "cq_update (partners' calendar entries) or other")
            rows.append(dict(what=f"{what} [{names.get(c, c)}]", calls=n, ir_per_call=ir / n,
                             ir_per_event=ir / events))
    print(f"N = 10976 lower branch, {a.collisions} collisions: {events:.0f} events "
          f"({ncross / ncoll:.2f} crossings, {nstale / ncoll:.3f} stale rescans per collision, "
          f"{nregrid:.0f} regrids)")
    print(f"{'':70s} {'calls':>8s} {'Ir/call':>10s} {'Ir/event':>9s}")
    for r in rows:
        print(f"{r['what'][:70]:70s} {r['calls'] if r['calls'] is not None else '':>8} "
              f"{'' if r['ir_per_call'] is None else format(r['ir_per_call'], '.0f'):>10s} "
              f"{r['ir_per_event']:9.0f}")
    print("(callees are named by their call counts: one scan_two per collision, one scan_all "
          "per stale rescan, one regrid per regrid, a bucket load per ~6 events)")
    sys.path.insert(0, str(SRC))
    from granshear.io import provenance, write_json
    write_json(OUT, dict(provenance(dict(n_particles=10976, state="lower_0.0142",
                                         collisions=a.collisions)),
                         events=events, collisions=ncoll, crossings=ncross, stale=nstale,
                         regrids=nregrid, rows=rows))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main(sys.argv[1:])
