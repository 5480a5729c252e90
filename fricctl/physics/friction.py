"""Friction: the parameter record and the model-independent entry points (docs/physics.md § Friction).

Each model is one object declared in its own module of :mod:`fricctl.physics.models` (its parameters,
state, force, state rate, stick/slip); this module holds the record of parameter values the engines
pass around (:class:`FrictionParams`, whose ``model`` names the model) and functions that ask the
model object of a record, so that no caller branches on a model's name. The laws are written over an
``ops`` namespace (:data:`NUMPY` or :data:`SYMPY`, :mod:`fricctl.physics.ops`), so the same expression
builds the float arrays the simulator integrates and the sympy expressions of the design model and of
the batched engine (``tests/test_friction.py`` checks that the two agree).

Models (seed equations 1–5), with v the sliding velocity and F the force of the track on the body
(it opposes motion):

* ``none``:        F = 0                                          (:mod:`fricctl.physics.models.none`)
* ``viscous``:     F = F_v v                                      (:mod:`~fricctl.physics.models.viscous`)
* ``coulomb``:     F = F_c sign(v) + F_v v  (the seed's "Da Vinci" model; :mod:`~fricctl.physics.models.coulomb`)
* ``exponential``: F = (F_c + (F_s − F_c) e^{−(v/v_s)²}) sign(v) + F_v v   (Stribeck;
  :mod:`~fricctl.physics.models.stribeck`)
* ``lugre``:       F = σ0 z + σ1 ż + σ2 v,  ż = v − |v| z / g(v),
  g(v) = (F_c + (F_s − F_c) e^{−(v/v_s)²}) / σ0               (:mod:`~fricctl.physics.models.lugre`)
* ``dahl``:        F = σ0 z + F_v v,  ż = v − σ0 |v| z / F_c        (:mod:`~fricctl.physics.models.dahl`)
* ``gms``:         F = Σ k_i z_i + F_v v, N stick/slip elements     (:mod:`~fricctl.physics.models.gms`)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from fricctl.physics.models import params as _P
from fricctl.physics.models.lugre import lugre_force, lugre_g, lugre_steady_state_z, lugre_zdot
from fricctl.physics.models.registry import model_of, names
from fricctl.physics.ops import (  # noqa: F401  (re-exported: the namespaces callers know from here)
    EXACT, NUMPY, SYMPY, AbsApprox, SignApprox, Smoothing, _erf, dirac_delta, smooth_abs, smooth_sign)

#: the model names (aliases resolved by the config), from the registry
FrictionModel = Literal[names()]


@dataclass(frozen=True)
class FrictionParams:
    """Friction parameters; the levels default to Table 1 of docs/physics.md § Friction.

    The defaults, units and bounds are declared once, in :mod:`fricctl.physics.models.params`; ``model``
    names the model object (:func:`fricctl.physics.models.registry.get`) that reads them. ``F_v`` is both
    the viscous coefficient of the static models and σ2 of LuGre. The model defaults to ``"none"``
    (frictionless), as an experiment config without ``friction.model`` does; these defaults are the
    config's (``fricctl.experiment.config`` reads them from here).
    """

    model: FrictionModel = "none"
    F_c: float = _P.F_c.default  # Coulomb level (N)
    F_s: float = _P.F_s.default  # static / break-away level (N)
    v_s: float = _P.v_s.default  # Stribeck velocity (m/s)
    F_v: float = _P.F_v.default  # viscous coefficient = σ2 (N·s/m)
    sigma0: float = _P.sigma0.default  # bristle stiffness (N/m)
    sigma1: float = _P.sigma1.default  # bristle damping (N·s/m)
    elements: int = _P.elements.default  # GMS: number of elements N
    k: tuple[float, ...] = _P.k.default  # GMS: element stiffnesses (N/m); () → σ0/N each
    alpha: tuple[float, ...] = _P.alpha.default  # GMS: element shares (Σ = 1); () → 2i/(N(N+1))
    C: float = _P.C.default  # GMS: attraction rate (N/s)
    smoothing: Smoothing = field(default_factory=Smoothing)

    @property
    def law(self):
        """The model object (:class:`fricctl.physics.models.base.FrictionModel`) of ``model``."""
        return model_of(self)

    @property
    def has_state(self) -> bool:
        """True for a model with an internal state (LuGre's bristle deflection z)."""
        return model_of(self).n_states > 0

    @property
    def is_set_valued(self) -> bool:
        """True when F has a hard sign at v = 0 (stick/slip must be resolved)."""
        return model_of(self).is_set_valued(self)

    @property
    def breakaway(self) -> float:
        """Largest force the contact holds at v = 0: F_s (Stribeck) or F_c (Coulomb), else 0."""
        return model_of(self).breakaway(self)


def stribeck_level(v, p: FrictionParams, ops=NUMPY):
    """Sliding level L(v) of the model: F_c + (F_s − F_c) e^{−(v/v_s)²} (Stribeck, LuGre), F_c (Coulomb)."""
    return model_of(p).level(v, p, ops)


def static_friction(v, p: FrictionParams, ops=NUMPY, smoothing: Smoothing | None = None):
    """Friction force of the memoryless models at velocity v.

    With the exact sign this is the value for v ≠ 0; at v = 0 the hard models are set-valued
    and the simulator resolves stick/slip (``fricctl.sim.scipy_engine``).
    """
    m = model_of(p)
    if m.n_states:
        raise ValueError(f"static_friction: model {p.model!r} has an internal state; use friction_force")
    return m.force(v, None, p, ops, smoothing)


def friction_force(v, z, p: FrictionParams, ops=NUMPY, smoothing: Smoothing | None = None):
    """Friction force F(v, z) of any model (z, the model's state, ignored by a memoryless one)."""
    return model_of(p).force(v, z, p, ops, smoothing)


def friction_rate(v, z, p: FrictionParams, ops=NUMPY, smoothing: Smoothing | None = None):
    """ż(v, z) of the model's internal state (a model with a state only)."""
    return model_of(p).rate(v, z, p, ops, smoothing)


__all__ = ["FrictionParams", "Smoothing", "EXACT", "NUMPY", "SYMPY", "smooth_sign", "smooth_abs", "dirac_delta",
           "stribeck_level", "static_friction", "friction_force", "friction_rate", "lugre_g", "lugre_zdot",
           "lugre_force", "lugre_steady_state_z"]
