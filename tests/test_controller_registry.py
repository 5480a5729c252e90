"""The controllers as declared objects (fricctl/experiment/controllers/): every config kind is declared, the
registry builds the same designs and blocks as the design functions called directly, the batched engine's law
code and batch key follow the declaration, and no controller-kind branch is left outside the registry."""

from __future__ import annotations

import ast
import typing
from pathlib import Path

import numpy as np
import pytest

from fricctl.control.feedback import StateFeedback
from fricctl.control.open_loop import OpenLoop
from fricctl.control.velocity_pi import VelocityPI
from fricctl.design.lqr import lqr
from fricctl.design.models import cartpole_design_model
from fricctl.errors import ConfigError, NotBatchable
from fricctl.experiment.batching import batch_key
from fricctl.experiment.build import build_controller, build_problem, design_params
from fricctl.experiment.config import Config, load_config
from fricctl.experiment.config.control import ControllerConfig
from fricctl.experiment.controllers import registry as controllers
from fricctl.sim.batch import BatchLoop

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = sorted(p for p in (ROOT / "configs").rglob("*.yaml") if "sweeps" not in p.parts)


def _load(path):
    cfg, _ = load_config(path, warn=lambda *a: None)
    return cfg


def _shipped():
    out = []
    for p in CONFIGS:
        try:
            out.append((p.relative_to(ROOT).as_posix(), _load(p)))
        except ConfigError:  # a sweep or study file (not a single run)
            continue
    return out


SHIPPED = _shipped()


def _of_kind(kind, pred=lambda c: True):
    return [(n, c) for n, c in SHIPPED if c.controller.kind == kind and pred(c)]


def test_every_config_kind_is_declared_once_and_an_unknown_kind_gets_a_suggestion():
    union = typing.get_args(ControllerConfig)[0]  # Annotated[Union[...], Field(discriminator="kind")]
    kinds = {m.model_fields["kind"].default for m in typing.get_args(union)}
    assert kinds == set(controllers.names())
    for name, c in controllers.CONTROLLERS.items():
        assert c.name == name
        assert (c.law_code is not None) == c.batchable, name  # a batchable controller names its compiled law
    with pytest.raises(ConfigError) as e:
        controllers.get("lqrr")
    assert "did you mean 'lqr'" in str(e.value) and "\n" not in str(e.value)
    # every kind has a shipped config (so the comparisons below cover it)
    assert {c.controller.kind for _, c in SHIPPED} == kinds


@pytest.mark.parametrize("name,cfg", _of_kind("lqr", lambda c: not c.rig.sampled
                                              and not any(x.kind == "integral" for x in c.compensators)),
                         ids=lambda v: v if isinstance(v, str) else "")
def test_lqr_gain_of_the_registry_is_the_riccati_gain_of_the_design_model_bit_for_bit(name, cfg):
    block, info = build_controller(cfg)
    c = cfg.controller
    dm = cartpole_design_model(design_params(cfg), cfg.plant.friction.to_params(), c.design.model,
                               c.design.smoothing.to_smoothing())
    A, B = dm.linearize()
    K, P, E = lqr(A, B, c.Q_matrix(dm.n), c.R_matrix())
    assert np.array_equal(info.arrays["K"], K) and np.array_equal(info.arrays["P"], P)
    assert isinstance(block, StateFeedback) and np.array_equal(block.K, np.asarray(K)[0])
    assert block.policy is None and block.kind == "lqr" and block.n_design == dm.n


def test_noc_policy_of_the_registry_is_the_hjb_series_of_the_design_model():
    from fricctl.design.noc import design as noc_design

    name, cfg = min(_of_kind("noc", lambda c: not c.rig.sampled and not c.compensators),
                    key=lambda nc: nc[1].controller.order)
    block, info = build_controller(cfg)
    c = cfg.controller
    dm = cartpole_design_model(design_params(cfg), cfg.plant.friction.to_params(), c.design.model,
                               c.design.smoothing.to_smoothing())
    want = noc_design(dm.f, dm.states, dm.inputs, c.Q_matrix(dm.n), c.R_matrix(), c.order).to_arrays()
    got = info.policy.to_arrays()
    assert set(got) == set(want)
    for k in set(want) - {"design_time"}:  # the design's wall time differs run to run
        assert np.array_equal(np.asarray(got[k]), np.asarray(want[k])), (name, k)
    assert block.policy is info.policy and info.attrs["order"] == c.order
    assert set(info.groups) == {"u_terms", "V_terms"}


@pytest.mark.parametrize("kind,cls", [("none", type(None)), ("open_loop", OpenLoop), ("velocity_pi", VelocityPI)])
def test_the_other_kinds_build_their_block_from_the_config(kind, cls):
    for name, cfg in _of_kind(kind):
        block, info = build_controller(cfg)
        assert isinstance(block, cls) and info.kind == kind and info.design_model is None, name
        c = cfg.controller
        if kind == "open_loop":
            assert info.attrs == {"signal": c.signal} and block.signal == c.signal
        if kind == "velocity_pi":
            assert info.attrs == {"kp": c.kp, "ki": c.ki} and block.vel_index == 1  # block or locked cart: [x, v]


def _compiled_law_code(loop) -> int:
    # the choice of fricctl/sim/batch/compiled/__init__.py (after "nd = loop.n_design"): 0 no controller,
    # 1 u = K x, 2 the policy's monomial table (3: the sampled loop's held command, not a config kind)
    if loop.ctrl_kind == "none":
        return 0
    return 2 if loop.policy is not None else 1


@pytest.mark.parametrize("kind", [k for k, c in controllers.CONTROLLERS.items() if c.batchable])
def test_the_declared_law_code_is_the_one_the_compiled_engine_chooses(kind):
    cands = [(n, c) for n, c in _of_kind(kind) if c.plant.kind == "cartpole" and not c.rig.sampled
             and not c.compensators and c.plant.friction.law.batchable]
    name, cfg = cands[0] if cands else ("default cart-pole", Config.model_validate({"controller": {"kind": kind}}))
    if kind == "noc":  # the cheapest NOC design
        name, cfg = min(_of_kind("noc", lambda c: not c.rig.sampled and not c.compensators),
                        key=lambda nc: nc[1].controller.order)
    block, _ = build_controller(cfg)
    loop = BatchLoop([build_problem(cfg, block)])
    assert _compiled_law_code(loop) == controllers.get(kind).law_code, name
    key = batch_key(cfg)
    assert key[2] == kind and key[3:5] == controllers.get(kind).batch_structure(cfg)
    assert (len(key) > 7) == controllers.get(kind).keys_on_design  # the design's hash after the time grid


@pytest.mark.parametrize("kind", [k for k, c in controllers.CONTROLLERS.items() if not c.batchable])
def test_a_controller_not_declared_batchable_is_refused_by_the_batch_key(kind):
    cfgs = _of_kind(kind)
    assert cfgs
    if controllers.get(kind).check(Config()) is None:  # it runs on the cart-pole too: the controller is refused
        cfgs.append(("default cart-pole", Config.model_validate({"controller": {"kind": kind}})))
    for name, cfg in cfgs:  # a block or locked-cart plant is refused before the controller is looked at
        with pytest.raises(NotBatchable, match=f"controller {kind}" if cfg.plant.kind == "cartpole" else "block plant"):
            batch_key(cfg)


#: controller-kind branches left outside fricctl/experiment/controllers/, and why
LEFT = {
    # a stored run file's kind (files of older versions included), read below the experiment layer
    "fricctl/api/run.py": 1,
    "fricctl/export/controller.py": 3,
    "fricctl/report/collect.py": 3,
    "fricctl/report/tables.py": 2,
    # the compiled engine's choice of law code (not edited: its kernels' cache digest)
    "fricctl/sim/batch/compiled/__init__.py": 1,
}
NAMES = set(controllers.names()) - {"none"}  # "none" is also a compensator kind: counted next to a controller only


def _branches(source: str) -> int:
    """Comparisons of a controller kind with a controller name (``c.kind in ("lqr", "noc")``,
    ``cfg.controller.kind == "none"``) in a module's source."""
    n = 0
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Compare):
            continue
        parts = [node.left, *node.comparators]
        text = " ".join(ast.unparse(p) for p in parts)
        consts = {c.value for p in parts for c in ast.walk(p) if isinstance(c, ast.Constant)}
        if "kind" in text and (consts & NAMES or ("none" in consts and ("controller" in text or "ctrl" in text))):
            n += 1
    return n


def test_no_new_controller_kind_branch_outside_the_registry():
    found = {}
    for f in sorted((ROOT / "fricctl").rglob("*.py")):
        rel = f.relative_to(ROOT).as_posix()
        if not rel.startswith("fricctl/experiment/controllers/") and _branches(f.read_text()):
            found[rel] = _branches(f.read_text())
    assert found == LEFT, {k: (found.get(k), LEFT.get(k)) for k in set(found) | set(LEFT) if found.get(k) != LEFT.get(k)}


def test_the_guard_finds_a_planted_branch():
    """The checker itself: the chains this registry replaced are found, a compensator's "none" is not."""
    assert _branches('if c.kind in ("lqr", "noc"): pass\nif cfg.controller.kind == "none": pass') == 2
    assert _branches('if c.kind not in ("lqr", "noc", "none"): pass\nx = kind == "velocity_pi"') == 2
    assert _branches('kinds = [x for x in items if x.kind != "none"]\nif c.kind == "aad": pass') == 0
