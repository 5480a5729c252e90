"""HDF5 result files: layout, provenance, atomic writes, checked reads.

Layout of a run file (``layout_version`` 1.x)::

    /                      attrs: fricctl_version, layout_version, kind="run", created,
                                  config_sha256, name, git_commit, versions (JSON)
    /config                resolved YAML text of the run
    /timeseries/time       (n_t,)
    /timeseries/state      (n_t, n)   attr names
    /timeseries/u, u_controller, u_compensator, friction, stuck
    /controller            attrs kind, order, design_model, smoothing, design_time, ...
    /controller/A, B, K, P, Q, R, closed_loop_eigenvalues; NOC: /controller/u_terms/<d>/...
    /metrics               attrs: ise_position, ise_angle, cost, control_energy,
                                  steady_state_error, lc_amplitude, lc_frequency_hz, stabilized, ...
    /solver                attrs: method, rtol, atol, nfev, njev, nlu, n_steps, n_switches,
                                  status, message, wall_time
    /<extra>               e.g. /aad (compensator data)

Files are written to ``<name>.tmp-<pid>`` in the same folder, flushed, and renamed over the final
name only when complete (``os.replace`` is atomic on POSIX), so an interrupted write never leaves a
half-written file under the final name.
"""

from __future__ import annotations

from fricctl.errors import ResultFileError  # noqa: F401  (re-exported)
import datetime as _dt
import glob
import hashlib
import json
import os
import subprocess
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np

from fricctl import LAYOUT_VERSION, __version__


def package_versions() -> dict:
    import importlib.metadata as md

    out = {}
    for name in ("numpy", "scipy", "sympy", "pydantic", "h5py", "typer", "pyyaml"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            pass
    return out


def git_commit() -> str:
    here = Path(__file__).resolve().parent
    try:
        r = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
        return r.stdout.strip() if r.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def sha256(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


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


def provenance(kind: str, config_text: str, name: str) -> dict:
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


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True  # exists (another user's), or not a pid we can judge: leave it
    return True


def remove_stale_temps(path: str | Path) -> list[Path]:
    """Delete ``<path>.tmp-<pid>`` left by a killed writer whose process no longer exists."""
    path = Path(path)
    removed = []
    for tmp in path.parent.glob(f"{glob.escape(path.name)}.tmp-*"):
        pid = tmp.name.rsplit(".tmp-", 1)[1]
        if not pid.isdigit() or int(pid) == os.getpid() or _pid_alive(int(pid)):
            continue
        try:
            tmp.unlink()
            removed.append(tmp)
        except OSError:
            pass
    return removed


@contextmanager
def atomic_h5(path: str | Path):
    """Open a temporary HDF5 file next to ``path``; rename it over ``path`` on success only."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(path)
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    with _deferred_interrupts() as hits:
        try:
            with h5py.File(tmp, "w") as f:
                yield f
                f.flush()
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
            if hits:  # Ctrl-C during the write: finish it cleanly, then drop it
                raise KeyboardInterrupt
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()


@contextmanager
def _deferred_interrupts():
    """Hold SIGINT (and a Python SIGTERM handler) while HDF5 is being written.

    A KeyboardInterrupt raised inside h5py's object clean-up is printed as "Exception ignored"
    and lost, so the signal is recorded instead and acted on once the file is closed. A second
    signal interrupts at once.
    """
    import signal
    import threading

    hits: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield hits
        return

    def handler(signum, frame):
        hits.append(signum)
        if len(hits) > 1:
            raise KeyboardInterrupt

    saved = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        prev = signal.getsignal(sig)
        if callable(prev):  # leave SIG_IGN / SIG_DFL alone
            saved[sig] = prev
            signal.signal(sig, handler)
    try:
        yield hits
    finally:
        for sig, prev in saved.items():
            signal.signal(sig, prev)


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
    with atomic_h5(path) as f:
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
        for name, grp in result.extra.items():
            g = f.create_group(name)
            write_attrs(g, grp.get("attrs", {}))
            for k, v in grp.get("datasets", {}).items():
                g.create_dataset(k, data=np.asarray(v))
            if grp.get("metrics"):
                write_attrs(g.require_group("metrics"), grp["metrics"])
    return Path(path)


def _is_hard(cfg) -> bool:
    return cfg.plant.friction.to_params().is_set_valued


def open_result(path: str | Path, expect: str | None = None) -> h5py.File:
    """Open a fricctl result read-only, checking it is one and of a compatible layout."""
    path = Path(path)
    if not path.exists():
        raise ResultFileError(f"{path}: file not found")
    if path.is_dir():
        raise ResultFileError(f"{path}: is a directory")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise ResultFileError(f"{path}: not a readable HDF5 file (truncated or foreign: {str(exc).splitlines()[0]})") from None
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
