"""Sweeps: grid resolution, hashing, resume after SIGKILL, failure isolation, Dask vs process pool."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from fricctl.errors import ResultFileError
from fricctl.experiment.config import ConfigError
from fricctl.sweep import (
    SweepError,
    SweepOptions,
    load_sweep,
    load_table,
    parse_axis_values,
    point_key,
    resolve,
    run_sweep,
)

BASE = {
    "plant": {"kind": "cartpole", "friction": {"model": "viscous"}, "initial": {"theta": 0.1}},
    "controller": {"kind": "lqr", "design": {"model": "viscous"}},
    "simulation": {"t_final": 2.0, "dt_save": 0.01},
}


@pytest.fixture
def fail_points(monkeypatch):
    """``fail_points(grid, indices)``: those points raise inside the worker (in this process), as a bug would.

    A chunk holding one of them fails on the batched path (and is rerun point by point); the point
    itself then raises on the single-run path.
    """
    import fricctl.sweep.worker as W

    def arm(grid, indices):
        bad = {grid.keys[i] for i in indices}
        real_batch, real_one = W.simulate_batch, W.simulate_one

        def batch(cfgs, opts):
            if any(point_key(c) in bad for c in cfgs):
                raise RuntimeError("injected failure (test)")
            return real_batch(cfgs, opts)

        def one(cfg):
            if point_key(cfg) in bad:
                raise RuntimeError("injected failure (test)")
            return real_one(cfg)

        monkeypatch.setattr(W, "simulate_batch", batch)
        monkeypatch.setattr(W, "simulate_one", one)

    return arm


def write_sweep(tmp_path, axes, name="sw", base=BASE, **extra):
    d = {"name": name, "base_config": base, "axes": axes, **extra}
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


# ------------------------------------------------------------------------- resolution, hashing


def test_axis_forms():
    assert parse_axis_values("linspace(0, 1, 3)", "x") == [0.0, 0.5, 1.0]
    assert parse_axis_values("logspace(0,4,5)", "x") == pytest.approx([1, 10, 100, 1e3, 1e4])
    assert parse_axis_values({"logspace": [0, 2, 3]}, "x") == pytest.approx([1, 10, 100])
    assert parse_axis_values("[lqr, noc]", "x") == ["lqr", "noc"]
    assert parse_axis_values("1,2", "x") == [1, 2]
    assert parse_axis_values({"linspace": [0.5, 1.5, 3], "scale": True}, "x", base_value=0.57) == pytest.approx(
        [0.285, 0.57, 0.855])
    with pytest.raises(SweepError, match="linspace needs"):
        parse_axis_values({"linspace": [0, 1]}, "axes.a")


def test_full_grid_and_zip(tmp_path):
    p = write_sweep(tmp_path, {"plant.initial.theta": [0.1, 0.2, 0.3], "plant.M": [0.5, 0.6],
                               "controller.Q": [[1, 100, 1, 1], [10, 100, 1, 1]]},
                    zip=[["plant.M", "controller.Q"]])
    sw = load_sweep(p)
    assert sw.shape == (3, 2)
    g = resolve(sw)
    assert g.n == 6
    # C order: the last dimension varies fastest; zipped axes move together
    assert [v["plant.initial.theta"] for v in g.values] == [0.1, 0.1, 0.2, 0.2, 0.3, 0.3]
    assert [(v["plant.M"], v["controller.Q"][0]) for v in g.values[:2]] == [(0.5, 1), (0.6, 10)]
    assert g.configs[3].plant.M == 0.6 and g.configs[3].plant.initial.theta == 0.2
    assert len(set(g.keys)) == 6


def test_cli_axes_and_scale(tmp_path):
    base = tmp_path / "base.yaml"
    base.write_text(yaml.safe_dump(BASE))
    sw = load_sweep(base, axes_cli=["plant.initial.theta=linspace(0,0.2,3)"], set_cli=["plant.M=0.6"])
    assert [c.plant.initial.theta for c in resolve(sw).configs] == pytest.approx([0, 0.1, 0.2])
    assert all(c.plant.M == 0.6 for c in resolve(sw).configs)
    p = write_sweep(tmp_path, {"plant.m": {"linspace": [0.5, 1.5, 3], "scale": True}},
                    study={"kind": "robustness"}, name="rob")
    vals = [c.plant.m for c in resolve(load_sweep(p)).configs]
    assert vals == pytest.approx([0.115, 0.23, 0.345])  # base pole mass 0.230 kg scaled by 0.5, 1, 1.5


def test_invalid_point_names_point_and_field(tmp_path):
    p = write_sweep(tmp_path, {"plant.M": [0.5, -1.0]})
    with pytest.raises(ConfigError) as ei:
        resolve(load_sweep(p))
    msg = str(ei.value)
    assert "point 1" in msg and "plant.M" in msg and "\n" not in msg


def test_bad_sweep_definitions(tmp_path):
    with pytest.raises(SweepError, match="zip"):
        load_sweep(write_sweep(tmp_path, {"plant.M": [0.5, 0.6], "plant.m": [0.2]}, zip=[["plant.M", "plant.m"]]))
    with pytest.raises(SweepError, match="study.axis"):
        load_sweep(write_sweep(tmp_path, {"plant.M": [0.5]}, study={"kind": "convergence", "axis": "plant.l"}))
    with pytest.raises(SweepError, match="unknown sweep key"):
        load_sweep(write_sweep(tmp_path, {"plant.M": [0.5]}, axis={}))


def test_point_key_is_hash_of_resolved_config(tmp_path):
    g1 = resolve(load_sweep(write_sweep(tmp_path, {"plant.M": [0.5, 0.6]}, name="a")))
    g2 = resolve(load_sweep(write_sweep(tmp_path, {"plant.M": [0.6, 0.7]}, name="b")))
    assert g1.keys[1] == g2.keys[0]  # same physics, different sweep name and position: same key
    assert g1.keys[0] != g1.keys[1]
    assert g1.key != g2.key
    # explicit defaults do not change the key (it hashes the resolved config)
    c = g1.configs[0]
    from fricctl.experiment.config import validate

    assert point_key(validate({**BASE, "plant": {**BASE["plant"], "M": 0.5, "g": 9.81}})) == point_key(c)


# ------------------------------------------------------------------------- execution, layout


def test_sweep_file_layout_and_failure_isolation(tmp_path, fail_points):
    axes = {"plant.initial.theta": [0.05, 0.1, 0.15, 0.2],
            "controller": [{"kind": "lqr", "design": {"model": "viscous"}}, {"kind": "none"}]}
    sw = load_sweep(write_sweep(tmp_path, axes))
    out = tmp_path / "out.h5"
    fail_points(resolve(sw), [2])
    o = run_sweep(sw, out, SweepOptions(progress=False))
    assert o.complete and o.n_run == 8
    df = load_table(out)
    assert len(df) == 8
    st = dict(zip(df["index"], df["status"]))
    assert st[2] == "error" and "injected failure" in df.loc[df["index"] == 2, "message"].item()
    # the uncontrolled pole falls (a recorded outcome, not an error); the others are fine
    assert all(st[i] == "diverged" for i in (1, 3, 5, 7))
    assert all(st[i] == "success" for i in (0, 4, 6))
    assert df.loc[df["index"] == 0, "stabilized"].item() is np.True_ or bool(df.loc[0, "stabilized"])
    with h5py.File(out, "r") as f:
        assert f.attrs["kind"] == "sweep" and "layout_version" in f.attrs
        assert list(f["axes/plant.initial.theta"][()]) == [0.05, 0.1, 0.15, 0.2]
        assert f["table/ise_position"].shape == (8,)
        assert "config" in f and "sweep_config" in f
        assert bool(f.attrs["complete"])
    # fail-fast stops early and leaves the rest pending
    out2 = tmp_path / "ff.h5"
    fail_points(resolve(sw), [0])
    o2 = run_sweep(sw, out2, SweepOptions(progress=False, fail_fast=True, chunk=1, engine="scipy"))
    assert not o2.complete and o2.n_run < 8 and o2.counts.get("pending", 0) > 0


def test_rows_record_the_integrator_their_result_reports(tmp_path):
    """method / rtol / atol per row come from the run's SimResult.options, not from the sweep's options."""
    import fricctl.sweep.worker as W

    sw = load_sweep(write_sweep(tmp_path, {"plant.initial.theta": [0.05, 0.1]},
                                base={**BASE, "simulation": {**BASE["simulation"], "rtol": 1e-7, "atol": 1e-9}}))
    out = tmp_path / "sp.h5"
    run_sweep(sw, out, SweepOptions(progress=False, engine="scipy"))
    df = load_table(out)
    assert list(df["method"]) == ["DOP853", "DOP853"]  # "auto" resolves to DOP853 without LuGre
    assert list(df["rtol"]) == [1e-7, 1e-7] and list(df["atol"]) == [1e-9, 1e-9]
    out = tmp_path / "bt.h5"
    run_sweep(sw, out, SweepOptions(progress=False, rtol=1e-6, atol=1e-8))
    runs, _ = W.simulate_batch(resolve(sw).configs, {"rtol": 1e-6, "atol": 1e-8})
    df = load_table(out)
    assert list(df["method"]) == [r.sim.options["method"] for r in runs] and df["method"].iloc[0] != ""
    np.testing.assert_array_equal(df["rtol"], [r.sim.options["rtol"] for r in runs])
    np.testing.assert_array_equal(df["atol"], [r.sim.options["atol"] for r in runs])


def test_changed_grid_keeps_matching_points_and_code_change_is_refused(tmp_path, monkeypatch):
    out = tmp_path / "g.h5"
    sw1 = load_sweep(write_sweep(tmp_path, {"plant.initial.theta": [0.05, 0.1]}))
    run_sweep(sw1, out, SweepOptions(progress=False))
    msgs = []
    sw2 = load_sweep(write_sweep(tmp_path, {"plant.initial.theta": [0.05, 0.1, 0.2]}))
    o = run_sweep(sw2, out, SweepOptions(progress=False), echo=msgs.append)
    assert o.n_kept == 2 and o.n_run == 1
    assert any("grid changed" in m for m in msgs)
    import fricctl.sweep.execute as S

    monkeypatch.setattr(S, "code_fingerprint", lambda: "different")
    with pytest.raises(SweepError, match="different code"):
        run_sweep(sw2, out, SweepOptions(progress=False))
    o = run_sweep(sw2, out, SweepOptions(progress=False, force=True))
    assert o.n_kept == 0 and o.n_run == 3


def _cli(args, **kw):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "fricctl", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, **kw)


def _slow_scipy_sweep(tmp_path, name: str, n: int):
    """A sweep of n single-run (scipy) LuGre points of ~0.1-0.5 s each, one per chunk: (file, output, CLI args)."""
    axes = {"plant.initial.theta": {"linspace": [0.02, 0.2, n]}}
    base = {**BASE, "plant": {**BASE["plant"], "friction": {"model": "lugre"}},
            "simulation": {"t_final": 4.0, "dt_save": 0.01}}
    p = write_sweep(tmp_path, axes, base=base, name=name)
    out = tmp_path / f"{name}.h5"
    return p, out, ["sweep", str(p), "-o", str(out), "--engine", "scipy", "--chunk", "1"]


def test_resume_after_sigkill_loses_and_recomputes_nothing(tmp_path):
    p, out, args = _slow_scipy_sweep(tmp_path, "kill", 10)
    proc = _cli(args)
    jdir = Path(str(out) + ".journal")
    t0 = time.time()
    while time.time() - t0 < 120:
        if len(list(jdir.glob("chunk-*.npz"))) >= 3 or proc.poll() is not None:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    n_before = len(list(jdir.glob("chunk-*.npz")))
    assert n_before >= 3, "the sweep ended before it could be killed"
    # the streamed file after the kill: pending rows marked, the journalled chunks in it (all, or all but
    # the one whose file write the kill interrupted). The kill lands right after a journal write, i.e.
    # in the milliseconds of the file's chunk write, which it may tear: the resume then rebuilds the
    # file from the journal, losing nothing.
    try:
        mid = load_table(out)
    except (OSError, ResultFileError):
        mid = None
    if mid is not None:
        assert len(mid) == 10 and n_before - 1 <= int((mid["status"] != "pending").sum()) <= n_before
        assert set(mid["status"]) <= {"success", "pending"}
        assert mid.loc[mid["status"] == "pending", "ise_position"].isna().all()
    if n_before >= 10:
        pytest.skip("sweep finished before SIGKILL")
    # the resume and the rerun in-process (the same CLI, without two more interpreter start-ups): what is
    # tested is what the SIGKILLed process left, and that is on disk
    from conftest import invoke

    r = invoke(*args)
    assert r.rc == 0, r.err
    assert f"resuming: {n_before} of 10 points kept" in r.err
    assert f"({n_before} kept, {10 - n_before} run)" in r.out
    df = load_table(out)
    assert len(df) == 10 and set(df["status"]) == {"success"}
    assert df["key"].nunique() == 10
    assert not jdir.exists()  # journal removed after the complete write
    # rerun of a complete sweep: nothing recomputed; and the values equal a fresh run
    r2 = invoke(*args)
    assert r2.rc == 0 and "(10 kept, 0 run)" in r2.out
    # a fresh run of the first point (kept from the killed process) and the last (run by the resume) gives the
    # same values (a fresh run of all 10 points was ~40 % of this test)
    ends = [float(df["plant.initial.theta"].iloc[0]), float(df["plant.initial.theta"].iloc[-1])]
    doc = yaml.safe_load(p.read_text())
    doc["axes"] = {"plant.initial.theta": ends}
    p2 = tmp_path / "fresh.yaml"
    p2.write_text(yaml.safe_dump(doc, sort_keys=False))
    fresh = tmp_path / "fresh.h5"
    run_sweep(load_sweep(p2), fresh, SweepOptions(progress=False, engine="scipy"))
    got = load_table(fresh)
    assert list(got["plant.initial.theta"]) == ends
    np.testing.assert_allclose(got["ise_position"], df["ise_position"].iloc[[0, -1]], rtol=1e-12)


def test_cli_errors_are_one_line_exit_2(tmp_path):
    base = tmp_path / "base.yaml"
    base.write_text(yaml.safe_dump(BASE))
    r = subprocess.run([sys.executable, "-m", "fricctl", "sweep", str(base), "--axis", "plant.M=linspace(0,1)",
                        "-o", str(tmp_path / "x.h5")], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "plant.M" in r.stderr
    # the same exit path in-process (the subprocess above is the interpreter's view of it)
    from conftest import invoke

    r = invoke("sweep", base, "--axis", "plant.M=[0.5,-2]", "-o", tmp_path / "x.h5")
    assert r.rc == 2 and "point 1" in r.err and "plant.M" in r.err and "Traceback" not in r.err
    assert len(r.err.strip().splitlines()) == 1


def test_dask_local_cluster_matches_process_pool(tmp_path):
    pytest.importorskip("distributed")
    axes = {"plant.initial.theta": [0.05, 0.1, 0.2], "controller.Q": [[10, 100, 1, 1], [1, 50, 1, 1]],
            "plant.friction.model": ["viscous", "coulomb"]}
    sw = load_sweep(write_sweep(tmp_path, axes, name="dk"))
    a, b = tmp_path / "pool.h5", tmp_path / "dask.h5"
    run_sweep(sw, a, SweepOptions(progress=False, workers=2, chunk=2))
    run_sweep(sw, b, SweepOptions(progress=False, dask="local-threads:2", chunk=2))
    ta, tb = load_table(a), load_table(b)
    assert list(ta["key"]) == list(tb["key"]) and list(ta["status"]) == list(tb["status"])
    for c in ("ise_position", "ise_angle", "cost", "lc_amplitude"):
        np.testing.assert_allclose(ta[c].astype(float), tb[c].astype(float), rtol=1e-12, equal_nan=True)


def test_convergence_study_records_deviation_and_slope(tmp_path):
    # ε → 0 of the augmented LuGre design: the trajectory converges to the smallest-ε run
    base = {"plant": {"kind": "cartpole", "friction": {"model": "lugre"}, "initial": {"theta": 0.2}},
            "controller": {"kind": "lqr", "design": {"model": "augmented", "smoothing": {"abs": "sqrt"},
                                                      "z_source": "oracle"}},
            "simulation": {"t_final": 3.0, "dt_save": 0.01}}
    sw = load_sweep(write_sweep(tmp_path, {"controller.design.smoothing.eps": {"logspace": [-8, -4, 5]}},
                                base=base, name="eps", study={"kind": "convergence",
                                                              "axis": "controller.design.smoothing.eps",
                                                              "reference": "min"}))
    out = tmp_path / "eps.h5"
    o = run_sweep(sw, out, SweepOptions(progress=False))
    g = next(iter(o.study["groups"].values()))
    dev = np.array(g["dev_p"])
    assert dev[0] == 0.0 and np.all(dev[1:] > 0)
    assert np.all(np.diff(dev[1:]) > 0)  # larger ε, larger deviation from the ε → 0 limit
    assert g["slope_successive"] > 0.2
    df = load_table(out)
    assert "dev_p" in df and "eps" in df
    assert df["is_reference"].sum() == 1 and bool(df.loc[df["eps"].idxmin(), "is_reference"])
    with h5py.File(out, "r") as f:
        assert f.attrs["sweep_kind"] == "convergence" and f["trajectories/state"].shape[0] == 5


def test_result_file_round_trip_keeps_string_and_bool_metrics(tmp_path):
    """Points kept from an existing file come back with their metrics (str, bool, float)."""
    from fricctl.sweep import _existing_rows, write_sweep as write_file

    g = resolve(load_sweep(write_sweep(tmp_path, {"plant.M": [0.5, 0.6]})))
    rows = {g.keys[0]: {"metrics": {"stabilized": True, "ise_position": 0.25, "note": "x"}, "status": "success",
                        "message": "ok", "engine": "scipy", "wall_time": 1.0, "traj": None}}
    out = tmp_path / "rt.h5"
    write_file(out, g, rows, "fp", {}, save_trajectories=False, complete=False)
    back, attrs = _existing_rows(out, set(g.keys))
    assert list(back) == [g.keys[0]]  # the pending point is not "kept"
    assert back[g.keys[0]]["metrics"] == {"stabilized": True, "ise_position": 0.25, "note": "x"}
    assert attrs["code_fingerprint"] == "fp" and not attrs["complete"]


def test_broken_executor_keeps_done_points_and_reports(tmp_path, monkeypatch):
    """A worker pool that dies mid-sweep: finished chunks kept, one-line SweepError, resume finishes."""
    import fricctl.sweep.execute as S

    sw = load_sweep(write_sweep(tmp_path, {"plant.initial.theta": [0.05, 0.1, 0.15, 0.2]}))
    real = S._execute

    def dying(*args):
        gen = real(*args)
        yield next(gen)
        raise RuntimeError("worker lost")

    monkeypatch.setattr(S, "_execute", dying)
    out = tmp_path / "b.h5"
    with pytest.raises(SweepError, match="worker lost.*1 of 4 points are kept"):
        run_sweep(sw, out, SweepOptions(progress=False, chunk=1))
    monkeypatch.setattr(S, "_execute", real)
    o = run_sweep(sw, out, SweepOptions(progress=False, chunk=1))
    assert o.complete and o.n_kept == 1 and o.n_run == 3


def test_absurd_grid_is_refused_before_resolution(tmp_path):
    p = write_sweep(tmp_path, {"plant.initial.theta": {"linspace": [-0.5, 0.5, 10000]},
                               "plant.initial.omega": {"linspace": [-1, 1, 10000]}})
    t0 = time.perf_counter()
    with pytest.raises(SweepError, match=r"1e\+08 points .*max_points = 200000"):
        load_sweep(p)
    assert time.perf_counter() - t0 < 2.0
    assert load_sweep(p, max_points=10**8).shape == (10000, 10000)  # allowed when asked for (not resolved here)
    with pytest.raises(SweepError, match="at most 1e\\+07 per axis"):
        parse_axis_values("linspace(0, 1, 1e9)", "x")


@pytest.mark.parametrize("text, expect", [
    ("name: s\nbase_config:\n  plant: {M: -1}\naxes:\n  plant.m: [1, 2]\n", "s.yaml:3: base_config.plant.M: "),
    ("name: s\nbase_config: {}\naxes:\n  plant.m: [1, 2]\nstudy:\n  kind: convergance\n",
     "s.yaml:6: study.kind: 'convergance' is not convergence, doa, robustness or grid (did you mean 'convergence'?)"),
    ("name: s\nbase_config: {}\naxis:\n  plant.m: [1, 2]\n", "s.yaml:3: axis: unknown sweep key (did you mean 'axes'?)"),
    ("name: s\nbase_config: {}\naxes:\n  plant.M: [1]\n  plant.m: [1, -2]\n",
     "s.yaml:5: axes: plant.m=-2: plant.m: Input should be greater than 0"),
    ("name: s\nbase_config: {}\naxes:\n  plant.m: [1, 2]\nlink: {plant.M: plant.mm}\n",
     "s.yaml:5: link.plant.M: plant.mm is not an axis (did you mean 'plant.m'?)"),
    ("name: s\nbase_config: {}\naxes:\n  plant.m: [1, 2]\nbatch:\n  chunks: 3\n",
     "s.yaml:6: batch.chunks: unknown key (did you mean 'chunk'?)"),
])
def test_validate_sweep_file_errors_name_the_line(tmp_path, text, expect):
    from conftest import invoke

    (tmp_path / "s.yaml").write_text(text)
    res = invoke("validate", tmp_path / "s.yaml")
    assert res.rc == 2 and expect in res.err, res.err
    assert len(res.err.strip().splitlines()) == 1


def test_dry_run_prints_size_engine_and_estimate_and_runs_nothing(tmp_path):
    from conftest import invoke

    out = tmp_path / "d.h5"
    res = invoke("sweep", "configs/sweeps/robust_mass.yaml", "--dry-run", "-o", out)
    assert res.rc == 0, res.err
    assert all(len(ln) <= 100 for ln in res.out.splitlines())  # wrapped to the width (fricctl.term)
    lines = res.out.strip().replace("\n  ", " ").splitlines()  # the lines as printed before wrapping
    assert lines[0].startswith("sweep robust_mass: 100 points (5 plant.M × 5 plant.m × 2 controller.kind × 2 "
                               "compensator.kind)")
    assert "100 batched with" in lines[1]  # the AAD points too (two batched passes)
    assert "expected time ≈" in lines[2] and "nothing was run" in lines[2]
    assert not list(tmp_path.iterdir())
    res = invoke("sweep", "configs/sweeps/robust_mass.yaml", "--dry-run", "--engine", "scipy", "-o", out)
    assert "100 one by one (scipy)" in res.out


def test_grid_sweep_ends_with_a_summary_table(tmp_path):
    from conftest import invoke

    res = invoke("sweep", "configs/paper/fig1_lqr.yaml", "--axis", "plant.initial.theta=[0.1,0.3]",
                 "--axis", "controller.kind=[lqr,noc]", "--set", "simulation.t_final=1", "-o", tmp_path / "g.h5")
    assert res.rc == 0, res.err
    table = res.out.split("success 4\n", 1)[1].splitlines()
    assert table[0].startswith("points") and "stabilised" in table[0]
    assert "∫u² dt [N² s]" in table[0] and "limit cycle p [m]" in table[0]
    assert table[2].startswith("controller LQR") and " 2/2 " in table[2]
    assert table[3].startswith("controller NOC")


def test_sweep_options_that_change_nothing_warn_and_strict_refuses(tmp_path):
    from conftest import invoke

    p = tmp_path / "s.yaml"
    p.write_text("name: s\nbase_config:\n  controller: {design: {model: viscous}}\n"
                 "axes:\n  controller.design.smoothing.a: [1, 10]\n")
    res = invoke("sweep", p, "--dry-run", "-o", tmp_path / "s.h5")
    assert res.rc == 0 and "warning" in res.err and "controller.design.smoothing: has no effect" in res.err
    res = invoke("validate", p, "--strict")
    assert res.rc == 2 and "[--strict" in res.err


def test_a_second_sweep_on_the_same_output_is_refused_and_the_first_completes(tmp_path, cli):
    """Two `fricctl sweep` on one output: the second gets one line (exit 2) and touches nothing; the first
    finishes with every point. (Before, the second rewrote the first's complete result with pending points.)"""
    _, out, args = _slow_scipy_sweep(tmp_path, "two", 8)
    proc = _cli(args)
    lock = Path(str(out) + ".lock")
    t0 = time.time()
    while time.time() - t0 < 120 and not lock.exists() and proc.poll() is None:
        time.sleep(0.02)
    if proc.poll() is not None:
        pytest.skip("the first sweep ended before the second could start")
    r = cli(*args)
    assert r.rc == 2 and f"another fricctl process (pid {proc.pid}) is writing it" in r.err
    assert len(r.err.strip().splitlines()) == 1
    assert proc.wait(timeout=300) == 0, proc.stderr.read()
    df = load_table(out)
    assert len(df) == 8 and set(df["status"]) == {"success"}
    assert not lock.exists()  # released by the first


def test_engine_numba_named_says_which_points_it_cannot_batch(tmp_path, cli):
    """``--engine numba`` on points the batched engine cannot take (a velocity PI loop): they run on scipy,
    and the sweep says so in one line instead of quietly switching engines."""
    sw = tmp_path / "s.yaml"
    sw.write_text("name: engtest\nbase_config:\n  plant: {kind: cartpole_locked, friction: {model: coulomb}}\n"
                  "  controller: {kind: velocity_pi}\n  simulation: {t_final: 0.3}\naxes:\n  plant.M: [1.0, 1.2]\n")
    r = cli("sweep", sw, "-o", tmp_path / "s.h5", "--engine", "numba")
    assert r.rc == 0, r.err
    assert "note: engine numba: 2 of 2 points cannot be batched" in r.err
    r = cli("sweep", sw, "-o", tmp_path / "t.h5")  # auto: the choice is fricctl's, nothing to say
    assert r.rc == 0 and "cannot be batched" not in r.err
