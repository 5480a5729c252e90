"""fricctl.io: atomic writes leave the complete file or the old one, never a part; provenance names
the packages that produce the numbers."""

from __future__ import annotations

import subprocess
import sys

import h5py
import pytest

from fricctl.io.atomic import atomic_h5, atomic_write_bytes
from fricctl.io.provenance import package_versions, provenance


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_write_bytes_replaces_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "sub" / "manifest.json"
    atomic_write_bytes(target, b"old")
    atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"new"
    assert sorted(p.name for p in target.parent.iterdir()) == ["manifest.json"]


def test_failed_write_keeps_the_old_file(tmp_path):
    target = tmp_path / "chunk.npz"
    atomic_write_bytes(target, b"complete")
    with pytest.raises(TypeError):
        atomic_write_bytes(target, "not bytes")  # fails inside the write
    assert target.read_bytes() == b"complete"
    assert [p.name for p in tmp_path.iterdir()] == ["chunk.npz"]


def test_failed_h5_write_leaves_nothing(tmp_path):
    target = tmp_path / "run.h5"
    with pytest.raises(RuntimeError):
        with atomic_h5(target) as f:
            f.attrs["x"] = 1
            raise RuntimeError("simulated failure half-way")
    assert list(tmp_path.iterdir()) == []


def test_a_dead_writers_temporary_is_removed(tmp_path):
    target = tmp_path / "run.h5"
    stale = tmp_path / f"run.h5.tmp-{_dead_pid()}"
    stale.write_bytes(b"half a file")
    with atomic_h5(target) as f:
        f.attrs["x"] = 1
    assert not stale.exists()
    with h5py.File(target, "r") as f:
        assert f.attrs["x"] == 1


def test_provenance_names_the_number_producing_packages():
    v = package_versions()
    for name in ("numpy", "scipy", "sympy", "numba"):
        assert name in v, name
    p = provenance("run", "a: 1\n", "x")
    assert p["versions"] == v and len(p["config_sha256"]) == 64
