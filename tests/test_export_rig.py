"""What the export says of a rig run: the law the sampled motor loop ran, at the rate it ran.

On the IP02 preset the loop limits the motor voltage (rig.motor.V_max) and never clips the force, so
``controller.u_max`` has no effect there (a warning says so). The exported law is therefore the unclipped
one, with the voltage limit stated: before, the header clipped at u_max and, closed in the loop (``--verify``),
diverged where the simulation had stayed up. The exports give the run's sample rate (500 Hz), not
"continuous-time".
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from fricctl.experiment.config import load_config
from fricctl.experiment.config.loading import check_ineffective
from fricctl.experiment.run import run_experiment
from fricctl.export import load_controller, render
from fricctl.export.ccompile import SKIP_REASON, find_compiler
from fricctl.export.sil import verify
from fricctl.io.store import write_run

ROOT = Path(__file__).resolve().parent.parent
CFG = ROOT / "configs" / "rig" / "fig2_lqr_lugre.yaml"
SETS = ["simulation.t_final=0.8", "controller.u_max=2.0"]  # 2 N: the LQR's demand is well above it early on


@pytest.fixture(scope="module")
def rig_run(tmp_path_factory):
    cfg, _ = load_config(CFG, SETS)
    return write_run(tmp_path_factory.mktemp("rig") / "rig.h5", run_experiment(cfg))


def test_u_max_with_the_motor_warns_that_it_has_no_effect():
    cfg, raw = load_config(CFG, SETS)
    found = check_ineffective(cfg, {"controller": {"u_max": 2.0}}, str(CFG))
    assert any("controller.u_max: has no effect with the motor" in w and "10 V" in w for w in found), found
    cfg2, _ = load_config(ROOT / "configs" / "lqr_lugre.yaml", ["controller.u_max=2.0"])  # no motor: it limits
    assert not check_ineffective(cfg2, {"controller": {"u_max": 2.0}}, "x.yaml")


def test_the_exported_law_is_the_simulated_one(rig_run):
    ctrl = load_controller(rig_run)
    assert ctrl.u_max is None and ctrl.design["voltage_limit"] == 10.0 and ctrl.sample_rate_hz == 500.0
    rf_run = run_experiment(load_config(CFG, SETS)[0])
    u_run = rf_run.sim.sampled["u"]  # the law's output at the samples, before the voltage limit
    xh = rf_run.sim.sampled["xhat"]
    x_d = xh - np.array([ctrl.p_ref, 0, 0, 0])
    assert np.abs(u_run).max() > 2.0  # u_max would have clipped it
    assert np.allclose(ctrl.policy(x_d), u_run, rtol=1e-12, atol=1e-12)
    header = render(ctrl, "c").decode()
    assert "#define FRICCTL_SATURATED 0" in header and "|V| <= 10 V" in header and "500 Hz" in header
    doc = json.loads(render(ctrl, "json"))
    assert doc["u_max"] is None and doc["sample_rate_hz"] == 500.0 and "10 V" in doc["saturation"]


@pytest.mark.skipif(find_compiler() is None, reason=f"SIL not run: {SKIP_REASON}")
def test_the_header_closes_the_motor_loop_as_simulated(rig_run):
    rep = verify(rig_run)
    assert rep.status == "pass", rep.table()


def test_mat_export_has_the_rate(rig_run, tmp_path):
    out = tmp_path / "c.mat"
    out.write_bytes(render(load_controller(rig_run), "mat"))
    m = scipy.io.loadmat(out, squeeze_me=True)
    assert float(m["sample_rate_hz"]) == 500.0 and np.size(m["u_max"]) == 0
