r"""Stick/slip mode logic of hard (set-valued) friction, compiled (docs/physics.md § Friction).

Mode s ∈ {−1, 0, +1}: slip left / stick / slip right. The event function of a mode is

* slip: :math:`g = s\,v` (the slip ends when g reaches 0),
* stick: :math:`g = |F_{st}| - F_{break}` (the contact breaks away when g > 0),

with :math:`F_{break} = L(0)` (F_c, or F_s for the Stribeck curve). At v = 0 the mode is resolved
by the set-valued rule: stick iff :math:`|F_{st}| \le F_{break}`, otherwise slip towards
:math:`\operatorname{sign}(F_{st})`.
"""

from __future__ import annotations

import numba

import fricctl.sim.batch.compiled.cache  # noqa: F401  (numba cache keyed by content; before any @njit)
from fricctl.sim.batch.compiled.field import breakaway, stick_force


@numba.njit
def event_fn(vf, mode, x, acc):
    """g of the current mode (see the module docstring); the stick branch evaluates at v = 0."""
    if mode != 0:
        return mode * x[2]
    v0 = x[2]
    x[2] = 0.0
    Fst, _u = stick_force(vf, x, acc)
    x[2] = v0
    return abs(Fst) - breakaway(vf)


@numba.njit
def crossed(mode, g):
    """Has the event of ``mode`` happened at a state with event value g?"""
    return (mode != 0 and g <= 0.0) or (mode == 0 and g > 0.0)


@numba.njit
def resolve(vf, x, acc):
    """Mode at state x: sign(v) if v ≠ 0; at v = 0 stick iff |F_st| ≤ F_break, else sign(F_st)."""
    if x[2] > 0.0:
        return 1
    if x[2] < 0.0:
        return -1
    Fst, _u = stick_force(vf, x, acc)
    if abs(Fst) <= breakaway(vf):
        return 0
    return 1 if Fst > 0 else -1


@numba.njit
def switch(vf, mode, x, acc):
    """New mode after an event of ``mode`` at x (x[2] is set to 0: the event happens at v = 0).

    A stuck row whose event fired but that re-resolves to stick is numerically at the threshold:
    it breaks away towards sign(F_st)."""
    x[2] = 0.0
    new = resolve(vf, x, acc)
    if mode == 0 and new == 0:
        Fst, _u = stick_force(vf, x, acc)
        new = 1 if Fst > 0 else -1
    return new
