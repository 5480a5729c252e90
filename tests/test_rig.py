"""The rig blocks: motor at constant voltage, track end stops in both engines, the rig config and its errors."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import fricctl.physics.friction as fr
from fricctl.cli import main
from fricctl.control.open_loop import OpenLoop
from fricctl.experiment.build import build_problem, design_controller
from fricctl.experiment.config import load_config
from fricctl.physics.plant import CartPoleParams
from fricctl.physics.rig import QUANSER_IP02
from fricctl.sim.batch import run_batch
from fricctl.sim.problem import Bounds, Horizon, Plant, Problem
from fricctl.sim.result import SolverOptions
from fricctl.sim.sampled.driver import run_sampled
from fricctl.sim.sampled.hold import HeldCommand
from fricctl.sim.sampled.motor import held_law, motor_gains
from fricctl.sim.sampled.spec import SampledSpec
from fricctl.sim.scipy_engine import simulate
from fricctl.sim.status import Status

CP = CartPoleParams()
OPT = SolverOptions(method="DOP853", rtol=1e-11, atol=1e-13)


def test_motor_at_constant_voltage_is_a_force_source_with_extra_damping():
    """F = η_g K_g η_m k_t (V r_mp − K_g k_m v)/(R_m r_mp²): at V0 = 3 V a force a V0 and damping b, by hand."""
    m = QUANSER_IP02.motor
    a_hand = m.eta_g * m.K_g * m.eta_m * m.k_t * m.r_mp / (m.R_m * m.r_mp**2)
    b_hand = m.eta_g * m.K_g * m.eta_m * m.k_t * m.K_g * m.k_m / (m.R_m * m.r_mp**2)
    a, b, vmax = motor_gains([m])
    K = held_law(np.array([3.0]), a, b, True)[:, 0]
    x0 = [0.0, 0.05, 0.2, 0.0]
    fp = fr.FrictionParams(model="viscous", F_v=1.0)
    held = Problem(plant=Plant("cartpole", CP, fp, x0), controller=HeldCommand(K=K), horizon=Horizon(1.0, 0.01),
                   solver=OPT)
    source = Problem(plant=Plant("cartpole", CP, fr.FrictionParams(model="viscous", F_v=1.0 + b_hand), x0),
                     controller=OpenLoop("constant", amplitude=a_hand * 3.0), horizon=Horizon(1.0, 0.01), solver=OPT)
    ref = simulate(source)
    assert np.abs(ref.x[-1, 2] - 0.2) > 0.1  # the voltage moves the cart
    for sim in (simulate(held), run_batch([held], rtol=1e-11, atol=1e-13).sim_result(0)):
        assert np.allclose(sim.x, ref.x, rtol=1e-8, atol=1e-9)
    assert vmax[0] == m.V_max


def _coasting(v0, track=0.4, model="none"):
    """No controller, θ = ω = 0, v0: the cart coasts (no friction) and reaches ±track at t = track/|v0|."""
    fp = fr.FrictionParams(model=model)
    return Problem(plant=Plant("cartpole", CP, fp, [0.0, 0.0, v0, 0.0]), controller=None, horizon=Horizon(2.0, 0.01),
                   bounds=Bounds(track=track), solver=OPT)


@pytest.mark.parametrize("v0,side", [(1.0, 1), (-0.5, -1)])
def test_track_end_stop_ends_the_run_with_its_status_time_and_side_in_both_engines(v0, side):
    t_hit = 0.4 / abs(v0)
    runs = {"scipy": simulate(_coasting(v0)), "batch": run_batch([_coasting(v0)], rtol=1e-10, atol=1e-12).sim_result(0)}
    sp = _coasting(v0)
    sp.sampled = SampledSpec(period=0.01)
    runs["sampled scipy"] = run_sampled([sp])[0]
    runs["sampled batch"] = run_sampled([sp], engine="batch", rtol=1e-10, atol=1e-12)[0]
    for name, sim in runs.items():
        assert sim.status is Status.HIT_TRACK_LIMIT, name
        assert sim.info["track_side"] == side, name
        assert sim.t_end == pytest.approx(t_hit, abs=1e-7), name
        assert sim.info["track_time"] == pytest.approx(t_hit, abs=1e-7)
        assert ("right" if side > 0 else "left") in sim.message
        assert not sim.status.is_failure
    # a looser divergence bound than the track is not a track hit, and vice versa
    wide = _coasting(v0)
    wide.bounds = Bounds(position=0.3, track=0.4)
    assert simulate(wide).status is Status.DIVERGED


def _cfg(tmp_path, text, name="c.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_ip02_preset_fills_defaults_and_the_config_overrides_field_by_field(tmp_path):
    p = _cfg(tmp_path, "rig: {preset: quanser_ip02, sampling: {rate_hz: 1000}}\nplant: {M: 1.0}\n"
                       "simulation: {t_final: 1, dt_save: 0.01}\n")
    cfg, _ = load_config(p)
    assert cfg.plant.M == 1.0 and cfg.plant.m == QUANSER_IP02.pole_mass and cfg.plant.friction.F_v == QUANSER_IP02.B_eq
    assert cfg.rig.sampling.rate_hz == 1000
    assert cfg.rig.sensors.resolution_p == pytest.approx(QUANSER_IP02.encoders.cart_resolution)
    assert cfg.rig.track.half_length == QUANSER_IP02.position_limit and cfg.rig.motor.enabled
    pr = build_problem(cfg, None)
    assert pr.sampled.period == 1e-3 and pr.bounds.track == QUANSER_IP02.position_limit
    assert pr.sampled.motor.force_gain == pytest.approx(QUANSER_IP02.motor.force_gain)
    # the ideal rig changes nothing: no sampled side, infinite track
    ideal, _ = load_config(_cfg(tmp_path, "simulation: {t_final: 1, dt_save: 0.01}\n", "i.yaml"))
    pi = build_problem(ideal, None)
    assert pi.sampled is None and pi.bounds.track == np.inf


def test_discretize_zoh_designs_the_discrete_lqr(tmp_path):
    from fricctl.design.lqr import dlqr, zoh

    p = _cfg(tmp_path, "rig: {sampling: {rate_hz: 50, discretize: zoh}}\nsimulation: {t_final: 1, dt_save: 0.01}\n")
    cfg, _ = load_config(p)
    info = design_controller(cfg)
    A, B, Q, R = (info.arrays[k] for k in "ABQR")
    Kd = dlqr(*zoh(A, B, 0.02), Q, R)[0]
    assert np.allclose(info.arrays["K"], Kd, rtol=1e-9)
    assert not np.allclose(info.arrays["K"], info.attrs["continuous_K"], rtol=1e-2)
    assert info.attrs["discretize"] == "zoh"


@pytest.mark.parametrize("text,needle", [
    ("rig: {sampling: {rate_hz: 0}}", "rig.sampling.rate_hz"),
    ("rig: {sampling: {rate_hz: -100}}", "rig.sampling.rate_hz"),
    ("rig: {sampling: {rate_hz: 100}, sensors: {resolution_p: 0}}", "rig.sensors.resolution_p"),
    ("rig: {sampling: {rate_hz: 100}, sensors: {resolution_theta: -0.001}}", "rig.sensors.resolution_theta"),
    ("rig: {sampling: {rate_hz: 100}, track: {half_length: 0}}", "rig.track.half_length"),
    ("rig: {sampling: {rate_hz: 100}, motor: {enabled: true, V_max: -1}}", "rig.motor.V_max"),
    ("rig: {sampling: {rate_hz: 100, delay_samples: 500}}", "rig.sampling.delay_samples"),
    ("rig: {sampling: {rate_hz: 100, discretize: zoh}}\ncontroller: {kind: noc, order: 3}", "NOC"),
    ("rig: {sampling: {rate_hz: 100}, motor: {command: voltage}}", "rig.motor.command"),
    ("rig: quanser_ip03", "rig.preset"),
    ("rig: {sampling: {rate_hz: 30}}", "whole multiples"),
    ("rig: {sensors: {velocity: lowpass}}", "needs a sampled loop"),
])
def test_bad_rig_input_is_one_line_exit_2_and_no_file(tmp_path, capsys, text, needle):
    p = _cfg(tmp_path, text + "\nsimulation: {t_final: 2, dt_save: 0.01}\n")
    out = tmp_path / "r.h5"
    code = main(["run", str(p), "-o", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and str(p) in err and needle in err, err
    assert "Traceback" not in err
    assert not out.exists() and not list(tmp_path.glob("r.h5*"))


def test_sampled_run_stores_measured_signals_and_rig_metrics(tmp_path):
    import h5py

    p = _cfg(tmp_path, yaml.safe_dump({"rig": {"preset": "quanser_ip02", "sensors": {"noise_p": 1e-5, "seed": 4}},
                                       "plant": {"friction": {"model": "coulomb"}, "initial": {"theta": 0.1}},
                                       "simulation": {"t_final": 1.0, "dt_save": 0.01}}))
    out = tmp_path / "r.h5"
    assert main(["run", str(p), "-o", str(out)]) == 0
    with h5py.File(out) as f:
        g = f["timeseries/measured"]
        n = g["time"].shape[0]
        assert n == 500 and g["time"][1] == pytest.approx(0.002)
        assert g["measured"].shape == (n, 2) and g["estimate"].shape == (n, 4)
        assert g.attrs["command_unit"] == "V"
        V = g["command_saturated"][()]
        assert np.abs(V).max() <= QUANSER_IP02.motor.V_max + 1e-12
        m = f["metrics"].attrs
        assert 0 <= m["saturated_fraction"] <= 1 and m["peak_voltage"] <= QUANSER_IP02.motor.V_max + 1e-12
        assert m["est_error_p"] > 0  # quantisation + noise
        cfg_text = f["config"][()].decode()
        assert "preset: quanser_ip02" in cfg_text and "rate_hz: 500.0" in cfg_text
    from fricctl.report.collect import collect
    from fricctl.report.tables import core_rows

    col = collect([out])
    assert col.runs[0].rig == "quanser_ip02, 500 Hz"
    heads, rows = core_rows(col.runs)
    assert rows[0][heads.index("rig")] == "quanser_ip02, 500 Hz"


def test_rig_options_that_change_nothing_are_warned(tmp_path):
    from fricctl.experiment.config.noop import ineffective_options

    raw = {"rig": {"sampling": {"rate_hz": 100}, "sensors": {"cutoff_hz": 20.0}, "motor": {"R_m": 3.0}},
           "simulation": {"t_final": 1, "dt_save": 0.01}}
    cfg, _ = load_config(_cfg(tmp_path, yaml.safe_dump(raw)))
    w = ineffective_options(cfg, raw)
    assert any("rig.sensors.cutoff_hz" in x for x in w) and any("rig.motor.R_m" in x for x in w)
    raw = {"rig": {"preset": "quanser_ip02", "sampling": {"rate_hz": None}, "sensors": {"seed": 3}},
           "simulation": {"t_final": 1, "dt_save": 0.01}}
    cfg, _ = load_config(_cfg(tmp_path, yaml.safe_dump(raw), "p.yaml"))
    assert cfg.rig.preset == "quanser_ip02" and build_problem(cfg, None).sampled is None
    assert any("rig.sensors.seed" in x for x in ineffective_options(cfg, raw))


def test_sweep_point_keys_of_ideal_rig_configs_are_those_without_the_rig_section(tmp_path):
    """The rig section at its default does not enter a sweep point's key (files written before it keep theirs);
    a preset does."""
    import hashlib
    import json

    from fricctl.sweep.grid import point_key

    cfg, _ = load_config(_cfg(tmp_path, "simulation: {t_final: 1, dt_save: 0.01}\n"))
    d = cfg.model_dump(mode="json")
    for k in ("name", "description", "rig"):
        d.pop(k)
    d["simulation"].pop("roundoff_check")  # at its default (auto) it stays out of the key too
    for k in ("elements", "k", "alpha", "C"):  # the GMS fields, at their defaults, stay out of the key too
        d["plant"]["friction"].pop(k)
    assert point_key(cfg) == hashlib.sha256(json.dumps(d, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:32]
    ip, _ = load_config(_cfg(tmp_path, "rig: quanser_ip02\nsimulation: {t_final: 1, dt_save: 0.01}\n", "p.yaml"))
    assert point_key(ip) != point_key(cfg)
