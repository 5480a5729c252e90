"""A fresh sweep on a process pool runs its first chunks while the grid is still resolving
(fricctl.sweep.pipeline): the same table as in one process, nothing written when a late point is invalid."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import fricctl.sweep.execute as S
import fricctl.sweep.pipeline as PL
from fricctl.experiment.config import ConfigError
from fricctl.sweep import SweepOptions, load_sweep, load_table, run_sweep

BASE = {
    "plant": {"kind": "cartpole", "friction": {"model": "viscous"}, "initial": {"theta": 0.1}},
    "controller": {"kind": "lqr", "design": {"model": "viscous"}},
    "simulation": {"t_final": 1.0, "dt_save": 0.01},
}


def _sweep(tmp_path, axes, name="pl"):
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump({"name": name, "base_config": BASE, "axes": axes}, sort_keys=False))
    return load_sweep(p)


def _watch(monkeypatch):
    """Record, for every chunk handed to the pool, how many points had been resolved by then."""
    seen = {"resolved": 0, "at_submit": []}

    class Counting(PL.ResolvedPoints):
        def __iter__(self):
            for item in super().__iter__():
                seen["resolved"] += 1
                yield item

    real = S.LocalPool.submit

    def submit(self, task):
        seen["at_submit"].append((seen["resolved"], len(task["indices"])))
        return real(self, task)

    monkeypatch.setattr(PL, "ResolvedPoints", Counting)
    monkeypatch.setattr(S.LocalPool, "submit", submit)
    return seen


def test_chunks_start_before_the_grid_is_resolved_and_rows_equal_one_process(tmp_path, monkeypatch):
    # two friction models: two batch groups, chunks filling in turn; three θ0 fall over (diverged rows)
    axes = {"plant.initial.theta": [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 1.2, 1.3, 1.4],
            "plant.friction.model": ["viscous", "lugre"]}
    sw = _sweep(tmp_path, axes)
    seen = _watch(monkeypatch)
    pooled, single = tmp_path / "pool.h5", tmp_path / "one.h5"
    o = run_sweep(sw, pooled, SweepOptions(progress=False, workers=2, chunk=2))
    assert o.complete and o.n_run == 18
    first_at, _ = seen["at_submit"][0]
    assert first_at < 18, "the first chunk waited for the whole grid"
    assert sum(n for _, n in seen["at_submit"]) == 18  # every point in exactly one chunk
    run_sweep(sw, single, SweepOptions(progress=False, workers=0, chunk=2))
    a, b = load_table(pooled), load_table(single)
    assert list(a.columns) == list(b.columns) and list(a["key"]) == list(b["key"])
    assert set(a["status"]) >= {"success"}
    for c in (c for c in a.columns if c != "wall_time"):  # every column, bit for bit (NaN where NaN)
        assert np.array_equal(a[c].to_numpy(), b[c].to_numpy(), equal_nan=a[c].dtype.kind == "f"), c


def test_a_rerun_on_an_existing_file_takes_the_ordinary_path(tmp_path, monkeypatch):
    sw = _sweep(tmp_path, {"plant.initial.theta": [0.05, 0.1, 0.15, 0.2]})
    out = tmp_path / "r.h5"
    run_sweep(sw, out, SweepOptions(progress=False, workers=2, chunk=1))
    seen = _watch(monkeypatch)
    o = run_sweep(sw, out, SweepOptions(progress=False, workers=2, chunk=1))
    assert o.n_kept == 4 and o.n_run == 0 and seen["at_submit"] == []  # kept, nothing resolved point by point


def test_an_invalid_late_point_writes_nothing(tmp_path):
    """Chunks of the first points may already run; the invalid point stops the sweep with its one-line error
    and no result file, journal or lock is left."""
    sw = _sweep(tmp_path, {"plant.M": [0.5, 0.6, 0.7, 0.8, 0.9, -2.0]})
    out = tmp_path / "bad.h5"
    with pytest.raises(ConfigError, match=r"point 5.*plant\.M"):
        run_sweep(sw, out, SweepOptions(progress=False, workers=2, chunk=1))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pl.yaml"]
