"""Benchmark: batched integrator (fricctl.sim.batch) vs a plain per-trajectory scipy solve_ivp loop.

Run: ``python benchmarks/bench_batch.py`` (``--quick`` for a smaller grid).

1. **Per-trajectory time at equal accuracy.** LuGre plant, LQR on the viscous design, 20 s runs
   from a spread of (θ0, ω0). A reference per trajectory comes from the scipy path at
   DOP853 rtol 1e-11. The batch (numba DP5) integrates a batch of rows; its
   error is max |Δp| on the save grid against the references. The scipy loop
   (``fricctl.experiment.run.simulate_loop`` — event-driven solve_ivp, one trajectory at a time) is
   then run over a ladder of rtol, and the loosest rtol whose error is ≤ the batch's error gives the
   scipy time at equal accuracy. The same is done for the hard Coulomb model (compiled DP5 with
   located stick/slip events against the event-driven stick/slip state machine of the scipy path).
2. **Domain-of-attraction grid.** 100 × 100 (θ0, ω0), LuGre plant, 20 s each, dt_save = 0.01 s,
   through the sweep machinery with 2 worker processes (what ``fricctl sweep --workers 2`` does:
   resolve and validate the grid, batched integration, ``compute_metrics`` per trajectory, HDF5),
   wall-clock time on this machine. The grid runs at batch rtol 1e-5 (a stabilised / not
   stabilised map does not need 1e-7); the benchmark checks on a 30 × 30 sub-grid that the
   classification is identical to rtol 1e-7 and prints the number of disagreements.

The batch is run at two tolerances (rtol 1e-7, the default, and 1e-5); each is matched with the
loosest scipy rtol that is at least as accurate.

Timings are wall-clock and include whatever else runs on the machine: the ratios are measured in
the same run, so they are comparable; absolute times are not.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from fricctl.experiment.config import set_dotted, validate
from fricctl.experiment.run import build_controller, build_loop, build_problem, simulate_loop
from fricctl.experiment.batching import run_batch_metrics
from fricctl.sim.batch import run_batch

BASE = {
    "plant": {"kind": "cartpole", "friction": {"model": "lugre"}},
    "controller": {"kind": "lqr", "design": {"model": "viscous"}},
    "simulation": {"t_final": 20.0, "dt_save": 0.01},
}


def cfgs_for(model, thetas, omegas, **sim):
    d = set_dotted(BASE, "plant.friction.model", model)
    for k, v in sim.items():
        d = set_dotted(d, f"simulation.{k}", v)
    return [validate(set_dotted(set_dotted(d, "plant.initial.theta", float(th)), "plant.initial.omega", float(om)))
            for th, om in zip(thetas, omegas)]


def scipy_loop(cfgs):
    """Plain loop: one event-driven solve_ivp per trajectory (the single-run path)."""
    out = []
    t0 = time.perf_counter()
    for c in cfgs:
        ctrl, _ = build_controller(c)
        sim, _ = simulate_loop(c, build_loop(c, ctrl))
        out.append(sim.x[:, 0] if sim.success else None)
    return out, (time.perf_counter() - t0) / len(cfgs)


def err(xs, refs):
    e = 0.0
    for x, r in zip(xs, refs):
        if x is None or r is None or x.shape != r.shape:
            return np.inf
        e = max(e, float(np.max(np.abs(x - r))))
    return e


def equal_accuracy(model, n_sample, n_batch, rtols, method, engine, step=None, batch_rtol=1e-7):
    rng = np.random.default_rng(0)
    th = rng.uniform(-0.35, 0.35, n_batch)
    om = rng.uniform(-1.0, 1.0, n_batch)
    th[:n_sample] = np.linspace(-0.3, 0.3, n_sample)
    om[:n_sample] = np.linspace(0.5, -0.5, n_sample)
    ref_cfgs = cfgs_for(model, th[:n_sample], om[:n_sample], method="DOP853", rtol=1e-11, atol=1e-13)
    refs, _ = scipy_loop(ref_cfgs)
    cfgs = cfgs_for(model, th, om)
    problems = [build_problem(c, build_controller(c)[0]) for c in cfgs]
    t0 = time.perf_counter()
    res = run_batch(problems, engine=engine, rtol=batch_rtol, atol=batch_rtol * 1e-2)
    t_batch = (time.perf_counter() - t0) / n_batch
    t_batch1 = float("nan")
    if res.engine == "numba":  # the same batch on one thread: time per trajectory per core
        from fricctl.sim.batch.compiled import threads

        with threads.limited(1):
            t0 = time.perf_counter()
            run_batch(problems, engine=engine, rtol=batch_rtol, atol=batch_rtol * 1e-2)
            t_batch1 = (time.perf_counter() - t0) / n_batch
    e_batch = err([res.x[b, :, 0] for b in range(n_sample)], refs)
    rows = []
    chosen = None
    for rt in rtols:
        xs, t_s = scipy_loop(cfgs_for(model, th[:n_sample], om[:n_sample], method=method, rtol=rt, atol=rt * 1e-2))
        e = err(xs, refs)
        rows.append((rt, e, t_s))
        if e <= e_batch and chosen is None:
            chosen = (rt, e, t_s)
    if chosen is None:  # scipy never reached the batch's accuracy on the ladder: take the tightest
        chosen = rows[-1]
    return dict(model=model, engine=f"{res.engine} rtol {batch_rtol:.0e}", n_batch=n_batch, t_batch=t_batch,
                t_batch1=t_batch1, e_batch=e_batch,
                ladder=rows, chosen=chosen, ratio=chosen[2] / t_batch)


def doa_grid(n, workers):
    """The production path: ``fricctl sweep`` machinery (resolve, chunks, workers, metrics, HDF5)."""
    import tempfile
    from pathlib import Path

    from fricctl.sweep import SweepOptions, load_sweep, run_sweep

    with tempfile.TemporaryDirectory() as td:
        spec = Path(td) / "doa.yaml"
        spec.write_text(
            "name: bench_doa\n"
            "base_config: {plant: {kind: cartpole, friction: {model: lugre}}, controller: {kind: lqr, design: {model: viscous}},"
            " simulation: {t_final: 20, dt_save: 0.01}}\n"
            f"axes: {{plant.initial.theta: {{linspace: [-1.0, 1.0, {n}]}}, plant.initial.omega: {{linspace: [-4.0, 4.0, {n}]}}}}\n"
            "study: {kind: doa, theta: plant.initial.theta, omega: plant.initial.omega}\n"
            "batch: {chunk: 1000, rtol: 1.0e-5, atol: 1.0e-7}\n")
        t0 = time.perf_counter()
        o = run_sweep(load_sweep(spec), Path(td) / "doa.h5", SweepOptions(workers=workers, progress=False))
        total = time.perf_counter() - t0
    g = next(iter(o.study["groups"].values()))
    return dict(n=n, total=total, workers=workers, stabilized=g["n_stabilized"], max_theta=g["max_stabilized_abs_theta0"],
                counts=o.counts)


def doa_tolerance_check(n=30):
    """Stabilised flags at rtol 1e-5 vs 1e-7 on an n × n grid: number of points that disagree."""
    TH, OM = np.meshgrid(np.linspace(-1.0, 1.0, n), np.linspace(-4.0, 4.0, n), indexing="ij")
    cfgs = cfgs_for("lugre", TH.ravel(), OM.ravel())
    flags = []
    for rt in (1e-7, 1e-5):
        runs, _ = run_batch_metrics(cfgs, rtol=rt, atol=rt * 1e-2)
        flags.append(np.array([r.metrics["stabilized"] for r in runs]))
    return int((flags[0] != flags[1]).sum()), n * n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="smaller batch and grid")
    a = ap.parse_args()
    nb = 256 if a.quick else 1024
    ngrid = 30 if a.quick else 100
    # warm up (numba compile / cache load) outside the timings
    run_batch([build_problem(c, build_controller(c)[0]) for c in cfgs_for("lugre", [0.1], [0.0])])
    rtols = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10]
    results = [equal_accuracy(m, 6, nb, rtols, meth, "auto", batch_rtol=brt)
               for m, meth in (("lugre", "LSODA"), ("coulomb", "DOP853")) for brt in (1e-7, 1e-5)]
    print("\n== per-trajectory time at equal accuracy (20 s runs) ==")
    print(f"{'plant':<9} {'batch engine':<18} {'rows':>5} {'batch ms/traj':>14} {'(1 thread)':>11} {'batch max|dp|':>14} "
          f"{'scipy rtol':>10} {'scipy max|dp|':>14} {'scipy ms/traj':>14} {'ratio':>8} {'(1 thread)':>11}")
    for r in results:
        rt, e, ts = r["chosen"]
        print(f"{r['model']:<9} {r['engine']:<18} {r['n_batch']:>5} {r['t_batch'] * 1e3:>14.3f} {r['t_batch1'] * 1e3:>11.3f} "
              f"{r['e_batch']:>14.2e} {rt:>10.0e} {e:>14.2e} {ts * 1e3:>14.1f} {ts / r['t_batch']:>7.1f}x "
              f"{ts / r['t_batch1']:>10.1f}x")
    print("  batch ms/traj: wall time of the whole batch / rows (numba threads on every core); (1 thread): the same "
          "batch on one thread; scipy: one trajectory at a time on one core")
    for r in results:
        print(f"  scipy ladder ({r['model']}): " + ", ".join(f"rtol {rt:.0e}: err {e:.1e}, {t * 1e3:.0f} ms" for rt, e, t in r["ladder"]))
    nd, nt = doa_tolerance_check()
    g = doa_grid(ngrid, 2)
    print(f"\n== domain of attraction {ngrid}x{ngrid} (theta0 in [-1, 1] rad, omega0 in [-4, 4] rad/s), LuGre, 20 s each ==")
    print(f"run_sweep with {g['workers']} worker processes (resolve + integrate + metrics + HDF5): {g['total']:.1f} s; "
          f"stabilised {g['stabilized']}/{ngrid * ngrid}, largest stabilised |theta0| at omega0 ~ 0: {g['max_theta']:.3f} rad; "
          f"target < 60 s: {'met' if g['total'] < 60 else 'NOT met'}")
    print(f"batch rtol 1e-5 vs 1e-7 on a 30x30 sub-grid: {nd} of {nt} stabilised flags differ")
    la = os.getloadavg()
    print(f"machine: {os.cpu_count()} cores, load average {la[0]:.1f} / {la[1]:.1f} / {la[2]:.1f} at the end "
          "(other jobs on the machine slow every timing above; the ratios are measured in the same run)")


if __name__ == "__main__":
    main()
