"""How many threads the compiled integrator spreads a batch's rows over.

The entry points of :mod:`fricctl.sim.batch.compiled.engine` release the GIL (``nogil=True``) and
integrate a range of rows; :func:`run_rows` cuts a batch into blocks and runs them on a thread pool.
Each row is integrated on its own, so the numbers do not depend on the thread count or the cut.

This replaced ``numba.prange`` (``parallel=True``): numba compiled the whole row integrator twice
for a parallel kernel (once for the parallel region's analysis, once inside its gufunc), doubling a
cold compile (measured, smooth kernel: 263 s → 76 s, docs/performance.md § Compile time), and its
thread pool makes a process unsafe to fork, so a sweep's parent could not compile before forking
its workers.

The count is :func:`get` — a thread's own :func:`limited` setting, else :func:`set_default`, else
``$FRICCTL_THREADS``, else the CPUs this process may use.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import threading
from contextlib import contextmanager

_DEFAULT: int | None = None
_LOCAL = threading.local()
_POOL: cf.ThreadPoolExecutor | None = None
_POOL_SIZE = 0
_POOL_LOCK = threading.Lock()
#: blocks per thread: rows differ in cost (a diverging row stops early), so a few blocks per thread
#: balance the load
BLOCKS_PER_THREAD = 4


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _env() -> int | None:
    v = os.environ.get("FRICCTL_THREADS", "").strip()
    if not v:
        return None
    try:
        n = int(v)
    except ValueError:
        return None
    return n if n >= 1 else None


def get() -> int:
    """Threads for the rows of a batch started by the calling thread."""
    n = getattr(_LOCAL, "n", None)
    if n is not None:
        return n
    return _DEFAULT or _env() or usable_cpus()


def set_default(n: int | None) -> None:
    """Every thread's count (None: ``$FRICCTL_THREADS`` or the usable CPUs); a pool worker sets its share."""
    global _DEFAULT
    _DEFAULT = None if n is None else max(1, int(n))


@contextmanager
def limited(n: int | None):
    """The calling thread's count inside the block (None: unchanged)."""
    old = getattr(_LOCAL, "n", None)
    if n is not None:
        _LOCAL.n = max(1, int(n))
    try:
        yield
    finally:
        _LOCAL.n = old


def _pool(n: int) -> cf.ThreadPoolExecutor:
    global _POOL, _POOL_SIZE
    with _POOL_LOCK:
        if _POOL is None or _POOL_SIZE < n:  # grown, never shut down: another caller may be submitting to it
            _POOL = cf.ThreadPoolExecutor(n, thread_name_prefix="fricctl-rows")
            _POOL_SIZE = n
        return _POOL


def _after_fork() -> None:  # a forked child has none of its parent's threads
    global _POOL, _POOL_SIZE, _POOL_LOCK
    _POOL, _POOL_SIZE, _POOL_LOCK = None, 0, threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork)


def run_rows(fn, n_rows: int, *args, stop=None) -> None:
    """``fn(*args, lo, hi)`` over row blocks covering ``0 ≤ b < n_rows``, on :func:`get` threads.

    The blocks run on the pool even for one thread, so that this (the main) thread waits in Python and a
    Ctrl-C or SIGTERM reaches it at once; it then sets ``stop[0]`` (the kernels' flag, checked every 1024
    steps), waits for the blocks to return and re-raises. A thread limited to one (:func:`limited`, the
    sampled loop's many short calls) runs ``fn`` itself."""
    n = min(get(), n_rows)
    if n <= 1 and getattr(_LOCAL, "n", None) == 1:
        fn(*args, 0, n_rows)
        return
    n = max(n, 1)
    k = min(n_rows, n * BLOCKS_PER_THREAD)
    edges = [n_rows * i // k for i in range(k + 1)]
    futs = [_pool(n).submit(fn, *args, lo, hi) for lo, hi in zip(edges[:-1], edges[1:]) if hi > lo]
    try:
        for f in futs:
            f.result()
    except BaseException:
        if stop is not None:
            stop[0] = 1
        for f in futs:
            f.cancel()
        cf.wait(futs)
        raise


__all__ = ["get", "set_default", "limited", "run_rows", "usable_cpus"]
