"""Provenance of a result file: fricctl and package versions, git commit, config hash, time."""

from __future__ import annotations

import datetime as _dt
import hashlib
import subprocess
from pathlib import Path

from fricctl.version import LAYOUT_VERSION, __version__


#: Distributions whose version can change a stored number: the arithmetic (numpy, scipy), the generated
#: design and vector-field code (sympy), the compiled engine (numba and its LLVM binding llvmlite), and
#: what reads the config's numbers and writes the results (pyyaml, pydantic, h5py); typer for the CLI.
VERSIONED_PACKAGES = ("numpy", "scipy", "sympy", "numba", "llvmlite", "pydantic", "h5py", "typer", "pyyaml")


def package_versions() -> dict:
    """{distribution: version} of :data:`VERSIONED_PACKAGES` that are installed."""
    import importlib.metadata as md

    out = {}
    for name in VERSIONED_PACKAGES:
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            pass
    return out


def git_commit() -> str:
    """The checkout's HEAD commit ('' outside a git checkout)."""
    here = Path(__file__).resolve().parent
    try:
        r = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
        return r.stdout.strip() if r.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def sha256(text: str) -> str:
    """Hex SHA-256 of the UTF-8 text."""
    return hashlib.sha256(text.encode()).hexdigest()


def provenance(kind: str, config_text: str, name: str) -> dict:
    """Root attributes of every result file: who wrote it, from which config text, with which versions."""
    return {
        "fricctl_version": __version__,
        "layout_version": LAYOUT_VERSION,
        "kind": kind,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "config_sha256": sha256(config_text),
        "name": name,
        "git_commit": git_commit(),
        "versions": package_versions(),
    }
