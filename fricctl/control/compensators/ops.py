"""Operations the compensator laws need beyond :data:`fricctl.physics.friction.NUMPY`/``SYMPY``.

The laws of :mod:`fricctl.control.compensators` and :mod:`fricctl.control.aad` are written once over
an ``ops`` namespace: on floats and numpy arrays (the scipy engine, ``ops.name == "numpy"``) and on
sympy symbols (the compiled engine generates its code from them, :mod:`fricctl.sim.batch.compgen`).
A vector law is written over numpy arrays; over sympy the arrays hold expressions (dtype object).

A third namespace, :data:`ROWS` (``ops.name == "rows"``), evaluates a law for many rows at once (the
sampled loop's blocks at a sample instant, :mod:`fricctl.sim.sampled.compensation`): every scalar of the
law is a :class:`Rows`, a float array over the rows that numpy treats as one opaque entry, so a vector
law's arrays hold Rows (dtype object) as they hold expressions over sympy, and each arithmetic operation
is one numpy operation over the rows. The law's text is the same; only the entries differ.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import sympy as sp


class Rows:
    """One scalar of a law for B rows: a float array (B,) behind the scalar operators. Not array-like
    for numpy (no ``__array__``, ``__len__``), so an object array of Rows has the law's own shape."""

    __slots__ = ("a",)

    def __init__(self, a):
        self.a = a

    def __repr__(self):
        return f"Rows({self.a!r})"

    def __bool__(self):  # a law that branches on a value cannot run over rows (the caller falls back)
        raise TypeError("a law branched on the value of a per-row quantity")


def _v(x):
    return x.a if isinstance(x, Rows) else x


def _binary(fn):
    # an ndarray operand (a law's vector of Rows, dtype object) applies the operation entry by entry itself
    def op(x, y):
        if type(y) is Rows:
            return Rows(fn(x.a, y.a))
        return NotImplemented if isinstance(y, np.ndarray) else Rows(fn(x.a, y))

    def rop(x, y):
        return NotImplemented if isinstance(y, np.ndarray) else Rows(fn(y, x.a))

    return op, rop


def _power(x, y):
    """x ** y as the scalar path computes it: numpy's array power with a scalar exponent takes a fast path
    (x ** 2 as x·x) that differs from the scalar pow() in the last bit for some x; an exponent array does not."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    shape = np.broadcast_shapes(x.shape, y.shape)
    return np.power(np.broadcast_to(x, shape), np.broadcast_to(y, shape).copy())


for _name, _fn in (("add", np.add), ("sub", np.subtract), ("mul", np.multiply), ("truediv", np.true_divide),
                   ("pow", _power), ("and", np.logical_and), ("or", np.logical_or)):
    _f, _r = _binary(_fn)
    setattr(Rows, f"__{_name}__", _f)
    setattr(Rows, f"__r{_name}__", _r)
for _name, _fn in (("lt", np.less), ("le", np.less_equal), ("gt", np.greater), ("ge", np.greater_equal)):
    setattr(Rows, f"__{_name}__", _binary(_fn)[0])
Rows.__neg__ = lambda x: Rows(-x.a)
Rows.__pos__ = lambda x: x
Rows.__abs__ = lambda x: Rows(np.abs(x.a))


def _lift(fn):
    return lambda x: Rows(fn(x.a)) if isinstance(x, Rows) else fn(x)


def _erf(x):
    import scipy.special  # as fricctl.physics.ops: only the dirac smoothing needs it

    return scipy.special.erf(x)


#: The numpy operations on :class:`Rows` (a float or int argument is a value shared by the rows).
ROWS = SimpleNamespace(name="rows", **{n: _lift(f) for n, f in (
    ("exp", np.exp), ("sqrt", np.sqrt), ("tanh", np.tanh), ("erf", _erf), ("sign", np.sign), ("abs", np.abs),
    ("sin", np.sin), ("cos", np.cos))})


def stack_rows(values) -> Rows | float:
    """The Rows of one quantity over the rows (its per-row values), or the float itself if all rows share
    it exactly (bit for bit)."""
    a = np.asarray(values, dtype=float)
    return float(a[0]) if a.size and np.all(a.view(np.int64) == a[:1].view(np.int64)) else Rows(a)


def over_rows(ops) -> bool:
    """True for the :data:`ROWS` namespace."""
    return ops.name == "rows"


def symbolic(ops) -> bool:
    """True for the sympy namespace."""
    return ops.name == "sympy"


def where(cond, a, b, ops):
    """a if cond else b (sympy: Piecewise((a, cond), (b, True)))."""
    if symbolic(ops):
        return sp.Piecewise((a, cond), (b, True))
    if over_rows(ops):
        return Rows(np.where(_v(cond), _v(a), _v(b))) if isinstance(cond, Rows) else (a if cond else b)
    return a if cond else b


def clip(x, lo, hi, ops):
    """min(max(x, lo), hi) (numpy: np.clip)."""
    if symbolic(ops):
        return sp.Min(sp.Max(x, lo), hi)
    if over_rows(ops):
        return Rows(np.minimum(np.maximum(_v(x), _v(lo)), _v(hi)))
    return np.clip(x, lo, hi)


def elementwise(fn, a, ops):
    """fn over every entry of a (a numpy ufunc on arrays; entry by entry over sympy expressions)."""
    if symbolic(ops) or over_rows(ops):
        out = np.empty(np.shape(a), dtype=object)
        out.reshape(-1)[:] = [fn(e) for e in np.ravel(a)]
        return out
    return fn(a)


def scalar(x, ops):
    """float(x) on numpy (the blocks return Python floats), x itself over sympy and over rows."""
    return x if symbolic(ops) or over_rows(ops) else float(x)


def empty(n: int, ops) -> np.ndarray:
    """An array of n entries for a law's output (dtype object over sympy and over rows)."""
    return np.empty(n, dtype=object) if symbolic(ops) or over_rows(ops) else np.empty(n)


def active(x) -> bool:
    """Is an optional term on: a symbol (a per-row parameter of the compiled engine), per-row values (rows
    share whether it is on: the blocks' structure) or a number > 0."""
    return isinstance(x, (sp.Basic, Rows)) or x > 0


__all__ = ["Rows", "ROWS", "stack_rows", "over_rows", "symbolic", "where", "clip", "elementwise", "scalar", "empty", "active"]
