"""HDF5 result files: the run layout, attributes, checked reads.

Provenance (:mod:`fricctl.io.provenance`) and atomic writes (:mod:`fricctl.io.atomic`) are shared
with the sweep file (``fricctl.sweep``) and re-exported here.

Layout of a run file (``layout_version`` 1.x)::

    /                      attrs: fricctl_version, layout_version, kind="run", created,
                                  config_sha256, name, git_commit, versions (JSON)
    /config                resolved YAML text of the run
    /timeseries/time       (n_t,)
    /timeseries/state      (n_t, n)   attr names
    /timeseries/u, u_controller, u_compensator, friction, stuck
    /timeseries/measured/  sampled loops only (rig.sampling): time (n_k,) of the samples, state_true,
                           measured [p, θ], estimate [p, θ, v, ω], u_law, command, command_saturated,
                           applied (attr command_unit: N or V)
    /controller            attrs kind, order, design_model, smoothing, design_time, ...
    /controller/A, B, K, P, Q, R, closed_loop_eigenvalues; NOC: /controller/u_terms/<d>/...
    /metrics               attrs: ise_position, ise_angle, cost, control_energy,
                                  steady_state_error, lc_amplitude, lc_frequency_hz, stabilized, ...
    /solver                attrs: method, rtol, atol, nfev, njev, nlu, n_steps, n_switches,
                                  status, message, wall_time
    /<extra>               e.g. /aad (compensator data)

Files are written to ``<name>.tmp-<pid>`` in the same folder, flushed, and renamed over the final
name only when complete (:func:`fricctl.io.atomic.atomic_h5`), so an interrupted write never leaves a
half-written file under the final name.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import h5py
import numpy as np

from fricctl.version import LAYOUT_VERSION
from fricctl.errors import ResultFileError
from fricctl.io.atomic import atomic_h5, remove_stale_temps  # noqa: F401  (re-exported)
from fricctl.io.provenance import git_commit, package_versions, provenance, sha256  # noqa: F401  (re-exported)

__all__ = ["ResultFileError", "atomic_h5", "git_commit", "open_result", "package_versions", "provenance",
           "read_attrs", "remove_stale_temps", "sha256", "write_attrs", "write_run"]


def _attr(v):
    if v is None:
        return "none"
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (list, tuple)):
        if all(isinstance(x, str) for x in v):
            return np.array(v, dtype=h5py.string_dtype())
        return np.asarray(v)
    if isinstance(v, dict):
        return json.dumps(v, default=str)
    return v


def write_attrs(obj, attrs: dict) -> None:
    for k, v in attrs.items():
        obj.attrs[k] = _attr(v)


def _write_group_tree(g, tree: dict) -> None:
    """Write a nested dict: arrays → datasets, scalars/strings → attrs, dicts → subgroups."""
    for k, v in tree.items():
        k = str(k)
        if isinstance(v, dict):
            _write_group_tree(g.require_group(k), v)
        elif isinstance(v, np.ndarray) or (isinstance(v, (list, tuple)) and v and not isinstance(v[0], str)):
            g.create_dataset(k, data=np.asarray(v))
        else:
            g.attrs[k] = _attr(v)


def write_run(path: str | Path, result) -> Path:
    """Write a :class:`fricctl.experiment.run.RunResult` atomically."""
    from fricctl.experiment.config import resolved_yaml

    cfg = result.config
    text = resolved_yaml(cfg)
    with atomic_h5(path, need=run_bytes(result, text)) as f:
        write_attrs(f, provenance("run", text, cfg.name))
        f.create_dataset("config", data=text, dtype=h5py.string_dtype())
        ts = f.create_group("timeseries")
        sim = result.sim
        ts.create_dataset("time", data=sim.t, compression="gzip")
        st = ts.create_dataset("state", data=sim.x, compression="gzip")
        st.attrs["names"] = np.array(list(result.state_names), dtype=h5py.string_dtype())
        ts.create_dataset("u", data=result.u, compression="gzip")
        ts.create_dataset("u_controller", data=result.u_controller, compression="gzip")
        ts.create_dataset("u_compensator", data=result.u_compensator, compression="gzip")
        ts.create_dataset("friction", data=sim.friction, compression="gzip")
        ts.create_dataset("stuck", data=sim.stuck.astype(np.int8), compression="gzip")
        if getattr(sim, "sampled", None):
            _write_measured(ts, sim.sampled)
        ctrl = f.create_group("controller")
        ctrl.attrs["kind"] = result.controller.kind
        write_attrs(ctrl, result.controller.attrs)
        for k, v in result.controller.arrays.items():
            ctrl.create_dataset(k, data=np.asarray(v))
        _write_group_tree(ctrl, result.controller.groups)
        met = f.create_group("metrics")
        write_attrs(met, result.metrics)
        sol = f.create_group("solver")
        write_attrs(sol, sim.options)
        write_attrs(sol, {
            "status": str(sim.status), "message": sim.message, "nfev": sim.nfev, "njev": sim.njev, "nlu": sim.nlu,
            "n_steps": sim.n_steps, "n_switches": sim.n_switches, "t_end": sim.t_end, "wall_time": sim.wall_time,
            "stick_slip": "event-driven stick/slip state machine" if getattr(sim, "n_switches", 0) or _is_hard(cfg) else "none (smooth friction)",
        })
        write_attrs(sol, getattr(sim, "info", None) or {})
        for name, grp in result.extra.items():
            g = f.create_group(name)
            write_attrs(g, grp.get("attrs", {}))
            for k, v in grp.get("datasets", {}).items():
                g.create_dataset(k, data=np.asarray(v))
            if grp.get("metrics"):
                write_attrs(g.require_group("metrics"), grp["metrics"])
    return Path(path)


def run_bytes(result, text: str = "") -> int:
    """About the bytes a run file takes (its arrays uncompressed, the config text, 64 kB of attributes)."""
    sim = result.sim
    arrays = [sim.t, sim.x, result.u, result.u_controller, result.u_compensator, sim.friction, sim.stuck]
    arrays += [np.asarray(v) for v in (getattr(sim, "sampled", None) or {}).values() if isinstance(v, np.ndarray)]
    for grp in result.extra.values():
        arrays += [np.asarray(v) for v in grp.get("datasets", {}).values()]
    return sum(int(getattr(a, "nbytes", 0)) for a in arrays) + len(text.encode()) + 65536


def _write_measured(ts, sm: dict) -> None:
    """/timeseries/measured: the sampled-data loop's signals at the sample instants (docs/results.md)."""
    g = ts.create_group("measured")
    g.attrs["command_unit"] = "V" if sm["voltage"] else "N"
    for name, key in (("time", "t"), ("state_true", "x"), ("measured", "y"), ("estimate", "xhat"),
                      ("u_law", "u"), ("command", "cmd"), ("command_saturated", "cmd_sat"), ("applied", "applied")):
        g.create_dataset(name, data=np.asarray(sm[key]), compression="gzip")
    g["measured"].attrs["names"] = np.array(["p", "theta"], dtype=h5py.string_dtype())
    g["estimate"].attrs["names"] = np.array(["p", "theta", "v", "omega"], dtype=h5py.string_dtype())


def _is_hard(cfg) -> bool:
    return cfg.plant.friction.to_params().is_set_valued


#: Attempts of a reader to open a file that fails to open (a sweep file is written in place, chunk by
#: chunk; a reader may hit the few milliseconds of a write), and the wait between them (s).
READ_RETRIES = 3
READ_RETRY_WAIT = 0.2


#: Seconds a forked reader may take to walk a file's metadata before the file is called damaged.
PROBE_S = 30.0
_probed: set = set()


def probe_metadata(path: Path, timeout: float | None = None) -> None:
    """Walk the metadata of ``path`` (the attributes of every object) in a forked child first, and refuse
    the file with one line if that does not end within ``timeout`` (:data:`PROBE_S`) seconds.

    HDF5 loops for ever on some damaged files (a cycle in a damaged B-tree), inside C, where neither
    Ctrl-C nor SIGTERM is honoured (found by ``benchmarks/hostile.py``); the child is killed instead of
    the command hanging. A child that fails otherwise is ignored (the real open reports the error). Each
    file (path, size, mtime) is probed once per process; nothing is done where ``fork`` is missing or
    other threads run (a fork could then deadlock in the child)."""
    import os
    import signal
    import threading

    try:
        st = path.stat()
    except OSError:
        return
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    if key in _probed or not hasattr(os, "fork") or threading.active_count() > 1:
        return
    pid = os.fork()
    if pid == 0:  # the child: read, then leave without any clean-up of the parent's state
        code = 3
        try:
            with h5py.File(path, "r") as f:
                dict(f.attrs)
                f.visititems(lambda name, obj: len(obj.attrs) and None)
            code = 0
        except BaseException:  # noqa: BLE001 - any failure: the parent's own open reports it
            pass
        os._exit(code)
    limit = PROBE_S if timeout is None else timeout
    t0 = time.monotonic()
    try:
        while True:
            done, _ = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            if time.monotonic() - t0 > limit:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                raise ResultFileError(f"{path}: damaged HDF5 file (reading its metadata did not end within "
                                      f"{limit:g} s)")
            time.sleep(0.002)
    except BaseException:
        try:  # an interrupt while waiting: the child goes too
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        except (OSError, ChildProcessError):
            pass
        raise
    _probed.add(key)


def open_result(path: str | Path, expect: str | None = None, probe: bool = False) -> h5py.File:
    """Open a fricctl result read-only, checking it is one and of a compatible layout.

    ``probe``: a file from elsewhere (report, export, identify) has its metadata walked in a forked child
    first (:func:`probe_metadata`): a damaged file on which HDF5 would loop for ever is refused instead.
    """
    path = Path(path)
    if not path.exists():
        raise ResultFileError(f"{path}: file not found")
    if path.is_dir():
        raise ResultFileError(f"{path}: is a directory")
    if probe:
        probe_metadata(path)
    for attempt in range(READ_RETRIES + 1):  # a sweep file in the milliseconds of a chunk write: retry
        try:
            f = h5py.File(path, "r")
            break
        except OSError as exc:
            if attempt == READ_RETRIES:
                raise ResultFileError(f"{path}: not a readable HDF5 file (truncated or foreign: "
                                      f"{str(exc).splitlines()[0]})") from None
            time.sleep(READ_RETRY_WAIT)
    try:  # a damaged file can open and still fail on its attributes (bad heap, bad encoding)
        lv = f.attrs.get("layout_version")
        has_version = "fricctl_version" in f.attrs
        kind = f.attrs.get("kind", "run")
        lv = lv.decode() if isinstance(lv, bytes) else lv
        kind = kind.decode() if isinstance(kind, bytes) else str(kind)
    except (OSError, KeyError, ValueError, RuntimeError, TypeError) as exc:
        f.close()
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ResultFileError(f"{path}: damaged HDF5 file (cannot read its attributes: {msg})") from None
    if lv is None or not has_version:
        f.close()
        raise ResultFileError(f"{path}: not a fricctl result (no layout_version attribute)")
    lv = str(lv)
    if lv.split(".")[0] != LAYOUT_VERSION.split(".")[0]:
        f.close()
        raise ResultFileError(f"{path}: layout version {lv} is incompatible with this fricctl (reads {LAYOUT_VERSION})")
    if expect is not None and kind != expect:
        f.close()
        raise ResultFileError(f"{path}: is a {kind!r} result, expected {expect!r}")
    return f


def read_attrs(g) -> dict:
    """Attributes of a group as plain Python values (ResultFileError if they cannot be read)."""
    out = {}
    try:
        for k, v in g.attrs.items():
            if isinstance(v, bytes):
                v = v.decode()
            elif isinstance(v, np.generic):
                v = v.item()
            out[k] = v
    except (OSError, RuntimeError, KeyError, ValueError, TypeError) as exc:
        where = getattr(getattr(g, "file", None), "filename", "?")
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ResultFileError(f"{where}: damaged HDF5 file (cannot read the attributes of {g.name}: {msg})") from None
    return out
