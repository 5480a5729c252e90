r"""Compensator blocks in the compiled engine: their force and state rates generated from their own laws.

Every compensator block (:mod:`fricctl.control.compensators`, :mod:`fricctl.control.aad`) computes its
output and state rates with laws written over ``ops``. Here the same functions are evaluated over
sympy symbols — the block's numbers become per-row parameters appended to the row's P, its states and
the plant's are the entries of x — and printed, through common-subexpression elimination, as one
compiled function of :mod:`fricctl.sim.batch.compiled.field`'s ``COMP_SIG``:

* ``comp(x, u_c, u, F, P, K, s)``, s < 0: the stack's force :math:`u_s = \sum_i \hat u_i(t, x, u_c)`
  (u_c: the controller's demand, read by the break-away assist of ``model_feedforward``);
* s ≥ 0: the blocks' state rates into row s of K (and ṫ = 1 when a block reads the time: dither, the
  AAD's sinusoids; t is then the last state), given the applied force u and the friction force F
  (hard friction: the slip or holding force of the mode; smooth: the plant's friction law at x).

Each block declares itself (:mod:`fricctl.control.declared`): its numbers (the per-row columns of P),
its structure (part of the batch's structure: rows of one batch share it) and its two laws
``force``/``rates`` over ``ops``. This module evaluates those laws on a copy of the block whose numbers are
symbols; it knows no block by name or type, and nothing of a law is written here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import fricctl.physics.friction as fr
import fricctl.physics.models.registry as models
from fricctl.control import declared
from fricctl.errors import NotBatchable

SYM = fr.SYMPY


def _declared(block):
    """The block, if it declares itself (:mod:`fricctl.control.declared`); NotBatchable otherwise."""
    if not all(hasattr(block, m) for m in ("numbers", "structure", "force", "rates")):
        raise NotBatchable(f"compensator {getattr(block, 'name', type(block).__name__)} (it declares no numbers "
                           "and laws for the compiled engine: fricctl.control.declared)")
    return block


@dataclass
class CompLayout:
    """The compensators of a batch: per-block specs of row 0, the structure, P's extra columns."""

    blocks: list  # row 0's blocks (their structure and laws; the numbers are per row)
    key: tuple
    names: list  # parameter names after u_max, "c<i>_<name>"
    values: np.ndarray  # (B, 1 + len(names)): u_max, then the blocks' numbers
    time: bool


def structure(problem) -> tuple:
    """The compensators' part of a problem's compiled structure (() without compensators)."""
    return tuple(declared.key(_declared(b)) for b in problem.compensators)


def layout(problems) -> CompLayout | None:
    """The CompLayout of a batch (None without compensators); rows must share :func:`structure`."""
    if not problems[0].compensators:
        return None
    rows = [[declared.values(_declared(b)) for b in p.compensators] for p in problems]
    keys = {structure(p) for p in problems}
    if len(keys) != 1:
        raise ValueError("problems of a batch must share the compensators' structure")
    names = [f"c{i}_{n}" for i, v in enumerate(rows[0]) for n in v]
    umax = [p.actuator.u_max if p.actuator.u_max is not None else np.inf for p in problems]
    vals = np.array([[u] + [float(x) for v in row for x in v.values()] for u, row in zip(umax, rows)], float)
    blocks = list(problems[0].compensators)
    return CompLayout(blocks, keys.pop(), names, vals, any(b.reads_time for b in blocks))


def comp_source(cl: CompLayout, model: str, smoothing: fr.Smoothing, hard: bool, n_plant: int, n_ctrl: int,
                block_sizes: list[int]) -> str:
    """Python source of ``comp(x, uc_in, u_in, F_in, P, K, s)`` (module docstring)."""
    import sympy as sp
    from sympy.printing.pycode import pycode

    from fricctl.sim.batch.compiled import codegen, record

    S0, _cp = codegen._symbols()
    names = record.layout(comp=cl.names).names  # P's columns: the fixed ones, u_max, the blocks' numbers
    S = dict(S0)
    S.update({n: sp.Symbol(f"P_{n}", real=True) for n in names[len(record.BASE):]})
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
    for i, (blk, ns) in enumerate(zip(cl.blocks, block_sizes)):
        sblk = declared.symbolic(blk, lambda nm, i=i: S[f"c{i}_{nm}"])  # the block over this batch's P columns
        f_i, r_i = sblk.force(t, xp, x[k:k + ns], uc, SYM), list(sblk.rates(t, xp, x[k:k + ns], u, F, SYM))
        if len(r_i) != ns:
            raise NotBatchable(f"compensator {blk.name}: {len(r_i)} rates for {ns} states")
        force = force + f_i
        rates += r_i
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


__all__ = ["CompLayout", "structure", "layout", "comp_source", "compiled"]
