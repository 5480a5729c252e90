"""Benchmark of ``fricctl tune``: the default candidates × 200 samples × 10 s on the IP02 preset.

Writes a FIT.yaml consistent with the IP02 preset's friction (the exponential map at the seed's Table 1 levels,
F_v = B_eq = 4.3 N s/m) with the correlation matrix ``fricctl identify`` reports for
examples/data/friction_map.csv and standard errors of a short, noisy recording (5 % on F_c and F_s, 10 % on
v_s, 7 % on F_v: 20–60 times the map's, so that the samples differ in their outcome), then runs
``fricctl tune`` on it as a separate process, timed whole (interpreter start, imports, the sweep, the
summary, the figure, chosen.yaml), and prints the ranked table with the whole-process time and the share
of it that the batched engine took (the rows' engine time, summed over the workers).

    python benchmarks/tune.py [-n 200] [--t-final 10] [-j 2] [-o results/bench_tune] [--export c]

Not part of the test run (it takes about a minute or more on the 2-core machine).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

FIT = """\
# benchmarks/tune.py: an exponential fit consistent with the IP02 preset (Table 1 levels, F_v = B_eq);
# correlation of `fricctl identify examples/data/friction_map.csv`, standard errors of a short noisy record.
plant:
  friction: {model: exponential, F_c: 0.431, F_s: 0.844, v_s: 0.105, F_v: 4.3}
fit:
  model: exponential
  steps:
  - name: static map
    parameters:
      F_c: {value: 0.431, unit: N, stderr: 0.0216, at_bound: null, interval_method: linearised, physical_range: [0.0, null]}
      F_s: {value: 0.844, unit: N, stderr: 0.0422, at_bound: null, interval_method: linearised, physical_range: [0.0, null]}
      v_s: {value: 0.105, unit: m/s, stderr: 0.0105, at_bound: null, interval_method: linearised, physical_range: [0.0, null]}
      F_v: {value: 4.3, unit: N s/m, stderr: 0.3, at_bound: null, interval_method: linearised, physical_range: [0.0, null]}
    correlation:
      names: [F_c, F_s, v_s, F_v]
      matrix:
      - [1.0, 0.274, -0.725, -0.949]
      - [0.274, 1.0, -0.477, -0.258]
      - [-0.725, -0.477, 1.0, 0.628]
      - [-0.949, -0.258, 0.628, 1.0]
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", "--samples", type=int, default=200)
    ap.add_argument("--t-final", type=float, default=10.0)
    ap.add_argument("-j", "--workers", type=int, default=2)
    ap.add_argument("-o", "--out", type=Path, default=Path("results/bench_tune"))
    ap.add_argument("--export", default=None)
    ap.add_argument("--keep", action="store_true", help="resume an existing result instead of --force")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    fit = a.out / "ip02.fit.yaml"
    fit.write_text(FIT)
    out = a.out / "ip02_tune.h5"
    cmd = [sys.executable, "-m", "fricctl", "tune", str(fit), "-o", str(out), "-n", str(a.samples), "--t-final",
           str(a.t_final), "-j", str(a.workers), "-q"] + ([] if a.keep else ["--force"])
    if a.export:
        cmd += ["--export", a.export]
    import resource

    load0 = os.getloadavg()
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the tune process and its (joined) pool workers
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    load1 = os.getloadavg()
    sys.stdout.write(r.stdout)
    if r.returncode:
        sys.stderr.write(r.stderr)
        return r.returncode
    import h5py
    import numpy as np

    with h5py.File(out, "r") as f:
        wt = np.asarray(f["table/wall_time"][()], float)
        eng = np.asarray([x.decode() if isinstance(x, bytes) else str(x) for x in f["table/engine"][()]])
        n = wt.size
        samp = json.loads(f["tune"].attrs["sampling"])
        names = [x.decode() if isinstance(x, bytes) else x for x in f["tune/summary/name"][()]]
    engine_s = float(np.nansum(wt))
    batched = int(np.count_nonzero(np.char.startswith(eng.astype(str), "batch")))
    print()
    print(f"benchmark: {len(names)} candidates run × {a.samples} samples × {a.t_final:g} s = {n} points, "
          f"-j {a.workers}, distribution {samp['distribution']}")
    print(f"whole process {wall:.1f} s (load average before {load0[0]:.2f}, after {load1[0]:.2f}; "
          f"{os.cpu_count()} cores)")
    print(f"CPU of the process and its workers {cpu:.1f} s (user + system): on {a.workers} idle cores at best "
          f"{cpu / a.workers:.1f} s")
    print(f"batched engine (the rows' engine time, summed over the workers): {engine_s:.1f} s = "
          f"{engine_s / (wall * a.workers):.0%} of {a.workers} × the whole time; {batched}/{n} rows batched")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
