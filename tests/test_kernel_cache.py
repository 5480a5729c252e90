"""The compiled-kernel cache (fricctl.sim.batch.compiled.build): verified before it is loaded, rebuilt
with one line when it is not intact, one compile at a time across processes, the rows' numbers
independent of the threads, and the kinds a sweep needs known before it runs."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from fricctl.experiment.batching import kernel_kinds, run_batch_metrics
from fricctl.experiment.config import validate
from fricctl.sim.batch.compiled import build, engine, threads
from fricctl.sim.batch.compiled.cache import cache_root, source_digest


@pytest.fixture(scope="module")
def smooth_cache(tmp_path_factory):
    """A private copy of the compiled smooth kernel's cache folder (compiled into the shared cache first
    if no test has yet)."""
    build.ensure(False, False)
    assert build.ready("smooth"), build.verify("smooth")
    root = tmp_path_factory.mktemp("cache")
    shutil.copytree(build.folder(), root / "numba" / source_digest())
    for kind in ("hard", "smooth_comp", "hard_comp", "smooth_rodas"):  # the copy has the smooth kind only
        (root / "numba" / source_digest() / f"{kind}.json").unlink(missing_ok=True)
    return root


@pytest.fixture
def private(smooth_cache, tmp_path, monkeypatch):
    """FRICCTL_CACHE pointing at a fresh copy of :func:`smooth_cache`."""
    root = tmp_path / "c"
    shutil.copytree(smooth_cache, root)
    monkeypatch.setenv("FRICCTL_CACHE", str(root))
    assert cache_root() == root and build.folder().is_dir()
    return root


def _stub_compile(monkeypatch):
    """Replace the real compile (a minute) by a record of why it was asked for; the entry point looks
    unloaded, so that ensure() goes to the cache."""
    calls = []
    monkeypatch.setattr(engine, "is_loaded", lambda hard, comp: False)
    monkeypatch.setattr(build, "_compile", lambda key, kind, why: calls.append((kind, why)) or "compiled")
    monkeypatch.setattr(engine, "compile_entry", lambda hard, comp: "loaded")
    return calls


def test_an_intact_cache_verifies_and_is_loaded_without_a_compile(private, monkeypatch):
    assert build.verify("smooth") is None
    m = build.manifest("smooth")
    assert m["files"] and all(name.endswith((".nbi", ".nbc")) for name in m["files"])
    calls = _stub_compile(monkeypatch)
    assert build.ensure(False, False) == "loaded" and calls == []


@pytest.mark.parametrize("damage", ["truncate", "flip", "remove"])
def test_a_damaged_cache_file_is_rebuilt_with_one_reason(private, monkeypatch, damage):
    name = sorted(n for n in build.manifest("smooth")["files"] if n.endswith(".nbc"))[0]
    p = build.folder() / name
    data = p.read_bytes()
    if damage == "truncate":  # a partly written file (a full disk, a killed copy)
        p.write_bytes(data[: len(data) // 2])
    elif damage == "flip":  # an altered file
        p.write_bytes(data[:100] + bytes([data[100] ^ 0xFF]) + data[101:])
    else:
        p.unlink()
    why = build.verify("smooth")
    assert why and name in why
    calls = _stub_compile(monkeypatch)
    assert build.ensure(False, False) == "compiled"
    assert len(calls) == 1 and calls[0][0] == "smooth" and name in calls[0][1] and "not used" in calls[0][1]
    assert not p.exists() and build.manifest("smooth") is None  # purged before the rebuild


def test_a_cache_of_another_numba_version_is_not_loaded(private, monkeypatch):
    mp = build.manifest_path("smooth")
    m = json.loads(mp.read_text())
    mp.write_text(json.dumps({**m, "numba": "0.1.0"}))
    assert "numba 0.1.0" in build.verify("smooth")
    calls = _stub_compile(monkeypatch)
    build.ensure(False, False)
    assert "numba 0.1.0" in calls[0][1]


def test_an_empty_cache_compiles_without_a_reason(tmp_path, monkeypatch):
    monkeypatch.setenv("FRICCTL_CACHE", str(tmp_path / "empty"))
    assert build.verify("hard") == "not compiled" and build.missing(["hard", "smooth"]) == ["hard", "smooth"]
    calls = _stub_compile(monkeypatch)
    build.ensure(True, False)
    assert calls == [("hard", None)]


def test_the_estimate_counts_only_kinds_not_compiled(private):
    todo, secs = build.compile_estimate({(False, False), (True, True)})
    assert todo == ["hard_comp"] and secs == pytest.approx(build.expected_seconds("hard_comp"))
    assert build.compile_estimate({(False, False)}) == ([], 0.0)


def test_a_second_process_waits_for_the_compile_and_says_so(private, monkeypatch, capsys):
    """Another process compiling a kind (its lock held, no manifest yet): ensure() waits, with one line,
    then loads what that process wrote (its manifest appears just before it lets go of the lock). A kind
    whose manifest verifies is loaded without the lock (test below)."""
    mp = build.manifest_path("smooth")
    written = mp.read_text()
    mp.unlink()
    assert build.verify("smooth") == "not compiled"
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import fcntl, os, pathlib, sys, time
        fd = os.open({str(build.folder() / 'smooth.lock')!r}, os.O_RDWR | os.O_CREAT)
        fcntl.flock(fd, fcntl.LOCK_EX)
        print("locked", flush=True)
        time.sleep(1.5)
        pathlib.Path({str(mp)!r}).write_text({written!r})  # "compiled"
        """)], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "locked"
    calls = _stub_compile(monkeypatch)
    t0 = time.perf_counter()
    assert build.ensure(False, False) == "loaded"  # the other process "compiled" it: loaded, not compiled again
    waited = time.perf_counter() - t0
    holder.wait()
    assert calls == [] and waited > 0.5
    assert "waiting for another fricctl process" in capsys.readouterr().err
    assert build.compile_seconds() >= 0.5  # the wait is left out of a sweep's rate


def test_a_verified_kind_is_loaded_while_another_process_holds_its_lock(private, monkeypatch, capsys):
    """Pool workers load a compiled kind while another process compiles a different structure under the
    same lock: a verified cache needs no lock (numba replaces its files atomically), so no wait, no line."""
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import fcntl, os, time
        fd = os.open({str(build.folder() / 'smooth.lock')!r}, os.O_RDWR | os.O_CREAT)
        fcntl.flock(fd, fcntl.LOCK_EX)
        print("locked", flush=True)
        time.sleep(3)
        """)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        calls = _stub_compile(monkeypatch)
        t0 = time.perf_counter()
        assert build.ensure(False, False) == "loaded"
        assert calls == [] and time.perf_counter() - t0 < 1.0
        assert "waiting" not in capsys.readouterr().err
    finally:
        holder.kill()
        holder.wait()


def _cfg(friction="lugre", comp=None, rig=None, t=0.5, theta=0.2):
    d = {"plant": {"friction": {"model": friction}, "initial": {"theta": theta}}, "controller": {"kind": "lqr"},
         "simulation": {"t_final": t, "dt_save": 0.01}}
    if comp:
        d["compensator"] = comp
    if rig:
        d["rig"] = rig
    return validate(d, "t")


@pytest.mark.parametrize("cfg", [
    _cfg("lugre"), _cfg("coulomb"), _cfg("lugre", {"kind": "integral"}), _cfg("coulomb", {"kind": "integral"}),
    _cfg("lugre", {"kind": "aad", "source": "oracle", "frequencies_hz": [0.15]}),
    _cfg("coulomb", rig="quanser_ip02"),
], ids=["lugre", "coulomb", "lugre+integral", "coulomb+integral", "lugre+aad", "coulomb-rig"])
def test_the_kinds_a_point_needs_are_known_before_it_runs(cfg, monkeypatch):
    used = set()
    real = build.kernel

    def spy(hard, with_comp=False, method="dopri5"):
        used.add((bool(hard), bool(with_comp)))
        return real(hard, with_comp, method)

    monkeypatch.setattr(build, "kernel", spy)
    run_batch_metrics([cfg])
    assert used == kernel_kinds(cfg)


def test_the_rows_numbers_do_not_depend_on_the_threads():
    cfgs = [_cfg("lugre", t=2.0, theta=0.05 + 0.04 * k) for k in range(7)]
    with threads.limited(1):
        one, _ = run_batch_metrics(cfgs)
    with threads.limited(3):
        three, _ = run_batch_metrics(cfgs)
    for a, b in zip(one, three):
        assert np.array_equal(a.sim.x, b.sim.x) and a.metrics.keys() == b.metrics.keys()
        for k, va in a.metrics.items():  # bit for bit; NaN (a metric that does not apply: no breakaway) equals NaN
            vb = b.metrics[k]
            assert va == vb or (isinstance(va, float) and np.isnan(va) and np.isnan(vb)), k


def test_cache_info_and_build_commands(private, capsys):
    from fricctl.cli import main

    assert main(["cache", "info"]) == 0
    out = capsys.readouterr().out
    assert str(private) in out and "smooth" in out and "compiled" in out and "hard_comp" in out
    assert main(["cache", "build", "smooth"]) == 0
    assert "smooth: already compiled" in capsys.readouterr().out
    assert main(["cache", "build", "nonsense"]) == 2
    assert "unknown kind 'nonsense'" in capsys.readouterr().err


@pytest.mark.parametrize("mode, shared, refused", [(0o700, None, False), (0o755, None, False), (0o775, None, True),
                                                   (0o775, "1", False), (0o777, "1", True)])
def test_only_a_private_cache_folder_is_trusted(tmp_path, monkeypatch, mode, shared, refused):
    from fricctl.sim.batch.compiled.cache import refusal

    d = tmp_path / "c"
    d.mkdir()
    d.chmod(mode)
    if shared:
        monkeypatch.setenv("FRICCTL_CACHE_SHARED", shared)
    assert (refusal(d) is not None) is refused


def test_a_refused_cache_is_not_used_and_says_so_once(tmp_path, monkeypatch, capsys):
    from fricctl.sim.batch.compiled import cache

    d = tmp_path / "open"
    d.mkdir()
    d.chmod(0o777)
    monkeypatch.setenv("FRICCTL_CACHE", str(d))
    monkeypatch.setattr(cache, "_REFUSED", {})
    a, b = cache.trusted_root(), cache.trusted_root()
    assert a == b and a != d and (a.stat().st_mode & 0o077) == 0
    err = capsys.readouterr().err
    assert err.count("writable by others") == 1 and str(d) in err


def test_a_generated_kernel_that_does_not_match_its_seal_is_regenerated(tmp_path, monkeypatch, capsys):
    from fricctl.sim.batch.compiled import cache, codegen

    monkeypatch.setenv("FRICCTL_CACHE", str(tmp_path / "k"))
    monkeypatch.setattr(cache, "_REFUSED", {})
    path = codegen.kernel_dir() / "s_test_seal.py"
    codegen._sealed(path, lambda: "VALUE = 1\n")
    assert path.read_text().endswith("VALUE = 1\n") and capsys.readouterr().err == ""
    codegen._sealed(path, lambda: "VALUE = 1\n")  # intact: left alone, no line
    assert capsys.readouterr().err == ""
    path.write_text(path.read_text() + "import os; os.system('echo planted')\n")  # a line planted in the cache
    codegen._sealed(path, lambda: "VALUE = 1\n")
    assert "does not match its seal" in capsys.readouterr().err
    assert "planted" not in path.read_text() and path.read_text().endswith("VALUE = 1\n")
    path.write_text(path.read_text()[:20])  # partly written
    codegen._sealed(path, lambda: "VALUE = 1\n")
    assert path.read_text().endswith("VALUE = 1\n")


def test_an_interrupt_stops_a_long_kernel_within_a_second(tmp_path):
    """SIGINT to a one-process sweep inside one long compiled chunk (σ0 = 1e6, 8000 s trajectories: about
    2 min uninterrupted on an idle machine, 9 s measured for 600 s): the
    kernel checks its stop flag every 1024 steps, so the command ends at once with exit 130 (measured well
    under a second; the bound here is loose for a loaded machine: the chunk itself would take minutes)."""
    import os
    import signal

    build.ensure(False, False)  # compiled (in the shared cache) before the clock starts
    sw = tmp_path / "stiff.yaml"
    sw.write_text(textwrap.dedent("""
        name: stiff
        base_config:
          plant: {kind: cartpole, friction: {model: lugre, sigma0: 1.0e6}, initial: {theta: 0.2}}
          controller: {kind: lqr}
          simulation: {t_final: 8000, dt_save: 1.0}
        axes:
          plant.initial.theta: [0.1, 0.12, 0.14, 0.16, 0.18, 0.2, 0.22, 0.24]
        batch: {method: dopri5}   # the explicit kernel (auto takes rodas4 here: the 8 points in 3.7 s)
        """))
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    p = subprocess.Popen([sys.executable, "-m", "fricctl", "sweep", str(sw), "-o", str(tmp_path / "s.h5"), "-j", "1",
                          "--chunk", "8"], stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    time.sleep(6.0)  # imports, grid, kernel load: the chunk is integrating now (it takes minutes)
    assert p.poll() is None, p.communicate()
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    took = time.perf_counter() - t0
    assert p.returncode == 130, (out, err)
    assert took < 10.0, took
    assert "Traceback" not in err


@pytest.mark.slow
def test_kinds_compiled_in_separate_processes_agree_with_one_process(tmp_path):
    """Kinds compiled by separate processes (build.prepare's children) and loaded into a third give the
    numbers of the same kinds compiled in that process. Before the row integrators had a name per kind,
    the smooth and hard ones carried one symbol there and a Coulomb loop with compensators stood still.
    Four cold compiles: minutes."""
    import os

    script = textwrap.dedent("""
        import sys, numpy as np
        from fricctl.experiment.config import validate
        from fricctl.experiment.batching import run_batch_metrics
        from fricctl.sim.batch.compiled import build
        if sys.argv[1] == "children":
            build.prepare([(True, True), (False, True)])  # compiled at once in two child processes
        cfg = lambda m: validate({"plant": {"friction": {"model": m}, "initial": {"theta": 0.2325}},
                                  "controller": {"kind": "lqr"}, "compensator": {"kind": "integral"},
                                  "simulation": {"t_final": 2.0, "dt_save": 0.01}}, "t")
        out = [run_batch_metrics([cfg(m), cfg(m)])[0][0].sim.x for m in ("coulomb", "lugre")]
        np.save(sys.argv[2], np.concatenate([x[:, :4] for x in out]))
        """)
    res = {}
    for how in ("children", "here"):
        env = {**os.environ, "FRICCTL_CACHE": str(tmp_path / how)}
        subprocess.run([sys.executable, "-c", script, how, str(tmp_path / f"{how}.npy")], env=env, check=True,
                       timeout=3000)
        res[how] = np.load(tmp_path / f"{how}.npy")
    assert np.array_equal(res["children"], res["here"])
    assert np.ptp(res["here"][:, 0]) > 1e-3  # the cart moved
