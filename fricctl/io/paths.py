"""Checks on an output path before anything is computed for it (one-line :class:`UserError` messages).

One definition each, shared by every command: :func:`check_name` for a ``name`` that becomes a file
name (experiment configs, sweep files, ``--set name=``), :func:`check_output` for ``-o`` and default
outputs (run, sweep, export, identify), :func:`check_output_folder` for ``report -o``.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from fricctl.errors import UserError

#: The longest file name most file systems take (ext4, xfs, btrfs, tmpfs: 255 bytes).
NAME_MAX = 255
#: Bytes the writers add to an output's name: ``.tmp-<pid>`` (atomic writes), ``.journal``, ``.lock``.
SUFFIX_RESERVE = len(".tmp-") + 10
#: Longest ``name`` (UTF-8 bytes): room for ``.h5`` / ``.fit.yaml`` and :data:`SUFFIX_RESERVE`.
NAME_BYTES = 200
#: Longest whole path (Linux PATH_MAX, with the same reserve).
PATH_BYTES = 4096 - SUFFIX_RESERVE


def check_name(v: str) -> str:
    """``v`` if it can name a result file (results/<name>.h5); a ValueError (pydantic's form) otherwise.

    The name must stay inside the output folder — no separators, no ``..`` — and fit a file name with
    the suffixes the writers add.
    """
    if not v.strip() or v in (".", ".."):
        raise ValueError("must be a non-empty file-name stem")
    if any(c in v for c in "/\\") or any(ord(c) < 32 or ord(c) == 127 for c in v):
        raise ValueError("must not contain path separators or control characters (it names the result file)")
    try:
        n = len(v.encode("utf-8"))
    except UnicodeEncodeError:
        raise ValueError("must be valid Unicode text") from None
    if n > NAME_BYTES:
        raise ValueError(f"is {n} bytes long; at most {NAME_BYTES} (it names the result file, and file names "
                         f"are limited to {NAME_MAX} bytes)")
    return v


def _check_length(out: Path) -> None:
    """Refuse a path the file system would reject with ENAMETOOLONG (after the writers' suffixes)."""
    def size(s: str) -> int:
        return len(os.fsencode(s))

    if size(str(out)) > PATH_BYTES:
        raise UserError(f"{str(out)[:60]}…: output path is {size(str(out))} bytes long (at most {PATH_BYTES})")
    for part in out.parts[:-1]:
        if size(part) > NAME_MAX:
            raise UserError(f"{part[:60]}…: a folder name of the output path is {size(part)} bytes long "
                            f"(at most {NAME_MAX})")
    if size(out.name) > NAME_MAX - SUFFIX_RESERVE:
        raise UserError(f"{out.name[:60]}…: output file name is {size(out.name)} bytes long (at most "
                        f"{NAME_MAX - SUFFIX_RESERVE}: file names are limited to {NAME_MAX} bytes)")


def check_output(out: Path, source: str | Path, what: str = "config file") -> None:
    """Refuse an unwritable output before spending a run on it (missing parents are created).

    The output must be a new path or a regular file: a folder, a device (``/dev/full``, ``/dev/null``),
    a FIFO or a socket would be replaced by the atomic rename (or written into) — refused.
    ``source`` is the input (a config or a result file): writing over it is refused too, and ``what``
    names it in that message.
    """
    out = Path(out)
    _check_length(out)
    try:
        mode = os.stat(out).st_mode
    except FileNotFoundError:
        mode = None
    except NotADirectoryError:
        raise UserError(f"{out}: a parent of the output path is a file, not a folder") from None
    except OSError as exc:
        raise UserError(f"{out}: cannot use as output ({exc.strerror or exc})") from None
    if mode is not None and stat.S_ISDIR(mode):
        raise UserError(f"{out}: output path is a directory")
    if mode is not None and not stat.S_ISREG(mode):
        raise UserError(f"{out}: output path is {_kind(mode)}, not a regular file; give a file name")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise UserError(f"{out}: a parent of the output path is a file, not a folder") from None
    except OSError as exc:
        raise UserError(f"{out}: cannot create the output folder ({exc.strerror or exc})") from None
    if not os.access(out.parent, os.W_OK):
        raise UserError(f"{out.parent}: output folder is not writable")
    if out.exists() and out.resolve() == Path(source).resolve():
        raise UserError(f"{out}: the output path is the {what} itself")


def check_output_folder(out: Path) -> None:
    """Refuse an output folder (``report -o``) that is a file or cannot be created or written."""
    out = Path(out)
    _check_length(out / "x")
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: output path exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise UserError(f"{out}: a parent of the output folder is a file, not a folder") from None
    except OSError as exc:
        raise UserError(f"{out}: cannot create the output folder ({exc.strerror or exc})") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise UserError(f"{out}: output folder is not writable")


def _kind(mode: int) -> str:
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


__all__ = ["NAME_BYTES", "NAME_MAX", "check_name", "check_output", "check_output_folder"]
