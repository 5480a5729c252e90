"""Running a sweep: resolve the grid, keep what is done, run the rest (in-process, pool or Dask), write.

Execution
---------
Chunks (:func:`fricctl.sweep.worker.make_tasks`) run in-process, in a local process pool
(``--workers N``) or on Dask (``--dask ADDRESS`` or ``--dask local:N``). Workers return arrays;
only the parent writes files. A failing point is recorded with its status and error and the sweep
goes on (``--fail-fast`` stops at the first point whose status is a failure).

Resume
------
Every finished chunk goes to the journal (:mod:`fricctl.sweep.journal`). Running the same command
again keeps every point whose key is in the journal or in an existing result file and runs only
the rest. A changed grid is reported (points whose key still matches are kept); a changed code
fingerprint (:func:`fricctl.sweep.grid.code_fingerprint`) is refused unless ``--force``, which
recomputes everything. The result file is only ever written whole, through a temporary file and
``os.replace``; after a complete write the journal is removed.
"""

from __future__ import annotations

import contextlib
import gc
import json
import math
from array import array
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fricctl.errors import Interrupted, SweepError, UserError
from fricctl.io.lock import exclusive
from fricctl.io.overwrite import check_replace
from fricctl.io.paths import check_output
from fricctl.sim.status import FAILURES, Status
from fricctl.sweep.engines import engine_choice
from fricctl.sweep.grid import KEEP_CONFIGS, Grid, code_fingerprint, definition_key, grid_size, resolve
from fricctl.sweep.journal import Journal
from fricctl.sweep.options import check_options
from fricctl.sweep.pipeline import PipelinedStart
from fricctl.sweep.progress import Progress
from fricctl.sweep.spec import SweepDef
from fricctl.sweep.stream import FileRows, file_state, finish, stream_chunk, stream_create
from fricctl.sweep.studies import postprocess
from fricctl.sweep.table import existing_rows
from fricctl.sweep.worker import INHERITED, TaskStream, make_tasks, preload, run_chunk, with_configs, worker_init


@dataclass
class SweepOptions:
    """How to run a sweep (the ``fricctl sweep`` options); ``None`` takes the definition's ``batch`` value."""

    workers: int | None = None
    dask: str | None = None
    chunk: int | None = None
    fail_fast: bool = False
    force: bool = False
    save_trajectories: bool = False
    traj_samples: int = 1001
    engine: str | None = None
    rtol: float | None = None
    atol: float | None = None
    #: the batched integrator's method: auto | dopri5 | rodas4 (None: the sweep file's batch.method, else auto)
    method: str | None = None
    progress: bool = True
    #: how the caller spells --force in a message (the Python API: ``force=True``)
    force_flag: str = "--force"
    #: every batched chunk ``chunk`` points of a group, no time sizing or split per worker (fricctl tune)
    fixed_chunks: bool = False


@dataclass
class SweepOutcome:
    """What a sweep did: points kept / run, status counts, the study results."""

    path: Path
    n_points: int
    n_kept: int
    n_run: int
    counts: dict
    complete: bool
    interrupted: bool
    study: dict
    wall_time: float
    messages: list = field(default_factory=list)


def _done_before(out: Path, grid, fp: str, journal: Journal) -> tuple[dict, list]:
    """Rows of this grid already in the result file or the journal (key -> row), and messages about them.

    Refused (SweepError) when either was computed by code with another fingerprint.
    """
    msgs: list = []
    keyset = set(grid.keys)
    man = journal.manifest() if journal.exists() else None
    file_rows, file_attrs = existing_rows(out, keyset)
    for src_name, fpr, gk in (("journal", (man or {}).get("code_fingerprint"), (man or {}).get("grid_sha256")),
                              ("result file", file_attrs.get("code_fingerprint"), file_attrs.get("grid_sha256"))):
        if fpr is None:
            continue
        if fpr != fp:
            raise SweepError(
                f"{out}: the existing {src_name} was computed by different code (fingerprint {fpr} ≠ {fp}); "
                "rerun with --force to recompute every point, or write to another file")
        if gk != grid.key:
            msgs.append(f"grid changed since the existing {src_name} was written; points whose resolved config "
                        "is unchanged are kept")
    kept = dict(file_rows)
    if man is not None:
        kept.update({k: v for k, v in journal.load().items() if k in keyset})
    return kept, msgs


#: Smallest grid that runs on a process pool by default (``workers=None``): below it the pool's start-up
#: (a Python + numba import per worker, about 2 s here) costs more than the second core saves
#: (benchmarks/speed.py measures both).
AUTO_POOL_MIN = 1000
#: With a pool, chunks are cut so that every worker gets at least this many (load balance at the end).
CHUNKS_PER_WORKER = 8


def usable_cpus() -> int:
    """Cores this process may run on (its affinity mask, else ``os.cpu_count()``)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def pool_size(options: SweepOptions, n_points: int) -> int:
    """Worker processes of a local pool: ``--workers N`` (0 and 1: none), or by default every core when
    the grid has at least :data:`AUTO_POOL_MIN` points; 0 with ``--dask``."""
    if options.dask:
        return 0
    if options.workers is None:
        n = usable_cpus()
        return n if n > 1 and n_points >= AUTO_POOL_MIN else 0
    return options.workers if options.workers > 1 else 0


def run_sweep(sweep: SweepDef, out: str | Path, options: SweepOptions = SweepOptions(), echo=None) -> SweepOutcome:
    """Resolve, (resume,) execute and write a sweep; see the module docstring.

    One process at a time writes ``out`` (``<out>.lock``, :func:`fricctl.io.lock.exclusive`): a second
    sweep on the same output is refused with one line instead of corrupting the first one's result.
    """
    out = Path(out)
    try:  # a folder, a device or a FIFO as output, a name too long: the one check of every command
        check_output(out, sweep.source, what="sweep file")
        check_options(options.workers, options.dask, options.traj_samples, options.chunk, None, options.rtol,
                      options.atol)  # SweepOptions built by a caller: the command line's rules
    except UserError as exc:
        raise SweepError(str(exc)) from None
    with exclusive(out):
        # a run or another sweep's result is not this sweep's to resume or replace (fricctl.io.overwrite);
        # a torn file of its own is rebuilt from the journal
        check_replace(out, "sweep", sweep.name, options.force, damaged_ok=True, flag=options.force_flag)
        n_grid = math.prod(sweep.shape) if sweep.shape else 1
        nw = pool_size(options, n_grid)
        # created first: spawned workers start while the grid resolves; a cluster is connected (or
        # refused) before anything is written
        pool = DaskRunner(options.dask) if options.dask else LocalPool(nw) if nw else None
        finished = False
        try:
            outcome = _run_sweep(sweep, out, options, echo, pool)
            finished = True
            return outcome
        finally:
            if pool is not None:
                if isinstance(pool, LocalPool):
                    pool.close(abort=not finished)  # interrupted or failed: end the workers now
                else:
                    pool.close()
            gc.unfreeze()


def _resume_fast(sweep: SweepDef, out: Path, fp: str, dk: str, journal: Journal, need_traj: bool):
    """(grid, done mask) from a streamed file of this definition and code, without resolving its finished
    points; the journal chunks the file does not hold yet are written into it first. ``None`` otherwise."""
    st = file_state(out)
    if st is None or st["attrs"].get("definition_sha256") != dk or st["attrs"].get("code_fingerprint") != fp:
        return None
    if need_traj and not st["trajectories"]:
        return None
    if journal.exists():
        # from the last chunk the file says it holds: a kill may have torn that write after its counter
        for seq, res in journal.chunks(after=int(st["attrs"].get("journal_seq", -1)) - 1):
            if any(not 0 <= i < len(st["keys"]) or st["keys"][i] != k for i, k in zip(res["indices"], res["keys"])):
                return None  # a chunk of another grid: matched by key instead (_start_file)
            stream_chunk(out, res, seq)
        st = file_state(out)
        if st is None:
            return None
    todo = np.flatnonzero(~st["done"]).tolist()
    if len(todo) > KEEP_CONFIGS and st["groups"] is not None and len(st["groups"]) == len(st["keys"]):
        # the definition and the code are those of the file: its keys and batch groups are what resolving
        # would compute, and so many points would not be kept anyway (their workers resolve them)
        return Grid(sweep, st["keys"], None, array("i", st["groups"].tolist())), st["done"]
    grid = resolve(sweep, only=todo)
    if any(grid.keys[i] != st["keys"][i] for i in todo):
        return None
    grid.keys = st["keys"]
    return grid, st["done"]


def _start_file(sweep: SweepDef, out: Path, fp: str, dk: str, journal: Journal, options: SweepOptions,
                need_traj: bool, traj_samples: int):
    """Resolve the grid, keep the rows of an older file and the journal (``_done_before``), and write a new
    streamed file holding them. Returns (grid, done mask, messages)."""
    grid = resolve(sweep)
    kept, msgs = ({}, []) if options.force else _done_before(out, grid, fp, journal)
    if need_traj:  # kept points without a trajectory are rerun
        kept = {k: v for k, v in kept.items() if v.get("traj") is not None}
    stream_create(out, grid, fp, dk, traj_samples if need_traj else 0)
    idx = [i for i, k in enumerate(grid.keys) if k in kept]
    if idx:
        stream_chunk(out, {"indices": idx, "rows": [kept[grid.keys[i]] for i in idx]}, journal.next_seq() - 1)
    done = np.zeros(grid.n, bool)
    done[idx] = True
    return grid, done, msgs


def _run_sweep(sweep: SweepDef, out: Path, options: SweepOptions, echo, pool) -> SweepOutcome:
    echo = echo or (lambda s: print(s, file=sys.stderr))
    t_start = time.perf_counter()
    engine = engine_choice(options.engine or sweep.batch.get("engine"), "--engine" if options.engine else "batch.engine")
    fp = code_fingerprint()
    dk = definition_key(sweep)
    journal = Journal(out)
    need_traj = options.save_trajectories or sweep.study.get("kind") == "convergence"
    if options.force:
        journal.clear()
    b = sweep.batch
    pick = lambda opt, key, default: opt if opt is not None else (b.get(key) if b.get(key) is not None else default)
    wopts = {"engine": engine, "rtol": float(pick(options.rtol, "rtol", 1e-7)),
             "atol": float(pick(options.atol, "atol", 1e-9)), "method": str(pick(options.method, "method", "auto")),
             "traj_samples": int(options.traj_samples) if need_traj else 0}

    max_chunk = int(pick(options.chunk, "chunk", 256))

    def chunk_for(n_todo: int) -> int:
        chunk = max_chunk
        if isinstance(pool, LocalPool) and not options.fixed_chunks:  # at least CHUNKS_PER_WORKER chunks a worker
            chunk = max(1, min(chunk, math.ceil(n_todo / (pool.workers * CHUNKS_PER_WORKER))))
        return chunk

    def start_journal(grid):
        journal.start({"grid_sha256": grid.key, "definition_sha256": dk, "code_fingerprint": fp, "n_points": grid.n,
                       "name": sweep.name, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}, wipe=False)

    pipelined = None
    if not options.fixed_chunks and _fresh_start(sweep, out, journal, options, pool):  # chunks run while it resolves
        pool.start()
        pipelined = PipelinedStart(sweep, pool, max_chunk, pool.workers, wopts)
        grid = pipelined.resolve()
    try:
        if pipelined is not None:
            stream_create(out, grid, fp, dk, options.traj_samples if need_traj else 0)
            done, msgs = np.zeros(grid.n, bool), []
        else:
            fast = None if options.force else _resume_fast(sweep, out, fp, dk, journal, need_traj)
            if fast is not None:
                (grid, done), msgs = fast, []
            else:
                grid, done, msgs = _start_file(sweep, out, fp, dk, journal, options, need_traj, options.traj_samples)
        start_journal(grid)
    except OSError as exc:
        raise SweepError(_write_failed(out, exc, journal, None)) from None
    todo = np.flatnonzero(~done).tolist()
    n_kept = grid.n - len(todo)
    if engine == "numba" and grid.groups is not None:  # asked for by name: say what it cannot take
        n_scipy = sum(1 for i in todo if grid.groups[i] < 0)
        if n_scipy:
            msgs.append(f"note: engine numba: {n_scipy} of {len(todo)} points cannot be batched (their friction "
                        "model, controller or compensators) and run on scipy, one event-driven run each")
    # the resolved grid (a validated config per point) lives to the end: out of the collector's sight, so
    # that the collections the chunks' allocations trigger do not walk it again and again (0.1 ms a point
    # in a worker), nor touch its pages in forked workers (copy on write); unfrozen at the end (run_sweep)
    gc.freeze()
    if pipelined is None and todo and engine != "scipy" and not isinstance(pool, DaskRunner):
        precompile(grid, todo)  # before the workers fork (they inherit the kernels) and before the progress
    if isinstance(pool, LocalPool) and todo:
        pool.start(grid)
    chunk = chunk_for(len(todo))
    if n_kept:
        msgs.append(f"resuming: {n_kept} of {grid.n} points kept (not recomputed), {len(todo)} to run")
    for m in msgs:
        echo(m)
    interrupted = False
    broken = None
    prog = Progress(grid.n, n_kept, enabled=options.progress, workers=getattr(pool, "workers", 1) or 1)
    n_run = 0
    seq = journal.next_seq()
    try:
        if todo:
            # chunks sized by time (a kill loses at most ~CHUNK_SECONDS of work a worker); Dask gets them all
            # at once, cut by count as before
            stream = None if pipelined or isinstance(pool, DaskRunner) else \
                TaskStream(grid, todo, chunk, wopts, fixed=options.fixed_chunks)
            results = (pipelined.results() if pipelined else
                       _execute(stream if stream is not None else make_tasks(grid, todo, chunk, wopts), grid, pool))
            for res in results:
                if stream is not None:
                    stream.observe(res)
                if pool is not None and res.get("code_fingerprint", fp) != fp:  # another process's code
                    raise SweepError(f"{out}: a worker on {res.get('host', '?')} (pid {res.get('pid')}) runs other "
                                     f"fricctl code (fingerprint {res['code_fingerprint']} ≠ {fp}); install the same "
                                     "fricctl on every machine (docs/cluster.md)")
                try:
                    journal.append(res, seq)  # first the journal (atomic), then the file's rows in place
                    stream_chunk(out, res, seq)
                except OSError as exc:
                    raise SweepError(_write_failed(out, exc, journal, seq)) from None
                seq += 1
                nf = sum(row["status"] in FAILURES for row in res["rows"])
                n_run += len(res["keys"])
                prog.update(len(res["keys"]), nf, compile_s=float(res.get("compile_s", 0.0)))
                if options.fail_fast and nf:
                    bad = next(r for r in res["rows"] if r["status"] in FAILURES)
                    echo(f"\n--fail-fast: stopping after a point failed ({bad['status']}: {bad['message']})")
                    break
    except KeyboardInterrupt:
        interrupted = True
    except SweepError:
        raise
    except Exception as exc:  # noqa: BLE001 - a broken pool / lost cluster: keep what is done, then report
        broken = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
    finally:
        prog.close()
    st = file_state(out)
    counts = json.loads(st["attrs"]["counts"]) if st else {}
    complete = bool(st) and bool(st["done"].all())
    study = postprocess(grid, FileRows(out)) if complete else {}
    try:
        finish(out, study, complete)
    except OSError as exc:
        raise SweepError(_write_failed(out, exc, journal, None)) from None
    if complete:
        journal.clear()
    outcome = SweepOutcome(out, grid.n, n_kept, n_run, counts, complete, interrupted, study,
                           time.perf_counter() - t_start, msgs)
    if interrupted:
        raise SweepInterrupted(outcome)
    if broken:
        done = grid.n - counts.get(Status.PENDING.value, 0)
        raise SweepError(f"{out}: execution failed ({broken}); {done} of {grid.n} points are kept in the journal "
                         "and the result file; run the same command again to resume")
    return outcome


def precompile(grid, todo: list[int]) -> list[str]:
    """Compile (or load) the integrator kinds the batched points of ``todo`` need, once, in this process and
    at once on the cores there are (:func:`fricctl.sim.batch.compiled.build.prepare`): one point per batch
    group decides (a group shares its structure). Returns the kinds compiled; nothing if numba is missing
    (the chunks then fall back to the single-run path and say so)."""
    first: dict = {}
    for i in todo:
        g = grid.groups[i]
        if g >= 0:
            first.setdefault(g, i)
    if not first:
        return []
    try:
        from fricctl.experiment.batching import kernel_kinds
        from fricctl.sim.batch.compiled.build import prepare
    except ImportError:  # pragma: no cover - numba missing
        return []
    keys: set = set()
    for i in first.values():
        keys |= kernel_kinds(grid.configs[i])
    return prepare(keys)


def _fresh_start(sweep: SweepDef, out: Path, journal: Journal, options: SweepOptions, pool) -> bool:
    """True when the sweep starts from nothing on a local pool (no result file and no journal, or ``--force``)
    and its configs are kept: its chunks can then run while the grid resolves (:mod:`fricctl.sweep.pipeline`)."""
    if not isinstance(pool, LocalPool) or grid_size(sweep) > KEEP_CONFIGS:
        return False
    return options.force or (not out.exists() and not journal.exists())


def _write_failed(out: Path, exc: OSError, journal: Journal, seq: int | None) -> str:
    """The one line of a write that failed (a full disk, a read-only folder): what is kept, what to do."""
    why = exc.strerror or (str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    where = exc.filename or out
    kept = sum(len(r["keys"]) for _, r in journal.chunks()) if journal.dir.exists() else 0
    return (f"{where}: cannot write ({why}); the {kept} finished points are kept in the journal {journal.dir}/ — "
            "free space or make the folder writable, then run the same command again to resume")


class SweepInterrupted(Interrupted):
    """A sweep stopped by Ctrl-C/SIGTERM; ``outcome`` says what was finished (and kept)."""

    def __init__(self, outcome: SweepOutcome):
        super().__init__("interrupted")
        self.outcome = outcome


class LocalPool:
    """A local process pool, one numba thread per worker (``cores // workers``).

    Where ``fork`` is available and numba's thread pool has not started in this process, the workers
    are forked once the grid is resolved (:meth:`start`): they inherit the imported modules (loaded
    here first, once: :func:`fricctl.sweep.worker.preload`) and the grid's validated configs, so no
    worker imports Python packages again or re-validates a point. Otherwise they are spawned at once,
    before the grid resolves, so that their start-up (imports, the kernel loaded from numba's cache)
    overlaps the parent's work, and resolve the points of their chunks themselves.
    """

    def __init__(self, workers: int):
        import multiprocessing as mp

        self.workers = workers
        self.threads = max(1, usable_cpus() // workers)
        self.ex = None
        self.token = None
        self.fork = "fork" in mp.get_all_start_methods() and not _numba_threads_started()
        if self.fork:
            preload()
        else:
            self._launch("spawn")

    def _launch(self, method: str):
        import concurrent.futures as cf
        import multiprocessing as mp

        import threading

        # the workers end with this process (even on SIGKILL), and leave Ctrl-C to it (worker_init)
        main = threading.current_thread() is threading.main_thread()
        self.ex = cf.ProcessPoolExecutor(self.workers, mp_context=mp.get_context(method), initializer=worker_init,
                                         initargs=(self.threads, os.getpid(), main))
        self.ex.submit(os.getpid)  # starts the workers now

    def start(self, grid=None) -> None:
        """Fork the workers (fork mode), handing them ``grid`` (``None``: the tasks carry their configs);
        nothing to do for spawned workers."""
        if self.ex is None:
            if grid is not None:
                self.token = f"{os.getpid()}-{id(grid)}"
                INHERITED[self.token] = grid
            self._launch("fork")

    def submit(self, task: dict):
        """One chunk on the pool: its future."""
        return self.ex.submit(run_chunk, self.task(task))

    def collect(self, futures: list):
        """Yield the results of ``futures`` as they finish; the unfinished ones are cancelled when the caller stops."""
        import concurrent.futures as cf

        try:
            for fut in cf.as_completed(futures):
                yield fut.result()
        finally:
            for fut in futures:
                fut.cancel()

    def task(self, t: dict) -> dict:
        return {**t, "grid": self.token} if self.token else t

    def run(self, tasks: list[dict]):
        """Yield chunk results as they finish, at most two chunks queued per worker."""
        import concurrent.futures as cf

        pending = set()
        it = iter(tasks)
        for t in it:
            pending.add(self.submit(t))
            if len(pending) >= 2 * self.workers:
                break
        try:
            while pending:
                done, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    yield fut.result()
                    nxt = next(it, None)
                    if nxt is not None:
                        pending.add(self.submit(nxt))
        finally:
            for fut in pending:
                fut.cancel()

    def close(self, abort: bool = False):
        """Shut the pool down; ``abort`` (an interrupt, an error): the workers are ended at once (SIGTERM,
        then SIGKILL after :data:`WORKER_STOP_S`) instead of finishing the chunk they run."""
        if self.ex is not None:
            procs = list((getattr(self.ex, "_processes", None) or {}).values())
            manager = getattr(self.ex, "_executor_manager_thread", None)  # shutdown() drops the reference
            self.ex.shutdown(wait=False, cancel_futures=True)
            if abort:
                stop_processes(procs)
                if manager is not None:  # it closes its wake-up pipe: else the exit hook may write to it then (EBADF)
                    manager.join(WORKER_STOP_S + 2.0)
        INHERITED.pop(self.token, None)


#: Seconds an aborted pool's workers get to end after SIGTERM before they are killed.
WORKER_STOP_S = 1.0


def stop_processes(procs) -> None:
    """SIGTERM to every live process of ``procs``, SIGKILL to those alive :data:`WORKER_STOP_S` s later."""
    for p in procs:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            if p.is_alive():
                p.terminate()
    deadline = time.monotonic() + WORKER_STOP_S
    for p in procs:
        with contextlib.suppress(OSError, ValueError, AttributeError, AssertionError):
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join(1.0)


def _numba_threads_started() -> bool:
    """True once numba's threading layer runs in this process (forking it then is unsafe)."""
    import sys as _sys

    if "numba" not in _sys.modules:
        return False
    try:
        from numba.np.ufunc import parallel
    except ImportError:
        return False
    return bool(getattr(parallel, "_is_initialized", True))


#: Seconds ``--dask ADDRESS`` waits for the scheduler before it gives up (one line, nothing written).
DASK_CONNECT_TIMEOUT = 10.0
DASK_MISSING = "--dask needs Dask, which is an optional extra: pip install 'fricctl[dask]'"


class DaskRunner:
    """Chunks on a Dask cluster: ``local:N`` (a LocalCluster of N worker processes with nannies, on the
    loopback), ``local-threads:N`` (N threads in this process), or a scheduler address
    (``tcp://host:8786``), connected before anything else is done.

    Each chunk is one task (``pure=False``); the parent writes a chunk when its future completes, each
    future once. A worker that dies is restarted by its nanny and the scheduler runs its lost tasks
    again, so no point is lost and none is written twice (a task whose workers die
    ``distributed.scheduler.allowed-failures`` times fails the sweep; what is done is kept)."""

    def __init__(self, address: str):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise UserError(DASK_MISSING) from None
        self.cluster = None
        if address.startswith("local"):
            spec = address.split(":", 1)[1] if ":" in address else "1"
            processes = not address.startswith("local-threads")
            try:
                n = int(spec)
            except ValueError:
                n = 0
            if n < 1:  # local:0 would start a cluster without workers and wait forever
                raise SweepError(f"--dask {address}: expected local:N or local-threads:N with N ≥ 1")
            kw = {"host": "127.0.0.1"} if processes else {}  # loopback only
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=processes,
                                        dashboard_address=None, **kw)
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(address, timeout=DASK_CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as exc:
                msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise SweepError(f"--dask {address}: no Dask scheduler answered within {DASK_CONNECT_TIMEOUT:g} s "
                                 f"({msg}); start one (docs/cluster.md) or check the address") from None

    def run(self, tasks: list[dict]):
        from distributed import as_completed

        futs = [self.client.submit(run_chunk, t, pure=False) for t in tasks]
        try:
            for fut in as_completed(futs):
                yield fut.result()
        finally:
            for f in futs:
                f.cancel()

    def close(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _execute(tasks: list[dict], grid, pool):
    """Yield chunk results as they finish: in this process, or on ``pool`` (a LocalPool or DaskRunner)."""
    if pool is not None:
        yield from pool.run(tasks)
    else:
        for t in tasks:
            yield run_chunk(with_configs(t, grid))
