"""What may be written over: an existing output is replaced only by a result of the same kind and name.

Rerunning a command (``fricctl run cfg.yaml`` twice, a sweep resumed or extended) replaces its own
result, as ``make`` replaces its own target. Anything else at the output path — a run where a sweep
is about to be written, another config's result, a file fricctl did not write — holds data the user
may not have elsewhere, so it is replaced only with ``--force`` (``force=True`` in the Python API);
without it the command stops with one line before anything is computed (exit code 2).
"""

from __future__ import annotations

from pathlib import Path

from fricctl.errors import UserError

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def existing_result(path: Path) -> tuple[str, str] | str | None:
    """What is at ``path``: None (nothing, or an empty file), ``(kind, name)`` of a fricctl result,
    ``"damaged"`` (an HDF5 file whose attributes cannot be read) or ``"foreign"`` (anything else)."""
    import h5py

    path = Path(path)
    try:
        if not path.is_file() or path.stat().st_size == 0:
            return None
        with open(path, "rb") as fh:
            head = fh.read(len(HDF5_SIGNATURE))
    except OSError:
        return "damaged"
    if head != HDF5_SIGNATURE:
        return "foreign"
    try:
        with h5py.File(path, "r") as f:
            if "layout_version" not in f.attrs or "fricctl_version" not in f.attrs:
                return "foreign"
            kind, name = f.attrs.get("kind", "run"), f.attrs.get("name", "")
    except Exception:  # noqa: BLE001 - truncated, torn, bad heap: h5py raises OSError, KeyError, ...
        return "damaged"
    text = lambda v: v.decode() if isinstance(v, bytes) else str(v)  # noqa: E731
    return text(kind), text(name)


def check_replace(out: Path, kind: str, name: str, force: bool, *, damaged_ok: bool = False,
                  flag: str = "--force") -> None:
    """Refuse (UserError, one line) to replace ``out`` unless it is absent, a ``kind`` result named
    ``name``, or ``force`` is set. ``damaged_ok``: an unreadable HDF5 file may be replaced (a sweep
    rebuilds its own torn file from the journal)."""
    if force:
        return
    found = existing_result(out)
    if found is None or found == (kind, name) or (found == "damaged" and damaged_ok):
        return
    if found == "foreign":
        what = "a file that is not a fricctl result"
    elif found == "damaged":
        what = "an HDF5 file that cannot be read (damaged?)"
    elif found[0] != kind:
        what = f"a {found[0]} result ({found[1]!r})"
    else:
        what = f"the {found[0]} result of another config ({found[1]!r}, not {name!r})"
    raise UserError(f"{out}: already holds {what}; write to another file or use {flag} to replace it")


def refuse_result(out: Path, what: str) -> None:
    """Refuse (UserError, one line) to write ``what`` (a FIT.yaml, an exported controller) over a fricctl run
    or sweep result: those files are replaced only by a result of the same kind (:func:`check_replace`)."""
    found = existing_result(Path(out))
    if isinstance(found, tuple):
        raise UserError(f"{out}: holds a {found[0]} result ({found[1]!r}); {what} is not written over it: "
                        "write to another file")


#: How a file written by ``fricctl export`` or ``fricctl identify`` begins (a .mat export: the variables it
#: holds): such a file is that command's own earlier output and is replaced like a rerun's target.
OWN_TEXT = {"export": (b"/* fricctl controller export", b'"format": "fricctl-controller"', b'"format": "fricctl-sil-report"'),
            "identify": (b"# fricctl identify:",)}
MAT_EXPORT_VARIABLES = {"K", "law", "sign_convention"}


def _own_output(path: Path, command: str) -> bool:
    try:
        with open(path, "rb") as fh:
            head = fh.read(512)
    except OSError:
        return False
    if any(m in head for m in OWN_TEXT[command]):
        return True
    if command == "export" and head.startswith(b"MATLAB 5.0 MAT-file"):
        try:
            import scipy.io

            return MAT_EXPORT_VARIABLES <= {name for name, _, _ in scipy.io.whosmat(str(path))}
        except Exception:  # noqa: BLE001 - an unreadable .mat is not ours
            return False
    return False


def check_replace_file(out: Path, command: str, what: str, force: bool) -> None:
    """Refuse (UserError, one line) to write ``what`` over a fricctl run or sweep result (never, as
    :func:`refuse_result`), or over an existing file ``fricctl <command>`` did not write (a config, a CSV,
    a user's own file) unless ``force``; the command's own earlier output is replaced."""
    refuse_result(out, what)
    out = Path(out)
    try:
        if force or not out.is_file() or out.stat().st_size == 0:
            return
    except OSError:
        return
    if not _own_output(out, command):
        raise UserError(f"{out}: already holds a file that fricctl {command} did not write; write to another "
                        "file or use --force to replace it")


__all__ = ["check_replace", "check_replace_file", "existing_result", "refuse_result"]
