"""Interop (issue 24): a run's controller as a python-control StateSpace, python-control's sign convention for
the LQR gains, and a sweep as an xarray Dataset. The extras are optional: without them the methods stop with
one line naming what to install; with them (pip install 'fricctl[control,xarray]') the results are checked."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import yaml

import fricctl
from fricctl.errors import UserError

SHORT = {"name": "lqr_short", "plant": {"kind": "cartpole", "friction": {"model": "viscous"}, "initial": {"theta": 0.1}},
         "controller": {"kind": "lqr", "design": {"model": "viscous"}}, "simulation": {"t_final": 0.3, "dt_save": 0.01}}


@pytest.fixture(scope="module")
def run():
    return fricctl.run(SHORT)


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    d = tmp_path_factory.mktemp("grid")
    cfg = d / "g.yaml"
    cfg.write_text(yaml.safe_dump(SHORT))
    return fricctl.sweep(cfg, d / "g.h5", axes=["plant.initial.theta=[0.05,0.1,0.15]", "plant.M=[0.5,1.0]"],
                         engine="scipy", workers=0)


def test_without_the_extras_the_methods_say_what_to_install(run, grid, monkeypatch):
    monkeypatch.setitem(sys.modules, "control", None)  # import control → ImportError
    monkeypatch.setitem(sys.modules, "xarray", None)
    with pytest.raises(UserError, match=r"python-control is not installed \(pip install 'fricctl\[control\]'"):
        run.statespace()
    with pytest.raises(UserError, match=r"xarray is not installed \(pip install 'fricctl\[xarray\]'"):
        grid.to_xarray()
    none = fricctl.run({**SHORT, "controller": {"kind": "none"}})
    with pytest.raises(UserError, match="only lqr and noc runs have a linearisation"):
        none.statespace()


def test_K_control_is_python_controls_sign(run):
    c = run.controller
    np.testing.assert_array_equal(c.K_control, -c.K)
    u = c.policy(np.array([0.01, 0.02, 0.0, 0.0]))  # fricctl: u = K x; python-control: u = −K_control x
    assert u == pytest.approx(float(-(c.K_control @ np.array([0.01, 0.02, 0.0, 0.0]))[0]), rel=1e-12)


def test_statespace_and_lqr_agree_with_python_control(run):
    control = pytest.importorskip("control")
    c = run.controller
    K, P, E = control.lqr(c.A, c.B, c.Q, c.R)
    assert np.abs(K - c.K_control).max() <= 1e-12 * np.abs(K).max()
    assert np.abs(P - c.P).max() <= 1e-12 * np.abs(P).max()
    sys_ = run.statespace()
    assert isinstance(sys_, control.StateSpace) and sys_.nstates == 4
    assert sys_.output_labels == ["p", "theta", "v", "omega"] and sys_.input_labels == ["u"]
    np.testing.assert_array_equal(sys_.A, c.A)
    cl = run.statespace(closed_loop=True)
    np.testing.assert_allclose(np.sort_complex(control.poles(cl)), np.sort_complex(c.eigenvalues), rtol=1e-10)


def test_to_xarray_has_the_axes_as_coordinates(grid):
    pytest.importorskip("xarray")
    ds = grid.to_xarray()
    assert dict(ds.sizes) == {"theta": 3, "M": 2}
    np.testing.assert_array_equal(ds["plant.initial.theta"].values, [0.05, 0.1, 0.15])
    t = grid.table
    for th in (0.05, 0.15):
        for M in (0.5, 1.0):
            row = t[(t["plant.initial.theta"] == th) & (t["plant.M"] == M)]
            assert ds["ise_position"].sel(theta=th, M=M).item() == row["ise_position"].item()
            assert ds["status"].sel(theta=th, M=M).item() == row["status"].item()
    assert "theta0" not in ds and "index" not in ds  # an axis alias is a coordinate, not a variable
