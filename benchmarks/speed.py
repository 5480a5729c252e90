"""Benchmark: the 100 × 100 LuGre domain-of-attraction map through ``fricctl sweep``, whole processes.

Run: ``python benchmarks/speed.py`` (``--n 40`` for a smaller grid, ``--scipy-points 25``).

Every figure is one ``fricctl sweep`` process started from the shell (import, grid resolution and
validation, chunks, workers, metrics, HDF5 write), timed wall-clock, with warm numba kernels (a
small sweep runs first, untimed, so that the kernels are in the cache). The study is
``configs/sweeps/doa_lugre.yaml`` resized: LQR designed on the viscous model, LuGre plant, 20 s,
dt_save 0.01 s, batch rtol 1e-5 / atol 1e-7, θ0 ∈ [−1.2, 1.2] × ω0 ∈ [−4, 4].

Rows of the table:

* ``default``: the command with no option (every core for a grid this size: a process pool);
* ``-j 1 (threads)``: one process, the rows spread over every core by threads (fricctl.sim.batch.compiled.threads);
* ``-j N (processes)``: N worker processes of one row thread each;
* ``best flags``: the fastest of the above;
* ``rtol 1e-7``: the default command at rtol 1e-7 / atol 1e-9; the number of cells whose
  stabilised flag differs from the rtol 1e-5 map is printed;
* ``scipy loop``: the same points as a ``--scipy-points`` sub-grid (every k-th θ0 and ω0 of the
  map) through ``--engine scipy`` (one event-driven solve_ivp run per point, the single-run path),
  in one process; the ratio is per-point time of the scipy loop over per-point time of the default
  batched command (``batched same points`` gives the batched whole-process time of the sub-grid too).

* ``rtol 1e-4`` / ``rtol 1e-3`` / ``rtol 1e-2``: looser batch tolerances (``--rtol R --atol R/100``), with the number of
  cells whose stabilised flag differs from the rtol 1e-7 map (the best flags are the fastest run
  whose map equals the rtol 1e-7 map up to the default's own differing cells);
* ``baseline``: with ``--baseline DIR`` (a checkout of another commit, e.g. main), the default
  command run with that tree first on PYTHONPATH, in the same run (the ratio is printed).

Memory of a 10⁶-point sweep (``--mem-n 1000``, 0 to skip) is measured, not extrapolated: a
``mem-n × mem-n`` grid of the same study with a 0.1 s horizon (``simulation.t_final: 0.1``), no
trajectories, run by the default command; the peak resident memory of the parent and of each pool
worker is the ``VmHWM`` of each process of the sweep's process group, read from ``/proc`` every 0.2 s
while it runs. That sweep is then SIGKILLed after 4 journalled chunks and resumed (the resume's wall
time, and its own peaks).

``--repeat K`` runs every timed command K times and shows the median. Every timed process runs in the
system's temporary folder, so that ``python -c`` does not put this checkout's fricctl before the
baseline's on sys.path.

A default sweep is SIGKILLed (with its pool) after 4 journalled chunks; the same command resumes it
(its wall time and the "resuming" line are printed), and a rerun of the complete file measures the
fixed cost of a resume (nothing left to run).

Steps and function evaluations per trajectory are measured in-process on a random sample of the
map's points (the kernel returns attempted steps per row; Dormand–Prince with first-same-as-last
evaluates the vector field 6 times per attempted step, plus once at the start).

Peak resident memory is the ``ru_maxrss`` of each finished child (the largest process of the sweep:
the parent, or a worker). The machine's load (``os.getloadavg``) is printed before and after: the
absolute times are only comparable with figures measured under the same load; the ratios are
measured in the same run.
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
import yaml

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "configs" / "lqr_lugre.yaml"
#: The ``fricctl`` command as its console script runs it (``console``: main, then the quick exit); a
#: baseline tree older than ``console`` runs ``main`` with the ordinary exit.
CLI = ("import sys\nsys.argv[0] = 'fricctl'\ntry:\n    from fricctl.cli import console\nexcept ImportError:\n"
       "    from fricctl.cli import main\n    console = lambda: sys.exit(main())\nconsole()")


def sweep_yaml(path: Path, thetas, omegas, rtol=1e-5, atol=1e-7, t_final=20.0) -> Path:
    """The resized doa_lugre study (LQR only) over the given θ0 and ω0 values."""
    d = {"name": path.stem, "base": str(BASE), "set": {"simulation.t_final": t_final, "simulation.dt_save": 0.01},
         "axes": {"plant.initial.theta": {"values": [float(v) for v in thetas]},
                  "plant.initial.omega": {"values": [float(v) for v in omegas]}},
         "study": {"kind": "doa", "theta": "plant.initial.theta", "omega": "plant.initial.omega"},
         "batch": {"chunk": 1000, "rtol": rtol, "atol": atol, "max_points": max(200_000, len(thetas) * len(omegas))}}
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path


def _env(tree: Path = ROOT) -> dict:
    return dict(os.environ, PYTHONPATH=str(tree) + os.pathsep + os.environ.get("PYTHONPATH", ""))


#: The folder every timed process runs in: ``python -c`` puts its working directory first on sys.path,
#: so a run started in a checkout would import that checkout's fricctl instead of ``tree``'s.
NEUTRAL = tempfile.gettempdir()


def _hwm_kb(pid: int) -> int:
    """Peak resident set (VmHWM, kB) of a live process, 0 if gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def _group(pgid: int) -> list[int]:
    """Live processes of a process group."""
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                if os.getpgid(int(d)) == pgid:
                    out.append(int(d))
            except OSError:
                pass
    return out


def run_tree(args: list[str], kill_after_chunks: int | None = None, out: Path | None = None):
    """One ``fricctl`` process in its own process group, its members' peak RSS polled from /proc.

    Returns (wall s, parent peak MB, largest worker peak MB, killed, [(s, stderr line)]). With
    ``kill_after_chunks``, the group is SIGKILLed once ``<out>.journal`` holds that many chunks."""
    import signal
    import threading

    t0 = time.perf_counter()
    p = subprocess.Popen([sys.executable, "-c", CLI, *args], env=_env(), stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, start_new_session=True, cwd=NEUTRAL)
    peaks: dict = {}
    lines: list = []
    stop = threading.Event()

    def poll():
        while not stop.is_set():
            for pid in _group(p.pid):
                peaks[pid] = max(peaks.get(pid, 0), _hwm_kb(pid))
            stop.wait(0.2)

    def read():
        for ln in p.stderr:
            lines.append((time.perf_counter() - t0, ln.rstrip()))

    threads = [threading.Thread(target=poll, daemon=True), threading.Thread(target=read, daemon=True)]
    for th in threads:
        th.start()
    killed = False
    if kill_after_chunks is not None:
        jdir = Path(f"{out}.journal")
        while p.poll() is None and len(list(jdir.glob("chunk-*.npz"))) < kill_after_chunks:
            time.sleep(0.1)
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            killed = True
    p.wait()
    wall = time.perf_counter() - t0
    stop.set()
    for th in threads:
        th.join()
    if p.returncode != 0 and not killed:
        raise SystemExit(f"fricctl {' '.join(args)} failed ({p.returncode}): {lines[-3:]}")
    parent = peaks.pop(p.pid, 0) / 1024.0
    return wall, parent, max(peaks.values(), default=0) / 1024.0, killed, lines


def run_cli(args: list[str], tree: Path = ROOT) -> tuple[float, float]:
    """One ``fricctl`` process: (wall time s, peak RSS MB of the process tree's largest member)."""
    env = _env(tree)
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as err:
        p = subprocess.Popen([sys.executable, "-c", CLI, *args], env=env, stdout=subprocess.DEVNULL, stderr=err,
                             cwd=NEUTRAL)
        _, status, usage = os.wait4(p.pid, 0)  # this child's rusage (its reaped workers included)
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        if p.returncode != 0:
            err.seek(0)
            raise SystemExit(f"fricctl {' '.join(args)} failed ({p.returncode}): {err.read().decode()[-400:]}")
    return wall, usage.ru_maxrss / 1024.0


def kill_and_resume(spec: Path, out: Path, after_chunks: int = 4) -> tuple[float, str, float]:
    """SIGKILL a default sweep (its whole process group, pool workers included) once its journal holds
    ``after_chunks`` chunks; then time the resume (the same command) and a rerun of the complete file.
    Returns (resume wall s, its "resuming: …" line, rerun wall s)."""
    import signal

    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    args = [sys.executable, "-c", CLI, "sweep", str(spec), "-o", str(out), "--force"]
    p = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
                         cwd=NEUTRAL)
    jdir = Path(f"{out}.journal")
    while p.poll() is None and len(list(jdir.glob("chunk-*.npz"))) < after_chunks:
        time.sleep(0.05)
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    t0 = time.perf_counter()
    r = subprocess.run(args[:-1], env=env, capture_output=True, text=True, cwd=NEUTRAL)
    resume = time.perf_counter() - t0
    line = next((ln for ln in r.stderr.splitlines() if ln.startswith("resuming")), "(nothing kept)")
    rerun, _ = run_cli(["sweep", str(spec), "-o", str(out), "-q"])
    return resume, line, rerun


def stabilised(path: Path) -> np.ndarray:
    from fricctl.sweep import load_table

    return load_table(path)["stabilized"].to_numpy(bool)


def steps_per_trajectory(spec: Path, n_sample: int, rtol: float, atol: float) -> tuple[float, float, float]:
    """(mean attempted steps, mean f-evaluations, kernel ms per row on one thread) over a random sample."""
    from fricctl.experiment.batching import controller_block, design_for
    from fricctl.experiment.build import build_problem
    from fricctl.sim.batch import run_batch
    from fricctl.sweep import load_sweep, resolve

    grid = resolve(load_sweep(spec))
    idx = np.random.default_rng(0).choice(grid.n, min(n_sample, grid.n), replace=False)
    cfgs = [grid.configs[i] for i in idx]
    probs = [build_problem(c, controller_block(c, design_for(c))) for c in cfgs]
    from fricctl.sim.batch.compiled import threads

    threads.set_default(1)
    run_batch(probs[:2], rtol=rtol, atol=atol)
    t0 = time.perf_counter()
    res = run_batch(probs, rtol=rtol, atol=atol)
    ms = (time.perf_counter() - t0) / len(probs) * 1e3
    steps = float(np.mean(res.n_steps))
    return steps, 6 * steps + 1, ms


def memory_sweep(td: Path, n: int) -> dict:
    """The n × n map at 0.1 s per point through the default command (peaks of parent and workers); then
    the same sweep SIGKILLed after 4 journalled chunks and resumed by the same command, the resume
    SIGKILLed in turn once it has journalled 2 more chunks (its fixed cost is the time to its
    "resuming" line, printed before it runs anything)."""
    spec = sweep_yaml(td / "mem.yaml", np.linspace(-1.2, 1.2, n), np.linspace(-4.0, 4.0, n), t_final=0.1)
    wall, parent, worker, *_ = run_tree(["sweep", str(spec), "-o", str(td / "mem.h5"), "-q", "--force"])
    killed_out = td / "mem_killed.h5"
    t_kill, *_ = run_tree(["sweep", str(spec), "-o", str(killed_out), "-q", "--force"], kill_after_chunks=4,
                          out=killed_out)
    t_res, r_parent, r_worker, _, lines = run_tree(["sweep", str(spec), "-o", str(killed_out)],
                                                   kill_after_chunks=6, out=killed_out)
    t_line, line = next(((t, ln[ln.index("resuming"):]) for t, ln in lines if "resuming" in ln),
                        (float("nan"), "(nothing kept)"))
    return {"n": n * n, "wall": wall, "parent": parent, "worker": worker, "t_kill": t_kill, "resume": t_line,
            "line": line, "t_res": t_res, "r_parent": r_parent, "r_worker": r_worker}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100, help="the map is n × n (default 100)")
    ap.add_argument("--scipy-points", type=int, default=25, help="points of the scipy loop (a square sub-grid)")
    ap.add_argument("--mem-n", type=int, default=1000, help="memory sweep: mem-n × mem-n points, 0.1 s each (0: skip)")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each timed command; the median is shown")
    ap.add_argument("--baseline", type=Path, default=None,
                    help="a checkout of another commit (e.g. main): its default command is timed in the same run")
    a = ap.parse_args()
    n = a.n
    th = np.linspace(-1.2, 1.2, n)
    om = np.linspace(-4.0, 4.0, n)
    k = max(1, int(round(np.sqrt(a.scipy_points))))
    sub = np.unique(np.linspace(0, n - 1, k).round().astype(int))
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load0 = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory(prefix="fricctl-speed-") as td:
        td = Path(td)
        full = sweep_yaml(td / "doa.yaml", th, om)
        tight = sweep_yaml(td / "doa_tight.yaml", th, om, rtol=1e-7, atol=1e-9)
        small = sweep_yaml(td / "doa_sub.yaml", th[sub], om[sub])
        run_cli(["sweep", str(small), "-o", str(td / "warm.h5"), "-q", "-j", "1"])  # kernels into the cache
        if a.baseline is not None:
            run_cli(["sweep", str(small), "-o", str(td / "warm_b.h5"), "-q", "-j", "1"], tree=a.baseline)
        run_cli(["sweep", str(small), "-o", str(td / "warm2.h5"), "-q", "-j", "1", "--engine", "scipy"])

        def timed(label, spec, out, *extra, tree=ROOT):
            runs = [run_cli(["sweep", str(spec), "-o", str(td / out), "-q", "--force", *extra], tree=tree)
                    for _ in range(a.repeat)]
            wall, rss = float(np.median([w for w, _ in runs])), max(r for _, r in runs)
            rows.append([label, spec, out, wall, rss, " ".join(extra) or "(none)"])
            return wall

        if a.baseline is not None:
            timed(f"baseline {a.baseline.name} (default)", full, "baseline.h5", tree=a.baseline)
        t_default = timed("default", full, "default.h5")
        timed("-j 1 (threads)", full, "threads.h5", "-j", "1")
        timed(f"-j {cores} (processes)", full, "procs.h5", "-j", str(cores))
        timed(f"-j {cores} --chunk 2000", full, "procs_big.h5", "-j", str(cores), "--chunk", "2000")
        timed("rtol 1e-7 (default command)", tight, "tight.h5")
        for r in (1e-4, 1e-3, 1e-2):
            timed(f"rtol {r:g}", full, f"loose_{r:g}.h5", "--rtol", f"{r:g}", "--atol", f"{r * 1e-2:g}")
        t_bsub = timed(f"batched same {len(sub) ** 2} points", small, "sub_batched.h5")
        t_scipy = timed(f"scipy loop, {len(sub) ** 2} points", small, "sub_scipy.h5", "--engine", "scipy", "-j", "1")
        t_resume, resumed, t_rerun = kill_and_resume(full, td / "killed.h5")
        ref = stabilised(td / "default.h5")
        ref7 = stabilised(td / "tight.h5")
        maps = [r for r in rows if r[1] == full or r[1] == tight]
        diffs = {r[0]: int((stabilised(td / r[2]) != ref).sum()) for r in maps}
        diffs7 = {r[0]: int((stabilised(td / r[2]) != ref7).sum()) for r in maps}
        mem = memory_sweep(td, a.mem_n) if a.mem_n else None
        steps5, fev5, ms5 = steps_per_trajectory(full, 1000, 1e-5, 1e-7)
        steps7, fev7, ms7 = steps_per_trajectory(full, 1000, 1e-7, 1e-9)
        loose_steps = {r: steps_per_trajectory(full, 1000, r, r * 1e-2) for r in (1e-3, 1e-2)}
    load1 = os.getloadavg()
    N, ns = n * n, len(sub) ** 2
    per_batched = t_default / N
    per_scipy = t_scipy / ns
    d7 = diffs7.get("default", 0)
    best = min((r for r in rows if r[1] == full and not r[0].startswith("baseline")
                and diffs7.get(r[0], 0) <= d7), key=lambda r: r[3])
    print(f"# fricctl sweep, {n} × {n} LuGre DOA (LQR, 20 s, dt_save 0.01), {cores} cores, "
          f"load average before {load0[0]:.2f} / after {load1[0]:.2f}")
    print(f"{'run':34s} {'flags':28s} {'wall s':>8s} {'ms/point':>9s} {'peak RSS MB':>12s} {'cells ≠ default':>16s} "
          f"{'≠ rtol 1e-7':>12s}")
    for label, spec, _out, wall, rss, flags in rows:
        npts = ns if spec == small else N
        print(f"{label:34s} {flags:28s} {wall:8.2f} {wall / npts * 1e3:9.3f} {rss:12.0f} "
              f"{str(diffs.get(label, '')):>16s} {str(diffs7.get(label, '')):>12s}")
    if a.baseline is not None:
        tb = next(r[3] for r in rows if r[0].startswith("baseline"))
        print(f"default command vs baseline {a.baseline}: {tb:.2f} s / {t_default:.2f} s = {tb / t_default:.2f}×")
    print(f"best flags (fastest map with no more cells ≠ rtol 1e-7 than the default): {best[5]} ({best[3]:.2f} s, "
          f"{diffs7.get(best[0])} cells ≠ rtol 1e-7; default {t_default:.2f} s)")
    print(f"stabilised cells at rtol 1e-5: {int(ref.sum())} of {N}; differing from rtol 1e-7: "
          f"{diffs.get('rtol 1e-7 (default command)')}")
    print(f"batched (default, whole process) vs scipy loop per point: {per_scipy * 1e3:.1f} ms / "
          f"{per_batched * 1e3:.3f} ms = {per_scipy / per_batched:.0f}×; on the same {ns} points, whole "
          f"processes: {t_scipy:.2f} s / {t_bsub:.2f} s = {t_scipy / t_bsub:.1f}×")
    print(f"resume after SIGKILL (default command again): {t_resume:.2f} s, {resumed}; rerun of the complete "
          f"file (nothing to run): {t_rerun:.2f} s")
    if mem is not None:
        print(f"memory, {mem['n']} points (0.1 s each, no trajectories, default command): wall {mem['wall']:.1f} s, "
              f"peak RSS parent {mem['parent']:.0f} MB, largest worker {mem['worker']:.0f} MB; SIGKILLed after 4 chunks "
              f"at {mem['t_kill']:.1f} s; the same command resumes: '{mem['line']}' after {mem['resume']:.1f} s "
              f"(its fixed cost), 2 more chunks by {mem['t_res']:.1f} s (peaks parent {mem['r_parent']:.0f} MB, "
              f"worker {mem['r_worker']:.0f} MB)")
    print(f"steps per trajectory (attempted, mean of 1000 points): rtol 1e-5 {steps5:.0f} ({fev5:.0f} f-evals, "
          f"kernel {ms5:.3f} ms/row on one thread), rtol 1e-7 {steps7:.0f} ({fev7:.0f} f-evals, {ms7:.3f} ms/row); "
          + ", ".join(f"rtol {r:g} {st:.0f} ({ms:.3f} ms/row)" for r, (st, _, ms) in loose_steps.items()))
    print(f"timed commands: median of {a.repeat} run(s) each")


if __name__ == "__main__":
    main()
