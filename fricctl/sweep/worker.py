"""Sweep workers: cut the points to run into chunks, run one chunk, return plain rows.

Points sharing structure (``batch_key``) are chunked and run by the batched integrator; the others
(AAD compensator, …) run one by one through :func:`fricctl.experiment.run.run_experiment`. A worker
returns arrays and dicts only (it may live in another process or on a Dask cluster); only the
parent writes files. A point never raises out of :func:`run_chunk`: a failing point becomes a row
with its status and error message, and the sweep goes on.

This is the one module of :mod:`fricctl.sweep` that imports the config-level batching functions
(``batch_key``, ``run_batch_metrics``) and the single-run protocol, and the only place that knows
the engine names. Those imports are made when a chunk is cut or run, so reading a sweep file
(:func:`fricctl.sweep.load_table`) does not load the simulation engines.
"""

from __future__ import annotations

import functools
import os
import socket
import sys
import time

import numpy as np

from fricctl.errors import DesignError
from fricctl.experiment.config import validate
from fricctl.sim.status import Status
from fricctl.sweep.engines import ENGINES, engine_choice  # noqa: F401 (re-exported: the old place)
from fricctl.sweep.grid import point_config
from fricctl.sweep.table import TRAJ_COLS, downsample

def make_tasks(grid, todo: list[int], chunk: int, opts: dict) -> list[dict]:
    """Chunks of at most ``chunk`` points of equal ``batch_key``; a point that cannot be batched is a chunk alone.

    A task carries the sweep definition and its point indices, not the configs: a worker resolves its
    points itself (:func:`fricctl.sweep.grid.point_config`), in parallel and without configs pickled,
    and the tasks of a large grid take little memory. :func:`with_configs` adds the configs a grid
    keeps (for a chunk run in this process).
    """
    groups: dict = {}
    singles = []
    for i in todo:
        g = grid.groups[i]
        if g < 0:
            singles.append(i)
        else:
            groups.setdefault(g, []).append(i)
    parts = [(idx[s:s + chunk], True) for idx in groups.values() for s in range(0, len(idx), chunk)]
    parts += [([i], False) for i in singles]
    return [{"indices": part, "keys": [grid.keys[i] for i in part], "batch": batch, "options": opts,
             "sweep": grid.sweep} for part, batch in parts]


#: A batched chunk is cut to about this much work (seconds), from the rate of the chunks finished so far:
#: a kill or an interrupt loses at most one chunk per worker of that size (checkpoint by time).
CHUNK_SECONDS = 10.0
#: Points of the first batched chunks, run before any rate is measured.
FIRST_CHUNK = 4
#: A chunk holds at most this many times the points of the last measured one (the rate of a first chunk
#: may include a kernel's compilation or loading: the sizes then grow back in a few chunks).
CHUNK_GROWTH = 4


class TaskStream:
    """The chunks of :func:`make_tasks`, cut as they are asked for, sized by time: a batched chunk holds
    about :data:`CHUNK_SECONDS` of work at the rate :meth:`observe` measured on the chunks finished so far
    (:data:`FIRST_CHUNK` points before any is measured, never more than ``chunk``, and at most
    :data:`CHUNK_GROWTH` times the last measured chunk). Rows do not depend on which rows share their
    chunk, so the sizes change nothing but how much a kill can lose."""

    def __init__(self, grid, todo: list[int], chunk: int, opts: dict, seconds: float = CHUNK_SECONDS,
                 fixed: bool = False):
        self.grid, self.opts, self.cap, self.seconds = grid, opts, max(1, int(chunk)), float(seconds)
        self.fixed = fixed  # every chunk ``chunk`` points (SweepOptions.fixed_chunks)
        self.per_point: float | None = None  # seconds per point of the last measured batched chunk
        self.last = min(self.cap, FIRST_CHUNK)
        groups: dict = {}
        self.singles = []
        for i in todo:
            g = grid.groups[i]
            if g < 0:
                self.singles.append(i)
            else:
                groups.setdefault(g, []).append(i)
        self.groups = list(groups.values())

    def size(self) -> int:
        """Points of the next batched chunk."""
        if self.fixed:
            return self.cap
        if self.per_point is None:
            return min(self.cap, FIRST_CHUNK)
        k = int(self.seconds / self.per_point) if self.per_point > 0 else self.cap
        return max(1, min(self.cap, k, self.last * CHUNK_GROWTH))

    def observe(self, result: dict) -> None:
        """Take the rate of a finished chunk (``run_chunk``'s result) into the next sizes."""
        rows, wall = result.get("rows") or [], result.get("wall_time")
        if not rows or wall is None or not str(rows[0].get("engine", "")).startswith("batch"):
            return
        self.per_point = float(wall) / len(rows)
        self.last = len(rows)

    def _task(self, part: list[int], batch: bool) -> dict:
        return {"indices": part, "keys": [self.grid.keys[i] for i in part], "batch": batch, "options": self.opts,
                "sweep": self.grid.sweep}

    def __iter__(self):
        for idx in self.groups:
            s = 0
            while s < len(idx):
                k = self.size()
                yield self._task(idx[s:s + k], True)
                s += k
        for i in self.singles:
            yield self._task([i], False)


def with_configs(task: dict, grid) -> dict:
    """``task`` with the validated configs of its points when the grid keeps them (else as it is)."""
    if grid.kept is None or any(grid.kept[i] is None for i in task["indices"]):
        return task
    return {**task, "configs": [grid.kept[i] for i in task["indices"]]}


def _number(v) -> float:
    return float(v) if v is not None else float("nan")


def row(metrics: dict, status, message: str, engine: str, wall: float, traj=None, options: dict | None = None) -> dict:
    """The record of one point, as journalled, kept and written.

    ``status`` is stored as its :class:`fricctl.sim.status.Status` value; ``method``, ``rtol`` and
    ``atol`` are copied from the run's ``SimResult.options`` (what the integrator reports it used),
    empty / NaN when no simulation ran (a design error, an exception).
    """
    opts = options or {}
    return {"metrics": metrics, "status": Status.of(status).value, "message": message, "engine": engine,
            "method": str(opts.get("method") or ""), "rtol": _number(opts.get("rtol")),
            "atol": _number(opts.get("atol")), "wall_time": wall, "traj": traj}


def _traj(t, x, u, t_grid):
    """Trajectory resampled onto the common grid (NaN where the run had ended)."""
    X = np.full((t_grid.size, TRAJ_COLS), np.nan)
    U = np.full(t_grid.size, np.nan)
    if t.size:
        last = t[-1]
        m = t_grid <= last + 1e-12
        for c in range(min(TRAJ_COLS, x.shape[1])):
            X[m, c] = np.interp(t_grid[m], t, x[:, c])
        if u.size == t.size:
            U[m] = np.interp(t_grid[m], t, np.nan_to_num(u))
    return X, U


def simulate_batch(cfgs: list, opts: dict):
    """One chunk (equal ``batch_key``) through the batched integrator: ``(runs, BatchResult)``."""
    from fricctl.experiment.batching import run_batch_metrics

    return run_batch_metrics(cfgs, engine=opts.get("engine", "auto"), rtol=opts.get("rtol", 1e-7),
                             atol=opts.get("atol", 1e-9), method=opts.get("method", "auto"))


def simulate_one(cfg):
    """One point through the single-run path (build → simulate → measure, the AAD protocol included)."""
    from fricctl.experiment.run import run_experiment

    return run_experiment(cfg, in_sweep=True)  # roundoff_check auto = off for sweep points


def run_chunk(task: dict) -> dict:
    """Worker: run the points of one chunk; return plain arrays/dicts (never raises for a point).

    ``task``: {"indices", "keys", "configs" (validated Config objects, or JSON mappings), "batch" (bool),
    "options" {...}}. A batched chunk that raises is rerun point by point on the single-run path.
    """
    from fricctl.sim.batch.compiled.build import compile_seconds

    t0 = time.perf_counter()
    c0 = compile_seconds()  # a kernel compiled in this chunk: not the points' time, not the sweep's rate
    opts = task["options"]
    inherited = INHERITED.get(task.get("grid"))
    if inherited is not None:  # a forked worker: the parent's validated configs
        task = with_configs(task, inherited)
    if "configs" in task:
        cfgs = [validate(c, f"point {i}") if isinstance(c, dict) else c for i, c in zip(task["indices"], task["configs"])]
    else:
        cfgs = [point_config(task["sweep"], i) for i in task["indices"]]
    want_traj = opts.get("traj_samples", 0) > 0
    rows: list = [None] * len(cfgs)

    def t_grid_for(cfg):
        s = cfg.simulation
        n_save = int(round(s.t_final / s.dt_save)) + 1
        t = np.linspace(0.0, s.t_final, n_save)
        return t[downsample(t, opts.get("traj_samples", 0))]

    if task["batch"] and opts.get("engine", "auto") != "scipy":
        try:
            runs, res = simulate_batch(cfgs, opts)
            per = max(res.wall_time - (compile_seconds() - c0), 0.0) / max(len(cfgs), 1)
            for k, (cfg, r) in enumerate(zip(cfgs, runs)):
                traj = _traj(r.sim.t, r.sim.x, r.u, t_grid_for(cfg)) if want_traj else None
                rows[k] = row(r.metrics, r.sim.status, r.sim.message, f"batch-{res.engine}", per, traj, r.sim.options)
        except Exception as exc:  # noqa: BLE001 - said, then the single-run path point by point (or, asked for numba, errors)
            rows = [None] * len(cfgs)
            why = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            asked = opts.get("engine", "auto") == "numba"
            print(f"fricctl: warning: the batched engine could not run {len(cfgs)} point(s) ({why}); "
                  + ("recorded as errors (--engine numba)" if asked else "they run on the scipy engine"),
                  file=sys.stderr, flush=True)
            if asked:  # the engine the user asked for cannot run them: failure as data, not another engine's numbers
                rows = [row({"stabilized": False}, Status.ERROR, f"batched engine: {why}", "numba", 0.0)
                        for _ in cfgs]
    for k, cfg in enumerate(cfgs):
        if rows[k] is not None:
            continue
        t1 = time.perf_counter()
        try:
            r = simulate_one(cfg)
            traj = _traj(r.sim.t, r.sim.x, r.u, t_grid_for(cfg)) if want_traj else None
            rows[k] = row(r.metrics, r.sim.status, r.sim.message, "scipy", time.perf_counter() - t1, traj,
                          r.sim.options)
        except DesignError as exc:
            rows[k] = row({"stabilized": False}, Status.DESIGN_ERROR, str(exc), "scipy", time.perf_counter() - t1)
        except Exception as exc:  # noqa: BLE001 - a point that raises is recorded, the sweep goes on
            msg = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            rows[k] = row({"stabilized": False}, Status.ERROR, msg, "scipy", time.perf_counter() - t1)
    return {"indices": list(task["indices"]), "keys": list(task["keys"]), "rows": rows,
            "wall_time": time.perf_counter() - t0, "compile_s": compile_seconds() - c0, "pid": os.getpid(),
            "host": socket.gethostname(),
            "code_fingerprint": _fingerprint()}


@functools.lru_cache(maxsize=1)
def _fingerprint() -> str:
    """This worker's :func:`fricctl.sweep.grid.code_fingerprint` (the parent refuses chunks of other code)."""
    from fricctl.sweep.grid import code_fingerprint

    return code_fingerprint()


#: Grids handed to forked pool workers (token → Grid, set in the parent before the fork): a worker
#: takes its points' validated configs from there instead of resolving them again.
INHERITED: dict = {}


def preload():
    """Import what a chunk needs (numba included; no kernel is loaded: that starts numba's thread pool,
    after which this process must not fork)."""
    import fricctl.experiment.batching  # noqa: F401
    import fricctl.experiment.run  # noqa: F401
    import fricctl.sim.batch.compiled.engine  # noqa: F401


def keep_freed_memory() -> None:
    """Ask glibc's malloc to keep freed blocks of any size for reuse (``mallopt``; a no-op elsewhere).

    A chunk's sample arrays are tens of MB (B × n_save × n doubles). By default glibc maps such a block
    afresh and unmaps it when freed, so every chunk pays a page fault per 4 kB of its arrays (0.1 s for
    the first 625-point chunk of a 20 s map, 13 ms for each later one). Kept, the next chunk reuses the
    pages; the worker's resident memory stays at its largest chunk's."""
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name) if name else None
        mallopt = getattr(libc, "mallopt", None)
    except OSError:
        return
    if mallopt is not None:
        M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # malloc.h
        mallopt(M_MMAP_THRESHOLD, 1 << 30)
        mallopt(M_TRIM_THRESHOLD, (1 << 31) - 1)


#: Seconds between two checks of a pool worker that its parent is still alive (where the kernel's
#: parent-death signal is not available, or as a second guard).
PARENT_CHECK_S = 1.0


def die_with_parent(parent: int, pdeathsig: bool = True) -> None:
    """End this worker when the sweep's process ``parent`` dies, even by SIGKILL.

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (the kernel kills this process when the thread that
    started it ends; ``pdeathsig`` False where that thread may end before the process: a pool started
    outside the main thread). Everywhere: a daemon thread that checks every :data:`PARENT_CHECK_S` s
    whether the parent changed (the worker was re-parented) and ends the process then. A parent that is
    already gone when this runs ends it at once."""
    import signal
    import sys
    import threading

    if pdeathsig and sys.platform.startswith("linux"):
        try:
            import ctypes

            PR_SET_PDEATHSIG = 1
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:
        os._exit(1)

    def watch():
        import time

        while True:
            time.sleep(PARENT_CHECK_S)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="fricctl-parent-watch", daemon=True).start()


def quiet_signals() -> None:
    """A pool worker leaves interrupts to the sweep's process: Ctrl-C (sent to the whole process group)
    is ignored here, so no worker prints a KeyboardInterrupt traceback, and SIGTERM (the parent ends its
    workers so) ends it at once, without the parent's Python handlers a forked worker inherits."""
    import signal

    for sig, how in ((signal.SIGINT, signal.SIG_IGN), (signal.SIGTERM, signal.SIG_DFL)):
        try:
            signal.signal(sig, how)
        except (ValueError, OSError):
            pass


def worker_init(threads: int, parent: int | None = None, pdeathsig: bool = True):
    """Process-pool initializer: interrupts left to the parent (:func:`quiet_signals`), the worker ends
    with its parent (:func:`die_with_parent`), freed memory kept for reuse (:func:`keep_freed_memory`),
    the CPUs shared fairly between the workers (``threads`` each), :func:`preload` (nothing left to import
    in a forked worker) and the smooth-friction kernel loaded from the cache where it is compiled already,
    before the first chunk arrives. A worker never compiles here: the parent compiles what the sweep needs
    before it starts the workers (:func:`fricctl.sweep.execute.precompile`), and a kernel another process
    is compiling is waited for, not compiled twice (:mod:`fricctl.sim.batch.compiled.build`)."""
    quiet_signals()
    if parent is not None:
        die_with_parent(parent, pdeathsig)
    keep_freed_memory()
    try:
        from fricctl.sim.batch.compiled import build, engine
        from fricctl.sim.batch.compiled import threads as row_threads

        row_threads.set_default(threads)
        preload()
        if not engine.is_loaded(False, False) and build.ready("smooth"):
            build.kernel(False)
    except Exception:  # noqa: BLE001 - numba missing or the cache unreadable: the first chunk says so
        pass
