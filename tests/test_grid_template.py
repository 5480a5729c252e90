"""A sweep's points validated against the template equal full validations (configs, keys, errors)."""

from __future__ import annotations

import pytest
import yaml

import fricctl.sweep.grid as G
from fricctl.errors import ConfigError
from fricctl.experiment.config import validate
from fricctl.sweep import load_sweep, resolve

BASE = {"plant": {"kind": "cartpole", "friction": {"model": "lugre"}, "initial": {"theta": 0.2}},
        "controller": {"kind": "lqr", "design": {"model": "viscous"}}, "simulation": {"t_final": 2.0}}


def _sweep(tmp_path, axes, **extra):
    p = tmp_path / "g.yaml"
    p.write_text(yaml.safe_dump({"name": "g", "base_config": BASE, "axes": axes, **extra}, sort_keys=False))
    return load_sweep(p)


def _full(sweep, i):
    """Point i validated the way every point was before the template: the whole mapping."""
    return validate(G._point_data(sweep, G.point_values(sweep, i)), "full")


@pytest.mark.parametrize("axes,extra", [
    ({"plant.initial.theta": [-0.3, 0.1, 0.5], "plant.initial.omega": [0, 2]}, {}),
    ({"plant.friction.F_c": [0.2, 0.4], "controller.Q": [[1, 1, 1, 1], [10, 50, 1, 1]]}, {}),
    ({"plant.friction.sigma0": [50, 121]}, {"link": {"controller.design.smoothing.a": "plant.friction.sigma0"}}),
    ({"simulation.t_final": [1, 2], "metrics.tail_fraction": [0.2, 0.3]}, {}),
])
def test_template_points_equal_full_validation(tmp_path, axes, extra, monkeypatch):
    monkeypatch.setattr(G, "CHECK_EVERY", 10**9)  # only the first and last point are checked in full
    sw = _sweep(tmp_path, axes, **extra)
    grid = resolve(sw)
    assert G._resolver(sw).template  # the template was used (not switched off by a disagreement)
    for i in range(grid.n):
        ref = _full(sw, i)
        assert grid.configs[i].model_dump(mode="json") == ref.model_dump(mode="json"), i
        assert grid.keys[i] == G.point_key(ref), i
    assert len(set(grid.keys)) == grid.n


def test_an_invalid_point_gets_the_full_validations_error(tmp_path):
    sw = _sweep(tmp_path, {"plant.initial.theta": [0.1, 0.2, 5.0, 0.3]})  # 5 rad is beyond theta_bound
    with pytest.raises(ConfigError, match=r"point 2 \(plant.initial.theta=5.0\).*theta_bound"):
        resolve(sw)
