"""The streamed sweep file: readable mid-run, resumed without re-resolving, full disk / read-only folder."""

from __future__ import annotations

import errno
import subprocess
import sys

import h5py
import numpy as np
import pytest
import yaml

import fricctl.sweep.execute as S
import fricctl.sweep.grid as G
import fricctl.sweep.journal as J
import fricctl.sweep.stream as ST
from fricctl.errors import SweepError, UserError
from fricctl.sweep import Sweep, SweepOptions, load_sweep, load_table, run_sweep

BASE = {
    "plant": {"kind": "cartpole", "friction": {"model": "viscous"}, "initial": {"theta": 0.1}},
    "controller": {"kind": "lqr", "design": {"model": "viscous"}},
    "simulation": {"t_final": 2.0, "dt_save": 0.01},
}
THETAS = [0.05, 0.1, 0.15, 0.2, 0.25, 1.2]  # the last one falls over: a failure row among them


def _sweep(tmp_path, name="st", **extra):
    p = tmp_path / f"{name}.yaml"
    d = {"name": name, "base_config": BASE, "axes": {"plant.initial.theta": THETAS}, **extra}
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return load_sweep(p)


def _same_tables(a, b):
    """Every column equal (wall times aside)."""
    assert list(a.columns) == list(b.columns)
    for c in a.columns:
        if c == "wall_time":
            continue
        if a[c].dtype.kind == "f":
            np.testing.assert_array_equal(a[c].to_numpy(), b[c].to_numpy(), err_msg=c)
        else:
            assert list(a[c]) == list(b[c]), c


def _watch(monkeypatch, read):
    """Call ``read()`` after each chunk (the parent has written it when the generator resumes), as a user
    reading the file would; returns (the real _execute, the list of what was read)."""
    seen = []
    real = S._execute

    def watching(*args):
        for res in real(*args):
            yield res
            seen.append(read())

    monkeypatch.setattr(S, "_execute", watching)
    return real, seen


def test_the_file_is_readable_mid_run_with_pending_rows_marked(tmp_path, monkeypatch):
    sw = _sweep(tmp_path)
    out = tmp_path / "mid.h5"
    real, seen = _watch(monkeypatch, lambda: (load_table(out), Sweep.from_file(out).attrs))
    o = run_sweep(sw, out, SweepOptions(progress=False, chunk=2))
    assert o.complete and len(seen) == 3
    for k, (df, attrs) in enumerate(seen, 1):
        done = df["status"] != "pending"
        assert len(df) == 6 and int(done.sum()) == 2 * k == attrs["n_done"]
        assert not attrs["complete"] or k == 3
        assert df.loc[~done, "ise_position"].isna().all() and not df.loc[~done, "stabilized"].any()
        assert df.loc[done, "ise_position"].notna().all()
        assert attrs["counts"].get("pending", 0) == 6 - 2 * k
    with h5py.File(out, "r") as f:
        assert f.attrs["complete"] and f.attrs["n_done"] == 6
        assert f["table/status"].chunks is not None and f["table/status"].maxshape == (None,)
    # chunk by chunk gives the same file as one chunk of every point
    whole = tmp_path / "whole.h5"
    monkeypatch.setattr(S, "_execute", real)
    run_sweep(sw, whole, SweepOptions(progress=False, chunk=6))
    _same_tables(load_table(out), load_table(whole))
    assert Sweep.from_file(out).study == Sweep.from_file(whole).study


def _broken_after(monkeypatch, n_chunks):
    real = S._execute

    def dying(*args):
        gen = real(*args)
        for _ in range(n_chunks):
            yield next(gen)
        raise RuntimeError("worker lost")

    monkeypatch.setattr(S, "_execute", dying)
    return real


def test_resume_validates_only_the_points_still_to_run(tmp_path, monkeypatch):
    sw = _sweep(tmp_path)
    out = tmp_path / "r.h5"
    real = _broken_after(monkeypatch, 2)
    with pytest.raises(SweepError, match="4 of 6 points are kept"):
        run_sweep(sw, out, SweepOptions(progress=False, chunk=2))
    monkeypatch.setattr(S, "_execute", real)
    calls = []
    real_point = G.point_config
    monkeypatch.setattr(G, "point_config", lambda sweep, i: calls.append(i) or real_point(sweep, i))
    o = run_sweep(sw, out, SweepOptions(progress=False, chunk=2))
    assert o.complete and o.n_kept == 4 and o.n_run == 2
    assert sorted(calls) == [4, 5]  # the finished points were read from the file, not resolved again
    fresh = tmp_path / "fresh.h5"
    run_sweep(sw, fresh, SweepOptions(progress=False, chunk=2))
    _same_tables(load_table(out), load_table(fresh))


def test_a_large_resume_takes_its_keys_and_batch_groups_from_the_file(tmp_path, monkeypatch):
    """More pending points than a grid keeps: nothing is resolved in the parent (the file's keys and batch
    groups are what resolving would give), and the finished table equals a fresh run's."""
    sw = _sweep(tmp_path)
    out = tmp_path / "big.h5"
    real = _broken_after(monkeypatch, 1)
    with pytest.raises(SweepError, match="2 of 6 points are kept"):
        run_sweep(sw, out, SweepOptions(progress=False, chunk=2))
    with h5py.File(out, "r") as f:
        assert f["batch_group"][()].tolist() == [0] * 6  # one structure: one batch group
    monkeypatch.setattr(S, "_execute", real)
    monkeypatch.setattr(S, "KEEP_CONFIGS", 3)
    resolved = []
    real_resolve = S.resolve
    monkeypatch.setattr(S, "resolve", lambda *a, **k: resolved.append(a) or real_resolve(*a, **k))
    o = run_sweep(sw, out, SweepOptions(progress=False, chunk=2))
    assert o.complete and o.n_kept == 2 and o.n_run == 4 and resolved == []
    fresh = tmp_path / "fresh.h5"
    run_sweep(sw, fresh, SweepOptions(progress=False, chunk=2))
    _same_tables(load_table(out), load_table(fresh))


def test_a_full_disk_during_a_file_write_loses_no_finished_point(tmp_path, monkeypatch):
    sw = _sweep(tmp_path)
    out = tmp_path / "full.h5"
    real_append = ST._append
    calls = []

    def append(path, res, seq):
        calls.append(seq)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real_append(path, res, seq)

    monkeypatch.setattr(ST, "_append", append)
    with pytest.raises(SweepError) as ei:
        run_sweep(sw, out, SweepOptions(progress=False, chunk=2))
    msg = str(ei.value)
    assert "\n" not in msg and "No space left on device" in msg and "the 4 finished points are kept" in msg
    jdir = tmp_path / "full.h5.journal"
    assert len(list(jdir.glob("chunk-*.npz"))) == 2 and not list(jdir.glob(".*tmp*"))
    monkeypatch.setattr(ST, "_append", real_append)
    o = run_sweep(sw, out, SweepOptions(progress=False, chunk=2))
    assert o.complete and o.n_kept == 4 and o.n_run == 2  # the chunk the file missed came from the journal


class _FullDisk:
    """A file whose write stores half the bytes, then fails as a full disk does."""

    def __init__(self, path, mode):
        self.fh = open(path, mode)  # noqa: SIM115

    def write(self, data):
        self.fh.write(data[: len(data) // 2])
        raise OSError(errno.ENOSPC, "No space left on device")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.fh.close()


def test_a_full_disk_during_a_journal_write_keeps_the_journal_intact(tmp_path, monkeypatch):
    sw = _sweep(tmp_path)
    out = tmp_path / "fullj.h5"
    n = []

    def fake_open(path, mode="r", *a, **k):
        if "chunk-" in str(path):
            n.append(path)
            if len(n) == 2:
                return _FullDisk(path, mode)
        return open(path, mode, *a, **k)

    monkeypatch.setattr(J, "open", fake_open, raising=False)
    with pytest.raises(SweepError, match="No space left on device.*the 2 finished points are kept"):
        run_sweep(sw, out, SweepOptions(progress=False, chunk=2))
    jdir = tmp_path / "fullj.h5.journal"
    assert len(list(jdir.glob("chunk-*.npz"))) == 1 and not list(jdir.glob(".*tmp*"))  # no half file left
    assert int((load_table(out)["status"] != "pending").sum()) == 2  # the file holds what the journal holds
    monkeypatch.undo()
    o = run_sweep(sw, out, SweepOptions(progress=False, chunk=2))
    assert o.complete and o.n_kept == 2 and o.n_run == 4


def test_a_read_only_output_folder_is_one_line_and_writes_nothing(tmp_path, monkeypatch, cli):
    """Simulated (the tests may run as root, whom file modes do not stop): the lock's creation fails as on
    a read-only file system."""
    import fricctl.io.lock as L

    real = L.os.open

    def ro(path, *a, **k):
        if str(path).endswith(".lock"):
            raise OSError(errno.EROFS, "Read-only file system", str(path))
        return real(path, *a, **k)

    monkeypatch.setattr(L.os, "open", ro)
    with pytest.raises(UserError, match="Read-only file system"):
        run_sweep(_sweep(tmp_path), tmp_path / "ro.h5", SweepOptions(progress=False))
    cfg = tmp_path / "run.yaml"
    cfg.write_text(yaml.safe_dump(BASE))
    r = cli("run", cfg, "-o", tmp_path / "ro_run.h5")
    assert r.rc == 2 and "Read-only file system" in r.err and len(r.err.strip().splitlines()) == 1
    assert not list(tmp_path.glob("ro*.h5*"))


def test_a_second_run_on_the_same_output_is_refused_naming_the_holder(tmp_path, cli):
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        out = tmp_path / "r.h5"
        (tmp_path / "r.h5.lock").write_text(str(holder.pid))
        cfg = tmp_path / "run.yaml"
        cfg.write_text(yaml.safe_dump(BASE))
        r = cli("run", cfg, "-o", out)
        assert r.rc == 2 and f"another fricctl process (pid {holder.pid}) is writing it" in r.err
        assert len(r.err.strip().splitlines()) == 1 and not out.exists()
    finally:
        holder.kill()
        holder.wait()
    r = cli("run", cfg, "-o", out)  # the holder is gone: its lock is stale and taken over
    assert r.rc == 0 and out.exists() and not (tmp_path / "r.h5.lock").exists()


def test_trajectories_stream_row_by_row(tmp_path, monkeypatch):
    sw = _sweep(tmp_path, name="tr")
    out = tmp_path / "tr.h5"

    def read():
        with h5py.File(out, "r") as f:
            return f["table/status"][()], f["trajectories/state"][()]

    real, seen = _watch(monkeypatch, read)
    run_sweep(sw, out, SweepOptions(progress=False, chunk=2, save_trajectories=True, traj_samples=51))
    status, state = seen[0]
    done = np.array([s != b"pending" for s in status])
    assert done.sum() == 2 and state.shape == (6, 51, 4)
    assert np.isnan(state[~done]).all() and np.isfinite(state[done, 0]).all()
    monkeypatch.setattr(S, "_execute", real)
    whole = tmp_path / "trw.h5"
    run_sweep(sw, whole, SweepOptions(progress=False, chunk=6, save_trajectories=True, traj_samples=51))
    with h5py.File(out, "r") as a, h5py.File(whole, "r") as b:
        np.testing.assert_array_equal(a["trajectories/state"][()], b["trajectories/state"][()])
        np.testing.assert_array_equal(a["trajectories/time"][()], b["trajectories/time"][()])


def test_a_metric_column_read_equals_the_rows_metrics(tmp_path):
    """The studies read one metric of many rows as a column (FileRows.metric): the same values, and the
    same default where a row has none (the failed row), as the rows' metrics dicts."""
    sw = _sweep(tmp_path)
    out = tmp_path / "st.h5"
    run_sweep(sw, out, SweepOptions(progress=False))
    rows = ST.FileRows(out)
    idx = [5, 0, 3, 3, 1]
    names = list(rows.cols) + ["no_such_metric"]
    assert {"stabilized", "lc_amplitude"} <= set(names)
    for name in names:
        for default in (None, np.nan, False):
            want = [rows[i]["metrics"].get(name, default) for i in idx]
            got = rows.metric(name, idx, default)
            assert [type(v) for v in got] == [type(v) for v in want], name
            assert all(g == w or (g != g and w != w) for g, w in zip(got, want)), name
    assert rows.metric("stabilized", [5], False) == [False]  # θ0 = 1.2 falls over
