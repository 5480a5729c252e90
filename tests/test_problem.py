"""The closed loop as data (fricctl.sim.problem): one Problem object, run by either engine.

Physics checked: the scipy event engine and the compiled batched engine, fed the *same* problem
objects (not the same config), agree on the save grid to max |Δp|, |Δθ| ≤ 1e-6 for smooth (LuGre)
and hard (Coulomb, Stribeck) friction, with the same stick/slip switch count; an external
disturbance is a force on the plant (a constant push below break-away holds a Coulomb cart still,
above it the cart slides). The problem object holds no pydantic Config, and fricctl/sim imports
no experiment module.
"""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pydantic
import pytest

import fricctl.physics.friction as fr
from fricctl.control.feedback import StateFeedback
from fricctl.design.lqr import lqr
from fricctl.design.models import cartpole_design_model
from fricctl.experiment.build import build_controller, build_problem
from fricctl.experiment.config import validate
from fricctl.physics.plant import CartPoleParams
from fricctl.sim.batch import simulate_batch
from fricctl.sim.problem import Bounds, Horizon, Plant, Problem, structure_key
from fricctl.sim.result import SolverOptions
from fricctl.sim.scipy_engine import simulate

ROOT = Path(__file__).resolve().parents[1]


def _lqr_problem(model: str, theta0: float, T: float = 4.0) -> Problem:
    """An LQR cart-pole loop written directly as data (no config anywhere)."""
    cp = CartPoleParams()
    fp = fr.FrictionParams(model=model)
    dm = cartpole_design_model(cp, fp, "viscous", fr.Smoothing())
    A, B = dm.linearize()
    K, _, _ = lqr(A, B, np.diag([10.0, 10.0, 1.0, 1.0]), np.array([[0.1]]))
    x0 = [0.0, theta0, 0.0, 0.0] + ([0.0] if model == "lugre" else [])
    return Problem(
        plant=Plant("cartpole", cp, fp, x0),
        controller=StateFeedback(K=K[0], n_design=4),
        horizon=Horizon(T, 0.002), bounds=Bounds(theta=1.5, position=50.0),
        solver=SolverOptions(method="DOP853", rtol=1e-10, atol=1e-12),
    )


@pytest.mark.parametrize("model", ["lugre", "coulomb", "exponential"])
def test_both_engines_agree_on_the_same_problem_objects(model):
    problems = [_lqr_problem(model, th) for th in (0.1, 0.2325)]
    refs = [simulate(p) for p in problems]
    rows = simulate_batch(problems, rtol=1e-10, atol=1e-12)
    for p, ref, row in zip(problems, refs, rows):
        assert type(row) is type(ref)
        assert ref.success and row.success
        assert row.names == ref.names == p.state_names
        np.testing.assert_array_equal(row.t, ref.t)
        dp = np.max(np.abs(row.x[:, 0] - ref.x[:, 0]))
        dth = np.max(np.abs(row.x[:, 1] - ref.x[:, 1]))
        assert dp <= 1e-6 and dth <= 1e-6, (dp, dth)
        assert row.n_switches == ref.n_switches
        if fr.FrictionParams(model=model).is_set_valued:
            assert ref.n_switches > 0  # the comparison covers stick/slip, not just sliding
        np.testing.assert_allclose(row.u, ref.u, atol=1e-5)


def test_disturbance_is_a_force_on_the_plant():
    """Coulomb block-free cart, no controller: a push d below F_c holds (stuck, p ≡ 0), above F_c slides."""
    cp = CartPoleParams()
    fp = fr.FrictionParams(model="coulomb", F_c=1.0)
    out = {}
    for d in (0.5, 1.5):
        # the friction force opposes a push of −d on the cart: F + d in the cart equation (cart pushed to −p)
        p = Problem(Plant("cartpole", cp, fp, [0.0, 0.0, 0.0, 0.0], disturbance=lambda t, d=d: d),
                    horizon=Horizon(1.0, 0.01))
        out[d] = simulate(p)
    assert np.all(out[0.5].stuck) and np.all(out[0.5].x[:, 0] == 0.0)
    assert out[1.5].x[-1, 0] < -0.01 and not out[1.5].stuck[-1]


def _walk(obj, seen=None):
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return
    seen.add(id(obj))
    yield obj
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            yield from _walk(getattr(obj, f.name), seen)
    elif isinstance(obj, (list, tuple)):
        for x in obj:
            yield from _walk(x, seen)
    elif isinstance(obj, dict):
        for x in obj.values():
            yield from _walk(x, seen)


def test_problem_from_a_config_carries_no_config():
    cfg = validate({"plant": {"kind": "cartpole", "friction": {"model": "lugre"}, "initial": {"theta": 0.1}},
                    "controller": {"kind": "lqr", "design": {"model": "augmented", "z_source": "observer",
                                                             "smoothing": {"abs": "sqrt", "eps": 1e-4}}},
                    "simulation": {"t_final": 1.0}})
    ctrl, _ = build_controller(cfg)
    problem = build_problem(cfg, ctrl)
    objs = list(_walk(problem))
    assert any(isinstance(o, StateFeedback) for o in objs) and any(isinstance(o, fr.FrictionParams) for o in objs)
    assert not [type(o).__name__ for o in objs if isinstance(o, pydantic.BaseModel)]
    assert problem.state_names == ("p", "theta", "v", "omega", "z", "zhat0")
    assert problem.layout == {"plant": slice(0, 5), "controller": slice(5, 6)}
    # equal structure, different numbers: one batch
    cfg2 = validate({**cfg.model_dump(mode="json"), "plant": {**cfg.plant.model_dump(mode="json"), "M": 0.9}})
    assert structure_key(build_problem(cfg2, build_controller(cfg2)[0])) == structure_key(problem)


def test_sim_imports_no_config_and_no_experiment_module():
    bad = []
    for f in (ROOT / "fricctl" / "sim").rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            mods = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            bad += [f"{f.name}: {m}" for m in mods if m.startswith(("fricctl.experiment", "pydantic"))]
    assert not bad, bad
