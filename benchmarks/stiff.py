"""Explicit vs implicit batched integration as the bristles stiffen (issue 22; docs/solvers.md).

One run, three tables:

1. cost on a grid of initial states (θ0 × ω0, LQR designed on the viscous model, LuGre plant, 20 s) at
   the sweeps' tolerances (rtol 1e-5, atol 1e-7): per σ0 and method, ms per point, attempted steps,
   Jacobian evaluations and LU factorisations per trajectory, and the cost against σ0 = 121's dopri5;
2. accuracy at rtol 1e-6 on a subset of the grid: the largest state difference (each state over its
   largest magnitude in the reference) to scipy's Radau at rtol 1e-10 (atol 1e-12), against the issue's
   target 100 × rtol;
3. the 100 × 100 DOA map (configs/sweeps/doa_lugre.yaml, both controllers) as whole ``fricctl sweep``
   processes with each method, and the cells whose stabilised flag differs from the map at rtol 1e-7.

σ1 keeps the paper's damping ratio: σ1 = 70 √(σ0/121) N·s/m (σ1 ∝ √σ0 at a fixed bristle damping ratio).
The machine's load is printed with the tables (the other processes share its cores).

    python benchmarks/stiff.py                       # the whole study (about 10-20 min on 2 cores)
    python benchmarks/stiff.py --grid 5 --ref 3 --no-doa   # a quick look
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fricctl.experiment.batching import design_for  # noqa: E402
from fricctl.experiment.build import build_problem, controller_block  # noqa: E402
from fricctl.experiment.config import read_yaml, set_dotted, validate  # noqa: E402
from fricctl.sim.batch import run_batch  # noqa: E402

SIGMA0 = (121.0, 1e3, 1e4, 1e5, 1e6)
METHODS = ("dopri5", "rodas4")


def problems(sigma0: float, grid: int, t_final: float):
    data, _ = read_yaml(ROOT / "configs" / "lqr_lugre.yaml")
    data = set_dotted(data, "plant.friction.sigma0", float(sigma0))
    data = set_dotted(data, "plant.friction.sigma1", 70.0 * np.sqrt(sigma0 / 121.0))
    data = set_dotted(data, "simulation.t_final", t_final)
    data = set_dotted(data, "simulation.dt_save", 0.01)
    out = []
    for th in np.linspace(-1.0, 1.0, grid):
        for om in np.linspace(-3.0, 3.0, grid):
            cfg = validate(set_dotted(set_dotted(data, "plant.initial.theta", float(th)), "plant.initial.omega", float(om)))
            out.append(build_problem(cfg, controller_block(cfg, design_for(cfg))))
    return out


def cost_table(args):
    rows = []
    base = None
    for s0 in args.sigma0:
        pbs = problems(s0, args.grid, args.t_final)
        for m in METHODS:
            run_batch(pbs[:1], method=m, rtol=args.rtol, atol=args.atol)  # the kernel loaded before the clock
            t0 = time.perf_counter()
            res = run_batch(pbs, method=m, rtol=args.rtol, atol=args.atol)
            ms = 1e3 * (time.perf_counter() - t0) / len(pbs)
            if base is None:
                base = ms
            ok = sum(s.name == "SUCCESS" for s in res.status)
            rows.append((s0, m, ms, ms / base, res.n_steps.mean(), res.n_steps.max(),
                         np.nan if res.n_jac is None else res.n_jac.mean(),
                         np.nan if res.n_lu is None else res.n_lu.mean(), f"{ok}/{len(pbs)}"))
            print(f"  sigma0 {s0:8.3g} {m:7s} {ms:9.2f} ms/point", file=sys.stderr, flush=True)
    print(f"\n1. Cost: {args.grid} x {args.grid} grid (theta0 in [-1, 1], omega0 in [-3, 3]), {args.t_final:g} s, "
          f"rtol {args.rtol:g}, atol {args.atol:g}, threads: all cores")
    print(f"{'sigma0':>9} {'method':>7} {'ms/point':>9} {'vs 121':>7} {'steps':>9} {'max':>9} {'jac':>8} {'LU':>8} {'success':>8}")
    for s0, m, ms, rel, st, stmax, nj, nl, ok in rows:
        print(f"{s0:9.3g} {m:>7} {ms:9.2f} {rel:6.2f}x {st:9.0f} {stmax:9d} {nj:8.0f} {nl:8.0f} {ok:>8}")


def accuracy_table(args):
    from fricctl.sim.scipy_engine import simulate

    rtol = args.acc_rtol
    print(f"\n2. Accuracy at rtol {rtol:g} (atol {rtol * 1e-2:g}) on {args.ref} points of the grid, {args.acc_t_final:g} s: "
          "max over points and states of |x - x_ref| / max|x_ref|, x_ref = scipy Radau rtol 1e-10, atol 1e-12")
    print(f"{'sigma0':>9} {'dopri5':>10} {'rodas4':>10} {'target':>8} {'Radau s/pt':>11}")
    for s0 in args.sigma0:
        rng = np.random.default_rng(0)  # the same points for every sigma0
        pbs = problems(s0, args.grid, args.acc_t_final)
        pick = sorted(rng.choice(len(pbs), size=min(args.ref, len(pbs)), replace=False))
        sub = [pbs[i] for i in pick]
        t0 = time.perf_counter()
        refs = [simulate(replace(p, solver=replace(p.solver, method="Radau", rtol=1e-10, atol=1e-12, max_wall_time=1800)))
                for p in sub]
        t_ref = (time.perf_counter() - t0) / len(sub)
        errs = {}
        for m in METHODS:
            res = run_batch(sub, method=m, rtol=rtol, atol=rtol * 1e-2)
            e = 0.0
            for b, ref in enumerate(refs):
                sim = res.sim_result(b)
                n = min(sim.t.size, ref.t.size)
                dts = ref.t[1] - ref.t[0]
                while n and abs(ref.t[n - 1] / dts - round(ref.t[n - 1] / dts)) > 1e-6:
                    n -= 1  # a diverged row's last sample is its crossing time, not a grid point
                scale = np.maximum(np.max(np.abs(ref.x[:n, :4]), axis=0), 1e-6)
                e = max(e, float(np.max(np.abs(sim.x[:n, :4] - ref.x[:n, :4]) / scale)))
            errs[m] = e
        print(f"{s0:9.3g} {errs['dopri5']:10.2e} {errs['rodas4']:10.2e} {100 * rtol:8.0e} {t_ref:11.1f}", flush=True)


def doa_table(args):
    sweep = ROOT / "configs" / "sweeps" / "doa_lugre.yaml"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    maps = {}
    print("\n3. DOA map configs/sweeps/doa_lugre.yaml (2 x 101 x 101 points), whole `fricctl sweep` processes")
    print(f"{'method':>8} {'rtol':>7} {'wall s':>8} {'method used':>18} {'cells != rtol 1e-7':>19}")
    runs = [("dopri5", 1e-7), ("dopri5", 1e-5), ("rodas4", 1e-5), ("auto", 1e-5)]
    with tempfile.TemporaryDirectory() as d:
        for m, rtol in runs:
            out = Path(d) / f"doa_{m}_{rtol:g}.h5"
            cmd = [sys.executable, "-m", "fricctl", "sweep", str(sweep), "-o", str(out), "--force", "-q",
                   "--method", m, "--rtol", f"{rtol:g}", "--atol", f"{rtol * 1e-2:g}"]
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
            wall = time.perf_counter() - t0
            import h5py

            with h5py.File(out) as f:
                stab = np.asarray(f["table/stabilized"][...]) if "table/stabilized" in f else None
                used = sorted({x.decode() if isinstance(x, bytes) else str(x) for x in f["table/method"][...]})
            maps[(m, rtol)] = stab
            ref = maps[("dopri5", 1e-7)]
            diff = "" if stab is None or ref is None else int(np.count_nonzero(np.asarray(stab) != np.asarray(ref)))
            print(f"{m:>8} {rtol:7.0e} {wall:8.2f} {','.join(used):>18} {diff!s:>19}", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=10, help="grid points per axis (default 10: 100 points)")
    ap.add_argument("--ref", type=int, default=8, help="points of the accuracy subset (default 8)")
    ap.add_argument("--acc-t-final", type=float, default=5.0, help="horizon of the accuracy runs (default 5 s: "
                    "scipy's Radau at rtol 1e-10 takes 30-150 s per 20 s trajectory on this machine)")
    ap.add_argument("--t-final", type=float, default=20.0)
    ap.add_argument("--rtol", type=float, default=1e-5)
    ap.add_argument("--atol", type=float, default=1e-7)
    ap.add_argument("--acc-rtol", type=float, default=1e-6)
    ap.add_argument("--sigma0", type=float, nargs="+", default=list(SIGMA0))
    ap.add_argument("--no-cost", action="store_true")
    ap.add_argument("--no-accuracy", action="store_true")
    ap.add_argument("--no-doa", action="store_true")
    args = ap.parse_args(argv)
    print(f"benchmarks/stiff.py  {time.strftime('%Y-%m-%d %H:%M:%S')}  load {os.getloadavg()[0]:.2f} "
          f"(1 min), {os.cpu_count()} CPUs")
    if not args.no_cost:
        cost_table(args)
    if not args.no_accuracy:
        accuracy_table(args)
    if not args.no_doa:
        doa_table(args)
    print(f"\nload at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
