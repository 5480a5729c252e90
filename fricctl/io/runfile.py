"""A whole run file read into memory: the layout of :mod:`fricctl.io.store`, as plain Python and numpy.

:func:`read_run` is the one reader of a run file for the Python API (:mod:`fricctl.api`) and the
controller export (:mod:`fricctl.export`). Every value comes back as stored (float64 arrays, Python
scalars), so numbers read here equal the numbers ``fricctl run`` wrote bit for bit.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np
import yaml

from fricctl.errors import ResultFileError
from fricctl.io.store import open_result, read_attrs

#: The per-sample signals of /timeseries besides time and state, in the order the API shows them.
SIGNALS = ("u", "u_controller", "u_compensator", "friction", "stuck")


@dataclass
class RunFile:
    """The content of a run file (all groups loaded, the file closed)."""

    path: Path
    attrs: dict  # root: provenance (fricctl_version, created, config_sha256, name, git_commit, versions)
    config_text: str
    config: dict  # /config parsed (resolved: every default filled in)
    time: np.ndarray
    state: np.ndarray  # (n_t, n)
    state_names: list
    signals: dict  # name -> (n_t,) array, see SIGNALS
    controller_attrs: dict
    controller_arrays: dict  # K, P, A, B, Q, R, closed_loop_eigenvalues (whatever was stored)
    controller_terms: dict  # {"u_terms": {d: (exponents, coeffs)}, "V_terms": {...}}
    metrics: dict
    solver: dict
    extra: dict = field(default_factory=dict)  # other groups: name -> {"attrs", "metrics", "datasets"}


def _attrs(g) -> dict:
    """read_attrs plus: string arrays to lists of str, JSON text of dicts left as text."""
    out = {}
    for k, v in read_attrs(g).items():
        if isinstance(v, np.ndarray) and v.dtype.kind in ("O", "S"):
            v = [x.decode() if isinstance(x, bytes) else str(x) for x in v]
        out[k] = v
    return out


def _terms(g) -> dict:
    """{degree: (exponents (M, n) int64, coeffs)} of a u_terms / V_terms group."""
    out = {}
    for d in sorted(g, key=int):
        out[int(d)] = (np.asarray(g[d]["exponents"][()], np.int64), np.asarray(g[d]["coeffs"][()], float))
    return out


def _datasets(g) -> dict:
    return {k: v[()] for k, v in g.items() if isinstance(v, h5py.Dataset)}


def read_run(path: str | Path) -> RunFile:
    """Read a run file whole (ResultFileError if it is missing, foreign, a sweep or incomplete)."""
    path = Path(path)
    with open_result(path, expect="run", probe=True) as f:
        try:
            text = f["config"][()]
            text = text.decode() if isinstance(text, bytes) else str(text)
            ts = f["timeseries"]
            state = ts["state"]
            names = [n.decode() if isinstance(n, bytes) else str(n) for n in state.attrs.get("names", [])]
            signals = {k: ts[k][()] for k in SIGNALS if k in ts}
            if "stuck" in signals:
                signals["stuck"] = signals["stuck"].astype(bool)
            ctrl = f["controller"]
            arrays = {k: v[()] for k, v in ctrl.items() if isinstance(v, h5py.Dataset)}
            terms = {k: _terms(ctrl[k]) for k in ("u_terms", "V_terms") if k in ctrl}
            known = {"config", "timeseries", "controller", "metrics", "solver"}
            extra = {}
            for name in f:
                if name in known or not isinstance(f[name], h5py.Group):
                    continue
                g = f[name]
                extra[name] = {"attrs": _attrs(g), "datasets": _datasets(g),
                               "metrics": _attrs(g["metrics"]) if "metrics" in g else {}}
            rf = RunFile(
                path=path, attrs=_attrs(f), config_text=text, config=yaml.safe_load(text) or {},
                time=ts["time"][()], state=state[()], state_names=names, signals=signals,
                controller_attrs=_attrs(ctrl), controller_arrays=arrays, controller_terms=terms,
                metrics=_attrs(f["metrics"]), solver=_attrs(f["solver"]), extra=extra,
            )
        except KeyError as exc:
            raise ResultFileError(f"{path}: incomplete run file (missing {str(exc).strip(chr(39))})") from None
        except (OSError, RuntimeError, ValueError, yaml.YAMLError) as exc:
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ResultFileError(f"{path}: damaged run file ({msg})") from None
    if "versions" in rf.attrs and isinstance(rf.attrs["versions"], str):
        try:
            rf.attrs["versions"] = json.loads(rf.attrs["versions"])
        except ValueError:
            pass
    return rf


def file_kind(path: str | Path) -> str:
    """``"run"`` or ``"sweep"`` (ResultFileError if the file is not a readable fricctl result)."""
    with open_result(path, probe=True) as f:
        kind = f.attrs.get("kind", "run")
    return kind.decode() if isinstance(kind, bytes) else str(kind)


__all__ = ["SIGNALS", "RunFile", "file_kind", "read_run"]
