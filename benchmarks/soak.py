"""Reliability soak: the fuzz and interruption tests with larger budgets (issue 7).

    python benchmarks/soak.py                 # fuzz ×10, 100 run kill cycles, 5 interrupted sweeps
    python benchmarks/soak.py --fuzz-scale 3 --cycles 30 --sweeps 2

It runs pytest on tests/test_fuzz_config.py and tests/test_interrupt.py (including the ``slow``
soak tests) with FRICCTL_FUZZ_SCALE, FRICCTL_SOAK_CYCLES and FRICCTL_SOAK_SWEEPS set, and prints
the counters the tests report (generated configs tried, kill/resume cycles).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fuzz-scale", type=float, default=10.0, help="multiplier of the hypothesis example budgets")
    ap.add_argument("--cycles", type=int, default=100, help="signal cycles against fricctl run")
    ap.add_argument("--sweeps", type=int, default=5, help="sweeps interrupted 4 times each, then resumed")
    a = ap.parse_args()
    env = dict(os.environ, FRICCTL_FUZZ_SCALE=str(a.fuzz_scale), FRICCTL_SOAK_CYCLES=str(a.cycles),
               FRICCTL_SOAK_SWEEPS=str(a.sweeps))
    cmd = [sys.executable, "-m", "pytest", "-q", "-s", "-p", "no:cacheprovider", "-m", "slow or not slow",
           "tests/test_fuzz_config.py", "tests/test_interrupt.py"]
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    for line in r.stdout.splitlines():
        if line.startswith(("[fuzz counts]", "[interrupt cycles]", "[soak]")) or " passed" in line or " failed" in line:
            print(line.strip())
    if r.returncode:
        print(r.stdout[-5000:], r.stderr[-2000:], sep="\n")
    return r.returncode


if __name__ == "__main__":
    sys.exit(main())
