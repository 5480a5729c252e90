"""A friction model with a parameter of its own, written in this file, varies per row in the batched engine.

A new-user review (issue 21) added a model with a parameter no other model reads, followed the recipe, and got a
sweep whose batched points were all alike: the generated code took the shared parameters from the row and
baked the new one in at its default. The model object now declares its own scalars per row by default
(:meth:`fricctl.physics.models.base.FrictionModel.own_scalars`), so the generated field reads them from P
(:mod:`fricctl.sim.batch.compiled.record`). Checked here against the scipy engine, row by row.

The test model reuses an existing field of the parameter record (GMS's ``C``, in N s/m here: the slope of the
force at v = 0), so the record needs no new field: F = F_c tanh(C v / F_c) + F_v v.
"""

from __future__ import annotations

import hashlib
import inspect
from dataclasses import replace

import numpy as np
import pytest

from fricctl.experiment.batching import design_for
from fricctl.experiment.build import build_problem, controller_block
from fricctl.experiment.compensate import build_blocks
from fricctl.experiment.config import validate
from fricctl.physics import friction as fr
from fricctl.physics.models import params as P
from fricctl.physics.models import registry
from fricctl.physics.models.base import FrictionModel
from fricctl.physics.ops import NUMPY
from fricctl.sim.batch import run_batch
from fricctl.sim.batch.compiled import record
from fricctl.sim.scipy_engine import simulate


class TanhCoulomb(FrictionModel):
    """F = F_c tanh(C v / F_c) + F_v v: Coulomb's level reached over a velocity F_c / C (smooth, memoryless)."""

    label = "tanh Coulomb"
    params = (P.F_c.tightened(strict=True, why="the law divides by F_c"), P.F_v, P.C)
    batchable = True

    def force(self, v, z, p, ops=NUMPY, smoothing=None):
        return p.F_c * ops.tanh(p.C * v / p.F_c) + p.F_v * v


# a name of this source: the generated code is cached by the model's name, so a changed law gets a new one
TanhCoulomb.name = "test_tanh_" + hashlib.sha256(inspect.getsource(TanhCoulomb).encode()).hexdigest()[:8]
SLOPES = (5.0, 50.0, 500.0)  # N s/m: F_c/C = 86, 8.6, 0.86 mm/s


@pytest.fixture
def model(monkeypatch):
    m = TanhCoulomb()
    monkeypatch.setitem(registry.MODELS, m.name, m)
    return m


def _problems(name):
    cfg = validate({"plant": {"kind": "cartpole", "friction": {"model": "viscous"}, "initial": {"theta": 0.2}},
                    "controller": {"kind": "lqr", "design": {"model": "viscous"}},
                    "simulation": {"t_final": 2.0, "dt_save": 0.01, "rtol": 1e-9, "atol": 1e-11}})
    info = design_for(cfg)
    ctrl = controller_block(cfg, info)
    base = build_problem(cfg, ctrl, build_blocks(cfg, ctrl, info))
    out = []
    for c in SLOPES:
        fp = fr.FrictionParams(model=name, F_c=0.431, F_v=3.0, C=c)
        out.append(replace(base, plant=replace(base.plant, friction=fp)))
    return out


def test_the_models_own_parameter_is_a_per_row_column(model):
    assert model.own_scalars() == ("C",) and model.row_param_names() == ("C",)
    assert model.row_params(fr.FrictionParams(model=model.name, C=7.0)) == (7.0,)
    from fricctl.sim.batch import BatchLoop

    loop = BatchLoop(_problems(model.name))
    Pm, rec = record.rows(loop, hard=False)
    assert rec.names == (*record.BASE.names, "C")
    assert Pm[:, rec.index("C")].tolist() == list(SLOPES)


def test_batched_rows_follow_their_own_parameter_as_the_scipy_engine_does(model):
    problems = _problems(model.name)
    batch = run_batch(problems, rtol=1e-9, atol=1e-11, method="dopri5")
    p_end = []
    for b, prob in enumerate(problems):
        ref = simulate(prob)
        assert batch.status[b] == ref.status
        assert np.max(np.abs(batch.x[b, :, :4] - ref.x[:, :4])) < 1e-6  # m, rad: both at rtol 1e-9
        p_end.append(batch.x[b, -1, 0])
    # the slope changes the motion (the reviewer's sweep had the same numbers for every row)
    assert np.ptp(p_end) > 1e-4


def test_compensators_with_a_models_own_parameters_are_refused_in_one_line(model):
    from fricctl.errors import NotBatchable
    from fricctl.sim.batch import check_batchable

    cfg = validate({"plant": {"kind": "cartpole", "friction": {"model": "viscous"}},
                    "controller": {"kind": "lqr", "design": {"model": "viscous"}},
                    "compensator": {"kind": "integral"}, "simulation": {"t_final": 1.0}})
    info = design_for(cfg)
    ctrl = controller_block(cfg, info)
    base = build_problem(cfg, ctrl, build_blocks(cfg, ctrl, info))
    prob = replace(base, plant=replace(base.plant, friction=fr.FrictionParams(model=model.name, C=5.0)))
    with pytest.raises(NotBatchable, match="parameters of its own per row: C"):
        check_batchable(prob)


def test_a_parameter_added_later_keeps_every_stored_point_key_at_its_default(monkeypatch):
    """A model that adds a field to the record (the reviewer's v_t) must not change the key of any stored point:
    at its declared default the field is left out of the key; away from it, it is part of it."""
    from fricctl.sweep import grid

    cfg = validate({"plant": {"kind": "cartpole", "friction": {"model": "lugre"}}})
    d = cfg.model_dump(mode="json")
    before = grid._key_of_dump(d)
    monkeypatch.setitem(P.PARAMS, "v_t", P.Param("v_t", "m/s", 0.01, "a later model's transition velocity"))
    grid._later_friction_defaults.cache_clear()
    try:
        with_default = {**d, "plant": {**d["plant"], "friction": {**d["plant"]["friction"], "v_t": 0.01}}}
        other = {**d, "plant": {**d["plant"], "friction": {**d["plant"]["friction"], "v_t": 0.02}}}
        assert grid._key_of_dump(with_default) == before
        assert grid._key_of_dump(other) != before
    finally:
        monkeypatch.undo()
        grid._later_friction_defaults.cache_clear()
