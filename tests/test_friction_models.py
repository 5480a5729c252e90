"""The friction models as declared objects (fricctl/physics/models/): registry, declarations, bounds, and the
generated kernels keyed by every model module."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import fricctl.physics.friction as fr
import fricctl.physics.models.registry as models
from fricctl.errors import ConfigError
from fricctl.experiment.config import FrictionConfig
from fricctl.physics.models.params import PARAMS


def test_names_and_aliases_select_one_object_and_an_unknown_name_gets_a_suggestion():
    assert models.get("davinci") is models.get("coulomb")
    assert models.get("stribeck") is models.get("exponential")
    with pytest.raises(ConfigError) as e:
        models.get("lugr")
    msg = str(e.value)
    assert "did you mean 'lugre'" in msg and "\n" not in msg


def test_the_parameter_record_and_the_config_take_their_defaults_from_the_declarations():
    rec = {f.name: f.default for f in dataclasses.fields(fr.FrictionParams)}
    cfg = FrictionConfig.model_fields
    for name, q in PARAMS.items():
        assert rec[name] == q.default and cfg[name].default == q.default, name
        assert (cfg[name].json_schema_extra or {}).get("unit") == (q.unit or None), name  # none: dimensionless
    # every parameter a model declares is a field of the record and of the config
    for m in models.MODELS.values():
        assert set(m.field_names) <= set(rec) & set(cfg), m.name
    assert set(FrictionConfig.model_fields["model"].annotation.__args__) == set(models.names(aliases=True))


@pytest.mark.parametrize("model", list(models.MODELS))
def test_each_model_is_the_same_law_over_numpy_and_sympy(model):
    """force (and the state's rate) built over sympy and lambdified equal the numpy evaluation."""
    law = models.get(model)
    sms = [fr.Smoothing()] + ([fr.Smoothing(sign="sigmoid", a=37.0)] if "sign" in law.smoothing_fields else []) \
        + ([fr.Smoothing(abs="sqrt", eps=1e-3)] if "abs" in law.smoothing_fields else [])
    p = fr.FrictionParams(model=model)
    v, z = sp.symbols("v z", real=True)
    V = np.linspace(-0.4, 0.4, 16)
    Z = np.linspace(-3e-3, 3e-3, 16)
    n = law.n_states
    if n > 1:  # N states (GMS): N symbols, the numpy rows along the last axis (some at and beyond the thresholds)
        zv = sp.symbols(f"z_1:{n + 1}", real=True)
        Zn = np.stack([np.linspace(-3e-3, 3e-3, 16)[::(-1) ** i] * (0.5 + i) for i in range(n)], axis=-1)
    for sm in sms:
        zs = (list(zv) if n > 1 else z) if n else None
        exprs = [law.force(v, zs, p, fr.SYMPY, sm)] + ([law.rate(v, zs, p, fr.SYMPY, sm)] if n else [])
        for e, fn_np in zip(exprs, (law.force, law.rate)):
            if n > 1:
                fn = sp.lambdify((v, *zv), e, modules=["numpy", "scipy"])
                got = np.stack([np.broadcast_to(x, V.shape) for x in fn(V, *Zn.T)], axis=-1) if isinstance(e, list) \
                    else fn(V, *Zn.T)
                np.testing.assert_allclose(got, fn_np(V, Zn, p, fr.NUMPY, sm), rtol=1e-12, atol=1e-13)
                continue
            fn = sp.lambdify((v, z), e, modules=["numpy", "scipy"])
            want = fn_np(V, Z if law.n_states else None, p, fr.NUMPY, sm)
            np.testing.assert_allclose(np.broadcast_to(fn(V, Z), V.shape), want, rtol=1e-12, atol=1e-13)


def test_a_set_valued_model_holds_up_to_its_breakaway_and_slides_at_its_level():
    for model, hold in (("coulomb", 0.431), ("exponential", 0.844)):
        p = fr.FrictionParams(model=model)
        assert p.is_set_valued and p.breakaway == hold
        assert float(p.law.level(0.0, p)) == pytest.approx(hold)
        # F = L(v) sign(v) + F_v v just off v = 0
        assert float(fr.friction_force(1e-9, None, p)) == pytest.approx(hold, rel=1e-6)
    smooth = fr.FrictionParams(model="coulomb", smoothing=fr.Smoothing(sign="sigmoid"))
    assert not smooth.is_set_valued
    assert not fr.FrictionParams(model="lugre").is_set_valued and fr.FrictionParams(model="lugre").breakaway == 0.0


@pytest.mark.parametrize("text, expect", [
    ("plant:\n  friction: {model: lugre, sigma0: -3}\n",
     "plant.friction.sigma0: -3 N/m is outside the bound: sigma0 > 0 N/m"),
    ("plant:\n  friction: {model: lugre, F_c: 0}\n",
     "plant.friction.F_c: 0 N is outside the bound of the lugre model: F_c > 0 N (g(v) = F_c/σ0 must stay positive)"),
    ("plant:\n  friction: {model: coulomb, F_v: -1}\n", "plant.friction.F_v: -1 N s/m is outside the bound: F_v ≥ 0 N s/m"),
])
def test_a_parameter_out_of_its_bound_names_field_unit_and_bound(tmp_path, cli, text, expect):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    r = cli("validate", p)
    assert r.rc == 2 and expect in r.err, r.err
    assert r.err.count("\n") == 1 and "Traceback" not in r.err


def test_coulomb_accepts_F_c_zero_where_lugre_refuses_it():
    """The bound is the model's own: F_c ≥ 0 generally, F_c > 0 where g(v) = F_c/σ0 divides."""
    assert FrictionConfig(model="coulomb", F_c=0).F_c == 0
    with pytest.raises(ValueError, match="bound of the lugre model"):
        FrictionConfig(model="lugre", F_c=0)


def test_a_field_of_another_model_says_which_model_reads_it(tmp_path, cli):
    p = tmp_path / "c.yaml"
    p.write_text("plant:\n  friction: {model: coulomb, sigma0: 100}\n")
    r = cli("validate", p)
    assert "plant.friction.sigma0: has no effect with friction model coulomb (a field of lugre, dahl, gms)" in r.err, r.err


def test_the_friction_state_has_its_own_slice_of_the_plant_state():
    from fricctl.physics.plant import BlockParams, CartPoleParams
    from fricctl.sim.problem import Plant

    cp = Plant("cartpole", CartPoleParams(), fr.FrictionParams(model="lugre"), np.zeros(5))
    assert cp.state_names[cp.friction_states] == ("z",) and cp.friction_states == slice(4, 5)
    blk = Plant("block", BlockParams(), fr.FrictionParams(model="lugre"), np.zeros(3))
    assert blk.friction_states == slice(2, 3)
    assert Plant("block", BlockParams(), fr.FrictionParams(model="coulomb"), np.zeros(2)).friction_state(
        np.zeros(2)) == 0.0


def test_generated_kernels_are_keyed_by_every_friction_model_module(monkeypatch):
    """An edit of a model's law (here: one byte appended to lugre.py) must not reuse a kernel generated from
    the old law: the digest that names the generated modules changes."""
    import fricctl.physics.models.lugre as lugre
    from fricctl.sim.batch.compiled import codegen

    codegen._inputs_digest.cache_clear()
    before = codegen._inputs_digest()
    target = Path(lugre.__file__).resolve()
    real = Path.read_bytes
    monkeypatch.setattr(Path, "read_bytes", lambda self: real(self) + (b"#" if self.resolve() == target else b""))
    codegen._inputs_digest.cache_clear()
    try:
        assert codegen._inputs_digest() != before
    finally:
        monkeypatch.undo()
        codegen._inputs_digest.cache_clear()
    assert codegen._inputs_digest() == before


#: The places outside fricctl/physics/models/ that still name a friction model in code, with the reason each
#: is left (issue 21); any other is a new name branch, which the model object should answer instead.
#: ``none`` and ``viscous`` are not searched: they are also design-model and compensator kinds.
NAMED = {
    "fricctl/analysis/claims.py": 8,  # the seed paper's claims pick its LuGre and static-friction figures
    "fricctl/design/models.py": 1,  # example_lugre_augmented(), a named example
    "fricctl/experiment/compensate.py": 1,  # the lugre_observer compensator's model is LuGre by definition
    "fricctl/experiment/config/compensators.py": 1,  # … and its config says so
    "fricctl/identify/blocksim.py": 1,  # the time-series (output-error) step simulates the LuGre block
}


def test_no_new_friction_model_name_branch_outside_the_models():
    import ast

    root = Path(__file__).resolve().parent.parent
    names = set(models.names(aliases=True)) - {"none", "viscous"}
    found = {}
    for f in sorted((root / "fricctl").rglob("*.py")):
        rel = f.relative_to(root).as_posix()
        if rel.startswith("fricctl/physics/models/"):
            continue
        tree = ast.parse(f.read_text())
        docs = {id(n.body[0].value) for n in ast.walk(tree)
                if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
                and n.body and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
        hits = [n.lineno for n in ast.walk(tree) if isinstance(n, ast.Constant) and n.value in names
                and id(n) not in docs]
        if hits:
            found[rel] = len(hits)
    assert found == NAMED, {k: (found.get(k), NAMED.get(k)) for k in set(found) | set(NAMED)
                            if found.get(k) != NAMED.get(k)}
