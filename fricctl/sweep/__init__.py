"""Parameter sweeps, robustness grids and domain-of-attraction maps: resolved, hashed, resumable.

The way through a sweep, one module each:

- :mod:`~fricctl.sweep.spec`: the definition (YAML or ``--axis`` options) → :class:`SweepDef`;
- :mod:`~fricctl.sweep.grid`: every point set, validated and hashed before anything runs → :class:`Grid`;
- :mod:`~fricctl.sweep.worker`: chunks of points run by the batched integrator or one by one → rows;
- :mod:`~fricctl.sweep.journal`: finished chunks kept on disk, so a killed sweep resumes;
- :mod:`~fricctl.sweep.progress`: the progress line;
- :mod:`~fricctl.sweep.execute`: :func:`run_sweep` (in-process, process pool or Dask);
- :mod:`~fricctl.sweep.studies`: robustness, convergence, domain of attraction, the summary;
- :mod:`~fricctl.sweep.table`: the HDF5 result file (layout described there) and :func:`load_table`;
- :mod:`~fricctl.sweep.stream`: that file written chunk by chunk while the sweep runs.
"""

from __future__ import annotations

import sys
import types

from fricctl.errors import Interrupted, SweepError
from fricctl.sweep.execute import SweepInterrupted, SweepOptions, SweepOutcome, run_sweep
from fricctl.sweep.grid import Grid, code_fingerprint, point_key, resolve
from fricctl.sweep.spec import MAX_POINTS, Axis, SweepDef, load_sweep, parse_axis_values
from fricctl.sweep.studies import postprocess, summary_lines
from fricctl.sweep.table import existing_rows as _existing_rows
from fricctl.sweep.stream import write_sweep
from fricctl.sweep.table import load_table
from fricctl.sweep.options import check_options
from fricctl.sweep.result import Sweep
from fricctl.sweep.result import sweep as _sweep_call


class _CallableModule(types.ModuleType):
    """The package is callable: ``fricctl.sweep(definition, output, ...)`` is :func:`fricctl.sweep.result.sweep`."""

    def __call__(self, *args, **kwargs):
        return _sweep_call(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule

__all__ = ["Axis", "Grid", "Interrupted", "MAX_POINTS", "Sweep", "SweepDef", "SweepError", "SweepInterrupted", "SweepOptions",
           "SweepOutcome", "check_options", "code_fingerprint", "load_sweep", "load_table", "parse_axis_values", "point_key",
           "postprocess", "resolve", "run_sweep", "summary_lines", "write_sweep", "_existing_rows"]
