"""Operations the compensator laws need beyond :data:`fricctl.physics.friction.NUMPY`/``SYMPY``.

The laws of :mod:`fricctl.control.compensators` and :mod:`fricctl.control.aad` are written once over
an ``ops`` namespace: on floats and numpy arrays (the scipy engine, ``ops.name == "numpy"``) and on
sympy symbols (the compiled engine generates its code from them, :mod:`fricctl.sim.batch.compgen`).
A vector law is written over numpy arrays; over sympy the arrays hold expressions (dtype object).
"""

from __future__ import annotations

import numpy as np
import sympy as sp


def symbolic(ops) -> bool:
    """True for the sympy namespace."""
    return ops.name == "sympy"


def where(cond, a, b, ops):
    """a if cond else b (sympy: Piecewise((a, cond), (b, True)))."""
    if symbolic(ops):
        return sp.Piecewise((a, cond), (b, True))
    return a if cond else b


def clip(x, lo, hi, ops):
    """min(max(x, lo), hi) (numpy: np.clip)."""
    if symbolic(ops):
        return sp.Min(sp.Max(x, lo), hi)
    return np.clip(x, lo, hi)


def elementwise(fn, a, ops):
    """fn over every entry of a (a numpy ufunc on arrays; entry by entry over sympy expressions)."""
    if symbolic(ops):
        return np.array([fn(e) for e in np.ravel(a)], dtype=object).reshape(np.shape(a))
    return fn(a)


def scalar(x, ops):
    """float(x) on numpy (the blocks return Python floats), x itself over sympy."""
    return x if symbolic(ops) else float(x)


def empty(n: int, ops) -> np.ndarray:
    """An array of n entries for a law's output (dtype object over sympy)."""
    return np.empty(n, dtype=object) if symbolic(ops) else np.empty(n)


def active(x) -> bool:
    """Is an optional term on: a symbol (a per-row parameter of the compiled engine) or a number > 0."""
    return isinstance(x, sp.Basic) or x > 0


__all__ = ["symbolic", "where", "clip", "elementwise", "scalar", "empty", "active"]
