"""fricctl's Python API: run, load and sweep from a script or a notebook (docs/api.md).

* :func:`run` — one experiment from a YAML path, a mapping or a Config → :class:`Run`
  (``timeseries`` DataFrame, ``metrics``, ``controller``, ``solver``, ``config``, ``plot()``).
* :func:`load` — a result file → :class:`Run` or :class:`Sweep` by the file's kind.
* :func:`sweep` — a sweep definition (path or mapping) → :class:`Sweep` (``table``, ``plot()``),
  exactly as ``fricctl sweep``.

Errors are :class:`fricctl.errors.FricctlError` subclasses whose message is the CLI's one line.
"""

from __future__ import annotations

from pathlib import Path

from fricctl.api.run import Run, run
from fricctl.io.runfile import file_kind
from fricctl.sweep.result import Sweep, sweep


def load(path: str | Path) -> Run | Sweep:
    """Read a result file: a :class:`Run` for ``fricctl run`` files, a :class:`Sweep` for sweeps.

    Raises ResultFileError (the CLI's one-line message) if the file is missing or not a fricctl result.
    """
    return Sweep.from_file(path) if file_kind(path) == "sweep" else Run.from_file(path)


__all__ = ["Run", "Sweep", "load", "run", "sweep"]
