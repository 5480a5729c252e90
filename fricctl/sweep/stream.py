"""The sweep file written while the sweep runs: created with every row pending, filled chunk by chunk.

:func:`create` writes the whole layout of :mod:`fricctl.sweep.table` at once (through a temporary
file and a rename): the attributes with ``complete = False`` and ``n_done``, the axes, and every
``/table`` column as a chunked, resizable dataset of one row per point, the points' rows pending
(status ``pending``, numbers NaN, flags False, text ""). :func:`append` writes one finished chunk
into its rows in place (the file is opened, written, flushed and closed per chunk, so between two
chunks it is a complete, readable HDF5 file) and updates ``n_done``, ``counts`` and ``journal_seq``
(the last journal chunk it holds). A metric column is created when its first value arrives.
:func:`finish` writes the study and sets ``complete``. Memory stays bounded: no row is kept
in the writing process.

A reader (``load_table``, ``fricctl.sweep.Sweep``) may open the file at any time; one that opens
it in the milliseconds of a chunk write may see an error and retries
(:func:`fricctl.io.store.open_result`). The writer does not take HDF5's file lock, so a reader
holding the file open never stops the sweep.
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import yaml

from fricctl.sweep.grid import Grid
from fricctl.sweep.spec import base_with_defaults, get_dotted
from fricctl.sweep.table import PENDING, ROW_NUMBERS, ROW_TEXT, TRAJ_COLS, _column, downsample

#: Rows per HDF5 chunk of the table's columns.
CHUNK_ROWS = 4096


def _open(path: Path, mode: str):
    import h5py

    try:
        return h5py.File(path, mode, locking=False)
    except TypeError:  # h5py without the locking keyword
        return h5py.File(path, mode)


@contextmanager
def _open_rw(path: Path):
    """The file open for writing in place; closed quietly when the write fails (the first error is the
    one reported: closing a file whose write failed raises again, or has crashed HDF5)."""
    from fricctl.io.atomic import close_quietly

    f = _open(path, "r+")
    try:
        yield f
    except BaseException:
        close_quietly(f)
        raise
    f.close()


def _col(t, name: str, n: int, kind: str):
    """A chunked, resizable column of n pending rows: kind f (NaN), b (False), s ("")."""
    import h5py

    dtype, fill = {"f": (float, np.nan), "b": (bool, False), "s": (h5py.string_dtype(), b"")}[kind]
    return t.create_dataset(name, shape=(n,), maxshape=(None,), chunks=(max(1, min(n, CHUNK_ROWS)),),
                            dtype=dtype, fillvalue=fill)


def traj_time(grid: Grid, traj_samples: int) -> np.ndarray:
    """The stored trajectory time grid: the save grid downsampled to about ``traj_samples`` samples."""
    s = grid.configs[0].simulation
    tt = np.linspace(0, s.t_final, int(round(s.t_final / s.dt_save)) + 1)
    nt = downsample(tt, traj_samples).size
    return tt[downsample(tt, nt)][:nt]


def create(out: Path, grid: Grid, fingerprint: str, definition: str, traj_samples: int = 0) -> None:
    """Write the file with every point pending (atomically); ``traj_samples`` > 0 adds /trajectories."""
    import h5py

    from fricctl.experiment.config import resolved_yaml
    from fricctl.io.store import atomic_h5, provenance, write_attrs

    sw = grid.sweep
    sweep_text = yaml.safe_dump(sw.to_mapping(), sort_keys=False, allow_unicode=True)
    base_text = resolved_yaml(grid.configs[0]) if grid.n else ""
    N = grid.n
    kind = sw.study.get("kind") or "grid"
    need = N * (64 + 8 * len(ROW_NUMBERS)) + 2 * len(sweep_text) + len(base_text) + 65536
    with atomic_h5(out, need=need) as f:
        write_attrs(f, provenance("sweep", sweep_text, sw.name))
        write_attrs(f, {
            "sweep_kind": kind, "axis_names": [a.name for a in sw.axes] or ["(none)"],
            "shape": np.array(sw.shape or (1,), dtype=np.int64), "zip": json.dumps(sw.zip_groups),
            "n_points": N, "n_done": 0, "complete": False, "grid_sha256": grid.key,
            "definition_sha256": definition, "code_fingerprint": fingerprint,
            "counts": json.dumps({PENDING: N}), "metric_columns": "[]", "metric_order": "{}",
            "journal_seq": -1, "study": "{}",
        })
        if kind == "convergence":
            f.attrs["parameter"] = sw.study["axis"]
            f.attrs["reference"] = json.dumps(sw.study.get("reference", "max"))
        f.create_dataset("config", data=base_text, dtype=h5py.string_dtype())
        if grid.groups is not None and len(grid.groups) == N:  # a resume cuts its chunks without resolving
            f.create_dataset("batch_group", data=np.asarray(grid.groups, dtype=np.int32))
        f.create_dataset("sweep_config", data=sweep_text, dtype=h5py.string_dtype())
        ga = f.create_group("axes")
        for d_i, dim in enumerate(sw.dims):
            for ax in dim:
                ds = ga.create_dataset(ax.name, data=_column(ax.values))
                ds.attrs["dim"] = d_i
        t = f.create_group("table")
        sdt = h5py.string_dtype()
        t.create_dataset("index", data=np.arange(N, dtype=np.int64), chunks=True, maxshape=(None,))
        t.create_dataset("key", data=np.array(grid.keys, dtype=object), dtype=sdt, chunks=True, maxshape=(None,))
        for c in ROW_TEXT:
            _col(t, c, N, "s")
        t["status"][:] = np.array([PENDING] * N, dtype=object)
        for c in ROW_NUMBERS:
            _col(t, c, N, "f")
        codes = _codes(sw, N)
        for d_i, dim in enumerate(sw.dims):
            for ax in dim:
                vals = _column(ax.values)
                t.create_dataset(ax.name, data=vals[codes[d_i]], chunks=True, maxshape=(None,))
        if kind == "robustness":
            base_full = base_with_defaults(sw.base, sw.source)
            for col, field_key, default in (("cart_mass_scale", "M", "plant.M"), ("pole_mass_scale", "m", "plant.m")):
                axn = sw.study.get(field_key, default)
                nom = (base_full.get("controller", {}).get("design", {}).get("nominal") or {}).get(field_key)
                nom = nom if nom is not None else get_dotted(base_full, default)
                vals = [float(get_dotted(c.model_dump(mode="json"), axn)) / float(nom) for c in grid.configs]
                t.create_dataset(col, data=np.array(vals))
        if traj_samples > 0:
            tt = traj_time(grid, traj_samples)
            nt = tt.size
            g = f.create_group("trajectories")
            g.attrs["columns"] = np.array(["p", "theta", "v", "omega"], dtype=object).astype(sdt)
            g.create_dataset("time", data=tt)
            g.create_dataset("state", shape=(N, nt, TRAJ_COLS), maxshape=(None, nt, TRAJ_COLS), dtype=float,
                             fillvalue=np.nan, compression="gzip", chunks=(1, nt, TRAJ_COLS))
            g.create_dataset("u", shape=(N, nt), maxshape=(None, nt), dtype=float, fillvalue=np.nan,
                             compression="gzip", chunks=(1, nt))


def _codes(sw, N: int) -> list:
    """Per grid dimension, the value index of every point (C order)."""
    sizes = [len(d[0]) for d in sw.dims]
    if not sizes:
        return []
    return [np.asarray(c).ravel() for c in np.unravel_index(np.arange(N), sizes)]


def _runs(idx: np.ndarray):
    """Contiguous runs of sorted indices as (start, stop, positions) slices."""
    cut = np.flatnonzero(np.diff(idx) != 1) + 1
    lo = 0
    for hi in list(cut) + [idx.size]:
        yield int(idx[lo]), int(idx[hi - 1]) + 1, slice(lo, hi)
        lo = hi


def _put(ds, idx: np.ndarray, vals) -> None:
    for a, b, s in _runs(idx):
        ds[a:b] = vals[s]


def _kind(v) -> str | None:
    if v is None:
        return None
    if isinstance(v, str):
        return "s"
    if isinstance(v, (bool, np.bool_)):
        return "b"
    return "f"


def chunk_bytes(result: dict) -> int:
    """About the bytes one chunk's rows take in the file (numbers, text, a trajectory each)."""
    n = len(result["rows"])
    per_row = 8 * (len(ROW_NUMBERS) + 64) + 256
    traj = sum(int(sum(np.asarray(a).nbytes for a in r["traj"])) for r in result["rows"] if r.get("traj") is not None)
    return n * per_row + traj


def append(out: Path, result: dict, seq: int) -> None:
    """Write one finished chunk (``run_chunk``'s result) into its rows; ``seq`` is its journal number.

    The file is written in place: HDF5 does not recover from a full disk mid-write, so the free space is
    checked first (:func:`fricctl.io.atomic.ensure_space`) and a failing write closes the file and raises
    one plain ``OSError`` (the chunk is in the journal already; a resume rebuilds the rows).
    """
    from fricctl.io.atomic import deferred_interrupts, ensure_space

    ensure_space(out, chunk_bytes(result))
    with deferred_interrupts() as hits:  # Ctrl-C inside an HDF5 write would leave it half done
        _guarded(out, _append, out, result, seq)
    if hits:
        raise KeyboardInterrupt


def _guarded(out: Path, fn, *args) -> None:
    """``fn(*args)``, an HDF5 write in place, with h5py's failures as one plain OSError."""
    from fricctl.io.atomic import as_write_error, is_write_failure

    try:
        fn(*args)
    except (OSError, RuntimeError) as exc:
        if not is_write_failure(exc):
            raise
        raise as_write_error(exc, out) from None


def _append(out: Path, result: dict, seq: int) -> None:
    rows = result["rows"]
    order = np.argsort(result["indices"], kind="stable")
    idx = np.asarray(result["indices"], np.int64)[order]
    rows = [rows[o] for o in order]
    with _open_rw(out) as f:
        t = f["table"]
        before = [s.decode() if isinstance(s, bytes) else str(s)
                  for a, b, _ in _runs(idx) for s in t["status"][a:b]]
        for c in ROW_TEXT:
            _put(t[c], idx, np.array([str(r.get(c, "")) for r in rows], dtype=object))
        for c in ROW_NUMBERS:
            _put(t[c], idx, np.array([r.get(c, np.nan) for r in rows], float))
        cols = json.loads(f.attrs["metric_columns"])
        first = json.loads(f.attrs["metric_order"])  # column -> [first grid index, position in its row]
        reserved = {"index", "key", *ROW_TEXT, *ROW_NUMBERS, *(a.decode() if isinstance(a, bytes) else str(a)
                                                               for a in f.attrs["axis_names"])}
        seen: dict = {}
        lowest: dict = {}  # the rows' tuples of metric names → the lowest grid index having it (rows share a few)
        typed: dict = {}  # tuple of names → every name in it has its column kind
        for i, r in zip(idx, rows):
            m = r["metrics"]
            names = tuple(m)
            if names not in lowest:
                lowest[names] = int(i)
            elif typed[names]:
                continue
            for k, v in m.items():
                if k not in seen and k not in reserved and _kind(v) is not None:
                    seen[k] = _kind(v)
            typed[names] = all(k in seen or k in reserved for k in names)
        for names, i in lowest.items():  # idx is sorted: the first row of each tuple is its lowest index
            for p, k in enumerate(names):
                if k not in reserved and (k not in first or [i, p] < first[k]):
                    first[k] = [i, p]
        for k, kind in seen.items():
            if k not in t:
                _col(t, k, f.attrs["n_points"], kind)
            ds = t[k]
            vals = [r["metrics"].get(k) for r in rows]
            if ds.dtype.kind == "b":
                arr = np.array([bool(v) if v is not None else False for v in vals])
            elif ds.dtype.kind == "f":
                arr = np.array([np.nan if v is None or isinstance(v, str) else float(v) for v in vals], float)
            else:
                arr = np.array(["" if v is None else str(v) for v in vals], dtype=object)
            _put(ds, idx, arr)
        if "trajectories" in f:
            S, U = f["trajectories/state"], f["trajectories/u"]
            nt = S.shape[1]
            for i, r in zip(idx, rows):
                x = r.get("traj")
                if x is not None and x[0].shape[0] == nt:
                    S[i], U[i] = x
        cols = [c for c in sorted(first, key=lambda c: first[c]) if c in t]
        f.attrs["metric_columns"] = json.dumps(cols)
        f.attrs["metric_order"] = json.dumps(first)
        counts = json.loads(f.attrs["counts"])
        for old, r in zip(before, rows):  # a chunk written again (a replayed journal entry) counts once
            counts[old] = counts.get(old, 0) - 1
            counts[r["status"]] = counts.get(r["status"], 0) + 1
        counts = {k: v for k, v in counts.items() if v}
        f.attrs["counts"] = json.dumps(counts)
        f.attrs["n_done"] = int(f.attrs["n_points"]) - counts.get(PENDING, 0)
        f.attrs["journal_seq"] = max(int(f.attrs["journal_seq"]), int(seq))
        f.flush()


def state(out: Path) -> dict | None:
    """What a resume needs from a streamed file: attrs, point keys, done mask, trajectories present, and
    each point's batch group (``batch_group``: the index of its batch key in the grid; ``None`` in files
    written before it).

    ``None`` when the file is missing, unreadable or not a streamed sweep file."""
    if not out.exists():
        return None
    try:
        with _open(out, "r") as f:
            if f.attrs.get("kind") not in ("sweep", b"sweep") or "definition_sha256" not in f.attrs:
                return None
            attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
            t = f["table"]
            keys = [k.decode() if isinstance(k, bytes) else str(k) for k in t["key"][()]]
            done = np.array([s not in (PENDING, PENDING.encode()) for s in t["status"][()]], bool)
            traj = "trajectories" in f
            groups = f["batch_group"][()] if "batch_group" in f else None
    except Exception:  # noqa: BLE001 - a damaged or foreign file: the sweep starts it again (journal kept)
        return None
    return {"attrs": attrs, "keys": keys, "done": done, "trajectories": traj, "groups": groups}


class FileRows:
    """The rows of a streamed file as the studies read them: ``rows[i]`` → {"status", "metrics", "traj"}."""

    def __init__(self, out: Path):
        with _open(out, "r") as f:
            t = f["table"]
            self.status = [s.decode() if isinstance(s, bytes) else str(s) for s in t["status"][()]]
            names = json.loads(f.attrs["metric_columns"])
            self.cols = {c: t[c][()] for c in names if c in t}
            self.S = f["trajectories/state"][()] if "trajectories" in f else None
            self.U = f["trajectories/u"][()] if "trajectories" in f else None

    def __len__(self):
        return len(self.status)

    def __getitem__(self, i):
        met = {}
        for c, arr in self.cols.items():
            v = arr[i]
            v = v.decode() if isinstance(v, bytes) else (v.item() if isinstance(v, np.generic) else v)
            if not ((isinstance(v, float) and np.isnan(v)) or v == ""):
                met[c] = v
        traj = None
        if self.S is not None and np.isfinite(self.S[i, 0, 0]):
            traj = (self.S[i], self.U[i])
        return {"status": self.status[i], "metrics": met, "traj": traj}

    def metric(self, name: str, idx, default=None) -> list:
        """``[rows[i]["metrics"].get(name, default) for i in idx]``, read from the column at once
        (building each row's whole metrics dict costs 25 µs a row)."""
        arr = self.cols.get(name)
        if arr is None:
            return [default] * len(idx)
        vals = arr[np.asarray(idx, dtype=np.intp)]
        if vals.dtype.kind == "f":
            return [default if v != v else v for v in vals.tolist()]  # NaN: no value
        if vals.dtype.kind in "biu":
            return vals.tolist()
        out = []
        for v in vals:
            v = v.decode() if isinstance(v, bytes) else (v.item() if isinstance(v, np.generic) else v)
            out.append(default if (isinstance(v, float) and np.isnan(v)) or v == "" else v)
        return out


def finish(out: Path, study: dict, complete: bool) -> None:
    """Store the study (attribute ``study`` and its table columns) and the ``complete`` flag."""
    from fricctl.io.atomic import ensure_space

    cols = study.get("columns", {})
    ensure_space(out, sum(np.asarray(a).size * 8 for a in cols.values()))
    _guarded(out, _finish, out, study, complete)


def _finish(out: Path, study: dict, complete: bool) -> None:
    with _open_rw(out) as f:
        t = f["table"]
        for c, arr in study.get("columns", {}).items():
            arr = np.asarray(arr)
            if c in t:
                del t[c]
            t.create_dataset(c, data=arr if arr.dtype == bool else arr.astype(float))
        f.attrs["study"] = json.dumps({k: v for k, v in study.items() if k != "columns"}, default=float)
        f.attrs["complete"] = bool(complete)
        f.flush()


def write_sweep(out: Path, grid: Grid, results: dict, fingerprint: str, study: dict, *, save_trajectories: bool,
                complete: bool, traj_samples: int = 1001) -> Path:
    """Write a whole sweep file from rows in memory (key → row): :func:`create`, :func:`append` and :func:`finish` at once."""
    from fricctl.sweep.grid import definition_key

    trs = [r.get("traj") for r in results.values() if r and r.get("traj") is not None]
    create(out, grid, fingerprint, definition_key(grid.sweep),
                  trs[0][0].shape[0] if save_trajectories and trs else 0)
    idx = [i for i, k in enumerate(grid.keys) if results.get(k) is not None]
    if idx:
        append(out, {"indices": idx, "rows": [results[grid.keys[i]] for i in idx]}, -1)
    finish(out, study, complete)
    return out


#: The names :mod:`fricctl.sweep.execute` uses.
file_state, stream_chunk, stream_create = state, append, create
