"""Compensators from the command line: bad input is one line, exit 2, no file; the AAD's oscillation warning."""

import pytest

from fricctl.cli import main

BASE = "plant: {friction: {model: lugre}}\ncontroller: {kind: lqr}\nsimulation: {t_final: 3}\n"


def _run(tmp_path, capsys, text, *extra):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(text)
    out = tmp_path / "r.h5"
    code = main(["run", str(cfg), "-o", str(out), *extra])
    cap = capsys.readouterr()
    return code, cap.out, cap.err, out


@pytest.mark.parametrize("comp, needle", [
    ("{kind: coulomb_magic}", "compensator: kind 'coulomb_magic' is not one of"),
    ("[{kind: dither, amplitude: 1}, {kind: nope}]", "compensator.1: kind 'nope'"),
    ("{kind: adaptive_coulomb, gain: -1}", "compensator.gain: Input should be greater than or equal to 0"),
    ("{kind: dither, amplitude: -0.5}", "compensator.amplitude"),
    ("{kind: aad, sigma: -0.1}", "compensator.sigma"),
    ("{kind: lugre_observer, gain: -3}", "compensator.gain"),
    ("{kind: model_feedforward, estimate: {model: maxwell}}", "compensator.estimate.model"),
    ("{kind: model_feedforward, estimate: {scale: -0.3}}", "compensator.estimate.scale"),
    ("[{kind: integral}, {kind: integral}]", "integral is given 2 times"),
    ("[{kind: dither, amplitude: 1}, {kind: dither, amplitude: 2}]", "dither is given 2 times"),
    ("[{kind: model_feedforward}, {kind: lugre_observer}]", "stack at most one of them"),
    ("[{kind: none}, {kind: dither}]", "'none' cannot be stacked"),
])
def test_bad_compensator_is_one_line_exit_2_no_file(tmp_path, capsys, comp, needle):
    code, so, se, out = _run(tmp_path, capsys, BASE + f"compensator: {comp}\n")
    assert code == 2
    assert needle in se and se.count("\n") == 1 and "Traceback" not in se
    assert not out.exists()


def test_integral_with_noc_is_refused(tmp_path, capsys):
    code, _, se, out = _run(tmp_path, capsys, BASE.replace("kind: lqr", "kind: noc") + "compensator: {kind: integral}\n")
    assert code == 2 and "integral needs an lqr controller" in se and not out.exists()


def test_a_stack_runs_and_names_every_block(tmp_path, capsys):
    code, so, se, out = _run(tmp_path, capsys, BASE + "compensator: [{kind: integral}, {kind: lugre_observer}]\n")
    assert code == 0, se
    assert "compensator integral + lugre_observer" in so and out.exists()


#: 20 s: the identification run's tail has settled (2.8e-6 m, no frequency picked); a shorter horizon is no
#: cheaper (at 15 s the tail's 1.4e-4 m still gives three spurious frequencies for the adaptive run)
STRIBECK = ("plant: {friction: {model: exponential}}\ncontroller: {kind: lqr}\ncompensator: {kind: aad}\n"
            "simulation: {t_final: 20}\n")


def test_aad_warns_when_the_identification_run_does_not_oscillate(tmp_path, capsys):
    code, so, se, out = _run(tmp_path, capsys, STRIBECK)
    assert code == 0, se
    assert "warning: AAD: the identification run has no oscillation worth cancelling" in so
    import h5py

    with h5py.File(out) as f:
        assert "no oscillation worth cancelling" in f["aad"].attrs["warning"]


def test_aad_require_oscillation_refuses(tmp_path, capsys):
    code, so, se, out = _run(tmp_path, capsys, STRIBECK, "--set", "compensator.require_oscillation=true")
    assert code == 2 and "compensator.require_oscillation" in se and se.count("\n") == 1
    assert not out.exists()


def test_aad_on_an_oscillating_rig_does_not_warn(tmp_path, capsys):
    code, so, se, out = _run(tmp_path, capsys, "plant: {friction: {model: lugre}}\ncontroller: {kind: lqr}\n"
                             "compensator: {kind: aad, require_oscillation: true}\nsimulation: {t_final: 10}\n")  # LuGre's
    # stick-slip cycle is there from the first seconds: 10 s identify 0.09, 2.89, 4.43 Hz (20 s before)
    assert code == 0, se
    assert "warning" not in so


# ---- anti-windup without a saturation: an option that changes nothing warns (README: --strict makes it an error)

AW = BASE.replace("t_final: 3", "t_final: 1")


def test_anti_windup_without_u_max_warns_and_changes_nothing(tmp_path, capsys):
    import h5py
    import numpy as np

    code, so, se, out = _run(tmp_path, capsys, AW + "compensator: {kind: integral, anti_windup: true}\n")
    assert code == 0, se
    lines = [x for x in se.splitlines() if x]
    assert len(lines) == 1 and "warning" in lines[0] and "compensator.anti_windup: has no effect without " \
        "controller.u_max" in lines[0]
    with h5py.File(out) as f:
        x_on = f["timeseries/state"][()]
    out.rename(tmp_path / "on.h5")
    code, so, se, out = _run(tmp_path, capsys, AW + "compensator: {kind: integral, anti_windup: false}\n")
    assert code == 0 and "anti_windup" not in se
    with h5py.File(out) as f:
        x_off = f["timeseries/state"][()]
    np.testing.assert_array_equal(x_on, x_off)  # nothing saturates: conditional integration never acts


def test_anti_windup_without_u_max_is_an_error_with_strict_and_silent_with_u_max(tmp_path, capsys):
    code, so, se, out = _run(tmp_path, capsys, AW + "compensator: {kind: integral, anti_windup: true}\n", "--strict")
    assert code == 2 and "compensator.anti_windup" in se and se.count("\n") == 1 and not out.exists()
    code, so, se, out = _run(tmp_path, capsys, AW + "compensator: {kind: integral, anti_windup: true}\n",
                             "--set", "controller.u_max=20")
    assert code == 0 and "anti_windup" not in se


# ---- stack members by path: --set and sweep axes

STACK = AW + "compensator: [{kind: integral}, {kind: lugre_observer}]\n"


def test_set_reaches_a_stack_member_by_index(tmp_path, capsys):
    import h5py
    import yaml

    code, so, se, out = _run(tmp_path, capsys, STACK, "--set", "compensator.1.gain=2.5")
    assert code == 0, se
    with h5py.File(out) as f:
        stored = yaml.safe_load(f["config"][()])
    assert stored["compensator"][1]["gain"] == 2.5 and stored["compensator"][1]["kind"] == "lugre_observer"
    assert "gain" not in stored["compensator"][0]  # the integral entry is left alone


@pytest.mark.parametrize("expr, needle", [
    ("compensator.2.gain=1", "--set compensator.2.gain: index 2 is out of range: 'compensator' has 2 entries (0–1)"),
    ("compensator.gain=1", "--set compensator.gain: 'compensator' is a list of 2 entries; give an index 0–1"),
    ("compensator.1.gain=-1", "--set compensator.1.gain: Input should be greater than or equal to 0"),
])
def test_bad_stack_path_is_one_line_exit_2_no_file(tmp_path, capsys, expr, needle):
    code, so, se, out = _run(tmp_path, capsys, STACK, "--set", expr)
    assert code == 2 and needle in se and se.count("\n") == 1 and "Traceback" not in se
    assert not out.exists()


def test_sweep_axis_on_a_stack_member(tmp_path, capsys):
    from fricctl.sweep import load_sweep, resolve

    (tmp_path / "base.yaml").write_text(STACK)
    sw = tmp_path / "s.yaml"
    sw.write_text("name: s\nbase: base.yaml\naxes:\n  compensator.1.gain: [0.0, 4.0]\n")
    grid = resolve(load_sweep(sw))
    assert [c.compensator[1].gain for c in grid.configs] == [0.0, 4.0]
    assert [c.compensator[0].kind for c in grid.configs] == ["integral", "integral"]
    bad = tmp_path / "b.yaml"
    bad.write_text("name: b\nbase: base.yaml\naxes:\n  compensator.3.gain: [0.0, 4.0]\n")
    out = tmp_path / "b.h5"
    code = main(["sweep", str(bad), "-o", str(out), "-q"])
    se = capsys.readouterr().err
    assert code == 2 and "axes.compensator.3.gain: index 3 is out of range" in se and se.count("\n") == 1
    assert not out.exists()
