"""One writer per output file: ``<name>.lock`` holds the pid of the process writing ``<name>``.

Two ``fricctl sweep`` processes pointed at one output used to interleave their journal and result
writes; the second could rewrite a complete result with pending points. The lock is created with
``O_CREAT | O_EXCL`` (atomic on POSIX); a lock whose process no longer exists (a killed sweep) is
taken over, so a kill never blocks the resume.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

from fricctl.errors import UserError
from fricctl.io.atomic import _pid_alive


def _holder(lock: Path) -> int | None:
    try:
        text = lock.read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


@contextmanager
def exclusive(path: str | Path):
    """Hold ``<path>.lock`` while the block runs; a one-line UserError if a live process holds it."""
    lock = Path(f"{path}.lock")
    for _ in range(2):  # a second try after removing a stale lock
        try:
            lock.parent.mkdir(parents=True, exist_ok=True)  # a sweep creates its output folder
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            break
        except FileExistsError:
            pid = _holder(lock)
            if pid is not None and pid != os.getpid() and _pid_alive(pid):
                raise UserError(f"{path}: another fricctl process (pid {pid}) is writing it; wait for it to "
                                f"finish (or remove {lock} if that process is not fricctl)") from None
            lock.unlink(missing_ok=True)  # its writer is gone: stale
        except OSError as exc:  # a read-only folder, a full disk: nothing was written
            raise UserError(f"{path}: cannot write in {lock.parent} ({exc.strerror or exc}); nothing was "
                            "written") from None
    else:
        raise UserError(f"{path}: could not take the lock {lock}")
    try:
        os.write(fd, str(os.getpid()).encode())
        os.close(fd)
    except OSError as exc:  # a full disk: the empty lock is not left behind
        _close(fd)
        lock.unlink(missing_ok=True)
        raise UserError(f"{path}: cannot write in {lock.parent} ({exc.strerror or exc}); nothing was "
                        "written") from None
    try:
        yield
    finally:
        if _holder(lock) == os.getpid():
            lock.unlink(missing_ok=True)


def _close(fd: int) -> None:
    try:
        os.close(fd)
    except OSError:
        pass


__all__ = ["exclusive"]
