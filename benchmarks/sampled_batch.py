"""Benchmark: a batch of sampled-data rows on the IP02 rig (the ``fricctl tune`` workload), with the
compensator blocks evaluated row by row ("before") and stacked over the rows ("after").

Run: ``python benchmarks/sampled_batch.py`` (``--rows 200 --t-final 10``; ``--quick``: 40 rows, 2 s).

The rows: the Quanser IP02 preset (500 Hz, quantised noisy encoders, low-pass velocity, motor with its
10 V limit, end stops), LuGre plant, LQR on the viscous design, θ0 spread over [0.05, 0.1] rad, each row its
own noise seed, through :func:`fricctl.experiment.batching.run_batch_metrics` (the sweep's batched route:
the sampled loop with one compiled call per sample interval for all rows, metrics per row). Three cases:
no compensator, ``lugre_observer``, ``aad`` (its two passes: the identification run with the monitoring
block, each row's frequency identification, the adaptive run). "before" sets
:data:`fricctl.sim.sampled.compensation.STACK_ROWS` beyond the batch (each block's ``output`` and
``derivative`` called row by row, the path before the stacked evaluation), "after" keeps the default.
Both are run in this invocation, so their ratio is measured under the same load; the script checks that
every row's metrics are the same in both (bit for bit) and prints where the AAD's time goes
(sampled passes vs the per-row identification).

Timings are wall-clock on a shared machine (``uptime`` is printed before and after): compare ratios
within one run, not absolute times across runs.
"""

from __future__ import annotations

import argparse
import os
import time

# one BLAS thread, as the CLI sets it (fricctl/cli/__init__.py) before numpy's first import: multithreaded
# OpenBLAS on a busy machine makes each of the identification's small lstsq calls tens of times slower
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

import fricctl.experiment.aad as aad_protocol  # noqa: E402
import fricctl.sim.sampled.compensation as compensation  # noqa: E402
from fricctl.experiment.batching import run_batch_metrics  # noqa: E402
from fricctl.experiment.config import validate  # noqa: E402

CASES = {"LQR": None, "LQR + lugre_observer": {"kind": "lugre_observer"}, "LQR + aad": {"kind": "aad"}}


def configs(comp, n: int, t_final: float):
    out = []
    for i, th in enumerate(np.linspace(0.05, 0.1, n)):
        d = {"name": f"p{i}", "plant": {"friction": {"model": "lugre"}, "initial": {"theta": float(th)}},
             "controller": {"kind": "lqr", "design": {"model": "viscous"}},
             "simulation": {"t_final": t_final}, "rig": {"preset": "quanser_ip02", "sensors": {"seed": i}}}
        if comp is not None:
            d["compensator"] = comp
        out.append(validate(d))
    return out


class _Timed:
    """Wall time spent in the AAD protocol's ``adapt`` (the per-row identification)."""

    def __init__(self):
        self.total = 0.0
        self.orig = aad_protocol.adapt

    def __enter__(self):
        def adapt(*a, **k):
            t0 = time.perf_counter()
            try:
                return self.orig(*a, **k)
            finally:
                self.total += time.perf_counter() - t0

        aad_protocol.adapt = adapt
        return self

    def __exit__(self, *exc):
        aad_protocol.adapt = self.orig


def run(cfgs, stacked: bool):
    old = compensation.STACK_ROWS
    compensation.STACK_ROWS = compensation.STACK_ROWS if stacked else len(cfgs) + 1
    try:
        with _Timed() as tm:
            t0 = time.perf_counter()
            runs, res = run_batch_metrics(cfgs)
            wall = time.perf_counter() - t0
    finally:
        compensation.STACK_ROWS = old
    return runs, res, wall, tm.total


def _same(a, b) -> bool:
    def eq(x, y):
        if isinstance(x, float) and isinstance(y, float):
            return x == y or (np.isnan(x) and np.isnan(y))
        return x == y

    return all(r.metrics.keys() == s.metrics.keys() and all(eq(r.metrics[k], s.metrics[k]) for k in r.metrics)
               and np.array_equal(r.sim.x, s.sim.x, equal_nan=True) for r, s in zip(a, b))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=200)
    ap.add_argument("--t-final", type=float, default=10.0)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    a = ap.parse_args()
    if a.quick:
        a.rows, a.t_final = 40, 2.0
    print("uptime before:", os.popen("uptime").read().strip())
    run_batch_metrics(configs(CASES["LQR + aad"], 1, 0.1))  # load the kernels and the imports outside the timing
    rs = a.rows * a.t_final
    print(f"\nIP02 rig (500 Hz, encoders, motor, end stops), LuGre, {a.rows} rows x {a.t_final:g} s, batched sampled "
          f"engine (rtol 1e-7); 'before': blocks row by row, 'after': stacked over the rows")
    head = f"{'case':<22}{'blocks':<8}{'wall [s]':>10}{'rows/s':>9}{'ms/row-s':>10}{'after/before':>14}  statuses"
    print(head)
    notes = []
    for name in a.cases:
        cfgs = configs(CASES[name], a.rows, a.t_final)
        if CASES[name] is None:  # no blocks: one path
            runs, res, wall, _ = run(cfgs, True)
            st = sorted({str(r.sim.status) for r in runs})
            print(f"{name:<22}{'-':<8}{wall:>10.2f}{a.rows / wall:>9.1f}{1e3 * wall / rs:>10.2f}{'':>14}  {st}")
            continue
        before = run(cfgs, False)
        after = run(cfgs, True)
        for lab, (runs, res, wall, ident) in (("before", before), ("after", after)):
            st = sorted({str(r.sim.status) for r in runs})
            ratio = f"{after[2] / before[2]:.3f}" if lab == "after" else ""
            print(f"{name:<22}{lab:<8}{wall:>10.2f}{a.rows / wall:>9.1f}{1e3 * wall / rs:>10.2f}{ratio:>14}  {st} "
                  f"[{res.engine}]")
            if ident:
                notes.append(f"{name} {lab}: identification (per row, scipy least_squares) {ident:.2f} s, the rest "
                             f"(two sampled passes, metrics) {wall - ident:.2f} s")
        notes.append(f"{name}: every row's metrics and trajectory the same before and after (bit for bit): "
                     f"{_same(before[0], after[0])}")
    print("\n".join(notes))
    print("uptime after:", os.popen("uptime").read().strip())


if __name__ == "__main__":
    main()
