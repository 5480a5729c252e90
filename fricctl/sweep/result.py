"""A sweep from Python: :func:`sweep` (definition → :class:`Sweep`, exactly as ``fricctl sweep``) and
:class:`Sweep` (a sweep file's table, axes and study).

``fricctl.sweep`` — the sub-package — is callable and calls :func:`sweep`, so
``fricctl.sweep("configs/sweeps/sigmoid_a.yaml", "out.h5")`` works next to ``fricctl.sweep.load_table``.
"""

from __future__ import annotations

import json
import re
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from fricctl.errors import FricctlError, Interrupted, SweepError, UserError
from fricctl.sweep.execute import SweepInterrupted, SweepOptions, run_sweep
from fricctl.sweep.options import check_options
from fricctl.sweep.spec import load_sweep
from fricctl.sweep.table import load_table

#: The metric :meth:`Sweep.plot` draws when none is named, by sweep kind.
DEFAULT_METRIC = {"convergence": "dev_p", "doa": "stabilized", "robustness": "stabilized", "grid": "ise_position"}


def _text(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


@dataclass
class Sweep:
    """A sweep result file's content.

    Attributes
    ----------
    name, kind : str
        The sweep's name and kind (``convergence``, ``robustness``, ``doa`` or ``grid``).
    path : Path
    table : pandas.DataFrame
        One row per point (C order over the grid): status, axis values (dotted names and short
        aliases such as ``a``, ``theta0``), metrics and study columns (:func:`fricctl.sweep.load_table`).
    axes : dict[str, ndarray]
        The values of each axis, by dotted name, in grid order.
    study : dict
        The study's results (convergence slopes, domain-of-attraction areas, …).
    attrs : dict
        Root attributes: provenance, shape, n_points, n_done, complete, counts.
    base_config, definition : str
        The resolved base config and the sweep definition (YAML text).
    """

    name: str
    kind: str
    path: Path
    table: object
    axes: dict
    study: dict
    attrs: dict = field(repr=False, default_factory=dict)
    base_config: str = field(repr=False, default="")
    definition: str = field(repr=False, default="")

    @classmethod
    def from_file(cls, path: str | Path) -> Sweep:
        """Read a sweep file (ResultFileError if it is not one)."""
        from fricctl.io.store import open_result, read_attrs

        table = load_table(path)
        with open_result(path, expect="sweep") as f:
            attrs = read_attrs(f)
            axes = {name: f["axes"][name][()] for name in f["axes"]} if "axes" in f else {}
            base = _text(f["config"][()]) if "config" in f else ""
            definition = _text(f["sweep_config"][()]) if "sweep_config" in f else ""
        for k in ("counts", "study", "zip", "metric_columns", "versions"):
            if isinstance(attrs.get(k), str):
                try:
                    attrs[k] = json.loads(attrs[k])
                except ValueError:
                    pass
        names = [_text(a) for a in np.atleast_1d(attrs.get("axis_names", []))]
        attrs["axis_names"] = [a for a in names if a != "(none)"]
        axes = {a: np.array([_text(v) for v in axes[a]], dtype=object) if axes[a].dtype.kind in "OS" else axes[a]
                for a in attrs["axis_names"] if a in axes}
        return cls(name=str(attrs.get("name", Path(path).stem)), kind=str(attrs.get("sweep_kind", "grid")),
                   path=Path(path), table=table, axes=axes, study=attrs.get("study") or {}, attrs=attrs,
                   base_config=base, definition=definition)

    @property
    def axis_names(self) -> list:
        return list(self.axes)

    @property
    def complete(self) -> bool:
        return bool(self.attrs.get("complete", True))

    def __repr__(self) -> str:
        shape = "×".join(str(len(v)) for v in self.axes.values()) or "1"
        return f"Sweep({self.name!r}, kind={self.kind}, grid={shape}, points={len(self.table)}, path={str(self.path)!r})"

    def plot(self, metric: str | None = None, x: str | None = None, *, by: str | None = None, y: str | None = None,
             ax=None, logx: bool | None = None):
        """``metric`` against the axis ``x``, one line per value of ``by`` (or a map over ``x`` × ``y``).

        Defaults: the sweep kind's metric (``dev_p`` for convergence, ``stabilized`` for doa and
        robustness, ``ise_position`` otherwise), ``x`` the first axis (the convergence parameter),
        ``by`` the remaining axes; a domain-of-attraction sweep is drawn as a map over θ0 × ω0.
        Axis names may be dotted (``controller.design.smoothing.a``) or short aliases (``a``).
        Returns a matplotlib Figure (no pyplot).
        """
        from fricctl.sweep.plot import plot_sweep_table

        return plot_sweep_table(self, metric or DEFAULT_METRIC.get(self.kind, "ise_position"), x, by=by, y=y,
                                ax=ax, logx=logx)


    def to_xarray(self):
        """The table as an ``xarray.Dataset`` over the grid (optional extra ``fricctl[xarray]``).

        One dimension per axis (a zip group is one dimension, named by its first axis, its other axes
        coordinates along it), named by the axis's short alias where that is unique (``theta``, ``a``,
        ``M``) else by its dotted name; the dotted names are coordinates too. Every other column of
        :attr:`table` (status, metrics, study columns) is a variable of the grid's shape, so
        ``ds["stabilized"].sel(theta=0.2, method="nearest")`` slices by axis value. UserError without
        xarray installed.
        """
        try:
            import xarray as xr
        except ImportError:
            raise UserError("Sweep.to_xarray: xarray is not installed (pip install 'fricctl[xarray]' or "
                            "pip install xarray)") from None
        df = self.table.sort_values("index") if "index" in self.table else self.table
        names = [a for a in self.attrs.get("axis_names", list(self.axes)) if a in self.axes]
        zips = [list(map(str, z)) for z in (self.attrs.get("zip") or [])]
        groups, seen = [], set()
        for a in names:
            if a not in seen:
                g = next(([b for b in z if b in self.axes] for z in zips if a in z), [a])
                seen.update(g)
                groups.append(g)
        shape = tuple(len(self.axes[g[0]]) for g in groups)
        if int(np.prod(shape)) != len(df):
            raise UserError(f"{self.path}: {len(df)} rows for a grid of {'×'.join(map(str, shape))} points")
        lasts = [a.split(".")[-1] for a in names]
        dim = {g[0]: (g[0].split(".")[-1] if lasts.count(g[0].split(".")[-1]) == 1 and g[0].split(".")[-1] not in names
                      else g[0]) for g in groups}
        coords = {}
        for g in groups:
            for a in g:
                coords[a] = (dim[g[0]], np.asarray(self.axes[a]))
            coords[dim[g[0]]] = (dim[g[0]], np.asarray(self.axes[g[0]]))
        dims = [dim[g[0]] for g in groups]
        skip = set(names) | set(coords) | {"index", "key"}
        axis_cols = [df[a].to_numpy() for a in names if a in df]
        data = {}
        for col in df.columns:
            if col in skip:
                continue
            values = df[col].to_numpy()
            if any(len(v) == len(values) and (v == values).all() for v in axis_cols):
                continue  # an alias of an axis (theta0 next to theta)
            data[col] = (dims, values.reshape(shape))
        return xr.Dataset(data, coords=coords, attrs={"name": self.name, "kind": self.kind, "path": str(self.path)})


def _definition_file(definition: dict, folder: Path) -> Path:
    """A mapping written as a sweep YAML (``base`` resolved against the current folder first)."""
    data = dict(definition)
    if "base" in data:
        data["base"] = str(Path(str(data["base"])).resolve())
    data.setdefault("name", "sweep")
    path = folder / f"{data['name']}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
    return path


def sweep(definition, output: str | Path, *, axes=None, zip=None, overrides=None, study: dict | None = None,
          max_points: int | None = None, workers: int | None = None, dask: str | None = None, chunk: int | None = None,
          fail_fast: bool = False, force: bool = False, save_trajectories: bool = False, traj_samples: int = 1001,
          engine: str | None = None, rtol: float | None = None, atol: float | None = None, method: str | None = None,
          progress: bool = False) -> Sweep:
    """Run (or resume) a sweep and write it to ``output``, as ``fricctl sweep DEFINITION -o OUTPUT``.

    Parameters
    ----------
    definition : path or dict
        A sweep YAML (``configs/sweeps/*.yaml``), an experiment YAML used as the base of ``axes``, or
        a mapping of the sweep YAML's keys (``base`` relative to the current folder, or ``base_config``).
    output : path
        The sweep file. Running the same call again resumes (finished points are kept).
    axes, zip, overrides : list of str
        As ``--axis dotted.field=VALUES``, ``--zip a,b`` and ``--set dotted.key=value``.
    study : dict
        As the YAML's ``study:`` (``{"kind": "convergence", "axis": ..., "reference": "max"}``,
        ``{"kind": "doa", "theta": ..., "omega": ...}``).
    max_points, workers, dask, chunk, fail_fast, force, save_trajectories, traj_samples, engine, rtol, atol, method
        The ``fricctl sweep`` options of the same names.
    progress : bool
        Print the progress line and messages on stderr (default: quiet).

    Raises
    ------
    SweepError, ConfigError, UserError
        With the CLI's one-line message.
    Interrupted
        Ctrl-C: what was finished is kept; the same call resumes.
    """
    check_options(workers, dask, traj_samples, chunk, max_points, rtol, atol, method)
    opts = SweepOptions(workers=workers, dask=dask, chunk=chunk, fail_fast=fail_fast, force=force,
                        save_trajectories=save_trajectories, traj_samples=traj_samples, engine=engine, rtol=rtol,
                        atol=atol, method=method, progress=progress, force_flag="force=True")
    echo = (lambda s: print(s, file=sys.stderr)) if progress else (lambda s: None)
    out = Path(output)
    as_list = lambda v: [v] if isinstance(v, str) else list(v or [])
    with tempfile.TemporaryDirectory(prefix="fricctl-sweep-") as tmp:
        if isinstance(definition, dict):
            path, shown = _definition_file(definition, Path(tmp)), "<sweep>"
        else:
            path, shown = Path(definition), None
        try:
            sw = load_sweep(path, axes_cli=as_list(axes), zip_cli=as_list(zip), set_cli=as_list(overrides),
                            study_cli=study, max_points=max_points)
        except FricctlError as exc:
            if shown is None:
                raise
            # a mapping has no lines: drop the line numbers of the temporary YAML it was written to
            raise type(exc)(re.sub(re.escape(str(path)) + r"(:\d+)?", shown, str(exc))) from None
    try:
        outcome = run_sweep(sw, out, opts, echo=echo)
    except SweepInterrupted as exc:
        o = exc.outcome
        done = o.n_points - o.counts.get("pending", 0)
        raise Interrupted(f"interrupted: {done} of {o.n_points} points are kept (journal {out}.journal/, partial "
                          f"results in {out}); the same call resumes") from None
    if not out.exists():
        raise SweepError(f"{out}: the sweep wrote no result file")
    result = Sweep.from_file(out)
    result.attrs["outcome"] = {"n_kept": outcome.n_kept, "n_run": outcome.n_run, "wall_time": outcome.wall_time,
                               "messages": list(outcome.messages)}
    return result


__all__ = ["DEFAULT_METRIC", "Sweep", "check_options", "sweep"]
