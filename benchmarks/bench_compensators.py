"""Benchmark: the compensator study (configs/benchmarks/compensators.yaml) batched vs scipy, and its ranking.

Run: ``python benchmarks/bench_compensators.py [-j 2] [--skip-scipy]``.

Runs ``fricctl sweep configs/benchmarks/compensators.yaml`` three times in fresh result files, each in its
own process (as a user would): the batched engine at its defaults (compiled Dormand–Prince 5(4),
rtol 1e-7 / atol 1e-9; every compensator and the AAD's two runs batched), the batched engine at
``--rtol 1e-8 --atol 1e-10`` (the scipy points' own tolerance), and ``--engine scipy`` (LSODA for LuGre,
DOP853 otherwise, rtol 1e-8). It prints

1. a table of wall-clock times with the ratio to the scipy run of the same invocation, the engines the
   rows report and the machine's load average before and after each run;
2. per friction model, the ranking by median residual (lc_amplitude + |steady-state error|) of each run
   (:func:`fricctl.report.tables.compensator_ranking`), and whether the orders agree;
3. the largest per-point difference between the batched and the scipy run of lc_amplitude,
   steady_state_error and control_energy, and the points where the stabilised flag differs.

Timings are wall-clock on a shared machine: the ratios are measured in the same invocation, absolute
times are not comparable between invocations. The first batched run pays for compiling the generated
compensator functions that are not yet in the kernel cache (``~/.cache/fricctl/kernels``).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "benchmarks" / "compensators.yaml"
KEYS = ("lc_amplitude", "steady_state_error", "control_energy", "residual")


def _load() -> str:
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def _sweep(out: Path, *args: str) -> float:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, "-c", "from fricctl.cli import main; main()", "sweep", str(CONFIG), "-o", str(out), "-q",
           *args]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=ROOT)
    return time.perf_counter() - t0


def _ranking(df) -> dict:
    """{"rig / friction model": [(setting, median residual text), …] in rank order}."""
    from fricctl.report.compensators import compensator_ranking

    return {f"{rig} / {fric}": [(r[1], r[4]) for r in rows] for rig, fric, _h, rows in compensator_ranking(df)}


def _tiers(rows) -> list:
    """The ranking as consecutive groups of equal (printed) median residual: ties in any order."""
    out: list = []
    for lab, res in rows:
        if out and out[-1][0] == res:
            out[-1][1].add(lab)
        else:
            out.append((res, {lab}))
    return [frozenset(g) for _, g in out]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-j", "--workers", type=int, default=2)
    ap.add_argument("--skip-scipy", action="store_true", help="batched runs only (no ratio)")
    a = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    from fricctl.report.compensators import compensator_label
    from fricctl.sweep import load_table

    runs = [("batched (rtol 1e-7, default)", []), ("batched (rtol 1e-8)", ["--rtol", "1e-8", "--atol", "1e-10"])]
    if not a.skip_scipy:
        runs.append(("scipy (rtol 1e-8)", ["--engine", "scipy"]))
    tables, times, loads = {}, {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, args in runs:
            out = Path(tmp) / f"{len(tables)}.h5"
            before = _load()
            times[name] = _sweep(out, "-j", str(a.workers), *args)
            loads[name] = (before, _load())
            tables[name] = load_table(out)
            print(f"  {name}: {times[name]:.1f} s", flush=True)
    ref = times.get("scipy (rtol 1e-8)")
    print(f"\ncompensator benchmark, {len(next(iter(tables.values())))} points, -j {a.workers}, {os.cpu_count()} cores")
    print(f"{'run':<30} {'wall [s]':>9} {'vs scipy':>9}  {'engines (rows)':<34} load before → after")
    for name in times:
        eng = tables[name]["engine"].value_counts().to_dict()
        eng_txt = ", ".join(f"{k} {v}" for k, v in eng.items())
        ratio = f"{ref / times[name]:.2f}×" if ref else "-"
        print(f"{name:<30} {times[name]:9.1f} {ratio:>9}  {eng_txt:<34} {loads[name][0]} → {loads[name][1]}")

    ranks = {name: _ranking(df) for name, df in tables.items()}
    names = list(tables)
    for fric in ranks[names[0]]:
        print(f"\nranking (fraction not stabilised, then median residual [m]), rig / friction {fric}:")
        cols = [ranks[n][fric] for n in names]
        print(f"  {'rank':<5}" + "".join(f"{n:<46}" for n in names))
        for i in range(max(len(c) for c in cols)):
            print(f"  {i + 1:<5}" + "".join(f"{(c[i][0] + ' ' + c[i][1]) if i < len(c) else '':<46}" for c in cols))
        same = all([r[0] for r in c] == [r[0] for r in cols[-1]] for c in cols)
        tied = all(_tiers(c) == _tiers(cols[-1]) for c in cols)
        print(f"  orders {'agree' if same else ('agree up to ties (equal residuals)' if tied else 'DIFFER')}")

    if ref:
        sp = tables["scipy (rtol 1e-8)"].set_index("index")
        for name in names[:-1]:
            bt = tables[name].set_index("index")
            print(f"\n{name} vs scipy, per point (max |Δ| over the {len(sp)} points, and where):")
            for k in KEYS:
                d = np.abs(bt[k].astype(float) - sp[k].astype(float))
                i = int(d.idxmax()) if np.isfinite(d).any() else -1
                print(f"  {k:<20} {np.nanmax(d):.3g}  (point {i}: {sp.loc[i, k]:.4g} scipy, {bt.loc[i, k]:.4g} batched)"
                      if i >= 0 else f"  {k:<20} n/a")
            print("  per compensator: max |Δ residual| [m], statuses batched / scipy")
            labels = [compensator_label(v)[0] for v in sp["compensator"]]
            d = np.abs(bt["residual"].astype(float) - sp["residual"].astype(float)).to_numpy()
            for lab in dict.fromkeys(labels):
                m = np.array([x == lab for x in labels])
                sb, ss = bt["status"].to_numpy()[m], sp["status"].to_numpy()[m]
                cnt = lambda a: ", ".join(f"{k} {v}" for k, v in zip(*np.unique(a, return_counts=True)))  # noqa: E731
                print(f"    {lab:<28} {np.nanmax(d[m]):9.3g}   {cnt(sb)} / {cnt(ss)}")
            flips = np.flatnonzero(bt["stabilized"].astype(bool).to_numpy() != sp["stabilized"].astype(bool).to_numpy())
            print(f"  stabilised flag differs at {len(flips)} points {list(sp.index[flips])}")


if __name__ == "__main__":
    main()
