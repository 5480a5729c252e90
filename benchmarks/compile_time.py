"""Cold compile time of each kind of the batched integrator, and where it goes (numba's compile events).

    python benchmarks/compile_time.py [KIND ...]      (default: smooth hard smooth_comp hard_comp smooth_rodas)

Each kind is compiled in a child process with an empty ``FRICCTL_CACHE`` (nothing loaded from a cache),
one after the other, so the numbers add up to what a first sweep needing every kind pays on one core.
Prints per kind the whole compile (wall and CPU seconds: the CPU time hardly depends on the load) and the
functions that took longest (inclusive wall times, as numba reports them), and the machine's load average: on a shared 2-core machine a compile takes 2–4 × longer
at load 4 than at load 1.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

CHILD = r"""
import json, sys, time
from numba.core import event
from fricctl.sim.batch.compiled import build, engine
kind = sys.argv[1]
key = {v: k for k, v in build.KINDS.items()}[kind]
with event.install_recorder("numba:compile") as rec:
    t, c = time.perf_counter(), time.process_time()
    build._compile_entry(key)
    dt, cpu = time.perf_counter() - t, time.process_time() - c
starts, durs = {}, {}
for ts, ev in rec.buffer:
    key = (id(ev.data["dispatcher"]), str(ev.data["args"]))
    name = ev.data["dispatcher"].py_func.__qualname__
    if ev.is_start:
        starts[key] = ts
    elif key in starts:
        durs[name] = durs.get(name, 0.0) + ts - starts.pop(key)
print(json.dumps({"seconds": dt, "cpu": cpu, "top": sorted(durs.items(), key=lambda kv: -kv[1])[1:7]}))
"""


def main(argv=None) -> int:
    kinds = (argv if argv is not None else sys.argv[1:]) or ["smooth", "hard", "smooth_comp", "hard_comp", "smooth_rodas"]
    rows = []
    for kind in kinds:
        with tempfile.TemporaryDirectory(prefix="fricctl-ct-") as cache:
            load0 = os.getloadavg()[0]
            out = subprocess.run([sys.executable, "-c", CHILD, kind], env={**os.environ, "FRICCTL_CACHE": cache},
                                 capture_output=True, text=True)
            if out.returncode:
                print(out.stderr[-2000:], file=sys.stderr)
                return 1
            r = json.loads(out.stdout.strip().splitlines()[-1])
            rows.append((kind, r, load0, os.getloadavg()[0]))
            print(f"{kind}: {r['seconds']:.1f} s wall, {r['cpu']:.1f} s CPU (load {load0:.1f} -> "
                  f"{os.getloadavg()[0]:.1f})", flush=True)
            for name, s in r["top"]:
                print(f"    {name:48s} {s:6.1f} s")
    print("\n| kind | cold compile, wall | CPU | load before → after |\n|---|---|---|---|")
    for kind, r, a, b in rows:
        print(f"| {kind} | {r['seconds']:.1f} s | {r['cpu']:.1f} s | {a:.1f} → {b:.1f} |")
    print(f"| the {len(rows)}, one after the other | {sum(r['seconds'] for _, r, _, _ in rows):.1f} s | "
          f"{sum(r['cpu'] for _, r, _, _ in rows):.1f} s | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
