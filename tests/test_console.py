"""The ``fricctl`` command's quick exit (fricctl.cli.app.console): main's exit code and output, files
complete, the pool's workers gone — what the interpreter's ordinary exit would leave."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import yaml

from fricctl.sweep import load_table


def _fricctl(*args, **kw):
    return subprocess.run([sys.executable, "-m", "fricctl", *args], capture_output=True, text=True, **kw)


def test_output_and_exit_code_survive_the_quick_exit(tmp_path):
    r = _fricctl("--version")
    assert r.returncode == 0 and r.stdout.startswith("fricctl ")
    r = _fricctl("run", str(tmp_path / "missing.yaml"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "missing.yaml" in r.stderr


def test_a_pool_sweep_leaves_a_complete_file_and_no_process(tmp_path):
    spec = tmp_path / "c.yaml"
    spec.write_text(yaml.safe_dump({
        "name": "c", "axes": {"plant.initial.theta": [0.05, 0.1, 0.15, 0.2]},
        "base_config": {"plant": {"kind": "cartpole", "friction": {"model": "viscous"}},
                        "controller": {"kind": "lqr", "design": {"model": "viscous"}},
                        "simulation": {"t_final": 1.0, "dt_save": 0.01}}}))
    out = tmp_path / "c.h5"
    p = subprocess.Popen([sys.executable, "-m", "fricctl", "sweep", str(spec), "-o", str(out), "-j", "2", "-q"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    so, se = p.communicate(timeout=300)
    assert p.returncode == 0, se
    assert so.strip() == str(out)  # -q prints the path: flushed before the exit
    t = load_table(out)
    assert len(t) == 4 and set(t["status"]) == {"success"}

    def group():
        pids = []
        for d in os.listdir("/proc"):
            if d.isdigit():
                try:
                    if os.getpgid(int(d)) == p.pid:
                        pids.append(int(d))
                except OSError:
                    pass
        return pids

    deadline = time.monotonic() + 10
    while group() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert group() == [], "pool workers outlived the command"
