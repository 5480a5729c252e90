"""Sweeps on Dask: the optional extra missing, an unreachable scheduler, a worker killed mid-sweep."""

from __future__ import annotations

import os
import signal
import socket
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import fricctl.sweep.execute as S
from fricctl.sweep import SweepOptions, load_sweep, load_table, run_sweep

BASE = {"plant": {"kind": "cartpole", "friction": {"model": "lugre"}, "initial": {"theta": 0.1}},
        "controller": {"kind": "lqr", "design": {"model": "viscous"}},
        "simulation": {"t_final": 4.0, "dt_save": 0.01}}


def _sweep_file(tmp_path, n=8, name="dk"):
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump({"name": name, "base_config": BASE,
                                 "axes": {"plant.initial.theta": {"linspace": [0.02, 0.2, n]}},
                                 "batch": {"engine": "scipy", "chunk": 1}}, sort_keys=False))
    return p


def test_dask_missing_is_one_line_naming_the_extra(tmp_path, monkeypatch, cli):
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if the extra were not installed
    out = tmp_path / "x.h5"
    r = cli("sweep", _sweep_file(tmp_path), "--dask", "local:1", "-o", out)
    assert r.rc == 2 and len(r.err.strip().splitlines()) == 1
    assert "pip install 'fricctl[dask]'" in r.err and "Traceback" not in r.err
    assert not list(tmp_path.glob("x.h5*"))


@pytest.mark.parametrize("spec", ["local:0", "local:-1", "local-threads:0", "local:abc"])
def test_a_local_cluster_without_workers_is_one_line(spec, tmp_path, cli):
    """local:0 would start a cluster with no worker and wait forever: refused before anything is written."""
    pytest.importorskip("distributed")
    out = tmp_path / "x.h5"
    r = cli("sweep", _sweep_file(tmp_path), "--dask", spec, "-o", out)
    assert r.rc == 2 and len(r.err.strip().splitlines()) == 1, r.err
    assert "N ≥ 1" in r.err and "Traceback" not in r.err
    assert not list(tmp_path.glob("x.h5*"))


def test_an_unreachable_scheduler_fails_within_the_timeout(tmp_path, cli, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(S, "DASK_CONNECT_TIMEOUT", 2.0)  # (10 s by default: the wait is the same code)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "x.h5"
    t0 = time.perf_counter()
    r = cli("sweep", _sweep_file(tmp_path), "--dask", f"tcp://127.0.0.1:{port}", "-o", out)
    took = time.perf_counter() - t0
    assert r.rc == 2 and len(r.err.strip().splitlines()) == 1, r.err
    assert f"no Dask scheduler answered within {S.DASK_CONNECT_TIMEOUT:g} s" in r.err
    assert took < S.DASK_CONNECT_TIMEOUT + 20
    assert not list(tmp_path.glob("x.h5*"))  # nothing written


def test_a_worker_killed_mid_sweep_loses_and_duplicates_no_point(tmp_path, monkeypatch):
    """LocalCluster with nannies: one worker SIGKILLed after the first chunks; its nanny restarts it, the
    scheduler reruns its lost tasks. Every point is written once; the table equals an undisturbed run's (in
    this process: each point's numbers do not depend on where it runs, and no pool of two more interpreters
    is started for the reference)."""
    distributed = pytest.importorskip("distributed")
    sw = load_sweep(_sweep_file(tmp_path))
    written: list = []
    real = S.stream_chunk
    monkeypatch.setattr(S, "stream_chunk", lambda out, res, seq: (written.extend(res["indices"]),
                                                                  real(out, res, seq))[1])
    out = tmp_path / "dask.h5"
    jdir = Path(f"{out}.journal")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        pids = {a: n.process.pid for a, n in cluster.workers.items()}  # the worker processes under the nannies
        killed = {}

        def killer():
            t0 = time.time()
            while time.time() - t0 < 120 and len(list(jdir.glob("chunk-*.npz"))) < 2:
                time.sleep(0.02)
            killed["done_before"] = len(list(jdir.glob("chunk-*.npz")))
            victim = next(iter(pids.values()))
            os.kill(victim, signal.SIGKILL)
            killed["pid"] = victim

        th = threading.Thread(target=killer)
        th.start()
        o = run_sweep(sw, out, SweepOptions(progress=False, dask=cluster.scheduler_address))
        th.join()
    assert "pid" in killed
    if killed["done_before"] >= 8:
        pytest.skip("the sweep finished before the worker was killed")
    assert o.complete and sorted(written) == list(range(8))  # every point once
    pool = tmp_path / "pool.h5"
    monkeypatch.setattr(S, "stream_chunk", real)
    run_sweep(sw, pool, SweepOptions(progress=False, workers=1))
    ta, tb = load_table(out), load_table(pool)
    assert list(ta["key"]) == list(tb["key"]) and set(ta["status"]) == {"success"}
    assert list(ta["status"]) == list(tb["status"])
    for c in ("ise_position", "ise_angle", "cost", "lc_amplitude", "control_energy"):
        np.testing.assert_allclose(ta[c].astype(float), tb[c].astype(float), rtol=1e-12, equal_nan=True)


def test_a_chunk_computed_by_other_code_is_refused(tmp_path, monkeypatch):
    """A worker with another fricctl (its chunk's code fingerprint differs): one line naming it, nothing of
    that chunk written. (Dask threads in this process, so that the patched fingerprint reaches the worker.)"""
    pytest.importorskip("distributed")
    import fricctl.sweep.worker as W
    from fricctl.errors import SweepError

    p = tmp_path / "fp.yaml"
    p.write_text(yaml.safe_dump({"name": "fp", "base_config": {**BASE, "plant": {**BASE["plant"], "friction": {
        "model": "viscous"}}, "simulation": {"t_final": 1.0, "dt_save": 0.01}},
        "axes": {"plant.initial.theta": [0.1, 0.2]}}))
    monkeypatch.setattr(W, "_fingerprint", lambda: "0123456789abcdef")
    out = tmp_path / "fp.h5"
    with pytest.raises(SweepError, match=r"runs other fricctl code \(fingerprint 0123456789abcdef ≠"):
        run_sweep(load_sweep(p), out, SweepOptions(progress=False, dask="local-threads:1"))
    assert set(load_table(out)["status"]) == {"pending"}
