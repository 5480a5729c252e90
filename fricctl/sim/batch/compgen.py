r"""Compensator blocks in the compiled engine: their force and state rates generated from their own laws.

Every compensator block (:mod:`fricctl.control.compensators`, :mod:`fricctl.control.aad`) computes its
output and derivative with functions written over ``ops``. Here the same functions are evaluated over
sympy symbols — the block's numbers become per-row parameters appended to the row's P, its states and
the plant's are the entries of x — and printed, through common-subexpression elimination, as one
compiled function of :mod:`fricctl.sim.batch.compiled.field`'s ``COMP_SIG``:

* ``comp(x, u_c, u, F, P, K, s)``, s < 0: the stack's force :math:`u_s = \sum_i \hat u_i(t, x, u_c)`
  (u_c: the controller's demand, read by the break-away assist of ``model_feedforward``);
* s ≥ 0: the blocks' state rates into row s of K (and ṫ = 1 when a block reads the time: dither, the
  AAD's sinusoids; t is then the last state), given the applied force u and the friction force F
  (hard friction: the slip or holding force of the mode; smooth: the plant's friction law at x).

:func:`block_spec` maps a block to its structure (part of the batch's structure: rows of one batch
share it), its numbers and its laws; nothing of a law is written here.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from types import SimpleNamespace
from typing import Callable

import numpy as np

import fricctl.physics.friction as fr
import fricctl.physics.models.registry as models
from fricctl.control.aad import AADBlock
from fricctl.control.aad.law import DesignFriction, aad_force, aad_rates
from fricctl.control.compensators import AdaptiveCoulomb, Dither, IntegralAction, LuGreObserver, ModelFeedforward
from fricctl.control.compensators.adaptive_coulomb import adaptive_rate, coulomb_force, model_friction
from fricctl.control.compensators.dither import dither_force
from fricctl.control.compensators.feedforward import feedforward_force
from fricctl.control.compensators.integral import integral_force, integral_rate
from fricctl.control.compensators.lugre_observer import observer_force, observer_rate
from fricctl.errors import NotBatchable
from fricctl.physics.plant import CartPoleParams, cartpole_accel

SYM = fr.SYMPY
_LEVELS = ("F_c", "F_s", "v_s", "F_v", "sigma0", "sigma1")
_DESIGN = ("M", "m", "l", "J", "g", "b_p")


@dataclass
class Spec:
    """One block in the compiled engine: structure key, numbers (name → value) and its laws
    ``laws(S, xp, xs, t, u_c, u, F, ops=SYMPY) -> (force, [rates])`` over sympy (S: name → symbol; the
    sampled loop evaluates them over :data:`fricctl.control.compensators.ops.ROWS`, S: name → the rows'
    values)."""

    key: tuple
    values: dict
    laws: Callable
    time: bool = False


def _levels(fp: fr.FrictionParams) -> dict:
    return {n: float(getattr(fp, n)) for n in _LEVELS}


def _with_levels(fp: fr.FrictionParams, S: dict) -> fr.FrictionParams:
    return replace(fp, **{n: S[n] for n in _LEVELS})


def _design(params) -> dict:
    if not isinstance(params, CartPoleParams):
        raise NotBatchable("compensator without cart-pole design parameters")
    return {n: float(getattr(params, n)) for n in _DESIGN}


def _feedforward(b: ModelFeedforward) -> Spec:
    assist = bool(b.assist and b.demand is not None)
    vi = b.vel_index

    def laws(S, xp, xs, t, uc, u, F, ops=SYM):
        est = _with_levels(b.estimate, S)
        return feedforward_force(xp[vi], uc, est, S["v_eps"], S["u_eps"], assist, S["design_F_v"], ops), []

    vals = {**_levels(b.estimate), "v_eps": b.v_eps, "u_eps": b.u_eps, "design_F_v": b.design_F_v}
    return Spec(("model_feedforward", b.estimate.model, b.estimate.smoothing, assist, vi), vals, laws)


def _lugre_observer(b: LuGreObserver) -> Spec:
    vi, pi = b.vel_index, b.pos_index

    def laws(S, xp, xs, t, uc, u, F, ops=SYM):
        est = _with_levels(b.estimate, S)
        v, e = xp[vi], xp[pi] - S["p_ref"]
        return (observer_force(v, e, xs[0], est, S["gain"], S["design_F_v"], ops),
                [observer_rate(v, e, xs[0], est, S["gain"], ops)])

    vals = {**_levels(b.estimate), "gain": b.gain, "p_ref": b.p_ref, "design_F_v": b.design_F_v}
    return Spec(("lugre_observer", b.estimate.model, b.estimate.smoothing, vi, pi), vals, laws)


def _adaptive_coulomb(b: AdaptiveCoulomb) -> Spec:
    vi = b.vel_index

    def laws(S, xp, xs, t, uc, u, F, ops=SYM):
        v, z = xp[vi], xs[0]
        cp = CartPoleParams(**{n: S[n] for n in _DESIGN})
        a = cartpole_accel(xp[1], xp[3], u, model_friction(v, z, S["gain"], S["v_eps"], S["F_v"], ops), cp, ops)[0]
        return coulomb_force(v, z, S["gain"], S["v_eps"], ops), [adaptive_rate(v, a, S["gain"], S["v_eps"], ops)]

    vals = {"gain": b.gain, "v_eps": b.v_eps, "F_v": b.F_v, **_design(b.params)}
    return Spec(("adaptive_coulomb", vi), vals, laws)


def _integral(b: IntegralAction) -> Spec:
    aw = bool(b.anti_windup and b.u_max is not None)
    pi = b.pos_index

    def laws(S, xp, xs, t, uc, u, F, ops=SYM):
        e = xp[pi] - S["p_ref"]
        return integral_force(xs[0], S["K_i"]), [integral_rate(e, u, S["u_max"] if aw else None, S["K_i"], aw, ops)]

    vals = {"K_i": b.K_i, "p_ref": b.p_ref, "u_max": b.u_max if b.u_max is not None else np.inf}
    return Spec(("integral", aw, pi), vals, laws)


def _dither(b: Dither) -> Spec:
    def laws(S, xp, xs, t, uc, u, F, ops=SYM):
        return dither_force(t, S["amplitude"], S["frequency_hz"], S["phase"], ops), []

    return Spec(("dither",), {"amplitude": b.amplitude, "frequency_hz": b.frequency_hz, "phase": b.phase}, laws,
                time=True)


def _aad(b: AADBlock) -> Spec:
    fd = b.f_design
    if not isinstance(fd, DesignFriction):
        raise NotBatchable("aad with an F_design that is not a DesignFriction")
    nw = b.omegas.size
    sig_on, dz_on = b.sigma > 0, b.dead_zone > 0
    fd_levels = fd.kind != "zero"
    vals = {f"w{j}": w for j, w in enumerate(b.omegas)}
    vals.update({f"g{j}": g for j, g in enumerate(b._gain)})
    vals.update({f"ph{j}": g for j, g in enumerate(b._phase)})
    vals.update({f"gam{i}": g for i, g in enumerate(b.gamma)})
    vals.update({"lam": b.bandwidth, "M": b.params.M, "m": b.params.m, "l": b.params.l, "v_eps": b.v_eps})
    if sig_on:
        vals["sigma"] = b.sigma
    if dz_on:
        vals["dead_zone"] = b.dead_zone
    if fd_levels:
        vals.update({f"fd_{k}": v for k, v in _levels(fd.params).items()})
    key = ("aad", nw, b.source, b.bias, b.n_sign, b.n_filter, sig_on, dz_on, fd.kind,
           (fd.params.model, fd.params.smoothing) if fd_levels else None)

    def laws(S, xp, xs, t, uc, u, F, ops=SYM):
        arr = lambda names: np.array([S[n] for n in names], dtype=object)  # noqa: E731
        fdp = replace(fd.params, **{k: S[f"fd_{k}"] for k in _LEVELS}) if fd_levels else None
        blk = SimpleNamespace(
            omegas=arr([f"w{j}" for j in range(nw)]), _gain=arr([f"g{j}" for j in range(nw)]),
            _phase=arr([f"ph{j}" for j in range(nw)]), gamma=arr([f"gam{i}" for i in range(b.gamma.size)]),
            bandwidth=S["lam"], params=SimpleNamespace(M=S["M"], m=S["m"], l=S["l"]),
            f_design=DesignFriction(fd.kind, fdp), source=b.source, bias=b.bias, n_theta=b.n_theta,
            n_bias=b.n_bias, n_sign=b.n_sign, n_filter=b.n_filter, n_params=b.n_params, n_states=b.n_states,
            sigma=S["sigma"] if sig_on else 0.0, dead_zone=S["dead_zone"] if dz_on else 0.0, v_eps=S["v_eps"])
        return aad_force(t, xp, xs, blk, ops), list(aad_rates(t, xp, xs, u, F, blk, ops))

    return Spec(key, vals, laws, time=nw > 0)


_SPECS = {ModelFeedforward: _feedforward, LuGreObserver: _lugre_observer, AdaptiveCoulomb: _adaptive_coulomb,
          IntegralAction: _integral, Dither: _dither, AADBlock: _aad}


def block_spec(block) -> Spec:
    """The compiled engine's view of one block (NotBatchable for a block it does not know)."""
    fn = _SPECS.get(type(block))
    if fn is None:
        raise NotBatchable(f"compensator {getattr(block, 'name', type(block).__name__)}")
    return fn(block)


@dataclass
class CompLayout:
    """The compensators of a batch: per-block specs of row 0, the structure, P's extra columns."""

    specs: list
    key: tuple
    names: list  # parameter names after u_max, "c<i>_<name>"
    values: np.ndarray  # (B, 1 + len(names)): u_max, then the blocks' numbers
    time: bool


def structure(problem) -> tuple:
    """The compensators' part of a problem's compiled structure (() without compensators)."""
    return tuple(block_spec(b).key for b in problem.compensators)


def layout(problems) -> CompLayout | None:
    """The CompLayout of a batch (None without compensators); rows must share :func:`structure`."""
    if not problems[0].compensators:
        return None
    specs = [[block_spec(b) for b in p.compensators] for p in problems]
    keys = {tuple(s.key for s in row) for row in specs}
    if len(keys) != 1:
        raise ValueError("problems of a batch must share the compensators' structure")
    names = [f"c{i}_{n}" for i, s in enumerate(specs[0]) for n in s.values]
    umax = [p.actuator.u_max if p.actuator.u_max is not None else np.inf for p in problems]
    vals = np.array([[u] + [float(v) for s in row for v in s.values.values()] for u, row in zip(umax, specs)], float)
    return CompLayout(specs[0], keys.pop(), names, vals, any(s.time for s in specs[0]))


def comp_source(cl: CompLayout, model: str, smoothing: fr.Smoothing, hard: bool, n_plant: int, n_ctrl: int,
                block_sizes: list[int]) -> str:
    """Python source of ``comp(x, uc_in, u_in, F_in, P, K, s)`` (module docstring)."""
    import sympy as sp
    from sympy.printing.pycode import pycode

    from fricctl.sim.batch.compiled import codegen

    S0, _cp = codegen._symbols()
    names = list(codegen.PARAM_NAMES) + ["u_max"] + cl.names
    S = dict(S0)
    S.update({n: sp.Symbol(f"P_{n}", real=True) for n in names[len(codegen.PARAM_NAMES):]})
    n = n_plant + n_ctrl + sum(block_sizes) + int(cl.time)
    x = np.array([sp.Symbol(f"x_{i}", real=True) for i in range(n)], dtype=object)
    uc, u, Fin = sp.symbols("uc_in u_in F_in", real=True)
    xp = x[:n_plant]
    t = x[-1] if cl.time else sp.Integer(0)
    law = models.get(model)  # the plant's friction model object
    if hard:
        F = Fin
    elif law.frictionless:
        F = sp.Integer(0)
    else:  # F(v, z), z the friction state at the end of the plant's states (LuGre's z)
        fp = codegen.plant_friction(model, smoothing, S)
        F = fr.friction_force(xp[2], xp[n_plant - 1] if law.n_states else 0, fp, SYM)
    force, rates = 0, []
    k = n_plant + n_ctrl
    for i, (spec, ns) in enumerate(zip(cl.specs, block_sizes)):
        Si = {key: S[f"c{i}_{key}"] for key in spec.values}
        f_i, r_i = spec.laws(Si, xp, x[k:k + ns], t, uc, u, F)
        if len(r_i) != ns:
            raise NotBatchable(f"compensator {spec.key[0]}: {len(r_i)} rates for {ns} states")
        force = force + f_i
        rates += list(r_i)
        k += ns
    if cl.time:
        rates.append(sp.Integer(1))
    i0 = n_plant + n_ctrl

    def block(exprs, tag, indent):
        repl, red = sp.cse([sp.sympify(e) for e in exprs], symbols=sp.numbered_symbols(tag))
        return [f"{indent}{a} = {pycode(e)}" for a, e in repl], [pycode(e) for e in red]

    fl, (fe,) = block([force], "c_", " " * 8)
    rl, re_ = block(rates, "d_", " " * 4) if rates else ([], [])
    lines = ["@numba.njit(COMP_SIG, cache=True)", "def comp(x, uc_in, u_in, F_in, P, K, s):"]
    lines += [f"    P_{nm} = P[{j}]" for j, nm in enumerate(names)]
    lines += [f"    x_{i} = x[{i}]" for i in range(n)]
    lines += ["    if s < 0:"] + fl + [f"        return {fe}"]
    lines += rl + [f"    K[s, {i0 + j}] = {e}" for j, e in enumerate(re_)] + ["    return 0.0", ""]
    return codegen._HEADER.format(sigs="COMP_SIG") + "\n".join(lines)


_LOADED: dict = {}


def compiled(cl: CompLayout, model, smoothing, hard, n_plant, n_ctrl, block_sizes):
    """The compiled ``comp`` of a batch's structure (generated once per structure and process)."""
    from fricctl.sim.batch.compiled import codegen

    key = (cl.key, model, smoothing, hard, n_plant, n_ctrl, tuple(block_sizes), cl.time)
    with codegen._LOAD_LOCK:
        if key not in _LOADED:
            _LOADED[key] = codegen.load(comp_source(cl, model, smoothing, hard, n_plant, n_ctrl, block_sizes)).comp
    return _LOADED[key]


__all__ = ["Spec", "CompLayout", "block_spec", "structure", "layout", "comp_source", "compiled"]
