"""The compiled engine's parameter record (fricctl/sim/batch/compiled/record.py) and its one entry point.

The record names the columns of a row's P once; these tests check that everything that reads P reads it
by that record: the batch's rows hold each named number of its problem, the generated code unpacks
``P_<name>`` from the record's column, and the integrator's own constants are the record's indices.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from fricctl.experiment.batching import design_for
from fricctl.experiment.build import build_problem, controller_block
from fricctl.experiment.compensate import build_blocks
from fricctl.experiment.config import validate
from fricctl.sim.batch import BatchLoop
from fricctl.sim.batch.compiled import codegen, record
from fricctl.sim.batch.compgen import comp_source


def _loop(friction, compensator=None, n=3):
    problems = []
    for i in range(n):  # rows that differ in every number the record reads
        d = {"plant": {"kind": "cartpole", "friction": dict(friction, F_c=0.3 + 0.01 * i, sigma0=100.0 + i),
                       "M": 0.5 + 0.1 * i, "initial": {"theta": 0.1}},
             "controller": {"kind": "lqr", "design": {"model": "viscous"}},
             "metrics": {"p_ref": 0.01 * i},
             "simulation": {"t_final": 1.0}}
        if compensator:
            d["compensator"] = compensator
        cfg = validate(d)
        info = design_for(cfg)
        ctrl = controller_block(cfg, info)
        problems.append(build_problem(cfg, ctrl, build_blocks(cfg, ctrl, info)))
    return BatchLoop(problems)


def _unpacked(src: str) -> dict:
    """{name: column} of the ``P_<name> = P[i]`` lines of a generated source."""
    return {m[1]: int(m[2]) for m in re.finditer(r"^\s+P_(\w+) = P\[(\d+)\]$", src, re.M)}


def test_rows_hold_each_named_number_of_the_problems():
    loop = _loop({"model": "lugre"})
    P, rec = record.rows(loop, hard=False)
    assert rec.names == record.BASE.names and P.shape == (3, len(rec))
    for b, p in enumerate(loop.problems):
        fp, cp = p.plant.friction, p.plant.params
        for name in ("M", "m", "l", "J", "g", "b_p"):
            assert P[b, rec.index(name)] == getattr(cp, name)
        for name in ("F_c", "F_s", "v_s", "F_v", "sigma0", "sigma1"):
            assert P[b, rec.index(name)] == getattr(fp, name)
        assert P[b, rec.index("p_ref")] == p.controller.p_ref
        assert P[b, rec.index("k_obs")] == p.controller.observer_gain
    assert P[:, rec.index("M")].tolist() == pytest.approx([0.5, 0.6, 0.7])  # the rows really differ
    assert P[:, rec.index("p_ref")].tolist() == pytest.approx([0.0, 0.01, 0.02])
    assert P[:, rec.index("F_c")].tolist() == pytest.approx([0.3, 0.31, 0.32])
    # hard friction: no smoothing columns in use, zeros
    Ph, _ = record.rows(loop, hard=True)
    assert np.all(Ph[:, rec.index("a_p")] == 0) and np.all(Ph[:, rec.index("eps_p")] == 0)


def test_a_models_own_numbers_follow_the_base_columns_by_name():
    loop = _loop({"model": "gms", "elements": 3, "k": [50.0, 30.0, 20.0], "alpha": [0.5, 0.3, 0.2]}, n=2)
    P, rec = record.rows(loop, hard=False)
    own = codegen.extra_names("gms", loop.friction_shape)
    assert rec.names == (*record.BASE.names, *own) and len(own) == 7  # k_i, α_i, C
    src = codegen.deriv_source("gms", loop.smoothing, False, loop.friction_shape)
    assert _unpacked(src) == {n: rec.index(n) for n in rec.names}
    k_cols = [rec.index(n) for n in own[:3]]
    assert P[0, k_cols].tolist() == [50.0, 30.0, 20.0]


def test_the_compensators_columns_and_their_generated_code_share_the_record():
    loop = _loop({"model": "lugre"}, [{"kind": "integral"}, {"kind": "lugre_observer", "estimate": {"scale": 0.7}}])
    P, rec = record.rows(loop, hard=False)
    cl = loop.comp
    assert rec.names == (*record.BASE.names, record.U_MAX, *cl.names)
    src = comp_source(cl, loop.model, loop.smoothing, False, loop.n_plant, loop.n_ctrl, loop.block_sizes)
    assert _unpacked(src) == {n: rec.index(n) for n in rec.names}
    umax = [p.actuator.u_max if p.actuator.u_max is not None else np.inf for p in loop.problems]
    assert P[:, rec.index(record.U_MAX)].tolist() == umax


def test_the_integrators_constants_are_the_records_indices():
    field = pytest.importorskip("fricctl.sim.batch.compiled.field")
    assert field.I_FV == record.BASE.index("F_v")
    assert field.I_PREF == record.BASE.index("p_ref")
    assert field.I_UMAX == record.layout(comp=()).index(record.U_MAX) == len(record.BASE)
    src = codegen.hard_source("coulomb")  # the hard case's functions unpack the same columns
    assert set(_unpacked(src).items()) <= {(n, record.BASE.index(n)) for n in record.BASE.names}


def test_record_errors_name_the_columns():
    with pytest.raises(KeyError, match="no column 'F_x' in the parameter record .*F_v"):
        record.BASE.index("F_x")
    with pytest.raises(ValueError, match="repeated"):
        record.Record(("a", "b", "a"))
    with pytest.raises(ValueError, match="compensators with a friction model"):
        record.layout(own=("k_1",), comp=("c0_k",))


def test_one_entry_point_definition_gives_each_kind_its_own_name_and_the_same_signature():
    engine = pytest.importorskip("fricctl.sim.batch.compiled.engine")
    from fricctl.sim.batch.compiled import implicit, signature

    names = {key: f.py_func.__name__ for key, f in engine._ENTRIES.items()}
    assert sorted(names.values()) == ["integrate_hard", "integrate_hard_comp", "integrate_smooth",
                                      "integrate_smooth_comp"]
    assert engine.SIGNATURE == signature.EXPLICIT
    assert implicit.SIGNATURE.args[4:] == signature.EXPLICIT.args[4:]  # the same groups; the Jacobian 4th
