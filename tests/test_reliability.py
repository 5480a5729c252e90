"""Reliability (issue 7, parts 3–5): numerical faults, unreadable results, resource bounds.

* A controller that cannot hold the pole, a solver that gives up, a step size that collapses, a NaN
  in the middle of a run, a stick/slip chatter: each ends as a *recorded outcome* — a complete
  run file whose /metrics attrs say ``stabilized = False`` and whose /solver attrs say why — within
  the configured budgets (simulation.max_wall_time, max_events), never a hang or a traceback.
* Result files that are missing, truncated, foreign or of another layout version are refused
  with a ResultFileError naming the file, and ``fricctl report`` says so in one line, exit 2.
* Absurd output sizes are refused up front with the estimated size unless max_samples is raised.
"""

from __future__ import annotations

import shutil
import time

import h5py
import numpy as np
import pytest

from fricctl.sim.scipy_engine import SetValuedFriction, SmoothFriction, SolverOptions, solve
from fricctl.io.store import ResultFileError, open_result


def _cfg(tmp_path, text="name: r\n"):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    return p


def _run(cli, complete_run, tmp_path, *sets, text="name: r\n", budget=None):
    """Run in-process; return (wall seconds, {"metrics", "solver"}) of the written file."""
    cfg = _cfg(tmp_path, text)
    out = tmp_path / "r.h5"
    args = [a for s in sets for a in ("--set", s)]
    t0 = time.perf_counter()
    res = cli("run", cfg, "-o", out, "-q", *args)
    wall = time.perf_counter() - t0
    assert res.rc == 0, res.err
    assert "Traceback" not in res.err
    info = complete_run(out)
    if budget is not None:
        assert wall < budget, f"run took {wall:.1f} s, budget {budget} s"
    return wall, info


# ------------------------------------------------------------------------------ numerical faults, via the CLI


@pytest.mark.parametrize(
    "sets, status, why",
    [
        # actuator far too weak to hold the pole
        (["controller.u_max=0.05", "simulation.t_final=3"], "diverged", "theta"),
        # absurd state weight: gains so high the loop goes unstable at once
        (["controller.Q=[1e12, 1e12, 1, 1]", "simulation.t_final=3"], "diverged", "bound"),
        # pole starting far beyond what the linear design can catch
        (["plant.initial.theta=1.2", "simulation.t_final=3"], "diverged", "theta"),
    ],
)
def test_destabilising_controller_is_a_recorded_outcome(sets, status, why, cli, complete_run, tmp_path):
    _, info = _run(cli, complete_run, tmp_path, *sets, budget=30)
    assert info["solver"]["status"] == status
    assert why in info["solver"]["message"]
    assert info["metrics"]["stabilized"] is False or info["metrics"]["stabilized"] == np.False_
    assert info["metrics"]["status"] == status


def test_solver_failing_on_its_first_step_is_a_recorded_outcome(cli, complete_run, tmp_path):
    """A spring end moving at 1e300 m/s: LSODA fails at once (no dense-output segment); the run is
    stored as nonfinite with its initial state, not a traceback (found by the config fuzzer)."""
    text = ("name: r\nplant: {kind: block, spring_k: 2.0, spring_velocity: 1.0e300, friction: {model: lugre}}\n"
            "controller: {kind: none}\nsimulation: {t_final: 1.0}\n")
    _, info = _run(cli, complete_run, tmp_path, text=text, budget=30)
    assert info["solver"]["status"] == "nonfinite"
    assert info["metrics"]["stabilized"] is False or info["metrics"]["stabilized"] == np.False_


def test_grossly_wrong_design_model_is_recorded(cli, complete_run, tmp_path):
    """LQR designed for a cart 100× heavier: the run completes and says it did not stabilise."""
    _, info = _run(cli, complete_run, tmp_path, "controller.design.nominal.M=50", "simulation.t_final=5", budget=30)
    assert not info["metrics"]["stabilized"]
    assert info["solver"]["status"] in ("success", "diverged")


@pytest.mark.parametrize(
    "sets",
    [
        # tiny R: enormous gains, a stiff loop for an explicit solver
        ["controller.R=1e-12", "simulation.t_final=5"],
        # tolerances beyond double precision: the step size collapses
        ["simulation.method=RK23", "simulation.rtol=1e-14", "simulation.atol=1e-300", "simulation.t_final=5"],
        # very stiff bristles integrated with an explicit method
        ["plant.friction.model=lugre", "plant.friction.sigma0=1e9", "simulation.method=RK45", "simulation.t_final=2"],
        # a step size limit that would take hours
        ["simulation.max_step=1e-9", "simulation.t_final=2"],
    ],
)
def test_collapsing_step_size_ends_within_the_wall_time_budget(sets, cli, complete_run, tmp_path):
    wall, info = _run(cli, complete_run, tmp_path, *sets, "simulation.max_wall_time=1.5", budget=20)
    assert info["solver"]["status"] in ("timeout", "failed"), info["solver"]
    assert info["solver"]["message"]
    assert not info["metrics"]["stabilized"]


def test_stick_slip_event_budget_is_recorded(cli, complete_run, tmp_path):
    import fricctl

    src = (fricctl.__path__[0] + "/../configs/benchmarks/stick_slip_exponential.yaml")
    text = open(src).read()
    _, info = _run(cli, complete_run, tmp_path, "simulation.max_events=3", text=text, budget=30)
    assert info["solver"]["status"] == "event_budget"
    assert "3 stick/slip switches" in info["solver"]["message"]


def test_design_without_stabilising_solution_is_one_line(cli, tmp_path):
    cfg = _cfg(tmp_path)
    out = tmp_path / "r.h5"
    res = cli("run", cfg, "-o", out, "--set", "plant.g=1e307", "--set", "plant.M=1e300")
    assert res.rc == 2
    assert res.err.startswith("fricctl: error: ") and res.err.strip().count("\n") == 0
    assert "controller" in res.err and str(cfg) in res.err
    assert not out.exists()


# ------------------------------------------------------------------------------ numerical faults, simulator level


def _smooth(rhs):
    return SmoothFriction(lambda t, x: 0.0), (lambda t, x, F: rhs(t, x))


def test_nan_mid_run_is_nonfinite_with_the_trajectory_so_far():
    fr, rhs = _smooth(lambda t, x: np.array([x[1], -x[0] if t < 0.5 else np.nan]))
    t0 = time.perf_counter()
    r = solve(rhs, [1.0, 0.0], 2.0, fr, vel_index=1, pos_index=0, t_save=np.linspace(0, 2, 201),
                 options=SolverOptions(method="RK45", rtol=1e-6, atol=1e-9))
    assert time.perf_counter() - t0 < 10
    assert r.status == "nonfinite"
    assert "non-finite" in r.message and "t = 0.5" in r.message
    assert r.t.size >= 2 and np.all(np.isfinite(r.x[:-1]))


@pytest.mark.parametrize("method", ["RK45", "DOP853", "LSODA", "Radau"])
def test_finite_time_blow_up_fails_cleanly(method):
    """x' = x², x(0) = 1 blows up at t = 1: the solver gives up or the state turns non-finite."""
    fr, rhs = _smooth(lambda t, x: np.array([x[0] ** 2, 0.0]))
    t0 = time.perf_counter()
    r = solve(rhs, [1.0, 0.0], 2.0, fr, vel_index=1, pos_index=0, t_save=np.linspace(0, 2, 201),
                 options=SolverOptions(method=method, rtol=1e-8, atol=1e-10, max_wall_time=2))
    assert time.perf_counter() - t0 < 20
    assert r.status in ("failed", "nonfinite", "timeout"), (r.status, r.message)
    assert r.message
    assert r.t_end <= 1.0 + 1e-6


def test_exception_in_vector_field_is_recorded():
    def rhs(t, x, F):
        if t > 0.3:
            raise ZeroDivisionError("division by zero in the model")
        return np.array([x[1], -x[0]])

    r = solve(rhs, [1.0, 0.0], 1.0, SmoothFriction(lambda t, x: 0.0), vel_index=1, pos_index=0,
                 options=SolverOptions(method="RK45"))
    assert r.status == "failed" and "ZeroDivisionError" in r.message


def test_wall_time_budget_holds_across_many_short_stick_slip_phases():
    """Regression: the clock was checked only every 200 calls *within* a phase, so a run of many
    short stick/slip phases never timed out (this case ran > 100 s with a 0.5 s budget)."""

    def rhs(t, x, F):
        return np.array([x[1], 2.0 * np.sin(50 * t) - F])

    fr = SetValuedFriction(level=lambda v: 1.0, F_v=0.0, breakaway=1.0)
    t0 = time.perf_counter()
    r = solve(rhs, [0.0, 0.0], 1000.0, fr, vel_index=1, pos_index=0, t_save=np.linspace(0, 1000, 1001),
                 options=SolverOptions(method="RK45", rtol=1e-3, atol=1e-6, max_events=10**9, max_wall_time=0.5))
    wall = time.perf_counter() - t0
    assert r.status == "timeout", (r.status, r.message, wall)
    assert wall < 5.0
    assert r.n_switches > 10


def test_event_budget_stops_zeno_chatter():
    def rhs(t, x, F):
        return np.array([x[1], 2.0 * np.sin(50 * t) - F])

    fr = SetValuedFriction(level=lambda v: 1.0, F_v=0.0, breakaway=1.0)
    r = solve(rhs, [0.0, 0.0], 1000.0, fr, vel_index=1, pos_index=0,
                 options=SolverOptions(method="RK45", rtol=1e-3, atol=1e-6, max_events=25, max_wall_time=30))
    assert r.status == "event_budget" and r.n_switches == 26
    assert "25 stick/slip switches" in r.message


# ------------------------------------------------------------------------------ reading results


@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    from fricctl.cli import main

    d = tmp_path_factory.mktemp("good")
    (d / "g.yaml").write_text("name: good\nsimulation: {t_final: 0.3}\n")
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["run", str(d / "g.yaml"), "-o", str(d / "good.h5"), "-q"]) == 0
    return d / "good.h5"


def _make(kind, good, d):
    p = d / f"{kind}.h5"
    if kind == "missing":
        return p
    if kind == "directory":
        p.mkdir()
    elif kind == "empty":
        p.write_bytes(b"")
    elif kind.startswith("truncated"):
        frac = {"truncated_half": 0.5, "truncated_tail": 0.98, "truncated_head": 0.01}[kind]
        data = good.read_bytes()
        p.write_bytes(data[: int(len(data) * frac)])
    elif kind == "text":
        p.write_text("time,p\n0,0\n")
    elif kind == "png":
        p.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(100))
    elif kind == "foreign_h5":
        with h5py.File(p, "w") as f:
            f["data"] = np.arange(3)
            f.attrs["layout_version"] = "1.0"  # but no fricctl_version: someone else's file
    elif kind.startswith("layout_"):
        shutil.copy(good, p)
        with h5py.File(p, "a") as f:
            f.attrs["layout_version"] = {"layout_2": "2.0", "layout_0": "0.3", "layout_garbage": "x.y"}[kind]
    elif kind == "garbled_superblock":
        data = bytearray(good.read_bytes())
        data[8:64] = bytes(56)
        p.write_bytes(bytes(data))
    return p


BAD_RESULTS = {
    "missing": "file not found",
    "directory": "is a directory",
    "empty": "not a readable HDF5",
    "truncated_half": "truncated",
    "truncated_tail": "truncated",
    "truncated_head": "not a readable HDF5",
    "text": "not a readable HDF5",
    "png": "not a readable HDF5",
    "foreign_h5": "not a fricctl result",
    "layout_2": "layout version 2.0 is incompatible",
    "layout_0": "layout version 0.3 is incompatible",
    "layout_garbage": "incompatible",
    "garbled_superblock": "not a readable HDF5",
}


@pytest.mark.parametrize("kind", sorted(BAD_RESULTS))
def test_open_result_refuses_bad_files(kind, good_run, tmp_path):
    p = _make(kind, good_run, tmp_path)
    with pytest.raises(ResultFileError) as ei:
        open_result(p).close()
    msg = str(ei.value)
    assert str(p) in msg and BAD_RESULTS[kind] in msg, msg
    assert "\n" not in msg


def test_open_result_checks_the_expected_kind(good_run):
    with open_result(good_run, expect="run") as f:
        assert f.attrs["kind"] == "run"
    with pytest.raises(ResultFileError, match="expected 'sweep'"):
        open_result(good_run, expect="sweep")


@pytest.mark.parametrize("kind", sorted(BAD_RESULTS))
def test_report_on_bad_files_is_one_line(kind, good_run, tmp_path, cli):
    from fricctl.cli import _register_optional, app

    _register_optional()
    if "report" not in {c.name or c.callback.__name__ for c in app.registered_commands}:
        pytest.skip("fricctl report not available")
    p = _make(kind, good_run, tmp_path)
    res = cli("report", p, "-o", tmp_path / "rep")
    assert res.rc == 2, (res.out, res.err)
    lines = res.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fricctl: error: "), res.err
    assert str(p) in lines[0] or p.name in lines[0]


def test_report_on_good_file_still_works(good_run, tmp_path, cli):
    from fricctl.cli import _register_optional, app

    _register_optional()
    if "report" not in {c.name or c.callback.__name__ for c in app.registered_commands}:
        pytest.skip("fricctl report not available")
    res = cli("report", good_run, "-o", tmp_path / "rep")
    assert res.rc == 0, res.err


# ------------------------------------------------------------------------------ resource bounds


def test_absurd_output_is_refused_up_front_with_the_size(cli, tmp_path):
    cfg = _cfg(tmp_path, "name: big\nsimulation: {t_final: 1.0e6, dt_save: 1.0e-3}\n")
    out = tmp_path / "big.h5"
    t0 = time.perf_counter()
    res = cli("run", cfg, "-o", out)
    assert time.perf_counter() - t0 < 5
    assert res.rc == 2
    msg = res.err.strip()
    assert msg.count("\n") == 0
    assert "simulation" in msg and "max_samples" in msg and "1e+09 samples" in msg and "GB" in msg, msg
    assert not out.exists()


def test_raising_max_samples_allows_it_explicitly(cli, tmp_path):
    cfg = _cfg(tmp_path, "name: big\nsimulation: {t_final: 1.0e6, dt_save: 1.0e-3}\n")
    assert cli("validate", cfg, "--set", "simulation.max_samples=2000000000").rc == 0


def test_max_samples_has_a_ceiling(cli, tmp_path):
    cfg = _cfg(tmp_path)
    res = cli("validate", cfg, "--set", "simulation.max_samples=10000000000000000")
    assert res.rc == 2 and "simulation.max_samples" in res.err




# ------------------------------------------------------------------------------ stderr stays readable


def test_error_exit_is_one_line_even_when_numpy_warns(tmp_path):
    """As a user sees it (a real process): the overflow warnings of a hopeless design do not
    precede the error line with warning text and source lines."""
    import os
    import subprocess
    import sys

    cfg = _cfg(tmp_path)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    r = subprocess.run([sys.executable, "-m", "fricctl", "run", str(cfg), "-o", str(tmp_path / "r.h5"),
                        "--set", "plant.g=1e307", "--set", "plant.M=1e300"],
                       capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fricctl: error: "), r.stderr


def test_warnings_of_a_successful_run_are_one_line_each(cli, tmp_path):
    cfg = _cfg(tmp_path)
    res = cli("run", cfg, "-o", tmp_path / "r.h5", "-q", "--set", "simulation.method=RK23",
              "--set", "simulation.rtol=1e-14", "--set", "simulation.t_final=0.05")
    assert res.rc == 0
    warn = [ln for ln in res.err.splitlines() if ln.strip()]
    assert warn and all(ln.startswith("fricctl: warning: ") for ln in warn), res.err
    assert any("rtol" in ln for ln in warn)


def test_absurd_sweep_grid_is_refused_up_front(cli, tmp_path):
    import signal

    pytest.importorskip("fricctl.sweep")
    cfg = _cfg(tmp_path, "name: g\nsimulation: {t_final: 0.1}\n")

    class Hung(Exception):
        pass

    def alarm(signum, frame):
        raise Hung

    prev = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(2)
    try:
        res = cli("sweep", cfg, "-o", tmp_path / "g.h5", "-q",
                  "--axis", "plant.initial.theta=linspace(-0.5,0.5,10000)",
                  "--axis", "plant.initial.omega=linspace(-1,1,10000)")
    except Hung:
        pytest.fail("a 1e8-point sweep grid was not refused within 2 s")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, prev)
    assert res.rc == 2 and "1e+08" in res.err.replace("100000000", "1e+08")
    assert res.err.strip().count("\n") == 0 and "max_points" in res.err, res.err
    assert not (tmp_path / "g.h5").exists()


def test_sweep_grid_bound_is_the_users_to_raise(cli, tmp_path):
    pytest.importorskip("fricctl.sweep")
    cfg = _cfg(tmp_path, "name: g\nsimulation: {t_final: 0.05, dt_save: 0.01}\n")
    axis = ["--axis", "plant.initial.theta=[0.1, 0.2, 0.3]"]
    res = cli("sweep", cfg, "-o", tmp_path / "g.h5", "-q", "--max-points", "2", *axis)
    assert res.rc == 2 and "max_points" in res.err, res.err
    assert not (tmp_path / "g.h5").exists()
    assert cli("sweep", cfg, "-o", tmp_path / "g.h5", "-q", "--max-points", "3", *axis).rc == 0


# ------------------------------------------------------------------------------ corrupted result files (fuzzed)

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_SCALE = float(__import__("os").environ.get("FRICCTL_FUZZ_SCALE", "1"))
_CORRUPT = settings(deadline=None, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


#: byte damage as a small description (offset fraction, length, seed) so a failure prints short
damage = st.tuples(
    st.lists(st.tuples(st.floats(0, 1, allow_nan=False), st.integers(1, 256), st.integers(0, 2**32 - 1)),
             min_size=1, max_size=6),
    st.one_of(st.none(), st.floats(0, 1, allow_nan=False)),
)


def corrupt(raw: bytes, spec) -> bytes:
    import random

    edits, cut = spec
    b = bytearray(raw)
    for frac, n, seed in edits:
        off = min(int(frac * len(b)), len(b) - 1)
        b[off:off + n] = random.Random(seed).randbytes(min(n, len(b) - off))
    if cut is not None:
        b = b[: int(cut * len(b))]
    return bytes(b)


COUNTS_CORRUPT = {"opened": 0, "refused": 0}


@settings(_CORRUPT, max_examples=max(1, int(20 * _SCALE)))  # 0.4 s each (a forked metadata walk): 60 with FRICCTL_FUZZ_SCALE=3
@given(spec=damage)
def test_open_result_on_corrupted_bytes_raises_only_result_file_error(spec, good_run, tmp_path_factory):
    """Random byte damage: open_result either opens the file or raises ResultFileError (never a
    bare h5py/KeyError/UnicodeDecodeError from reading the root attributes)."""
    p = tmp_path_factory.mktemp("cor") / "c.h5"
    p.write_bytes(corrupt(good_run.read_bytes(), spec))
    try:
        f = open_result(p)
    except ResultFileError as exc:
        assert str(p) in str(exc) and "\n" not in str(exc)
        COUNTS_CORRUPT["refused"] += 1
        return
    f.close()
    COUNTS_CORRUPT["opened"] += 1


def test_report_on_a_damaged_dataset_is_one_line(good_run, tmp_path, cli):
    p = tmp_path / "c.h5"
    p.write_bytes(corrupt(good_run.read_bytes(), ([(1.0, 1, 0)], None)))  # last byte: inside state's chunk
    res = cli("report", p, "-o", tmp_path / "rep")
    assert res.rc in (0, 2), (res.rc, res.err[-500:])
    if res.rc == 2:
        assert res.err.strip().count("\n") == 0


@pytest.mark.slow
@settings(_CORRUPT, max_examples=max(1, int(20 * _SCALE)))
@given(spec=damage)
def test_report_on_corrupted_bytes_is_rc_0_or_one_line(spec, good_run, tmp_path_factory, cli):
    from fricctl.cli import _register_optional, app

    _register_optional()
    if "report" not in {c.name or c.callback.__name__ for c in app.registered_commands}:
        pytest.skip("fricctl report not available")
    d = tmp_path_factory.mktemp("corr")
    p = d / "c.h5"
    p.write_bytes(corrupt(good_run.read_bytes(), spec))
    res = cli("report", p, "-o", d / "rep")
    assert res.rc in (0, 2), (res.rc, res.err[-2000:])
    assert "Traceback" not in res.err
    if res.rc == 2:
        lines = res.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("fricctl: error: "), res.err


def test_diverged_run_ends_on_the_state_that_crossed_the_bound(cli, tmp_path):
    """Regression: a smooth-friction run that diverged stored the *initial* state as its last sample."""
    cfg = _cfg(tmp_path)
    out = tmp_path / "r.h5"
    assert cli("run", cfg, "-o", out, "-q", "--set", "controller.u_max=0.05", "--set", "simulation.t_final=3").rc == 0
    with h5py.File(out) as f:
        th = f["timeseries/state"][:, 1]
        t = f["timeseries/time"][()]
        t_end = f["solver"].attrs["t_end"]
    assert abs(abs(th[-1]) - 1.5) < 1e-6  # simulation.theta_bound
    assert t[-1] == pytest.approx(t_end) and np.all(np.diff(t) > 0)


@pytest.mark.parametrize("method", ["LSODA", "RK45", "auto"])
def test_nan_in_the_friction_model_is_a_recorded_outcome(method, cli, complete_run, tmp_path):
    """LuGre with g(v) → 0 past the Stribeck velocity (F_c ≈ 0, σ0 huge): ż = v − |v| z / g(v)
    turns non-finite once the cart moves. Recorded as 'nonfinite', promptly. (``auto`` picks Radau for
    these bristles, σ0 = 1e300, docs/solvers.md; its run may instead end at the θ bound first: diverged.)"""
    _, info = _run(cli, complete_run, tmp_path, "plant.friction.model=lugre", "plant.friction.F_c=1e-300",
                   "plant.friction.F_s=1", "plant.friction.v_s=1e-3", "plant.friction.sigma0=1e300",
                   "plant.friction.sigma1=0", f"simulation.method={method}", "simulation.t_final=1",
                   "simulation.max_wall_time=5", budget=30)
    if method == "auto":
        assert info["solver"]["method"] == "Radau" and info["solver"]["status"] in ("nonfinite", "diverged"), info["solver"]
    else:
        assert info["solver"]["status"] == "nonfinite", info["solver"]
        assert "non-finite" in info["solver"]["message"]
    assert not info["metrics"]["stabilized"]


def test_read_attrs_on_damaged_attributes_is_a_result_file_error(good_run, tmp_path, cli):
    """Byte damage inside an attribute heap (found by the fuzz above): a one-line error, not a
    RuntimeError from h5py's attribute iteration."""
    from fricctl.io.store import read_attrs

    p = tmp_path / "c.h5"
    p.write_bytes(corrupt(good_run.read_bytes(), ([(0.8125, 1, 0)], None)))
    try:
        f = open_result(p)
    except ResultFileError:
        return  # refused at the door: fine too
    with f:
        for name in ("metrics", "solver", "controller", "timeseries"):
            if name in f:
                try:
                    read_attrs(f[name])
                except ResultFileError as exc:
                    assert str(p) in str(exc) and "\n" not in str(exc)
    res = cli("report", p, "-o", tmp_path / "rep")
    assert res.rc in (0, 2) and "Traceback" not in res.err
