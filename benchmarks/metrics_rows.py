"""Per-row cost of the metrics of a batched sweep chunk, against the numpy implementation they replaced.

    PYTHONPATH=$PWD python benchmarks/metrics_rows.py SWEEP.yaml [--points 1000] [--repeat 5] [--base REV]

Integrates one worker chunk of ``--points`` points of the sweep (evenly spread over its grid, as a pool
worker does: one core), keeps the inputs of :func:`fricctl.experiment.measure.metrics_for_rows`, then
times on the same rows

* ``metrics_for_rows`` (the whole per-row metrics of the chunk: grouping, the diverged rows one by one,
  status, stuck fraction, predicted cost);
* ``compute_metrics_batch`` on the rows that reached t_final, 64 at a time (the old code's blocks);

for this tree and for the code of git revision ``--base`` (default e70cde8, before the compiled pass),
loaded from ``git show`` into separate modules. It checks that every metric of every row is the same
bit for bit and prints a table of ms per row (the best of ``--repeat``) with the ratio base / new and
the machine's load.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
import types

import numba
import numpy as np


def _module(name: str, source: str, deps: dict) -> types.ModuleType:
    """A module from source text, its ``from X import …`` of the modules in ``deps`` bound to those."""
    mod = types.ModuleType(name)
    saved = {k: sys.modules.get(k) for k in deps}
    sys.modules.update(deps)
    try:
        exec(compile(source, f"<{name}>", "exec"), mod.__dict__)
    finally:
        for k, v in saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v
    return mod


def base_modules(rev: str):
    """(metrics, measure) of revision ``rev``."""
    show = lambda p: subprocess.run(["git", "show", f"{rev}:{p}"], check=True, capture_output=True, text=True).stdout
    met = _module("base_metrics", show("fricctl/analysis/metrics.py"), {})
    mea = _module("base_measure", show("fricctl/experiment/measure.py"), {"fricctl.analysis.metrics": met})
    return met, mea


def capture_chunk(path: str, points: int):
    """The arguments of ``metrics_for_rows`` in one worker chunk of ``points`` points of the sweep."""
    import fricctl.experiment.batching as batching
    from fricctl.sweep.grid import resolve
    from fricctl.sweep.spec import load_sweep
    from fricctl.sweep.worker import make_tasks, run_chunk, with_configs

    sw = load_sweep(path)
    grid = resolve(sw)
    opts = {"engine": "auto", "rtol": sw.batch.get("rtol"), "atol": sw.batch.get("atol"), "traj_samples": 0}
    idx = np.linspace(0, grid.n - 1, points).astype(int).tolist()
    got = []
    real = batching.metrics_for_rows

    def keep(*args):
        got.append(args)
        return real(*args)

    batching.metrics_for_rows = keep
    try:
        run_chunk(with_configs(make_tasks(grid, idx, points, opts)[0], grid))
    finally:
        batching.metrics_for_rows = real
    return got[0]


def _bits_equal(a: dict, b: dict) -> bool:
    if list(a) != list(b):
        return False
    for k in a:
        x, y = a[k], b[k]
        if type(x) is not type(y):
            return False
        if isinstance(x, float):
            if not (np.float64(x).view(np.int64) == np.float64(y).view(np.int64) or (math.isnan(x) and math.isnan(y))):
                return False
        elif x != y:
            return False
    return True


def best(f, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep")
    ap.add_argument("--points", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--base", default="e70cde8")
    a = ap.parse_args()
    from fricctl.sim.batch.compiled import threads

    threads.set_default(1)
    from fricctl.analysis import metrics as new_met
    from fricctl.experiment import measure as new_mea

    old_met, old_mea = base_modules(a.base)
    cfgs, sims, us, infos = capture_chunk(a.sweep, a.points)
    n = len(cfgs)
    ok = [b for b in range(n) if sims[b].success and not sims[b].sampled and np.isfinite(sims[b].x[:, :2]).all()]
    cfg, info = cfgs[ok[0]], infos[ok[0]]
    m = cfg.metrics
    Q, R = new_mea._weights(cfg, info)
    kw = dict(Q=Q, R=R, p_ref=m.p_ref, tail_fraction=m.tail_fraction, ball_theta=m.ball_theta, ball_p=m.ball_p,
              converged_tol=m.converged_tol, kind=cfg.plant.kind)
    t = sims[ok[0]].t
    blocks = [ok[s:s + 64] for s in range(0, len(ok), 64)]
    stacked = [(np.stack([sims[b].x for b in i]), np.stack([us[b] for b in i])) for i in blocks]

    def batch_old():
        return [r for X, U in stacked for r in old_met.compute_metrics_batch(t, X, U, **kw)]

    def batch_new():
        return [r for i in blocks for r in new_met.compute_metrics_batch(t, [sims[b].x for b in i], [us[b] for b in i], **kw)]

    # the rows' metrics dicts are filled in place by _run_metrics: each call gets fresh ones
    rows_old = lambda: old_mea.metrics_for_rows(cfgs, sims, us, infos)
    rows_new = lambda: new_mea.metrics_for_rows(cfgs, sims, us, infos)
    same_batch = all(_bits_equal(x, y) for x, y in zip(batch_old(), batch_new()))
    same_rows = all(_bits_equal(x, y) for x, y in zip(rows_old(), rows_new()))
    times = {"compute_metrics_batch": (best(batch_old, a.repeat) / len(ok), best(batch_new, a.repeat) / len(ok)),
             "metrics_for_rows": (best(rows_old, a.repeat) / n, best(rows_new, a.repeat) / n)}
    load = os.getloadavg()
    print(f"{a.sweep}: {n} points in the chunk, {len(ok)} reached t_final on the common grid, "
          f"{n - len(ok)} measured one by one; {t.size} samples; best of {a.repeat}; "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(f"bit-identical to {a.base}: compute_metrics_batch {same_batch}, metrics_for_rows {same_rows}")
    print(f"| | base {a.base} (ms/row) | this tree (ms/row) | base / new |")
    print("|---|---|---|---|")
    for k, (o, w) in times.items():
        print(f"| {k} | {o * 1e3:.4f} | {w * 1e3:.4f} | {o / w:.1f}× |")


if __name__ == "__main__":
    main()
