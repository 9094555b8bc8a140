"""Instructions per EDMD event, by compiled function, counted by valgrind's callgrind.

    taskset -c 0 .venv/bin/python benchmarks/profile_edmd_callgrind.py        # ~6 min
    taskset -c 0 .venv/bin/python benchmarks/profile_edmd_callgrind.py --blocks 40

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

--blocks K also counts every machine instruction of the event loop (callgrind --dump-instr) and
prints its K hottest stretches of straight-line code (consecutive instructions executed equally
often: a basic block, or a few adjacent ones): offset in the loop's code, executions per event,
length, instructions per event and their mnemonics (disassembled with objdump from the loop's
code bytes, which the child writes). Executions per event tell the path: ~0.9 once per
crossing, ~0.09 once per collision, > 1 a loop over cells or candidates.
"""
from __future__ import annotations

import argparse
import ctypes
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

OUT = Path(__file__).resolve().parent / "out" / "profile_edmd_callgrind.json"
SRC = Path(__file__).resolve().parent.parent / "src"
CODE_BYTES = 1 << 17        # the event loop's machine code is ~20 kB; the rest is not executed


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
        p = cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)
        print("LOOP", hex(p))
        (marks / "code.bin").write_bytes(ctypes.string_at(p, readable_bytes(p, CODE_BYTES)))


def readable_bytes(p, n):
    """min(n, bytes from address p to the end of its mapping in /proc/self/maps)."""
    for line in Path("/proc/self/maps").read_text().splitlines():
        lo, hi = (int(x, 16) for x in line.split()[0].split("-"))
        if lo <= p < hi:
            return min(n, hi - p)
    raise RuntimeError(f"address {p:#x} is not mapped")


def wait_for(path, timeout):
    t0 = time.time()
    while not path.exists():
        if time.time() - t0 > timeout:
            raise SystemExit(f"timed out waiting for {path}")
        time.sleep(0.5)


def parse(out_file):
    """Self cost (Ir) per function, (calls, inclusive Ir) of each callee of each function, the
    functions' names, and each function's self cost per position (with --dump-instr=yes
    --dump-line=no a position is an instruction address: absolute 0x..., relative +n / -n, or
    * for the same; functions are keyed by their compressed id, so a function named once and
    referred to by its id later is one function)."""
    self_ir, calls, names, at = {}, {}, {}, {}
    fn, pending, pos = None, None, 0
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
        elif s and s[0] in "0123456789+-*":
            p = s.split()
            tok = p[0]
            if tok[0] in "+-":
                pos += int(tok, 0)
            elif tok != "*":
                pos = int(tok, 0)
            if i != pending and len(p) > 1:   # not a call's inclusive cost
                self_ir[fn] = self_ir.get(fn, 0) + int(p[1])
                f_at = at.setdefault(fn, {})
                f_at[pos] = f_at.get(pos, 0) + int(p[1])
    return self_ir, calls, names, at


def hot_blocks(code_file, base, counts, events, k):
    """The k stretches of consecutive instructions with equal counts that cost the most."""
    dis = subprocess.run(["objdump", "-D", "-b", "binary", "-m", "i386:x86-64", str(code_file)],
                         check=True, capture_output=True, text=True).stdout
    end = max(counts) - base
    runs = []
    for line in dis.splitlines():
        head, _, rest = line.partition(":")
        try:
            off = int(head.strip(), 16)
        except ValueError:
            continue
        if off > end:
            break
        fields = rest.split("\t")
        if len(fields) < 3:
            continue
        mnem = fields[2].split()[0] if fields[2].split() else ""
        c = counts.get(base + off, 0) / events
        if runs and abs(runs[-1]["per_event"] - c) < 1e-12:
            runs[-1]["mnemonics"].append(mnem)
        else:
            runs.append(dict(offset=off, per_event=c, mnemonics=[mnem]))
    for r in runs:
        r["n"] = len(r["mnemonics"])
        r["ir_per_event"] = r["per_event"] * r["n"]
    runs = [r for r in runs if r["per_event"] > 0]
    return sorted(runs, key=lambda r: -r["ir_per_event"])[:k]


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--collisions", type=int, default=100_000)
    ap.add_argument("--blocks", type=int, default=0, metavar="K",
                    help="also print the event loop's K hottest stretches of machine code")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        return child(a.collisions, Path(a.child))
    if a.collisions < 1000:
        ap.error("--collisions must be >= 1000")
    if a.blocks < 0:
        ap.error("--blocks must be >= 0")
    for tool in ("valgrind", "callgrind_control") + (("objdump",) if a.blocks else ()):
        if shutil.which(tool) is None:
            raise SystemExit(f"{tool} not found (Debian: apt-get install valgrind)")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        out_file = tmp / "callgrind.out"
        env = dict(os.environ, NUMBA_NUM_THREADS="1")
        instr = ["--dump-instr=yes", "--dump-line=no"] if a.blocks else []
        p = subprocess.Popen(["valgrind", "--tool=callgrind", "--instr-atstart=no", *instr,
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
        self_ir, calls, names, at = parse(out_file)
        loop_addr = next(line.split()[1] for line in stdout.splitlines()
                         if line.startswith("LOOP"))
        events = ncoll + ncross + nstale + nregrid + nshift
        loop = next((f for f, nm in names.items() if nm.endswith(loop_addr[2:])), None)
        if loop is None:
            loop = max(self_ir, key=self_ir.get)
        blocks = (hot_blocks(tmp / "code.bin", int(loop_addr, 16), at.get(loop, {}), events,
                             a.blocks) if a.blocks else [])
    total = sum(self_ir.values())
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
    if blocks:
        print(f"\nThe event loop's {len(blocks)} hottest stretches of straight-line code "
              f"(executions per event: {ncross / events:.3f} = once per crossing, "
              f"{ncoll / events:.3f} = once per collision)")
        print(f"{'offset':>7s} {'per event':>9s} {'instr':>5s} {'Ir/event':>8s}  mnemonics")
        for b in blocks:
            print(f"{b['offset']:7x} {b['per_event']:9.3f} {b['n']:5d} {b['ir_per_event']:8.1f}  "
                  + " ".join(b["mnemonics"])[:90])
    sys.path.insert(0, str(SRC))
    from granshear.io import provenance, write_json
    write_json(OUT, dict(provenance(dict(n_particles=10976, state="lower_0.0142",
                                         collisions=a.collisions)),
                         events=events, collisions=ncoll, crossings=ncross, stale=nstale,
                         regrids=nregrid, rows=rows, blocks=blocks))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main(sys.argv[1:])
