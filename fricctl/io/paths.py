"""Checks on an output path before anything is computed for it (one-line :class:`UserError` messages)."""

from __future__ import annotations

import os
from pathlib import Path

from fricctl.errors import UserError


def check_output(out: Path, source: str | Path, what: str = "config file") -> None:
    """Refuse an unwritable output before spending a run on it (missing parents are created).

    ``source`` is the input (a config or a result file): writing over it is refused too, and ``what``
    names it in that message.
    """
    out = Path(out)
    if out.exists() and out.is_dir():
        raise UserError(f"{out}: output path is a directory")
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


__all__ = ["check_output"]
