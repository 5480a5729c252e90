"""One run from Python: :func:`run` (config → :class:`Run`) and :class:`Run` (a run file's content).

A :class:`Run` is always what a run file holds: :func:`run` writes the result through the same
writer as ``fricctl run`` (to ``output``, or to a temporary file it then deletes) and reads it back
with :func:`fricctl.io.runfile.read_run`, so ``fricctl.run(cfg).metrics`` equals
``fricctl.load(path).metrics`` of the CLI's file for the same config, bit for bit.
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from fricctl.api.config import as_config
from fricctl.errors import DesignError, UserError
from fricctl.export.controller import STATE_UNITS, Controller
from fricctl.io.runfile import SIGNALS, RunFile, read_run

#: Units of the time-series columns (docs/physics.md § Conventions and units); unknown states get "".
UNITS = {**STATE_UNITS, "t": "s", "x": "m", "zhat0": "m", "u": "N", "u_controller": "N", "u_compensator": "N",
         "friction": "N", "stuck": "bool"}


def _metric_value(v):
    return None if isinstance(v, str) and v == "none" else v  # the store writes None as "none"


@dataclass
class Run:
    """A finished run: time series, metrics, controller, solver report and config.

    Attributes
    ----------
    name : str
        The config's name.
    path : Path or None
        The result file, or None when :func:`run` was called without ``output``.
    timeseries : pandas.DataFrame
        Index ``t`` (s); columns: the state names (``p``, ``theta``, ``v``, ``omega``, ``z`` …) and
        ``u``, ``u_controller``, ``u_compensator``, ``friction`` (N), ``stuck`` (bool). Units by
        column in ``timeseries.attrs["units"]``.
    metrics : dict
        The metrics of docs/physics.md § Metrics (``stabilized``, ``ise_position``, ``cost`` …).
    controller : Controller or None
        Gains, P, NOC terms and design attributes (:class:`fricctl.export.controller.Controller`);
        None for ``controller.kind`` ``none`` or ``open_loop``.
    solver : dict
        ``status``, ``message``, ``method``, ``rtol``, ``atol``, ``nfev``, ``n_switches``, ``wall_time`` …
    config_dict : dict
        The resolved config (every default filled in), as stored.
    attrs : dict
        Provenance: ``fricctl_version``, ``created``, ``config_sha256``, ``git_commit``, ``versions``.
    extra : dict
        A compensator's own group (e.g. ``"aad"``: ``{"attrs", "metrics", "datasets"}``).
    """

    name: str
    path: Path | None
    timeseries: object
    metrics: dict
    controller: Controller | None
    solver: dict
    config_dict: dict
    attrs: dict = field(default_factory=dict, repr=False)
    extra: dict = field(default_factory=dict, repr=False)
    _file: RunFile | None = field(default=None, repr=False)
    _result: object = field(default=None, repr=False)

    @classmethod
    def from_file(cls, path: str | Path, *, keep_path: bool = True) -> Run:
        """Read a run file (ResultFileError if it is not one)."""
        import pandas as pd

        rf = read_run(path)
        cols = {name: rf.state[:, i] for i, name in enumerate(rf.state_names)}
        cols.update({k: rf.signals[k] for k in SIGNALS if k in rf.signals})
        df = pd.DataFrame(cols, index=pd.Index(rf.time, name="t"))
        df.attrs["units"] = {"t": "s", **{c: UNITS.get(c, "") for c in df.columns}}
        ctrl = Controller.from_run(rf) if rf.controller_attrs.get("kind") in ("lqr", "noc") else None
        return cls(name=str(rf.attrs.get("name", Path(path).stem)), path=Path(path) if keep_path else None,
                   timeseries=df, metrics={k: _metric_value(v) for k, v in rf.metrics.items()}, controller=ctrl,
                   solver=dict(rf.solver), config_dict=rf.config, attrs=dict(rf.attrs), extra=rf.extra, _file=rf)

    @property
    def config(self):
        """The run's :class:`~fricctl.experiment.config.Config` (validated from the stored config)."""
        cfg, _ = as_config(self.config_dict)
        return cfg

    @property
    def state_names(self) -> list:
        return list(self._file.state_names) if self._file is not None else []

    def __repr__(self) -> str:
        m = self.metrics
        ctrl = self.controller.kind if self.controller is not None else self.config_dict.get("controller", {}).get("kind")
        return (f"Run({self.name!r}, controller={ctrl}, status={m.get('status')!r}, stabilized={m.get('stabilized')}, "
                f"samples={len(self.timeseries)}, path={str(self.path) if self.path else None!r})")

    # -- actions -------------------------------------------------------------------------------
    def plot(self, axes=None):
        """Position, angle and force against time (a matplotlib Figure; no pyplot, so Agg-safe).

        Block-plant runs show x, v and u with the friction force. ``axes``: three Axes to draw into.
        """
        from fricctl.api.plots import plot_run

        return plot_run(self, axes)

    def save(self, path: str | Path, *, force: bool = False) -> Path:
        """Write this run's result file to ``path`` (the same file ``fricctl run -o path`` writes).

        An existing file there that is not a run named as this one (a sweep, another config's run, a
        file fricctl did not write) is replaced only with ``force=True`` (UserError otherwise).
        """
        from fricctl.io.overwrite import check_replace
        from fricctl.io.paths import check_output

        out = Path(path)
        if self.path is not None and out.exists() and out.resolve() == self.path.resolve():
            return out  # it is this run's own file
        check_output(out, Path(), what="folder")  # Path(): no input file to protect
        check_replace(out, "run", self.name, force, flag="force=True")
        if self._result is not None:
            from fricctl.io.store import write_run

            write_run(out, self._result)
        elif self.path is not None:
            shutil.copyfile(self.path, out)
        else:
            raise UserError(f"{out}: this run holds no data to save")
        return out

    def statespace(self, closed_loop: bool = False):
        """The controller's design linearisation as a python-control ``StateSpace`` (optional extra
        ``fricctl[control]``): :meth:`fricctl.export.controller.Controller.statespace`."""
        if self.controller is None:
            raise UserError(f"{self.name}: controller {self.config_dict.get('controller', {}).get('kind')!r} has no "
                            f"design model; only lqr and noc runs have a linearisation")
        return self.controller.statespace(closed_loop)

    def export(self, format: str = "json", output: str | Path | None = None, force: bool = False,
               verify: bool = False, cc: str | None = None, encoders: str = "exact") -> Path:
        """Write the controller as ``json``, ``c`` or ``mat`` (as ``fricctl export``; an existing file that is
        not an earlier export is replaced only with ``force=True``). ``verify=True`` (format ``c``, a run
        with a result file): the software-in-the-loop check first, as ``fricctl export --verify``
        (:func:`fricctl.export.export`; ``cc``: the compiler, ``encoders``: ``exact`` or ``run``); a failure raises
        :class:`fricctl.export.VerifyFailed`."""
        from fricctl.export import FORMATS, write, write_verified

        if self.controller is None:
            raise UserError(f"{self.name}: controller {self.config_dict.get('controller', {}).get('kind')!r} is not a "
                            f"state-feedback law; only lqr and noc controllers can be exported")
        if output is None:
            if self.path is None:
                raise UserError("export: give output= (this run has no result file to name it after)")
            output = self.path.with_suffix(FORMATS.get(format, (None, ""))[1])
        if verify:
            if format != "c":
                raise UserError(f"export: verify=True checks the C export: use format='c' (not {format!r})")
            if self.path is None:
                raise UserError("export: verify=True needs the run's result file (run(..., output=...) or load(path))")
            return write_verified(self.controller, output, self.path, force, cc, encoders=encoders)
        return write(self.controller, format, output, self.path or Path(), force)


def run(config, *, overrides=None, output: str | Path | None = None, force: bool = False) -> Run:
    """Run one experiment, as ``fricctl run``; return the :class:`Run`.

    Parameters
    ----------
    config : str, os.PathLike, dict or Config
        A YAML config file, a mapping of its fields (``name`` defaults to ``experiment``), or a Config.
    overrides : list of str or dict, optional
        ``"dotted.key=value"`` like ``--set`` (values parsed as YAML), or ``{"dotted.key": value}``.
    output : path, optional
        Where to write the HDF5 result. Without it nothing is written (a temporary file is used
        and removed). An existing file there that is not a run of the same name is replaced only
        with ``force=True``, as ``fricctl run --force``.

    Raises
    ------
    ConfigError
        The config does not validate; ``str(exc)`` is the CLI's one-line message.
    DesignError
        No controller can be designed (message ``<source>: controller: …``, as the CLI's).
    UserError
        An unwritable output, an output holding another result (without ``force``), not enough memory.
    """
    from fricctl.experiment.run import run_experiment
    from fricctl.io.overwrite import check_replace
    from fricctl.io.paths import check_output
    from fricctl.io.store import write_run

    cfg, source = as_config(config, overrides)
    out = Path(output) if output is not None else None
    if out is not None:
        check_output(out, source)
        check_replace(out, "run", cfg.name, force, flag="force=True")
    try:
        res = run_experiment(cfg)
    except DesignError as exc:
        raise DesignError(f"{source}: {exc}") from None
    except MemoryError:
        raise UserError(f"{source}: not enough memory for this run (simulation.t_final/dt_save or rig.sampling.rate_hz too large?)") from None
    with tempfile.TemporaryDirectory(prefix="fricctl-run-") as tmp:
        path = out if out is not None else Path(tmp) / f"{cfg.name}.h5"
        try:
            write_run(path, res)
        except OSError as exc:
            raise UserError(f"{path}: cannot write the result ({exc.strerror or exc}); nothing was written under this name") from None
        r = Run.from_file(path, keep_path=out is not None)
    r._result = res
    return r


__all__ = ["UNITS", "Run", "run"]
