"""Atomic file writes: a temporary file next to the target, fsync, rename over it when complete.

``os.replace`` is atomic on POSIX, so an interrupted write never leaves a half-written file under the
final name; the directory is fsync'd afterwards so the rename itself survives a crash. A temporary
``<name>.tmp-<pid>`` whose writer has died is removed by the next write of the same file.
"""

from __future__ import annotations

import errno
import glob
import os
from contextlib import contextmanager
from pathlib import Path

import h5py


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True  # exists (another user's), or not a pid we can judge: leave it
    return True


def remove_stale_temps(path: str | Path) -> list[Path]:
    """Delete ``<path>.tmp-<pid>`` left by a killed writer whose process no longer exists."""
    path = Path(path)
    removed = []
    for tmp in path.parent.glob(f"{glob.escape(path.name)}.tmp-*"):
        pid = tmp.name.rsplit(".tmp-", 1)[1]
        if not pid.isdigit() or int(pid) == os.getpid() or _pid_alive(int(pid)):
            continue
        try:
            tmp.unlink()
            removed.append(tmp)
        except OSError:
            pass
    return removed


#: Bytes kept free beyond a write's own estimate: HDF5's metadata and B-trees, the folder's entry, the
#: fsync. HDF5 does not recover from a write that fails for want of space (every later call fails, and
#: closing the file has crashed the process), so its writes check the free space first.
SPACE_MARGIN = 1 << 20


def free_bytes(folder: str | Path) -> int | None:
    """Bytes an unprivileged writer may still use in ``folder`` (None if the file system will not say)."""
    try:
        st = os.statvfs(folder)
    except (OSError, AttributeError):
        return None
    return int(st.f_bavail) * int(st.f_frsize)


def ensure_space(path: str | Path, need: int = 0) -> None:
    """An ``OSError(ENOSPC)`` naming ``path`` when its folder has less than ``need`` + :data:`SPACE_MARGIN`
    bytes free; nothing when there is room or the file system does not report its free space."""
    path = Path(path)
    free = free_bytes(path.parent if not path.is_dir() else path)
    want = int(need) + SPACE_MARGIN
    if free is not None and free < want:
        raise OSError(errno.ENOSPC, f"No space left on device ({_kb(free)} free, about {_kb(want)} needed)",
                      str(path))


def _kb(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 10**6 else f"{n / 1e3:.0f} kB"


def as_write_error(exc: BaseException, path: str | Path) -> OSError:
    """An HDF5 write failure (h5py's OSError or RuntimeError, whose messages hold HDF5's error stack) as
    one plain OSError naming ``path``: ENOSPC when it was the disk, else the first line of HDF5's message."""
    msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    if getattr(exc, "errno", None) == errno.ENOSPC or "errno = 28" in str(exc) or "No space left" in str(exc):
        return OSError(errno.ENOSPC, "No space left on device", str(path))
    if isinstance(exc, OSError) and exc.strerror:
        return OSError(exc.errno, exc.strerror, exc.filename or str(path))
    return OSError(errno.EIO, f"HDF5 write failed ({msg})", str(path))


def is_write_failure(exc: BaseException) -> bool:
    """True for an OSError, or a RuntimeError raised inside h5py (HDF5's "Can't decrement id ref count",
    "Slist already enabled?" after a failed write); a RuntimeError of fricctl's own code is a bug, not this."""
    if isinstance(exc, OSError):
        return True
    if not isinstance(exc, RuntimeError):
        return False
    tb = exc.__traceback__
    while tb is not None:
        if f"{os.sep}h5py{os.sep}" in tb.tb_frame.f_code.co_filename or tb.tb_frame.f_code.co_filename.startswith("h5py"):
            return True
        tb = tb.tb_next
    return False


def close_quietly(f) -> None:
    """Close an h5py file after a failed write; a second error while closing is not the one to report."""
    try:
        f.close()
    except Exception:  # noqa: BLE001 - the first error is raised by the caller
        pass


def _temp_for(path: Path) -> Path:
    """``<path>.tmp-<pid>`` after creating the folder and removing dead writers' temporaries."""
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(path)
    return path.with_name(f"{path.name}.tmp-{os.getpid()}")


def _commit(tmp: Path, path: Path) -> None:
    """fsync the complete temporary file, rename it over ``path``, fsync the folder (the rename)."""
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    try:
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass  # a folder that cannot be opened or fsync'd (some file systems): the rename is still atomic


@contextmanager
def atomic_h5(path: str | Path, need: int = 0):
    """Open a temporary HDF5 file next to ``path``; rename it over ``path`` on success only.

    ``need``: the bytes the write will take (about); the folder must have that much free and
    :data:`SPACE_MARGIN` more, checked before HDF5 is touched. A write that fails anyway (the disk filled
    meanwhile) closes the file, removes the temporary and raises one plain ``OSError``
    (:func:`as_write_error`); ``path`` is never touched then.
    """
    path = Path(path)
    tmp = _temp_for(path)
    ensure_space(tmp, need)
    with deferred_interrupts() as hits:
        try:
            try:
                f = h5py.File(tmp, "w")
            except (OSError, RuntimeError) as exc:
                if not is_write_failure(exc):
                    raise
                raise as_write_error(exc, tmp) from None
            try:
                yield f
                f.flush()
            except BaseException as exc:
                close_quietly(f)
                if is_write_failure(exc):
                    raise as_write_error(exc, tmp) from None
                raise
            try:
                f.close()
            except (OSError, RuntimeError) as exc:
                if not is_write_failure(exc):
                    raise
                raise as_write_error(exc, tmp) from None
            if hits:  # Ctrl-C during the write: finish it cleanly, then drop it
                raise KeyboardInterrupt
            _commit(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file, fsync, rename; nothing on failure)."""
    path = Path(path)
    tmp = _temp_for(path)
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
        _commit(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


@contextmanager
def deferred_interrupts():
    """Hold SIGINT (and a Python SIGTERM handler) while HDF5 is being written.

    A KeyboardInterrupt raised inside h5py's object clean-up is printed as "Exception ignored"
    and lost, so the signal is recorded instead and acted on once the file is closed. A second
    signal interrupts at once.
    """
    import signal
    import threading

    hits: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield hits
        return

    def handler(signum, frame):
        hits.append(signum)
        if len(hits) > 1:
            raise KeyboardInterrupt

    saved = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        prev = signal.getsignal(sig)
        if callable(prev):  # leave SIG_IGN / SIG_DFL alone
            saved[sig] = prev
            signal.signal(sig, handler)
    try:
        yield hits
    finally:
        for sig, prev in saved.items():
            signal.signal(sig, prev)
