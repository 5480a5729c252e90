"""The cart of the cart-pole with its pendulum locked (plant.kind: cartpole_locked): one body of mass M + m.

Analytic case (a constant force on a Coulomb + viscous contact), the velocity PI staircase on it, and the
round trip through `fricctl identify` from its run file (the mass M + m read from the run's plant)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from test_identify_roundtrip import RT  # the round-trip benchmark's rig model and parameter sets

ROOT = Path(__file__).resolve().parent.parent
CFG = ROOT / "configs" / "identify" / "cart_locked_staircase.yaml"


def test_locked_cart_accelerates_as_one_mass_M_plus_m():
    """u = 1.5 N from rest on F = F_c sign v + F_v v: v(t) = (u − F_c)/F_v (1 − exp(−F_v t/(M + m)))."""
    from fricctl.experiment.config import validate
    from fricctl.experiment.run import run_experiment

    M, m, F_c, F_v, u = 0.7, 0.3, 0.4, 2.0, 1.5
    cfg = validate({"name": "locked", "plant": {"kind": "cartpole_locked", "M": M, "m": m,
                                                "friction": {"model": "coulomb", "F_c": F_c, "F_v": F_v}},
                    "controller": {"kind": "open_loop", "signal": "constant", "amplitude": u},
                    "simulation": {"t_final": 1.0, "dt_save": 0.01}}, "<test>")
    res = run_experiment(cfg)
    assert res.state_names[:2] == ("x", "v")
    v_exact = (u - F_c) / F_v * (1 - np.exp(-F_v * res.sim.t / (M + m)))
    assert np.max(np.abs(res.sim.x[:, 1] - v_exact)) < 1e-6
    v_cart_only = (u - F_c) / F_v * (1 - np.exp(-F_v * res.sim.t / M))
    assert np.max(np.abs(res.sim.x[:, 1] - v_cart_only)) > 0.05  # the pole's mass counts


def test_velocity_pi_is_refused_on_the_swinging_cartpole_and_named_for_the_locked_one(cli, tmp_path):
    swinging = tmp_path / "swinging.yaml"
    swinging.write_text(CFG.read_text().replace("kind: cartpole_locked", "kind: cartpole"))
    r = cli("run", swinging, "-o", tmp_path / "x.h5", "-q")
    assert r.rc == 2 and "cartpole_locked" in r.err and not (tmp_path / "x.h5").exists()
    lqr = tmp_path / "lqr.yaml"
    lqr.write_text(CFG.read_text().split("controller:")[0] + "controller: {kind: lqr}\n")
    r = cli("run", lqr, "-o", tmp_path / "y.h5", "-q")
    assert r.rc == 2 and "cartpole_locked plant takes only" in r.err


@pytest.mark.parametrize("model", ["exponential", "coulomb"])
def test_locked_cart_round_trip_from_the_run_file(model, tmp_path, cli):
    """The staircase on the locked cart (second parameter set) identified from its run file: mass M + m, parameters in bounds."""
    true = {k: RT.SECOND[k] for k in RT._fields(model)}
    out = tmp_path / "cart.h5"
    sets = [f"plant.friction.model={model}", "plant.M=0.703", "plant.m=0.127"] + [
        f"plant.friction.{k}={v}" for k, v in true.items()]
    r = cli("run", CFG, "-o", out, "-q", *sum((["--set", s] for s in sets), []))
    assert r.rc == 0, r.err
    fit = tmp_path / "fit.yaml"
    r = cli("identify", out, "--model", model, "-o", fit)
    assert r.rc == 0, r.err
    assert "pendulum locked" in r.out + r.err
    doc = yaml.safe_load(fit.read_text())
    assert doc["fit"]["data"][0]["mass_kg"] == pytest.approx(0.83, rel=1e-12)
    for k, v in true.items():
        assert abs(doc["plant"]["friction"][k] / v - 1) <= RT.BOUNDS[k], (k, doc["plant"]["friction"][k], v)
