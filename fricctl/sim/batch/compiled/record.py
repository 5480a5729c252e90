r"""The parameter record of a compiled row: the columns of P by name, declared once.

A row's numbers travel to the compiled code as one float vector P (a row of the (B, n_P) array). Its
layout is

.. code-block:: text

    [ BASE (16 columns) | the friction model's own numbers | u_max, the compensators' numbers ]

* :data:`BASE`: the cart-pole parameters (:class:`fricctl.physics.plant.CartPoleParams`), the friction
  parameters every model draws from (:data:`fricctl.physics.models.params.SHARED`), the plant smoothing's a and ε
  (0 for hard friction, which does not use them), the position reference and the z-observer gain;
* the model's own per-row numbers (:meth:`fricctl.physics.models.base.FrictionModel.row_param_names`: by
  default every scalar parameter the model declares beyond the shared ones; GMS's k_i, α_i, C; none for the
  models shipped before GMS);
* with compensators: ``u_max`` (the saturation of u = u_c + u_s), then each block's declared numbers
  (:mod:`fricctl.control.declared`), named ``c<i>_<name>`` by :func:`fricctl.sim.batch.compgen.layout`.

Everything that reads P reads it through this record: the generated code unpacks ``P_<name> = P[i]``
from :meth:`Record.names`; the integrator's own reads (F_v of the slip force, p_ref of the design state,
u_max with compensators) are :func:`BASE.index` constants; the rows of a batch are :func:`rows`. The
order is therefore written in one place (before: three lists that had to agree).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from fricctl.physics.models.params import SHARED


@dataclass(frozen=True)
class Column:
    """One column of P: its name, unit and where a batch's rows take it from (``read(loop, hard)`` → (B,)
    or a scalar for all rows)."""

    name: str
    unit: str
    read: Callable


def _cartpole(name: str, unit: str) -> Column:
    return Column(name, unit, lambda loop, hard: getattr(loop.rows.cp, name))


def _friction(name: str, unit: str) -> Column:
    return Column(name, unit, lambda loop, hard: getattr(loop.rows.fp, name))


def _smoothing(name: str, field: str) -> Column:  # hard friction has no smoothed sign or |v|: 0
    return Column(name, "m/s", lambda loop, hard: 0.0 if hard else float(getattr(loop.smoothing, field)))


class Record:
    """An ordered set of named columns (a parameter record): ``names``, ``index(name)``, ``len``."""

    def __init__(self, names):
        self.names = tuple(names)
        self._index = {n: i for i, n in enumerate(self.names)}
        if len(self._index) != len(self.names):
            raise ValueError(f"parameter record with a repeated name: {self.names}")

    def index(self, name: str) -> int:
        """The column of ``name`` (KeyError naming the record's columns if it has none)."""
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"no column {name!r} in the parameter record ({', '.join(self.names)})") from None

    def __len__(self) -> int:
        return len(self.names)

    def __contains__(self, name) -> bool:
        return name in self._index

    def __repr__(self) -> str:
        return f"Record({', '.join(self.names)})"


#: The fixed columns, in order (module docstring).
COLUMNS = (
    _cartpole("M", "kg"), _cartpole("m", "kg"), _cartpole("l", "m"), _cartpole("J", "kg m²"),
    _cartpole("g", "m/s²"), _cartpole("b_p", "N m s/rad"),
    *(_friction(q.name, q.unit) for q in SHARED),  # the friction parameters every model draws from (declared once)
    _smoothing("a_p", "a"), _smoothing("eps_p", "eps"),
    Column("p_ref", "m", lambda loop, hard: loop.rows.p_ref),
    Column("k_obs", "1/s", lambda loop, hard: loop.rows.k_obs),
)
BASE = Record(c.name for c in COLUMNS)

#: The saturation column of a loop with compensators, right after BASE (such loops have no model numbers:
#: :func:`fricctl.sim.batch.check_batchable` refuses compensators with a multi-state friction model).
U_MAX = "u_max"


def layout(own=(), comp=None) -> Record:
    """The record of one structure: BASE, the model's own numbers ``own``, then (``comp``: the compensators'
    column names, None without compensators) ``u_max`` and those."""
    tail = () if comp is None else (U_MAX, *comp)
    if comp is not None and own:
        raise ValueError("compensators with a friction model of its own per-row numbers")
    return Record((*BASE.names, *own, *tail))


def rows(loop, hard: bool) -> tuple[np.ndarray, Record]:
    """(P (B, n_P), its record) of a batch (:class:`fricctl.sim.batch.BatchLoop`) for the kernel of ``hard``
    friction: BASE from :data:`COLUMNS`, the model's own numbers (``loop.friction_rows``), then with
    compensators u_max and the blocks' numbers (``loop.comp.values``)."""
    B = loop.B
    cols = [np.broadcast_to(np.asarray(c.read(loop, hard), float), (B,)) for c in COLUMNS]
    parts = [np.stack(cols, axis=1)]
    own = getattr(loop, "friction_rows", None)
    own_names = ()
    if own is not None and own.shape[1]:  # named by the model object of the rows' N (GMS: k_1..k_N, α_1..α_N, C)
        own_names = loop.problems[0].plant.friction.law.row_param_names()
        parts.append(own)
    cl = getattr(loop, "comp", None)
    comp_names = None
    if cl is not None:
        comp_names = tuple(cl.names)
        parts.append(cl.values)  # u_max, then the blocks' numbers
    rec = layout(own_names, comp_names)
    P = np.ascontiguousarray(np.hstack(parts) if len(parts) > 1 else parts[0])
    if P.shape[1] != len(rec):
        raise ValueError(f"parameter rows of {P.shape[1]} columns for the record's {len(rec)}")
    return P, rec


__all__ = ["Column", "Record", "COLUMNS", "BASE", "U_MAX", "layout", "rows"]
