"""What `fricctl run` says it ran (issue 24): the rig, its sampling rate and the engine, with counters that
are real, and the metrics that apply to the kind of experiment."""

from __future__ import annotations

import re


def _lines(res):
    assert res.rc == 0, res.err
    return res.out


def test_a_rig_run_names_the_rig_the_rate_and_the_engine_without_a_false_nfev(tmp_path, cli):
    out = _lines(cli("run", "configs/rig/fig2_lqr_lugre.yaml", "--set", "simulation.t_final=0.2",
                     "-o", tmp_path / "r.h5"))
    text = " ".join(out.split())  # lines may be wrapped
    assert "rig quanser_ip02: controller sampled at 500 Hz (T = 2 ms, zero-order hold)" in text
    assert "DC motor, |V| ≤ 10 V" in text and "end stops at ±0.407 m" in text and "encoders 22.75 µm" in text
    assert "engine scipy LSODA rtol=1e-08 atol=1e-10 (the plant between samples)" in text
    assert "100 sample intervals" in text
    steps = int(re.search(r"(\d+) steps", text).group(1))
    assert steps > 100  # at least one step per interval: a real counter
    assert "nfev=0" not in text and "function evaluations" not in text  # not counted: not printed as 0


def test_a_continuous_run_says_so_and_counts_its_evaluations(tmp_path, cli):
    out = _lines(cli("run", "configs/lqr_lugre.yaml", "--set", "simulation.t_final=0.5", "-o", tmp_path / "r.h5"))
    text = " ".join(out.split())
    assert "rig ideal: continuous-time control on the exact state, ideal force actuator" in text
    n = int(re.search(r"(\d+) function evaluations", text).group(1))
    import fricctl

    assert n == fricctl.load(tmp_path / "r.h5").solver["nfev"] > 0
    assert "limit cycle p [m]" in text and "stabilized" in text


def test_an_identification_run_prints_motion_metrics_not_stabilisation_ones(tmp_path, cli):
    out = _lines(cli("run", "configs/identify/breakaway_ramp.yaml", "-o", tmp_path / "ramp.h5"))
    for absent in ("stabilized", "limit cycle", "limit-cycle", "∫(p_ref−p)²", "steady-state error", "converged"):
        assert absent not in out, (absent, out)
    for present in ("max |p| [m]", "final position p [m]", "peak |u| [N]", "time stuck"):
        assert present in out, (present, out)
    text = " ".join(out.split())
    assert f"identification experiment, break-away (force ramp): `fricctl identify {tmp_path / 'ramp.h5'}`" in text
