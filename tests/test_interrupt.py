"""Interruption (issue 7, part 2): ``fricctl run`` (and ``fricctl sweep``) killed as a user would kill it.

Subprocesses get SIGINT, SIGTERM and SIGKILL at random points (seeded) — while computing and while
the HDF5 file is being written (the test watches for the ``<out>.tmp-<pid>`` file and strikes then).
After every cycle, a file under the final name either does not exist or opens with h5py and has the
complete layout. A SIGKILL may leave ``<out>.tmp-<pid>``; the next run removes it. Ctrl-C prints one
line saying what was kept. In-process tests inject KeyboardInterrupt at exact points of the write.

Signals sent during the first ~0.3 s (the interpreter importing typer, before ``main`` runs) are
outside fricctl's control and are not tested; ``fricctl`` handles them from ``main`` on.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest

from fricctl.errors import ResultFileError

N_SOAK = int(os.environ.get("FRICCTL_SOAK_CYCLES", "40"))
CYCLES: dict = {"sigint": 0, "sigterm": 0, "sigkill": 0, "resumed_ok": 0}

RUN_CONFIG = """\
name: intr
plant: {friction: {model: lugre}}
simulation: {t_final: 8, dt_save: 0.0005}
"""


@pytest.fixture(scope="module", autouse=True)
def _report_cycles():
    yield
    if any(CYCLES.values()):
        print("\n[interrupt cycles] " + ", ".join(f"{k}={v}" for k, v in CYCLES.items()))


def _start(args, cwd) -> subprocess.Popen:
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    return subprocess.Popen([sys.executable, "-m", "fricctl", *map(str, args)], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _temps(out: Path) -> list[Path]:
    return sorted(out.parent.glob(out.name + ".tmp-*"))


def _wait_for_temp(proc: subprocess.Popen, out: Path, timeout: float = 60.0) -> bool:
    """Wait until *this* process starts writing (a SIGKILLed predecessor's temp may be there)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if any(t.name.endswith(f".tmp-{proc.pid}") for t in _temps(out)):
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.001)
    return False


def _final_is_absent_or_complete(out: Path, complete_run) -> bool:
    """True if a complete file is there, False if none; AssertionError for anything half-written."""
    if not out.exists():
        return False
    complete_run(out)
    return True


@pytest.fixture
def run_cfg(tmp_path) -> Path:
    p = tmp_path / "intr.yaml"
    p.write_text(RUN_CONFIG)
    return p


def _interrupt_cycle(rng, cfg, out, sig, complete_run, during_write=False):
    proc = _start(["run", cfg, "-o", out, "-q"], cfg.parent)
    if during_write:
        saw = _wait_for_temp(proc, out)
        assert saw or proc.poll() is not None
        time.sleep(rng.uniform(0.0, 0.05))
    else:
        time.sleep(rng.uniform(1.2, 4.0))  # past the interpreter start (typer import, before main)
    if proc.poll() is None:
        proc.send_signal(sig)
    so, se = proc.communicate(timeout=120)
    CYCLES[{signal.SIGINT: "sigint", signal.SIGTERM: "sigterm", signal.SIGKILL: "sigkill"}[sig]] += 1
    assert "Traceback" not in se, se
    if proc.returncode == 0:  # finished before the signal
        assert complete_run(out)
        return "finished"
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
    elif proc.returncode == -sig and not se.strip():
        # the signal landed after main() had returned (interpreter shutdown): the run had finished
        assert complete_run(out)
        return "finished"
    else:
        assert proc.returncode in (130, -signal.SIGINT), (proc.returncode, se)
        lines = se.strip().splitlines()
        assert len(lines) == 1 and "interrupted" in lines[0], se
        assert "nothing was written" in lines[0] or "previous result there is unchanged" in lines[0], se
        mine = [t for t in _temps(out) if t.name.endswith(f".tmp-{proc.pid}")]
        assert not mine, "Ctrl-C/SIGTERM left its temp file"  # (a SIGKILLed predecessor's may remain)
    _final_is_absent_or_complete(out, complete_run)
    return "interrupted"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_while_computing_leaves_nothing(sig, run_cfg, tmp_path, complete_run):
    rng = random.Random(7 + int(sig))
    out = tmp_path / "out" / "r.h5"
    _interrupt_cycle(rng, run_cfg, out, sig, complete_run)
    assert not out.exists() or complete_run(out)


def test_sigint_during_write_leaves_nothing(run_cfg, tmp_path, complete_run):
    out = tmp_path / "r.h5"
    _interrupt_cycle(random.Random(1), run_cfg, out, signal.SIGINT, complete_run, during_write=True)
    assert not _temps(out)


def test_sigkill_during_write_then_rerun(run_cfg, tmp_path, cli, complete_run):
    """SIGKILL mid-write: at most a temp file remains, never a final name; the next run cleans it."""
    out = tmp_path / "r.h5"
    proc = _start(["run", run_cfg, "-o", out, "-q"], tmp_path)
    assert _wait_for_temp(proc, out), "the run never started writing"
    proc.kill()
    proc.communicate(timeout=60)
    CYCLES["sigkill"] += 1
    assert not out.exists() or complete_run(out)
    left = _temps(out)
    # rerun in-process (fast): a complete file appears and the dead writer's temp is gone
    assert cli("run", run_cfg, "-o", out, "-q", "--set", "simulation.t_final=0.5").rc == 0
    complete_run(out)
    assert not _temps(out), f"stale temp files not cleaned: {left}"
    CYCLES["resumed_ok"] += 1


def test_kill_during_overwrite_keeps_previous_result(run_cfg, tmp_path, cli, complete_run):
    """An existing result is replaced atomically: killed mid-write, the old file stays intact."""
    out = tmp_path / "r.h5"
    assert cli("run", run_cfg, "-o", out, "-q", "--set", "simulation.t_final=0.3").rc == 0
    before = out.read_bytes()
    proc = _start(["run", run_cfg, "-o", out, "-q"], tmp_path)
    assert _wait_for_temp(proc, out)
    proc.kill()
    proc.communicate(timeout=60)
    CYCLES["sigkill"] += 1
    # either the old file, byte for byte, or (if the rename won the race) the new one — complete either way
    complete_run(out)
    if out.read_bytes() != before:
        assert not _temps(out)


# ------------------------------------------------------------------------------ in-process, exact points


@pytest.mark.parametrize("at_call", [1, 4, 9])
def test_keyboard_interrupt_inside_write(at_call, tmp_path, monkeypatch, cli, complete_run):
    """Ctrl-C at the n-th dataset of the write: exit 130, one line, no temp, old result untouched."""
    cfg = tmp_path / "c.yaml"
    cfg.write_text("name: k\nsimulation: {t_final: 0.2}\n")
    out = tmp_path / "r.h5"
    assert cli("run", cfg, "-o", out, "-q").rc == 0
    before = out.read_bytes()
    calls = {"n": 0}
    real = h5py.Group.create_dataset

    def flaky(self, *a, **kw):
        calls["n"] += 1
        if calls["n"] == at_call:
            raise KeyboardInterrupt
        return real(self, *a, **kw)

    monkeypatch.setattr(h5py.Group, "create_dataset", flaky)
    res = cli("run", cfg, "-o", out, "-q", "--set", "simulation.t_final=0.3")
    monkeypatch.undo()
    assert res.rc == 130
    assert res.err.strip().count("\n") == 0 and "interrupted" in res.err
    assert "previous result there is unchanged" in res.err and "rerun" in res.err
    assert out.read_bytes() == before
    assert not _temps(out)
    complete_run(out)


def test_write_error_mid_file_leaves_nothing(tmp_path, monkeypatch, cli):
    """A failing disk (OSError in the middle of the write) is one line, exit 2, nothing under the name."""
    cfg = tmp_path / "c.yaml"
    cfg.write_text("name: k\nsimulation: {t_final: 0.2}\n")
    out = tmp_path / "r.h5"
    real = h5py.Group.create_dataset

    def full(self, name, *a, **kw):
        if "friction" in str(name):
            raise OSError(28, "No space left on device")
        return real(self, name, *a, **kw)

    monkeypatch.setattr(h5py.Group, "create_dataset", full)
    res = cli("run", cfg, "-o", out, "-q")
    monkeypatch.undo()
    assert res.rc == 2, res.err
    assert "No space left" in res.err and res.err.strip().count("\n") == 0
    assert not out.exists() and not _temps(out)


def test_stale_temps_of_dead_writers_are_removed(tmp_path, cli, complete_run):
    out = tmp_path / "r.h5"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f"r.h5.tmp-{dead.pid}"
    stale.write_bytes(b"\x89HDF\r\n\x1a\n half")
    alive = tmp_path / f"r.h5.tmp-{os.getppid()}"  # a live process: maybe writing right now
    alive.write_bytes(b"busy")
    other = tmp_path / "other.h5.tmp-999999999"
    other.write_bytes(b"not ours")
    cfg = tmp_path / "c.yaml"
    cfg.write_text("name: k\nsimulation: {t_final: 0.1}\n")
    assert cli("run", cfg, "-o", out, "-q").rc == 0
    complete_run(out)
    assert not stale.exists()
    assert alive.exists() and other.exists()


# ------------------------------------------------------------------------------ soak


@pytest.mark.slow
def test_soak_random_signals(run_cfg, tmp_path, cli, complete_run):
    """Many cycles of random signals at random points, including mid-write; then a clean rerun."""
    rng = random.Random(2026)
    out = tmp_path / "soak" / "r.h5"
    run_cfg.write_text(RUN_CONFIG.replace("t_final: 8", "t_final: 25"))  # long enough that most signals land mid-run
    outcomes = {"finished": 0, "interrupted": 0}
    for i in range(N_SOAK):
        sig = rng.choice([signal.SIGINT, signal.SIGTERM, signal.SIGKILL, signal.SIGKILL])
        outcomes[_interrupt_cycle(rng, run_cfg, out, sig, complete_run, during_write=rng.random() < 0.5)] += 1
    assert cli("run", run_cfg, "-o", out, "-q", "--set", "simulation.t_final=0.5").rc == 0
    complete_run(out)
    assert not _temps(out)
    CYCLES["resumed_ok"] += 1
    print(f"\n[soak] {N_SOAK} cycles: {outcomes}")


# ------------------------------------------------------------------------------ sweeps


SWEEP_BASE = """\
name: sw
plant: {friction: {model: lugre}}
simulation: {t_final: 1, dt_save: 0.01}
"""
#: 24 points of ~0.15 s (quiet machine) to ~0.45 s (loaded), one per chunk: a kill cycle strikes within 0.8 s
#: of this process's first point, so two cycles leave at least half the grid for the resume (was 40 points)
SWEEP_N = 24
SWEEP_ARGS = ["--axis", f"plant.initial.theta=linspace(-0.3,0.3,{SWEEP_N})", "--engine", "scipy", "--chunk", "1",
              "-q"]


def _check_sweep_file(out: Path, n: int):
    """A sweep file under its final name is whole: every column has one row per grid point."""
    from fricctl.io.store import open_result

    with open_result(out, expect="sweep") as f:
        cols = list(f["table"])
        assert {"index", "key", "status"} <= set(cols)
        for c in cols:
            assert f["table"][c].shape[0] == n, (c, f["table"][c].shape)
        status = [s.decode() if isinstance(s, bytes) else str(s) for s in f["table/status"][()]]
        complete = bool(f.attrs["complete"])
    assert not complete or "pending" not in status  # written row by row: complete once the study is in
    return status


def _table(out: Path):
    from fricctl.sweep import load_table

    t = load_table(out).sort_values("index").reset_index(drop=True)
    return t.drop(columns=[c for c in ("wall_time", "engine") if c in t.columns])


@pytest.fixture
def sweep_env(tmp_path):
    base = tmp_path / "swbase.yaml"
    base.write_text(SWEEP_BASE)
    return base


def _assert_same_table(ref, got):
    import numpy as np

    assert len(got) == len(ref) and got["key"].is_unique and got["index"].is_unique
    assert list(got["key"]) == list(ref["key"]), "points differ or are out of order"
    assert list(got.columns) == list(ref.columns)
    for c in ref.columns:
        a, b = ref[c].to_numpy(), got[c].to_numpy()
        if a.dtype.kind in "fc":
            assert np.array_equal(a, b, equal_nan=True), c
        else:
            assert list(a) == list(b), c


def _sweep_kill_resume(base, out, cycles, rng, cli):
    """Interrupt the sweep ``cycles`` times (SIGINT or SIGKILL at random points), then finish it."""
    n_points = SWEEP_N
    for i in range(cycles):
        sig = signal.SIGINT if i % 2 == 0 else signal.SIGKILL
        journal = out.parent / (out.name + ".journal")
        n0 = len(list(journal.glob("chunk-*"))) if journal.exists() else 0
        proc = _start(["sweep", base, "-o", out, *SWEEP_ARGS], base.parent)
        t0 = time.monotonic()  # wait until this process has finished a point, then strike at random
        while proc.poll() is None and time.monotonic() - t0 < 60:
            if journal.exists() and len(list(journal.glob("chunk-*"))) > n0:
                break
            time.sleep(0.01)
        time.sleep(rng.uniform(0.0, 0.8))
        if proc.poll() is None:
            proc.send_signal(sig)
        _, se = proc.communicate(timeout=120)
        CYCLES["sweep_" + ("sigint" if sig == signal.SIGINT else "sigkill")] = CYCLES.get(
            "sweep_" + ("sigint" if sig == signal.SIGINT else "sigkill"), 0) + 1
        assert "Traceback" not in se, se
        if sig == signal.SIGINT and proc.returncode == 130:
            assert "points are kept" in se and "resume with: " in se, se
        if out.exists():
            try:
                _check_sweep_file(out, n_points)
            except (OSError, ResultFileError):
                # the file is written in place chunk by chunk: a SIGKILL in the milliseconds of a chunk
                # write may tear it (SIGINT is held until the write ends); the resume rebuilds it from
                # the journal, losing nothing (checked below)
                assert sig == signal.SIGKILL

    res = cli("sweep", base, "-o", out, *SWEEP_ARGS)
    assert res.rc == 0, res.err
    status = _check_sweep_file(out, n_points)
    assert "pending" not in status
    assert not (out.parent / (out.name + ".journal")).exists(), "journal left after a complete sweep"
    CYCLES["resumed_ok"] += 1


def test_sweep_interrupt_and_resume(sweep_env, tmp_path, cli):
    """SIGINT then SIGKILL mid-sweep; the resumed sweep has every point once and the same table."""
    ref_out = tmp_path / "ref.h5"
    assert cli("sweep", sweep_env, "-o", ref_out, *SWEEP_ARGS).rc == 0
    out = tmp_path / "sw.h5"
    _sweep_kill_resume(sweep_env, out, 2, random.Random(11), cli)
    _assert_same_table(_table(ref_out), _table(out))


@pytest.mark.slow
def test_soak_sweep_interrupts(sweep_env, tmp_path, cli):
    ref_out = tmp_path / "ref.h5"
    assert cli("sweep", sweep_env, "-o", ref_out, *SWEEP_ARGS).rc == 0
    ref = _table(ref_out)
    rng = random.Random(99)
    for k in range(int(os.environ.get("FRICCTL_SOAK_SWEEPS", "4"))):
        out = tmp_path / f"sw{k}.h5"
        _sweep_kill_resume(sweep_env, out, 4, rng, cli)
        _assert_same_table(ref, _table(out))


def test_an_interrupt_swallowed_by_a_callback_is_delivered_again():
    """Ctrl-C / SIGTERM landing in a callback that cannot raise (a finaliser here; numba's compile callbacks in a
    run) is not lost: fricctl's unraisable hook interrupts the main thread again, outside that callback, and
    prints nothing for it; any other unraisable exception still goes to the previous hook."""
    import sys

    from fricctl.cli.app import _redeliver_interrupts

    seen = []

    class Finaliser:
        def __init__(self, exc):
            self.exc = exc

        def __del__(self):
            raise self.exc

    old = sys.unraisablehook
    sys.unraisablehook = _redeliver_interrupts(lambda u: seen.append(u.exc_type))
    try:
        f = Finaliser(ValueError("not an interrupt"))
        del f
        assert seen == [ValueError]
        with pytest.raises(KeyboardInterrupt):
            f = Finaliser(KeyboardInterrupt())
            del f  # swallowed by Python here ...
            t0 = time.time()
            while time.time() - t0 < 5.0:  # ... and raised again within 10 ms, in this loop
                pass
        assert time.time() - t0 < 1.0 and seen == [ValueError]
    finally:
        sys.unraisablehook = old
