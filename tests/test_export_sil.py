"""`fricctl export --verify`: the compiled C header closes the sampled loop (software in the loop).

Three short runs on the Quanser IP02 preset (500 Hz, quantised encoders, low-pass velocity, DC motor):
an LQR, a NOC of order 5 and an LQR with the LuGre observer compensator (a state, stepped in C). Each
must track the Python sampled controller to 1e-9 of the state scale; a gain changed by 1e-6 in the
header must fail; without a compiler the check is skipped, never passed.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from fricctl.errors import UserError
from fricctl.experiment.config import load_config
from fricctl.experiment.run import run_experiment
from fricctl.export import load_controller, render
from fricctl.export.ccompile import SKIP_REASON, find_compiler
from fricctl.export.sil import TOLERANCE, SilReport, report_path, verify
from fricctl.io.store import write_run

ROOT = Path(__file__).resolve().parent.parent
RIG = ROOT / "configs" / "rig"
T_FINAL = 0.4  # s: 200 samples at 500 Hz, through the first swing of the pole

CASES = {  # name: (config, overrides)
    "lqr": (RIG / "fig2_lqr_viscous.yaml", [f"simulation.t_final={T_FINAL}"]),
    # from the LQR runs' 0.2325 rad (from the config's 0.4235 rad the cart reaches the IP02's end stop)
    "noc5": (RIG / "fig3_noc_lugre.yaml", [f"simulation.t_final={T_FINAL}", "plant.initial.theta=0.2325"]),
    "observer": (RIG / "lqr_lugre_observer.yaml", [f"simulation.t_final={T_FINAL}"]),
}

needs_cc = pytest.mark.skipif(find_compiler() is None, reason=f"SIL not run: {SKIP_REASON}")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sil")
    return {name: write_run(folder / f"{name}.h5", run_experiment(load_config(cfg, sets)[0]))
            for name, (cfg, sets) in CASES.items()}


@needs_cc
@pytest.mark.parametrize("name", list(CASES))
def test_compiled_controller_tracks_the_python_one(name, runs):
    rep = verify(runs[name])
    assert rep.status == "pass", rep.table()
    assert rep.max_rel <= TOLERANCE and all(s["max_rel"] <= TOLERANCE for s in rep.states)
    assert rep.sample_rate_hz == 500.0 and rep.horizon_s == T_FINAL and rep.n_samples == 200
    assert rep.runs["python"] == rep.runs["c"] and rep.encoders == "exact" and rep.quantisation[0] > 0
    assert rep.reference_vs_stored is None  # unquantised encoders: the reference is not the stored run
    names = [s["name"] for s in rep.states]
    assert names[:4] == ["p", "theta", "v", "omega"]
    if name == "observer":  # the compensator's state is compared too, and it moved
        assert rep.compensator == "lugre_observer" and "lugre_zhat" in names
        assert rep.states[names.index("lugre_zhat")]["scale"] > 1e-4
    assert rep.controller == ("noc order 5" if name == "noc5" else "lqr order 1")


@needs_cc
def test_with_the_runs_encoders_the_observer_loop_is_bit_identical(runs):
    """LQR + LuGre observer: every C operation is numpy's, so even the quantised loop matches exactly, and
    the Python reference is the stored run itself."""
    rep = verify(runs["observer"], encoders="run", floor=True)
    assert rep.status == "pass" and rep.max_rel == 0.0 and rep.command["max_abs"] == 0.0, rep.table()
    assert rep.reference_vs_stored == 0.0 and "as run" in rep.table()
    # the loop's own round-off floor: the Python loop against itself with every command moved by 1 ulp
    assert 0.0 < rep.floor["max_rel"] < TOLERANCE and "round-off floor" in rep.table()


def _perturbed(header: bytes, rel: float = 1e-6) -> bytes:
    """The header with its first coefficient (the gain on p − p_ref) scaled by 1 + rel."""
    text = header.decode()
    m = re.search(r"fricctl_coefficients\[FRICCTL_N_TERMS\] = \{\s*([-0-9.e+]+)", text)
    return (text[:m.start(1)] + f"{float(m.group(1)) * (1 + rel):.17g}" + text[m.end(1):]).encode()


@needs_cc
@pytest.mark.parametrize("name", ["observer"])
def test_a_gain_changed_by_1e6_fails(name, runs):
    rep = verify(runs[name], header=_perturbed(render(load_controller(runs[name]), "c")))
    assert rep.status == "fail" and rep.max_rel > TOLERANCE, rep.table()
    assert "FAIL" in rep.table() and "worst state" in rep.reason


@needs_cc
def test_cli_verify_writes_header_and_report(runs, cli, tmp_path, monkeypatch):
    out = tmp_path / "controller.h"
    r = cli("export", runs["lqr"], "-f", "c", "-o", out, "--verify")
    assert r.rc == 0, r.err
    assert "PASS" in r.out and "omega" in r.out and "500 Hz" in r.out and "-std=c99 -O2 -fPIC -shared" in r.out
    assert out.read_bytes() == render(load_controller(runs["lqr"]), "c")
    doc = json.loads(report_path(out).read_text())
    assert doc["status"] == "pass" and doc["tolerance"] == 1e-9 and doc["compiler"]["path"]
    assert SilReport.load(report_path(out)).passed
    # a failing check exits 1 and keeps both files to look at
    bad = tmp_path / "bad.h"
    from fricctl.export import sil

    orig = sil.verify
    monkeypatch.setattr(sil, "verify", lambda result, header=None, **kw: orig(result, header=_perturbed(header), **kw))
    r = cli("export", runs["lqr"], "-f", "c", "-o", bad, "--verify")
    assert r.rc == 1 and "FAIL" in r.out and bad.exists()
    assert json.loads(report_path(bad).read_text())["status"] == "fail"


def test_no_compiler_is_a_skip_never_a_pass(runs, cli, tmp_path, monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    rep = verify(runs["lqr"])
    assert rep.status == "skipped" and not rep.passed and rep.reason == SKIP_REASON
    assert rep.states == [] and rep.max_rel is None
    out = tmp_path / "c.h"
    r = cli("export", runs["lqr"], "-f", "c", "-o", out, "--verify")
    assert r.rc == 0, r.err
    assert f"SIL verify skipped: {SKIP_REASON}" in r.out and "PASS" not in r.out
    assert json.loads(report_path(out).read_text())["status"] == "skipped"
    with pytest.warns(RuntimeWarning, match="skipped"):
        from fricctl.export import export

        export(runs["lqr"], "c", tmp_path / "api.h", verify=True)


@needs_cc
def test_bad_compiler_or_input_is_one_line_exit_2_and_writes_nothing(runs, cli, tmp_path, monkeypatch,
                                                                    tmp_path_factory):
    cases = [
        (["--verify", "--cc", tmp_path / "no-such-cc"], "no such compiler"),
        (["--verify", "--cc", shutil.which("false") or "/bin/false"], "compiling the exported C failed"),
        (["--cc", "gcc"], "add --verify"),
        (["--verify-floor"], "add --verify"),
        (["--verify", "-f", "json"], "use --format c"),
    ]
    for extra, expected in cases:
        argv = ["export", runs["lqr"], "-f", "c", "-o", tmp_path / "out.h", *extra]
        r = cli(*argv)
        assert r.rc == 2 and r.err.startswith("fricctl: error: ") and r.err.strip().count("\n") == 0, (extra, r.err)
        assert expected in r.err, (expected, r.err)
    cont = write_run(tmp_path_factory.mktemp("cont") / "continuous.h5", run_experiment(load_config(
        ROOT / "configs" / "lqr_lugre.yaml", ["simulation.t_final=0.05"])[0]))
    r = cli("export", cont, "-f", "c", "-o", tmp_path / "out.h", "--verify")
    assert r.rc == 2 and "continuous-time" in r.err and r.err.strip().count("\n") == 0, r.err
    # a header that does not compile: the compiler's first error line
    with pytest.raises(UserError, match=r"compiling the exported C failed: .*error"):
        verify(runs["lqr"], header=b"#error this header is broken\n")
    monkeypatch.setenv("CC", "no-such-compiler-here")
    r = cli("export", runs["lqr"], "-f", "c", "-o", tmp_path / "out.h", "--verify")
    assert r.rc == 2 and "$CC=no-such-compiler-here: no such compiler" in r.err
    assert not any(tmp_path.iterdir())


@needs_cc
def test_api_run_export_verify(runs, tmp_path):
    import fricctl
    from fricctl.export import VerifyFailed

    run = fricctl.load(runs["lqr"])
    out = run.export("c", tmp_path / "lqr.h", verify=True)
    assert out.exists() and SilReport.load(report_path(out)).passed
    with pytest.raises(UserError, match="format='c'"):
        run.export("json", tmp_path / "lqr.json", verify=True)
    assert issubclass(VerifyFailed, UserError)


@needs_cc
def test_the_observer_header_is_strict_c99(runs, tmp_path):
    """The compensator section compiles under -pedantic -Werror and its step equals the Python block's."""
    import subprocess

    from fricctl.api.config import as_config
    from fricctl.experiment.compensate import BUILDERS
    from fricctl.io.runfile import read_run
    from types import SimpleNamespace

    (tmp_path / "controller.h").write_bytes(render(load_controller(runs["observer"]), "c"))
    (tmp_path / "main.c").write_text(r"""
#include <stdio.h>
#include "controller.h"
int main(void)
{
    fricctl_compensator_state s;
    double x[FRICCTL_N_STATES] = {0.01, 0.02, 0.0, 0.0};
    int k;
    fricctl_compensator_init(&s);
    for (k = 0; k < 50; ++k) {
        x[2] = 0.3 * (k % 7 - 3) / 3.0;
        double u_s = fricctl_compensator_step(&s, x);
        printf("%.17g %.17g\n", u_s, s.x[0]);
    }
    return 0;
}
""")
    cc = find_compiler().path
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2", "-o", str(tmp_path / "m"),
                    str(tmp_path / "main.c"), "-lm"], check=True, capture_output=True, cwd=tmp_path)
    got = np.array(subprocess.run([str(tmp_path / "m")], capture_output=True, text=True, check=True).stdout.split(),
                   float).reshape(-1, 2)
    cfg, _ = as_config(read_run(runs["observer"]).config)
    blk = BUILDERS["lugre_observer"](cfg, cfg.compensators[0], None,
                                     SimpleNamespace(design_model=SimpleNamespace(kind="viscous")))
    T, zs, ref = 1.0 / 500.0, blk.initial_state(), []
    for k in range(50):
        xp = np.array([0.01 + cfg.metrics.p_ref, 0.02, 0.3 * (k % 7 - 3) / 3.0, 0.0])
        u = blk.output(0.0, xp, zs)
        zs = zs + T * blk.derivative(0.0, xp, zs, 0.0, np.nan)  # the sampled loop's forward Euler
        ref.append((u, zs[0]))
    np.testing.assert_allclose(got, np.array(ref), rtol=1e-14, atol=1e-18)


def test_report_json_is_strict_and_reads_back(tmp_path):
    rep = SilReport(status="fail", reason="the runs differ in length", result="r.h5", controller="lqr order 1",
                    sample_rate_hz=500.0, horizon_s=1.0,
                    compensator="none", states=[{"name": "p", "unit": "m", "scale": 1.0, "max_abs": float("inf"),
                                                 "max_rel": float("inf")}], max_rel=float("inf"))
    doc = json.loads(rep.to_json(), parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert doc["format"] == "fricctl-sil-report" and doc["max_rel"] is None
    back = SilReport.load(rep.write(tmp_path / "r.sil.json"))
    assert back.status == "fail" and not back.passed and back.states[0]["max_rel"] is None
    assert "inf" in rep.table() and "FAIL" in rep.table()
    (tmp_path / "other.json").write_text('{"status": "pass"}')
    with pytest.raises(UserError, match="not a fricctl verify report"):
        SilReport.load(tmp_path / "other.json")
