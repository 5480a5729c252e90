"""Compiling the batched integrator: once per install, announced, one process at a time, verified.

numba compiles each entry point of :mod:`fricctl.sim.batch.compiled.engine` (one per *kind*:
:data:`KINDS`) into its on-disk cache, ``$FRICCTL_CACHE/numba/<digest>``
(:mod:`fricctl.sim.batch.compiled.cache`). A cold compile takes about a minute per kind, so
:func:`ensure`, through which every first use goes,

* says so at once on stderr, in one line, with the kind and the expected time (the time the last
  compile of that kind took on this machine, else :data:`EXPECTED_S`), then shows the elapsed time
  while it compiles (on a terminal) and the time it took;
* holds a file lock per kind (``<kind>.lock``): a second process (a pool worker, another sweep)
  waits, says that it waits, and then loads what the first one compiled instead of compiling it too;
* writes a manifest (``<kind>.json``: the SHA-256 of numba's index and data files of the entry point)
  after a compile, and before loading a cached kernel checks the files against it. A partly
  written, truncated or altered file, a cache of another numba version or a folder it cannot write is
  not loaded: the kernel is rebuilt (or compiled in memory only) with one line saying why.

``fricctl cache build`` compiles ahead of time; ``fricctl cache info`` shows what is compiled where.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sys
import threading
import time
from pathlib import Path

from fricctl.sim.batch.compiled.cache import source_digest, trusted_root

#: (hard friction, with compensators) -> kind of the explicit method; (…, "rodas4") -> the implicit one's
KINDS = {(False, False): "smooth", (True, False): "hard", (False, True): "smooth_comp", (True, True): "hard_comp",
         (False, False, "rodas4"): "smooth_rodas"}
#: what each kind integrates, for the user
LABELS = {
    "smooth": "smooth friction (LuGre, smoothed Coulomb/Stribeck, viscous)",
    "hard": "stick/slip friction (exact Coulomb/Stribeck)",
    "smooth_comp": "smooth friction with compensators",
    "hard_comp": "stick/slip friction with compensators",
    "smooth_rodas": "smooth friction, implicit Rodas4 (stiff LuGre)",
}
#: cold compile of each kind on the 2-core development machine at load ≈ 1 (s; docs/performance.md §
#: Compile time), the estimate until this machine has compiled the kind once
EXPECTED_S = {"smooth": 60.0, "hard": 80.0, "smooth_comp": 70.0, "hard_comp": 90.0, "smooth_rodas": 60.0}


def kind_key(key) -> tuple:
    """A kind's key normalised: ``(hard, with_comp)`` for the explicit method (a third entry "dopri5" or None
    is dropped), ``(hard, with_comp, method)`` for an implicit one."""
    if len(key) == 2 or key[2] in (None, "dopri5"):
        return (bool(key[0]), bool(key[1]))
    return (bool(key[0]), bool(key[1]), str(key[2]))


def kind_name(key) -> str:
    """The name of the kind of ``key`` (:data:`KINDS`)."""
    return KINDS[kind_key(key)]

# numba calls a first-class function type "experimental" on every compile and call site that types one; the
# kernels take the generated physics as such functions by design (fricctl/sim/batch/compiled/field.py), and
# the golden numbers check them: nothing a user can act on
import warnings as _warnings  # noqa: E402

from numba.core.errors import NumbaExperimentalFeatureWarning as _Experimental  # noqa: E402

_warnings.filterwarnings("ignore", category=_Experimental, message="First-class function type")

_say_lock = threading.Lock()
#: seconds this process has spent compiling kernels or waiting for another process to (compile_seconds)
_SPENT = [0.0]


def compile_seconds() -> float:
    """Seconds this process has spent compiling (or waiting for a compile): a sweep's rate and per-point
    wall times leave them out."""
    return _SPENT[0]


def say(msg: str) -> None:
    """One line on stderr (the user's terminal, also from a pool worker)."""
    with _say_lock:
        print(msg, file=sys.stderr, flush=True)


def folder() -> Path:
    """numba's cache folder of the current sources."""
    return trusted_root() / "numba" / source_digest()


def _times_path() -> Path:
    return trusted_root() / "compile_times.json"


def expected_seconds(kind: str) -> float:
    """How long compiling ``kind`` is expected to take on this machine (last measured, else the default)."""
    try:
        t = json.loads(_times_path().read_text()).get(kind)
        if isinstance(t, (int, float)) and t > 0:
            return float(t)
    except (OSError, ValueError):
        pass
    return EXPECTED_S[kind]


def _record_time(kind: str, seconds: float) -> None:
    p = _times_path()
    try:
        times = json.loads(p.read_text()) if p.exists() else {}
    except (OSError, ValueError):
        times = {}
    times[kind] = round(seconds, 1)
    _atomic_write(p, json.dumps(times, indent=1, sort_keys=True))


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink()


def _entry(*key):
    key = kind_key(key)
    if len(key) == 3:
        import fricctl.sim.batch.compiled.implicit as implicit  # noqa: PLR0402

        return implicit.integrate_smooth_rodas
    import fricctl.sim.batch.compiled.engine as engine  # noqa: PLR0402 (not through the package: no cycle)

    return engine._ENTRIES[key]


def _is_loaded(key) -> bool:
    if len(key) == 3:
        import fricctl.sim.batch.compiled.implicit as implicit  # noqa: PLR0402

        return implicit.is_loaded()
    import fricctl.sim.batch.compiled.engine as engine  # noqa: PLR0402 (not through the package: no cycle)

    return engine.is_loaded(*key)


def _compile_entry(key):
    if len(key) == 3:
        import fricctl.sim.batch.compiled.implicit as implicit  # noqa: PLR0402

        return implicit.compile_entry()
    import fricctl.sim.batch.compiled.engine as engine  # noqa: PLR0402 (not through the package: no cycle)

    return engine.compile_entry(*key)


def _cache_files(kind: str) -> list[Path]:
    """numba's index and data files of the entry point of ``kind`` in :func:`folder`."""
    k = _entry(*_KEY[kind])
    base = getattr(getattr(getattr(k, "_cache", None), "_impl", None), "filename_base", None)
    d = folder()
    if base is None or not d.is_dir():
        return []
    return sorted(p for p in d.iterdir() if p.name.startswith(base + ".") and not p.name.count(".tmp."))


_KEY = {v: k for k, v in KINDS.items()}


def _sha(p: Path) -> str:
    h = hashlib.sha256()
    with open(p, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def manifest_path(kind: str) -> Path:
    return folder() / f"{kind}.json"


def manifest(kind: str) -> dict | None:
    """The manifest of a compiled kind (None: not compiled, or unreadable)."""
    try:
        m = json.loads(manifest_path(kind).read_text())
    except (OSError, ValueError):
        return None
    return m if isinstance(m, dict) and isinstance(m.get("files"), dict) else None


def verify(kind: str) -> str | None:
    """None when the cached kernel of ``kind`` is complete and unaltered, else why not."""
    m = manifest(kind)
    if m is None:
        return "not compiled"
    import numba

    if m.get("numba") != numba.__version__:
        return f"compiled by numba {m.get('numba')}, this is {numba.__version__}"
    files = {p.name: p for p in _cache_files(kind)}
    for name, digest in m["files"].items():
        p = files.get(name)
        if p is None:
            return f"{name} is missing"
        try:
            if _sha(p) != digest:
                return f"{name} was changed or only partly written"
        except OSError as e:
            return f"{name} cannot be read ({e.strerror})"
    if not m["files"]:
        return "the manifest lists no files"
    return None


def ready(kind: str) -> bool:
    """Whether ``kind`` is compiled in the cache (and verifies)."""
    return verify(kind) is None


def missing(kinds) -> list[str]:
    """The kinds of ``kinds`` that a first use would compile."""
    return [k for k in kinds if not ready(k)]


def _purge(kind: str) -> None:
    for p in _cache_files(kind) + [manifest_path(kind)]:
        with contextlib.suppress(OSError):
            p.unlink()


@contextlib.contextmanager
def _file_lock(kind: str, label: str):
    """An exclusive lock per kind in the cache folder (none where the folder cannot be written)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    try:
        folder().mkdir(parents=True, exist_ok=True)
        fd = os.open(folder() / f"{kind}.lock", os.O_RDWR | os.O_CREAT, 0o600)
    except OSError:
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            say(f"waiting for another fricctl process that is compiling the {label} kernel …")
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


class _Elapsed:
    """Elapsed seconds on stderr while a compile runs (a terminal only: a log gets the two lines)."""

    def __init__(self, text: str):
        self.text = text
        self.stop = threading.Event()
        self.thread = None

    def __enter__(self):
        if sys.stderr.isatty():
            self.t0 = time.perf_counter()
            self.thread = threading.Thread(target=self._run, daemon=True)
            self.thread.start()
        return self

    def _run(self):
        frames = "|/-\\"
        i = 0
        while not self.stop.wait(0.5):
            with _say_lock:
                sys.stderr.write(f"\r  {frames[i % 4]} {self.text} {time.perf_counter() - self.t0:4.0f} s")
                sys.stderr.flush()
            i += 1

    def __exit__(self, *exc):
        self.stop.set()
        if self.thread is not None:
            self.thread.join()
            with _say_lock:
                sys.stderr.write("\r" + " " * (len(self.text) + 14) + "\r")
                sys.stderr.flush()
        return False


def _compile(key, kind: str, why: str | None):
    label = LABELS[kind]
    est = expected_seconds(kind)
    lead = f"{why}; " if why else ""
    say(f"{lead}compiling the batched integrator for {label}: once per install (and after an update of "
        f"fricctl's kernels), ≈ {est:.0f} s")
    t0 = time.perf_counter()
    with _Elapsed(f"compiling {kind}"):
        k = _compile_entry(key)
    dt = time.perf_counter() - t0
    files = {}
    for p in _cache_files(kind):
        with contextlib.suppress(OSError):
            files[p.name] = _sha(p)
    import numba

    if files:
        _atomic_write(manifest_path(kind), json.dumps({"kind": kind, "seconds": round(dt, 1), "numba": numba.__version__,
                                                       "created": time.strftime("%Y-%m-%dT%H:%M:%S"), "files": files},
                                                      indent=1, sort_keys=True))
        _record_time(kind, dt)
        say(f"compiled the {kind} kernel in {dt:.0f} s (cached in {folder()})")
    else:
        say(f"compiled the {kind} kernel in {dt:.0f} s; the cache folder {folder()} cannot be written, so the next "
            "process compiles it again (set FRICCTL_CACHE to a writable folder)")
    return k


def ensure(hard: bool, with_comp: bool = False, method: str = "dopri5"):
    """The entry point of one kind, loaded from the verified cache or compiled (module docstring)."""
    key = kind_key((hard, with_comp, method))
    if _is_loaded(key):
        return _compile_entry(key)
    kind = KINDS[key]
    t0 = time.perf_counter()
    try:
        return _ensure(key, kind, t0)
    finally:
        spent = time.perf_counter() - t0
        if spent > 1.0:  # a load from the cache takes well under a second; more is a compile or a wait
            _SPENT[0] += spent


def _ensure(key, kind, t0):
    if verify(kind) is None:  # compiled and intact: loaded without the lock (numba's files are replaced
        try:                  # atomically, and only a compile takes the lock)
            return _compile_entry(key)
        except Exception:  # noqa: BLE001 - rebuilt under the lock below, with its reason
            pass
    with _file_lock(kind, LABELS[kind]):
        if _is_loaded(key):  # another thread of this process
            return _compile_entry(key)
        why = verify(kind)
        if why is None:
            try:
                return _compile_entry(key)  # numba loads it from the cache
            except Exception as e:  # noqa: BLE001 - an unloadable cache entry is rebuilt, whatever numba raised
                why = f"the cached {kind} kernel could not be loaded ({type(e).__name__}: {str(e)[:80]})"
        elif why == "not compiled":
            why = None
        else:
            why = f"the cached {kind} kernel is not used ({why})"
        _purge(kind)
        return _compile(key, kind, why)


def compile_estimate(kind_keys) -> tuple[list[str], float]:
    """``(kinds not compiled yet, expected seconds to compile them)`` for ``(hard, with_comp)`` keys."""
    todo = missing(sorted({kind_name(k) for k in kind_keys}))
    return todo, sum(expected_seconds(k) for k in todo)


def prepare(kind_keys, parallel: bool = True) -> list[str]:
    """Load or compile every kind of ``kind_keys`` (``(hard, with_comp)``) before a sweep runs, so that
    its progress and rate start after the compile. Two or more kinds to compile are compiled at once, one
    child process per kind and at most one per core (numba compiles holding the GIL, so not threads:
    ``python -m fricctl.sim.batch.compiled.build KIND``), the wall time that of the longest rather than the
    sum; this process then loads them from the cache (verified). Returns the kinds that were compiled."""
    from fricctl.sim.batch.compiled.threads import usable_cpus

    keys = sorted({kind_key(k) for k in kind_keys})
    todo = [KINDS[k] for k in keys if not _is_loaded(k) and not ready(KINDS[k])]
    cores = usable_cpus()
    if parallel and len(todo) > 1 and cores > 1:
        import subprocess

        todo.sort(key=expected_seconds, reverse=True)  # the longest first
        say(f"compiling {len(todo)} kernels, {min(len(todo), cores)} at a time (one per core): {', '.join(todo)}")
        s0, t0 = _SPENT[0], time.perf_counter()
        queue, running = list(todo), []
        try:
            while queue or running:
                while queue and len(running) < cores:
                    kind = queue.pop(0)
                    try:
                        running.append(subprocess.Popen([sys.executable, "-m", "fricctl.sim.batch.compiled.build", kind]))
                    except OSError:  # no child: this process compiles it below
                        break
                if not running:
                    break
                time.sleep(0.2)
                running = [p for p in running if p.poll() is None]
        finally:
            for p in running:
                p.kill()
        _SPENT[0] = s0 + time.perf_counter() - t0
    for k in keys:  # loaded from the cache the children wrote (or compiled here if they could not)
        ensure(*k)
    return todo


def build(kinds=None) -> dict:
    """Compile ``kinds`` (default: all) ahead of time, at once on the cores there are; returns
    {kind: 'cached' | 'compiled'}."""
    kinds = list(kinds or KINDS.values())
    was = {k: ready(k) for k in kinds}
    prepare([_KEY[k] for k in kinds])
    return {k: "cached" if was[k] else "compiled" for k in kinds}


def kernel(hard: bool, with_comp: bool = False, method: str = "dopri5"):
    """The entry point of one kind (hard or smooth friction, with or without compensators, the explicit or
    the implicit method), compiled or loaded from the cache on first use only (announced when it compiles)."""
    key = kind_key((hard, with_comp, method))
    if _is_loaded(key):
        return _entry(*key)
    return ensure(*key)


def integrate(problem) -> None:
    """Integrate every row of a :class:`fricctl.sim.batch.compiled.RowProblem` on its save grid j·dts,
    j < n_save, by the entry point of its kind (hard or smooth friction, with or without compensators, the
    explicit or the implicit method), filling ``problem.out`` in place (the groups: :mod:`.signature`).

    The rows are spread over :func:`fricctl.sim.batch.compiled.threads.get` threads; each row's numbers do not
    depend on how. Ctrl-C or SIGTERM sets the kernels' stop flag: the rows return within ~1024 steps."""
    import numpy as np

    from fricctl.sim.batch.compiled.threads import run_rows

    p = problem
    stop = np.zeros(1, np.int64)
    run_rows(kernel(p.hard, p.with_comp, p.method), p.n_rows, *p.functions, p.rows, p.ctl, p.tol, p.limits, p.out,
             stop, stop=stop)


def _main(argv: list[str]) -> int:
    """``python -m fricctl.sim.batch.compiled.build KIND...``: compile into the cache (a child of prepare)."""
    for kind in argv:
        ensure(*_KEY[kind])
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))


def info() -> list[dict]:
    """One record per kind: its state in the cache, its size and the time its compile took."""
    rows = []
    for kind in KINDS.values():
        m = manifest(kind)
        why = verify(kind)
        size = sum(p.stat().st_size for p in _cache_files(kind) if p.exists())
        rows.append({"kind": kind, "what": LABELS[kind], "state": "compiled" if why is None else why,
                     "seconds": (m or {}).get("seconds"), "bytes": size, "created": (m or {}).get("created")})
    return rows


__all__ = ["KINDS", "LABELS", "EXPECTED_S", "kernel", "kind_key", "kind_name", "integrate", "ensure", "prepare", "compile_seconds", "compile_estimate", "build", "info", "ready", "missing", "verify", "folder",
           "expected_seconds"]
