"""The compensator benchmark inside ``fricctl reproduce``: run on the --rig choice, coarsened by --quick to
the exact-parameter settings from the largest θ0, each quick point a point of the full benchmark."""

from __future__ import annotations

import numpy as np
import yaml

from fricctl.cli import main
from fricctl.cli.reproduce import _load_sweep_def
from fricctl.report.compensators import compensator_label
from fricctl.sweep import load_table

COMPS = [{"kind": "none"}, {"kind": "lugre_observer", "estimate": {"scale": 0.7}}, {"kind": "lugre_observer"},
         [{"kind": "integral"}, {"kind": "lugre_observer", "estimate": {"scale": 1.3}}],
         [{"kind": "integral"}, {"kind": "lugre_observer"}]]


def _bench(root, rig_axis=True):
    (root / "benchmarks").mkdir(parents=True)
    (root / "paper").mkdir()
    axes = {"plant.friction.model": ["coulomb", "lugre"], "plant.initial.theta": [0.1, 0.2], "compensator": COMPS}
    if rig_axis:
        axes["rig"] = ["ideal", "quanser_ip02"]
    sweep = {"name": "bench", "base_config": {"plant": {"kind": "cartpole", "friction": {"model": "lugre"}},
                                              "controller": {"kind": "lqr", "design": {"model": "viscous"}},
                                              "simulation": {"t_final": 1.0, "dt_save": 0.002}},
             "axes": axes, "study": {"kind": "grid"}}
    (root / "benchmarks" / "bench.yaml").write_text(yaml.safe_dump(sweep, sort_keys=False))
    (root / "benchmarks" / "a_run.yaml").write_text("plant: {kind: block}\n")  # a run config: not a benchmark
    return root / "benchmarks" / "bench.yaml"


def test_quick_keeps_every_compensator_exact_from_the_largest_theta_and_cuts_the_rig(tmp_path):
    path = _bench(tmp_path / "configs")
    sd = _load_sweep_def(path, True, "ideal")
    ax = {a.name: a.values for a in sd.axes}
    assert ax["plant.initial.theta"] == [0.2] and ax["rig"] == ["ideal"]
    assert ax["plant.friction.model"] == ["coulomb", "lugre"]
    # every kind and stack kept, only with exact parameters
    assert [compensator_label(v) for v in ax["compensator"]] == [
        ("none", 1.0), ("lugre_observer", 1.0), ("integral + lugre_observer", 1.0)]
    assert {compensator_label(v)[0] for v in ax["compensator"]} == {compensator_label(v)[0] for v in COMPS}
    full = _load_sweep_def(path, False, "all")
    assert {a.name: len(a.values) for a in full.axes} == {"plant.friction.model": 2, "plant.initial.theta": 2,
                                                          "compensator": 5, "rig": 2}
    assert [a.values for a in _load_sweep_def(path, True, "quanser_ip02").axes if a.name == "rig"] == [["quanser_ip02"]]


def test_a_benchmark_without_a_rig_axis_runs_on_the_ideal_rig_only(tmp_path):
    path = _bench(tmp_path / "configs", rig_axis=False)
    assert _load_sweep_def(path, True, "quanser_ip02") is None
    assert _load_sweep_def(path, True, "ideal") is not None and _load_sweep_def(path, True, "all") is not None


def test_reproduce_runs_the_benchmark_and_its_quick_points_are_full_points(tmp_path, capsys):
    root = tmp_path / "configs"
    _bench(root)
    q, f = tmp_path / "q", tmp_path / "f"
    assert main(["reproduce", "--configs", str(root), "-o", str(q), "--quick"]) == 0
    text = capsys.readouterr().out
    assert "benchmark_bench: 6 points" in text and "Compensator ranking, bench: rig ideal, friction lugre" in text
    md = (q / "report.md").read_text()
    assert "### bench: rig ideal, friction coulomb" in md and "pareto_bench.png" in md and "bench_grid.png" in md
    assert "exact parameters only" in md
    dq = load_table(q / "sweeps" / "benchmark_bench.h5")
    assert len(dq) == 6 and set(dq["plant.initial.theta"]) == {0.2}
    assert main(["reproduce", "--configs", str(root), "-o", str(f), "--only", "benchmark"]) == 0
    capsys.readouterr()
    df = load_table(f / "sweeps" / "benchmark_bench.h5")
    assert len(df) == 2 * 2 * 5 and set(df["rig"]) == {"ideal"}
    # the same point (key) gives the same numbers in the quick and the full benchmark
    m = dq.merge(df, on="key", suffixes=("_q", "_f"))
    assert len(m) == 6
    for col in ("residual", "lc_amplitude", "steady_state_error", "control_energy"):
        np.testing.assert_array_equal(m[f"{col}_q"].to_numpy(float), m[f"{col}_f"].to_numpy(float))
