r"""What a compensator block declares: its numbers, its structure and its laws over ``ops``.

In the manner of Drake's ``LeafSystem`` (a block declares its state and numeric parameters, then computes
its derivatives), every compensator block (:mod:`fricctl.control.compensators`, :mod:`fricctl.control.aad`)
declares

* ``numbers()``: its per-row numbers, as :class:`Number` entries — an attribute (dotted for a nested
  record: ``params.M``) and the name the generated code gives it (``gain``, ``lam``; the prefix of a
  record's or an array's entries: ``fd_F_c``, ``w0``). A number may differ from row to row of one batch;
* ``structure()``: the values that fix the shape of its laws (state indices, switches, model names);
  rows of one compiled batch share them;
* ``reads_time``: whether its laws read t (the compiled engine then carries t as the last state);
* ``stacks``: whether ``output``/``derivative`` are exactly its laws over numpy with u_c = 0 (the sampled
  loop then evaluates rows of one structure together);
* its laws written once over an ``ops`` namespace (:mod:`fricctl.physics.ops`):
  ``force(t, xp, xs, u_c, ops)`` (its output û; u_c the controller's demand) and
  ``rates(t, xp, xs, u, F, ops)`` (its state rates, given the applied force u and the friction force F).

``output`` and ``derivative`` (the continuous-block protocol the scipy engine and the sampled loop call) are
these laws over numpy. The compiled engine (:mod:`fricctl.sim.batch.compgen`) evaluates the same two laws
on :func:`symbolic` — a copy of the block whose numbers are sympy symbols — and knows no block by name.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from fricctl.errors import NotBatchable

#: the levels of a friction-parameter record a block's estimate reads (kind ``levels``)
LEVELS = ("F_c", "F_s", "v_s", "F_v", "sigma0", "sigma1")
#: the fields of a cart-pole parameter record (kind ``design``)
DESIGN = ("M", "m", "l", "J", "g", "b_p")


@dataclass(frozen=True)
class Number:
    """One declared per-row number of a block.

    Parameters
    ----------
    path : str
        Attribute holding it (dotted for a nested record, e.g. ``params.M``).
    symbol : str
        Its name in the generated code; for kinds ``levels``, ``design`` and ``array`` the prefix of the
        entries' names. Default: the last part of ``path``; "" for a record (bare level names).
    kind : {"scalar", "levels", "design", "array"}
        A float (None reads as ∞: an absent limit); a :class:`fricctl.physics.friction.FrictionParams`
        (its :data:`LEVELS`); a :class:`fricctl.physics.plant.CartPoleParams` (its :data:`DESIGN` fields); a
        1-D float array (one number per entry).
    """

    path: str
    symbol: str | None = None
    kind: str = "scalar"

    @property
    def name(self) -> str:
        if self.symbol is not None:
            return self.symbol
        return "" if self.kind in ("levels", "design") else self.path.split(".")[-1]


def _get(obj, path: str):
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def _set(obj, path: str, value):
    """A shallow copy of ``obj`` with ``path`` set to ``value`` (nested records copied, never mutated; no
    ``__post_init__`` runs: the copy keeps what the block derived from its numbers)."""
    head, _, rest = path.partition(".")
    new = copy.copy(obj)
    object.__setattr__(new, head, _set(getattr(obj, head), rest, value) if rest else value)
    return new


def _fields(num: Number, value, block) -> tuple[str, ...]:
    if num.kind == "levels":
        from fricctl.physics.friction import FrictionParams

        if not isinstance(value, FrictionParams):
            raise NotBatchable(f"compensator {block.name}: {num.path} is not a friction-parameter record")
        return LEVELS
    if num.kind == "design":
        from fricctl.physics.plant import CartPoleParams

        if not isinstance(value, CartPoleParams):
            raise NotBatchable(f"compensator {block.name} without cart-pole design parameters")
        return DESIGN
    raise ValueError(f"{num.kind!r} is not a record kind")


def values(block) -> dict[str, float]:
    """The block's numbers by generated name (the per-row columns of the compiled engine's P)."""
    out: dict[str, float] = {}
    for num in block.numbers():
        v = _get(block, num.path)
        if num.kind == "scalar":
            out[num.name] = math.inf if v is None else float(v)
        elif num.kind == "array":
            out.update({f"{num.name}{j}": float(e) for j, e in enumerate(np.asarray(v, float).reshape(-1))})
        else:
            out.update({f"{num.name}{f}": float(getattr(v, f)) for f in _fields(num, v, block)})
    return out


def symbolic(block, symbol: Callable[[str], object]):
    """A copy of ``block`` whose declared numbers are ``symbol(name)`` (sympy symbols); its structure and
    everything it derived at construction stay."""
    new = block
    for num in block.numbers():
        v = _get(block, num.path)
        if num.kind == "scalar":
            s = symbol(num.name)
        elif num.kind == "array":
            s = np.array([symbol(f"{num.name}{j}") for j in range(np.asarray(v).size)], dtype=object)
        else:
            s = v
            for f in _fields(num, v, block):
                s = _set(s, f, symbol(f"{num.name}{f}"))
        new = _set(new, num.path, s)
    return new


def key(block) -> tuple:
    """The block's part of a compiled structure: its name and declared structure."""
    return (block.name, *block.structure())


class Declared:
    """Defaults of the declaration: no numbers beyond those listed, no time, no states."""

    reads_time = False
    #: ``output``/``derivative`` are ``force``/``rates`` over numpy with u_c = 0, so rows of one structure can be
    #: evaluated together over :data:`fricctl.control.compensators.ops.ROWS` (the sampled loop's stacked path)
    stacks = True

    def numbers(self) -> tuple[Number, ...]:
        return ()

    def structure(self) -> tuple:
        return ()


__all__ = ["Number", "Declared", "values", "symbolic", "key", "LEVELS", "DESIGN"]
