"""Measured data for ``fricctl identify``: a CSV file with a header row, or a fricctl run result (HDF5).

Two kinds of data (SI units throughout):

* a **friction map**: columns ``v`` [m/s] and ``F`` [N], one row per constant-velocity experiment;
* a **time series** of a body on the track: ``t`` [s], ``u`` [N, applied force], ``p`` [m], optional
  ``v`` [m/s] and ``F`` [N, a measured friction force]. A run file of ``fricctl run`` on the block
  plant (or the cart) gives ``t``, ``u``, ``p`` = the position state and ``v`` = the velocity state.

Every problem with the input is a :class:`fricctl.errors.UserError` whose message is one line naming
the file, the row (1-based, the header is row 1) or the column, and the problem.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fricctl.errors import FricctlError, UserError

MAP_COLUMNS = ("v", "F")
SERIES_COLUMNS = ("t", "u", "p")
OPTIONAL_SERIES = ("v", "F")
MAX_BYTES = 512 * 2**20
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


@dataclass
class Data:
    """Columns of one data file, checked: finite floats, ``t`` strictly increasing.

    ``kind`` is ``"map"`` (v, F) or ``"series"`` (t, u, p [, v, F]); ``mass`` is the moving mass
    read from a run file's plant (None for a CSV); ``sha256`` the hash of the file's bytes.
    """

    path: Path
    kind: str
    columns: dict
    sha256: str
    mass: float | None = None
    source: str = "csv"
    notes: list = field(default_factory=list)
    rows: np.ndarray | None = None  # file row (1-based) of each sample, CSV only

    @property
    def n(self) -> int:
        return len(next(iter(self.columns.values())))

    def __getitem__(self, key):
        return self.columns[key]

    def has(self, key) -> bool:
        return key in self.columns


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def read_data(path: str | Path, columns: str | None = None) -> Data:
    """Read and check a data file (CSV or fricctl run result); UserError naming file, row/column and problem.

    ``columns``: a ``--columns`` mapping (``v=speed:mm/s,F=force``) of a CSV's columns to the quantities
    above, with a unit or scale factor each (:mod:`fricctl.identify.columns`).
    """
    path = Path(path)
    mapping = None
    if columns:
        from fricctl.identify.columns import parse

        mapping = parse(columns, path)
    if not path.exists():
        raise UserError(f"{path}: file not found")
    if path.is_dir():
        raise UserError(f"{path}: is a directory, not a data file")
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
        size = path.stat().st_size
    except OSError as exc:
        raise UserError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if head == _HDF5_MAGIC:
        if mapping:
            raise UserError(f"{path}: --columns applies to CSV files; a fricctl run result names its signals itself")
        data = _read_run(path)
    else:
        if size > MAX_BYTES:
            raise UserError(f"{path}: too large for a data file (over {MAX_BYTES // 2**20} MiB)")
        data = _read_csv(path, mapping)
    _check_time(data)
    return data


def _read_csv(path: Path, mapping=None) -> Data:
    raw = path.read_bytes()
    if b"\x00" in raw[:4096]:
        raise UserError(f"{path}: not a CSV file nor a fricctl result (binary content)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise UserError(f"{path}: not a CSV file nor a fricctl result (not UTF-8 text)") from None
    lines = [ln for ln in text.splitlines()]
    reader = csv.reader(io.StringIO("\n".join(lines)))
    rows = []
    try:
        for r in reader:
            rows.append(r)
    except csv.Error as exc:  # a field over the csv module's limit (131072 characters), a stray NUL
        raise UserError(f"{path}: row {reader.line_num}: not readable as CSV ({exc})") from None
    # blank lines and '#' comment lines are skipped; row numbers stay those of the file
    numbered = [(i + 1, r) for i, r in enumerate(rows) if r and any(c.strip() for c in r)
                and not r[0].lstrip().startswith("#")]
    if not numbered:
        raise UserError(f"{path}: empty (expected a header row: t,u,p[,v,F] or v,F)")
    hrow, header = numbered[0]
    names = [h.strip() for h in header]
    if len(names) < 2 or any(_is_number(h) for h in names):
        raise UserError(f"{path}: row {hrow}: not a CSV header of column names (expected t,u,p[,v,F] or v,F)")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise UserError(f"{path}: row {hrow}: column {dup[0]!r} given twice")
    if mapping:
        from fricctl.identify.columns import rename

        names = rename(names, mapping, path, hrow)
    kind = _kind(path, names)
    wanted = [c for c in names if c in (SERIES_COLUMNS + OPTIONAL_SERIES if kind == "series" else MAP_COLUMNS)]
    idx = {c: names.index(c) for c in wanted}
    cols: dict = {c: [] for c in wanted}
    label = {c.name: c.source for c in mapping or ()}  # messages name the file's own column
    linenos = []
    for lineno, r in numbered[1:]:
        linenos.append(lineno)
        if len(r) != len(names):
            raise UserError(f"{path}: row {lineno}: {len(r)} fields, the header has {len(names)}")
        for c, j in idx.items():
            cell = r[j].strip()
            try:
                val = float(cell)
            except ValueError:
                shown = repr(cell) if len(cell) <= 40 else f"{cell[:30]!r}… ({len(cell)} characters)"
                raise UserError(f"{path}: row {lineno}, column {label.get(c, c)!r}: {shown} is not a number") from None
            if not math.isfinite(val):
                raise UserError(f"{path}: row {lineno}, column {label.get(c, c)!r}: {cell} is not a finite number")
            cols[c].append(val)
    if not cols[wanted[0]]:
        raise UserError(f"{path}: no data rows after the header")
    scale = {c.name: c.factor for c in mapping or ()}
    d = Data(path, kind, {c: np.asarray(v, float) * scale.get(c, 1.0) for c, v in cols.items()}, sha256_of(path),
             rows=np.asarray(linenos))
    if mapping:
        d.notes.append(f"{path}: columns " + "; ".join(c.describe() for c in mapping))
    return d


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _kind(path: Path, names: list) -> str:
    """'series' if t is a column, else 'map'; a missing or misspelled column is named."""
    from fricctl.experiment.config.suggest import did_you_mean

    known = SERIES_COLUMNS + OPTIONAL_SERIES
    if "t" in names or not ("v" in names and "F" in names):
        need = SERIES_COLUMNS if ("t" in names or "u" in names or "p" in names) else MAP_COLUMNS
        for c in need:
            if c not in names:
                extra = [n for n in names if n not in known]
                hint = ""
                for e in extra:
                    hint = did_you_mean(e, [c])
                    if hint:
                        hint = f" (column {e!r}{hint})"
                        break
                layout = "t,u,p[,v,F] (time series)" if need == SERIES_COLUMNS else "v,F (friction map)"
                raise UserError(f"{path}: row 1: column {c!r} missing{hint}; expected {layout}, "
                                f"found {','.join(names)}")
        return "series" if need == SERIES_COLUMNS else "map"
    return "map"


def _read_run(path: Path) -> Data:
    """A fricctl run result: t, u, p = position state, v = velocity state; the plant's mass."""
    from fricctl.io.runfile import read_run

    try:
        rf = read_run(path)
    except FricctlError as exc:
        raise UserError(f"not a CSV file nor a usable fricctl result: {exc}") from None
    plant = rf.config.get("plant", {})
    names = list(rf.state_names)
    if plant.get("kind") == "cartpole":
        pos, vel = "p", "v"
        mass = float(plant.get("M", 0)) + float(plant.get("m", 0))
        note = ("cart-pole run: the moving mass is M + m (the pendulum is treated as locked; "
                "a swinging pendulum adds forces this fit does not model)")
    elif plant.get("kind") == "cartpole_locked":
        pos, vel = "x", "v"
        mass = float(plant.get("M", 0)) + float(plant.get("m", 0))
        note = "cart with the pendulum locked: the moving mass is M + m"
    else:
        pos, vel = "x", "v"
        mass = float(plant.get("mass", 1.0))
        note = None
        if float(plant.get("spring_k", 0.0)) != 0.0:
            raise UserError(f"{path}: plant.spring_k: a block on a spring is not supported (u must be the only "
                            "applied force)")
    if pos not in names or vel not in names or "u" not in rf.signals:
        raise UserError(f"{path}: /timeseries: no {pos!r}/{vel!r} state or no 'u' signal")
    cols = {"t": np.asarray(rf.time, float), "u": np.asarray(rf.signals["u"], float),
            "p": np.asarray(rf.state[:, names.index(pos)], float), "v": np.asarray(rf.state[:, names.index(vel)], float)}
    for c, v in cols.items():
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise UserError(f"{path}: /timeseries sample {bad[0]}, column {c!r}: not a finite number "
                            f"(the run's status: {rf.metrics.get('status', '?')})")
    d = Data(path, "series", cols, sha256_of(path), mass=mass, source="run")
    if note:
        d.notes.append(note)
    d.notes.append(f"run file: friction model of the run {plant.get('friction', {}).get('model', '?')!r}")
    return d


def _check_time(d: Data) -> None:
    if d.kind != "series":
        return
    t = d["t"]
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        where = f"row {d.rows[i]}" if d.rows is not None else f"sample {i}"
        raise UserError(f"{d.path}: {where}, column 't': not increasing (t = {t[i]:g} after {t[i - 1]:g})")


def check_mass(mass: float | None, path: Path) -> float:
    if mass is None:
        raise UserError(f"{path}: time series needs the moving mass: give --mass KG (a run file carries it)")
    if not math.isfinite(mass) or mass <= 0:
        raise UserError(f"--mass {mass:g}: the moving mass must be a positive number of kg")
    return float(mass)


__all__ = ["Data", "read_data", "check_mass", "sha256_of", "MAP_COLUMNS", "SERIES_COLUMNS"]
