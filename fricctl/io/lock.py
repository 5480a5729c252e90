"""One writer per output file: ``<name>.lock`` holds the pid of the process writing ``<name>``.

Two ``fricctl sweep`` processes pointed at one output used to interleave their journal and result
writes; the second could rewrite a complete result with pending points. The lock is created with
``O_CREAT | O_EXCL`` (atomic on POSIX) and holds ``<pid> <start time>`` (Linux: the process's start
time in /proc, so that a pid reused by another program is not taken for the writer). A lock whose
process no longer exists (a killed sweep), or whose pid now belongs to another program, is taken over
with one note on stderr, so a kill never blocks the resume.
"""

from __future__ import annotations

import os
import sys
import time
from contextlib import contextmanager
from pathlib import Path

from fricctl.errors import UserError
from fricctl.io.atomic import _pid_alive


#: A lock younger than this whose pid is not written yet is being taken (created, not yet written).
FRESH_LOCK_S = 5.0


def _start_time(pid: int) -> str | None:
    """The kernel's start time of process ``pid`` (Linux /proc; clock ticks since boot), None elsewhere."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            stat = fh.read().decode(errors="replace")
    except OSError:
        return None
    fields = stat.rsplit(")", 1)[-1].split()  # the command name (in parentheses) may hold spaces
    return fields[19] if len(fields) > 19 else None


def _cmdline(pid: int) -> str | None:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            return fh.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return None


def _lock_text() -> str:
    """What a lock holds: the pid, and its start time so that a reused pid is not taken for the writer."""
    st = _start_time(os.getpid())
    return f"{os.getpid()} {st}" if st else str(os.getpid())


def _holder(lock: Path) -> int | None:
    try:
        text = lock.read_text().split()
    except OSError:
        return None
    return int(text[0]) if text and text[0].isdigit() else None


def _holder_state(lock: Path) -> tuple[str, int | None]:
    """("live", pid) when the lock's writer is running; ("stale", pid) when it is gone (no such process, or
    its pid now belongs to another program: the start time differs, or it is not fricctl); ("taking", None)
    for a lock just created and not yet written."""
    try:
        text = lock.read_text().split()
        age = time.time() - lock.stat().st_mtime
    except FileNotFoundError:
        return "stale", None
    except OSError:
        return "live", None  # unreadable: not ours to remove
    if not text or not text[0].isdigit():
        return ("taking", None) if age < FRESH_LOCK_S else ("stale", None)
    pid = int(text[0])
    if pid == os.getpid() or not _pid_alive(pid):
        return "stale", pid
    now = _start_time(pid)
    if len(text) > 1 and now is not None:
        return ("live" if now == text[1] else "stale"), pid
    cmd = _cmdline(pid)
    if cmd is not None and "fricctl" not in cmd and "python" not in cmd.lower():
        return "stale", pid  # a pid of the lock's era, now another program's (init, a shell, ...)
    return "live", pid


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
            state, pid = _holder_state(lock)
            if state == "live":
                raise UserError(f"{path}: another fricctl process (pid {pid}) is writing it; wait for it to "
                                f"finish (or remove {lock} if that process is not fricctl)") from None
            if state == "taking":
                raise UserError(f"{path}: another fricctl process is starting to write it ({lock} was just "
                                "created); wait for it to finish") from None
            lock.unlink(missing_ok=True)  # its writer is gone: stale
            if pid != os.getpid():
                gone = ("an empty lock left by a writer killed while taking it" if pid is None else
                        f"its writer, pid {pid}, is no longer running" if not _pid_alive(pid) else
                        f"pid {pid} is now another program, not its writer")
                sys.stderr.write(f"fricctl: note: {lock}: taking over a stale lock ({gone})\n")
        except OSError as exc:  # a read-only folder, a full disk: nothing was written
            raise UserError(f"{path}: cannot write in {lock.parent} ({exc.strerror or exc}); nothing was "
                            "written") from None
    else:
        raise UserError(f"{path}: could not take the lock {lock}")
    try:
        os.write(fd, _lock_text().encode())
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
