"""The system C compiler: found (or named), and a C header built into a shared library for ctypes.

:func:`find_compiler` looks for ``--cc`` (the caller's), then ``$CC``, then ``cc``, ``gcc``, ``clang``
on PATH; a compiler that is *named* (``--cc`` or ``$CC``) and missing is a UserError, none at all is
``None`` (the caller reports a skip, never a pass). :func:`build_shared` compiles a small shim that
includes the header into ``lib<name>.so`` with :data:`FLAGS` in a folder the caller owns.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from fricctl.errors import UserError

#: Flags of the shared library: ISO C99 (so no floating-point contraction), optimised, position-independent.
FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared")

#: Where a compiler is looked for when none is named.
SEARCH = ("cc", "gcc", "clang")

SKIP_REASON = "no C compiler found (looked for $CC, cc, gcc, clang)"


@dataclass(frozen=True)
class Compiler:
    """A C compiler: the command (``argv``, from ``$CC`` possibly several words), its path and version line."""

    argv: tuple
    path: str
    version: str
    source: str  # "--cc", "$CC" or "PATH"


def _version(path: str) -> str:
    try:
        out = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=20, check=False)
    except (OSError, subprocess.SubprocessError):
        return "?"
    lines = (out.stdout or out.stderr).strip().splitlines()
    return lines[0] if lines else "?"


def _resolve(cmd: str, source: str) -> Compiler:
    argv = tuple(shlex.split(cmd)) if source == "$CC" else (cmd,)
    if not argv:
        raise UserError(f"{source} is empty: name a C compiler (e.g. gcc)")
    path = shutil.which(argv[0])
    if path is None or not os.path.isfile(path):
        where = f"--cc {cmd}" if source == "--cc" else f"$CC={cmd}"
        raise UserError(f"{where}: no such compiler (not found{' on PATH' if os.sep not in argv[0] else ''})")
    return Compiler(argv=(path, *argv[1:]), path=path, version=_version(path), source=source)


def find_compiler(cc: str | os.PathLike | None = None) -> Compiler | None:
    """The compiler named by ``cc``, else ``$CC``, else the first of cc, gcc, clang on PATH (None: none).

    Raises
    ------
    UserError
        ``cc`` or ``$CC`` names a compiler that does not exist.
    """
    if cc is not None and str(cc) != "":
        return _resolve(str(cc), "--cc")
    env = os.environ.get("CC")
    if env:
        return _resolve(env, "$CC")
    for name in SEARCH:
        path = shutil.which(name)
        if path:
            return Compiler(argv=(path,), path=path, version=_version(path), source="PATH")
    return None


def first_error(text: str) -> str:
    """The compiler's first error line (else its first non-empty line)."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for ln in lines:
        if "error" in ln.lower():
            return ln
    return lines[0] if lines else "(no output)"


def build_shared(compiler: Compiler, header: bytes, shim: str, folder: Path, name: str = "fricctl_sil") -> Path:
    """Compile ``shim`` (which ``#include "controller.h"``) with ``header`` as ``controller.h`` into
    ``folder/lib<name>.so`` (:data:`FLAGS`, ``-lm``); UserError with the compiler's first error line."""
    folder = Path(folder)
    (folder / "controller.h").write_bytes(header)
    src = folder / f"{name}.c"
    src.write_text(shim)
    lib = folder / f"lib{name}.so"
    cmd = [*compiler.argv, *FLAGS, "-o", str(lib), str(src), "-lm"]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, cwd=folder, timeout=120, check=False)
    except (OSError, subprocess.SubprocessError) as exc:
        raise UserError(f"{compiler.path}: cannot run the compiler ({exc})") from None
    if out.returncode != 0 or not lib.exists():
        text = out.stderr + out.stdout
        why = first_error(text) if text.strip() else f"exit status {out.returncode}, no output"
        raise UserError(f"{compiler.path}: compiling the exported C failed: {why}")
    return lib


__all__ = ["FLAGS", "SEARCH", "SKIP_REASON", "Compiler", "build_shared", "find_compiler", "first_error"]
