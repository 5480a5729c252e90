"""Compensator blocks declare themselves (fricctl.control.declared): the compiled engine builds a block's
symbols from its declared numbers and evaluates its own laws, knowing no block by name or type.

* every shipped block's symbolic copy, its symbols replaced by the declared values, gives the numeric
  output and rates at random states (the declaration lists every number the laws read);
* a block defined here, in a test, that the package has never seen, runs in the batched engine and agrees
  with the scipy engine (rtol 1e-8 in both: |Δp|, |Δθ| ≤ 1e-5, its state ≤ 1e-4, as for the shipped blocks);
* a block that declares nothing is refused in one line (NotBatchable), not integrated wrongly.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest
import sympy as sp

import fricctl.physics.friction as fr
from fricctl.control import declared
from fricctl.control.declared import Declared, Number
from fricctl.errors import NotBatchable
from fricctl.sim.batch import compgen, run_batch
from fricctl.sim.scipy_engine import simulate
from tests.test_compensators_batched import _cfg, _problem

SHIPPED = {
    "model_feedforward": {"kind": "model_feedforward"},
    "lugre_observer": {"kind": "lugre_observer", "estimate": {"scale": 0.7}, "gain": 3.0},
    "adaptive_coulomb": {"kind": "adaptive_coulomb"},
    "integral": {"kind": "integral"},
    "dither": {"kind": "dither", "amplitude": 1.0, "frequency_hz": 10.0},
    "aad": {"kind": "aad", "sigma": 0.1, "bias": "cancel", "sign_regressor": True, "dead_zone": 0.05},
}


def _aad_block(cfg):
    """An AAD block on two given frequencies (the protocol identifies them in a first run)."""
    import fricctl.experiment.aad as proto
    from fricctl.experiment.batching import design_for

    return proto.make_block(cfg, design_for(cfg), [3.0, 7.5], [2.0] * 4, bias="cancel")


@pytest.mark.parametrize("name", list(SHIPPED))
def test_symbolic_copy_with_the_declared_values_is_the_numeric_block(name):
    cfg = _cfg("lugre", SHIPPED[name])
    pb = _problem(cfg)
    blk = _aad_block(cfg) if name == "aad" else pb.compensators[0]
    vals = declared.values(blk)
    syms = {n: sp.Symbol(f"S_{n}", real=True) for n in vals}
    sblk = declared.symbolic(blk, lambda n: syms[n])
    assert declared.key(sblk)[0] == blk.name
    rng = np.random.default_rng(7)
    ns = blk.n_states
    args = [syms[n] for n in vals]
    for _ in range(4):
        xp = rng.normal(0, 0.2, 5) * np.array([1, 1, 1, 1, 1e-3])
        xs = rng.normal(0, 0.3, ns)
        t, uc, u, F = rng.uniform(0, 3), rng.normal(), rng.normal(), rng.normal()
        exprs = [sblk.force(t, xp, xs, uc, fr.SYMPY), *sblk.rates(t, xp, xs, u, F, fr.SYMPY)]
        got = np.array(sp.lambdify(args, [sp.sympify(e) for e in exprs], modules="math")(*vals.values()), float)
        want = np.array([blk.force(t, xp, xs, uc), *blk.rates(t, xp, xs, u, F)], float)
        assert got.size == 1 + ns
        assert np.allclose(got, want, rtol=1e-11, atol=1e-13), (got, want)


@dataclass
class VelocityLowpassDamping(Declared):
    """A block no module of fricctl knows: damping injection on a low-passed velocity,
    v̇_f = λ (v − v_f), û = −c v_f."""

    c: float
    lam: float
    name = "velocity_lowpass_damping"
    n_states = 1
    state_names = ("vf",)

    def numbers(self):
        return Number("c"), Number("lam")

    def initial_state(self):
        return np.zeros(1)

    def force(self, t, xp, xs, u_c, ops=fr.NUMPY):
        return -self.c * xs[0]

    def rates(self, t, xp, xs, u, F, ops=fr.NUMPY):
        return [self.lam * (xp[2] - xs[0])]

    def output(self, t, xp, xs):
        return float(self.force(t, xp, xs, 0.0))

    def derivative(self, t, xp, xs, u, F):
        return np.array(self.rates(t, xp, xs, u, F))


@pytest.mark.parametrize("model", ["lugre", "coulomb"])
def test_a_block_defined_outside_the_package_runs_in_both_engines(model):
    pb = _problem(_cfg(model, {"kind": "none"}))
    pbs = [replace(pb, compensators=(VelocityLowpassDamping(c, 20.0),)) for c in (0.5, 2.0)]
    refs = [simulate(p) for p in pbs]
    res = run_batch(pbs, rtol=1e-8, atol=1e-10)  # one batch: the two rows differ in c (a declared number)
    for b, ref in enumerate(refs):
        got = res.sim_result(b)
        assert got.status == ref.status and got.n_switches == ref.n_switches
        dx = np.abs(got.x - ref.x).max(axis=0)
        assert dx[0] <= 1e-5 and dx[1] <= 1e-5 and dx[-1] <= 1e-4, dx
    # the damping acts: the two rows differ
    assert np.abs(res.sim_result(0).x[:, 0] - res.sim_result(1).x[:, 0]).max() > 1e-4
    assert compgen.structure(pbs[0]) == (("velocity_lowpass_damping",),)


def test_a_block_without_a_declaration_is_refused_in_one_line():
    @dataclass
    class Undeclared:
        name = "undeclared"
        n_states = 0
        state_names = ()

        def initial_state(self):
            return np.zeros(0)

        def output(self, t, xp, xs):
            return 0.0

        def derivative(self, t, xp, xs, u, F):
            return np.zeros(0)

    pb = replace(_problem(_cfg("lugre", {"kind": "none"})), compensators=(Undeclared(),))
    with pytest.raises(NotBatchable, match="undeclared .*declares no numbers") as e:
        compgen.structure(pb)
    assert "\n" not in str(e.value)


def _perturbed(blk, f=1.1):
    """The block with every float number it holds scaled by f (records and arrays too), rebuilt through its
    constructor (so what it derives from them, such as the AAD's filter gains, follows)."""
    import dataclasses

    from fricctl.physics.plant import CartPoleParams

    def scale(v):
        if isinstance(v, bool) or v is None or isinstance(v, (int, str)) or callable(v):
            return v
        if isinstance(v, float):
            return v * f + (0.01 if v == 0 else 0.0)
        if isinstance(v, np.ndarray) and v.dtype.kind == "f":
            return v * f
        if isinstance(v, fr.FrictionParams):
            return replace(v, **{n: getattr(v, n) * f for n in declared.LEVELS})
        if isinstance(v, CartPoleParams):
            return replace(v, **{n: getattr(v, n) * f for n in ("M", "m", "l")})
        if dataclasses.is_dataclass(v):  # DesignFriction
            return replace(v, **{fl.name: scale(getattr(v, fl.name)) for fl in dataclasses.fields(v)})
        return v

    skip = {"params"} if hasattr(blk, "accel") else set()  # its numeric rates call the experiment's accel closure
    kw = {fl.name: scale(getattr(blk, fl.name)) for fl in dataclasses.fields(blk)
          if fl.init and not fl.name.startswith("_") and fl.name not in skip}
    return replace(blk, **kw)


@pytest.mark.parametrize("name", list(SHIPPED))
def test_every_number_a_law_reads_is_declared(name):
    """The symbolic copy of the block, given the numbers of another block of the same structure (every float
    scaled by 1.1), computes that block's force and rates: a number the laws read but the declaration leaves
    out would stay the first block's constant and fail this (rows of one batch differ in their numbers)."""
    cfg = _cfg("lugre", SHIPPED[name])
    blk = _aad_block(cfg) if name == "aad" else _problem(cfg).compensators[0]
    other = _perturbed(blk)
    assert declared.key(other) == declared.key(blk)
    vals = declared.values(other)
    assert vals != declared.values(blk)
    syms = {n: sp.Symbol(f"S_{n}", real=True) for n in vals}
    sblk = declared.symbolic(blk, lambda n: syms[n])
    rng = np.random.default_rng(11)
    for _ in range(3):
        xp = rng.normal(0, 0.2, 5) * np.array([1, 1, 1, 1, 1e-3])
        xs = rng.normal(0, 0.3, blk.n_states)
        t, uc, u, F = rng.uniform(0, 3), rng.normal(), rng.normal(), rng.normal()
        exprs = [sblk.force(t, xp, xs, uc, fr.SYMPY), *sblk.rates(t, xp, xs, u, F, fr.SYMPY)]
        got = np.array(sp.lambdify(list(syms.values()), [sp.sympify(e) for e in exprs], modules="math")(
            *vals.values()), float)
        want = np.array([other.force(t, xp, xs, uc), *other.rates(t, xp, xs, u, F)], float)
        assert np.allclose(got, want, rtol=1e-11, atol=1e-13), (got, want)
