r"""What a friction model declares: its parameters, its state, its force and state rate, its stick/slip.

A friction model is one object (an instance of a subclass of :class:`FrictionModel`, one module per
model, found by name in :mod:`fricctl.physics.models.registry`). In the manner of Drake's
``LeafSystem``, it *declares* what it has and then computes:

* its parameters (:class:`Param`: name, unit, bound, default, description), which the config model,
  ``fricctl schema``, the "has no effect" warnings and the report's names read;
* its state (``states``: the names of z; none for a memoryless model) and its initial value;
* its force :math:`F(v, z)` (:meth:`FrictionModel.force`) and state rate :math:`\dot z(v, z)`
  (:meth:`FrictionModel.rate`), written once over an ``ops`` namespace (:mod:`fricctl.physics.ops`) so the
  same lines build numpy arrays (scipy engine), sympy expressions (design model, batched engine's code);
* whether it is set-valued at v = 0 (:meth:`FrictionModel.is_set_valued`: a hard sign(v), resolved by
  stick/slip events), its sliding level L(v) (:meth:`FrictionModel.level`, for F = L(v) sign(v) + F_v v)
  and the largest force it holds at rest (:meth:`FrictionModel.breakaway`);
* the smooth approximation an augmented design uses (:meth:`FrictionModel.design_smoothing`).

``p`` below is any record with the parameters as attributes (:class:`fricctl.physics.friction.FrictionParams`;
its values may be sympy symbols), ``z`` the model's state: a scalar for a one-state model (a sympy symbol,
a float or an array over rows), for N states a list of N (sympy) or an array whose last axis holds them
(numpy), ignored for a memoryless one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from fricctl.errors import DesignError
from fricctl.physics.ops import NUMPY, Smoothing


#: The parameters every model draws from (:data:`fricctl.physics.models.params.SHARED`), which the compiled
#: engine carries in fixed columns (fricctl/sim/batch/compiled/record.py).
SHARED_NAMES = ("F_c", "F_s", "v_s", "F_v", "sigma0", "sigma1")


@dataclass(frozen=True)
class Param:
    """One declared parameter of a friction model.

    Parameters
    ----------
    name : str
        Field name (of the parameter record and of ``plant.friction``).
    unit : str
        SI unit, as the config reference prints it.
    default : float
        Default value (Table 1 of docs/physics.md § Friction).
    description : str
        What it is, for the config reference.
    lower, upper : float
        Bounds; ``strict`` makes the lower one exclusive (value > lower instead of ≥).
    why : str
        The reason of a bound a model tightens (said in the error message).
    symbol : str
        How messages and reports write it (σ0); the name if empty.
    at_least : str
        Another parameter (same unit) this one may not fall below (F_s ≥ F_c): the config refuses the
        pair, and identification fits it as that one plus a non-negative offset.
    at_least_note : str
        What it means when the fit puts it at that bound (said as a warning).
    shape : {"scalar", "count", "per_element"}
        A float (the default), an integer count (GMS's number of elements) or a list of floats, one per
        element (GMS's k_i, α_i: the bounds apply to each entry; empty: the model's generated default).
    count : str
        For a per-element list: the count parameter its length sets (``elements``).
    """

    name: str
    unit: str
    default: float
    description: str
    lower: float = 0  # an int: the JSON Schema prints "minimum": 0, as before
    strict: bool = False
    upper: float = math.inf
    why: str = ""
    symbol: str = ""
    at_least: str = ""
    at_least_note: str = ""
    shape: str = "scalar"
    count: str = ""

    @property
    def sym(self) -> str:
        """The symbol messages write (σ0), else the name."""
        return self.symbol or self.name

    @property
    def bound(self) -> str:
        """The bound as a reader writes it, e.g. ``sigma0 > 0 N/m`` or ``0 ≤ F_c ≤ 10 N``."""
        op = ">" if self.strict else "≥"
        if math.isfinite(self.upper):
            lo = "<" if self.strict else "≤"
            return f"{self.lower:g} {lo} {self.name} ≤ {self.upper:g} {self.unit}".rstrip()
        return f"{self.name} {op} {self.lower:g} {self.unit}".rstrip()

    def violation(self, value: float, model: str | None = None) -> str | None:
        """None when ``value`` is within the bounds, else the one-line reason (value, unit, bound)."""
        if self.shape == "per_element" and isinstance(value, (list, tuple)):
            for i, x in enumerate(value):
                why = self.violation(float(x), model)
                if why:
                    return f"entry {i + 1} of {len(value)}: {why}"
            return None
        low = value > self.lower if self.strict else value >= self.lower
        if low and value <= self.upper:
            return None
        whose = f" of the {model} model" if model and self.why else ""
        why = self.why or self.description
        return f"{value:g} {self.unit} is outside the bound{whose}: {self.bound} ({why})".replace("  ", " ")

    def tightened(self, **bounds) -> Param:
        """This parameter with a model's own bound (e.g. LuGre's F_c > 0) and its reason ``why``."""
        return replace(self, **bounds)


class FrictionModel:
    """Base of the friction models: the declarations with their defaults and the methods to override.

    Class attributes a model sets:

    ``name``, ``aliases``
        the config's ``plant.friction.model`` values that select it;
    ``label``
        its name in tables and figures;
    ``params``
        the :class:`Param` it reads (its own bounds applied); the other fields of the record change nothing;
    ``states``, ``state_units``
        names (and units) of its internal state z, empty for a memoryless model;
    ``smoothing_fields``
        the fields of :class:`fricctl.physics.ops.Smoothing` its force reads (``sign``/``a`` or ``abs``/``eps``);
    ``hard_sign``
        True when F holds sign(v): set-valued at v = 0 unless the plant's smoothing replaces the sign;
    ``stiff``
        True when its state makes the ODE stiff (``simulation.method: auto`` picks LSODA);
    ``design_as``
        the design kind an augmented design of it amounts to (``nominal``, ``viscous``), None if its own;
    ``batchable``
        whether the batched engine runs it (set once tests/test_batch.py shows it agrees with the scipy
        engine; until then ``check_batchable`` and ``batch_key`` refuse it and sweeps run it on scipy);
    ``seconds_per_second``
        wall time per simulated second of one run (``fricctl reproduce``'s estimate);
    ``identifiable``
        whether ``fricctl identify`` fits it;
    ``steady_map``
        the memoryless model its steady-sliding force is (LuGre: ``exponential``), None for its own name;
    ``design_refused``
        the one-line reason an augmented design of it is refused (empty: the design smooths it);
    ``identify_note``
        what ``fricctl identify --model <name>`` says of a model it does not fit (empty: the generic message);
    ``lugre_fixed``
        for a model with a state that is LuGre with some parameters fixed (Dahl: σ1 = 0, F_s = F_c), those
        LuGre parameters: {name: a value, or the name of the parameter it equals}; ``fricctl identify`` fits
        the others by output error through the LuGre block (``{}`` for LuGre itself, None: not a LuGre case);
    ``auto_candidate``
        whether ``fricctl identify --model auto`` fits it among the candidates (an identifiable model);
    ``identify_route``
        the route of a model with a state fitted otherwise than through the LuGre block: ``"elements"`` (GMS:
        the element stiffnesses of a presliding record, fricctl/identify/gms.py); empty: the default routes.

    A model whose state count depends on its parameters (GMS: N elements) returns the object of a record's
    count from :meth:`specialised`; :meth:`structure` (what fixes the batched engine's code),
    :meth:`row_params` / :meth:`row_param_names` (per-row numbers beyond the compiled engine's fixed columns; by
    default the model's own scalar parameters, :meth:`own_scalars`) and
    :meth:`with_row_symbols` (the record's fields as those numbers' symbols) carry its per-element parameters.
    """

    name: str = ""
    aliases: tuple[str, ...] = ()
    label: str = ""
    params: tuple[Param, ...] = ()
    states: tuple[str, ...] = ()
    state_units: tuple[str, ...] = ()
    smoothing_fields: frozenset[str] = frozenset()
    hard_sign: bool = False
    stiff: bool = False
    design_as: str | None = None
    batchable: bool = False
    seconds_per_second: float = 0.015
    identifiable: bool = False
    steady_map: str | None = None
    design_refused: str = ""
    identify_note: str = ""
    lugre_fixed: dict | None = None
    auto_candidate: bool = True
    identify_route: str = ""

    # ------------------------------------------------------------------ declarations, derived
    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def field_names(self) -> tuple[str, ...]:
        """Names of the parameters it reads, in declaration order."""
        return tuple(q.name for q in self.params)

    @property
    def frictionless(self) -> bool:
        """True for the model of no friction (F = 0 whatever the parameters)."""
        return self.design_as == "nominal"

    @property
    def steady_model(self) -> str:
        """The memoryless model whose force is this one's in steady sliding (its own name if memoryless)."""
        return self.steady_map or self.name

    def param(self, name: str) -> Param | None:
        """The declaration of parameter ``name`` (None: the model does not read it)."""
        return next((q for q in self.params if q.name == name), None)

    def specialised(self, p) -> FrictionModel:
        """The model object of record ``p`` (itself, unless its state count depends on ``p``)."""
        return self

    def structure(self, p) -> dict:
        """Record fields that fix the generated code's shape (GMS: ``elements``); none for a fixed model."""
        return {}

    def own_scalars(self) -> tuple[str, ...]:
        """The scalar parameters this model declares beyond the shared ones (:data:`SHARED_NAMES`, the compiled
        engine's fixed columns): each becomes a per-row number of the batched engine by default."""
        return tuple(q.name for q in self.params if q.shape == "scalar" and q.name not in SHARED_NAMES)

    def row_params(self, p) -> tuple:
        """Per-row numbers of record ``p`` beyond the engine's fixed parameter vector (in :meth:`row_param_names`'
        order): by default the values of :meth:`own_scalars` (none for a model of the shared parameters only)."""
        return tuple(float(getattr(p, n)) for n in self.own_scalars())

    def row_param_names(self) -> tuple[str, ...]:
        """The names of :meth:`row_params` (the columns of P after the fixed ones)."""
        return self.own_scalars()

    def with_row_symbols(self, S: dict) -> dict:
        """Record fields built from the symbols ``S`` of :meth:`row_param_names` (batched engine's code): so a
        declared parameter of the model's own varies per row in the generated code, not baked in as its default."""
        return {n: S[n] for n in self.own_scalars()}

    def initial_state(self, z0: float = 0.0) -> tuple[float, ...]:
        """z(0): the config's ``plant.initial.z`` for a one-state model, nothing for a memoryless one."""
        return (float(z0),) * self.n_states

    def check(self, p) -> str | None:
        """A cross-field condition the parameters break (one line), or None: a declared ``at_least`` pair
        (F_s ≥ F_c) of parameters this model reads. Single bounds: :meth:`Param.violation`."""
        read = set(self.field_names)
        for q in self.params:
            if q.at_least in read and getattr(p, q.name) < getattr(p, q.at_least):
                return f"{q.name} ({getattr(p, q.name):g}) must be ≥ {q.at_least} ({getattr(p, q.at_least):g})"
        return None

    # ------------------------------------------------------------------ the laws
    def force(self, v, z, p, ops=NUMPY, smoothing: Smoothing | None = None):
        """F(v, z): the force of the track on the body (it opposes motion)."""
        raise NotImplementedError

    def rate(self, v, z, p, ops=NUMPY, smoothing: Smoothing | None = None):
        """ż(v, z) of the internal state (models with ``states`` only)."""
        raise ValueError(f"friction model {self.name!r} has no internal state")

    def level(self, v, p, ops=NUMPY):
        """Sliding level L(v) of F = L(v) sign(v) + F_v v (0 for a model without a sign term)."""
        return 0 * v

    def is_set_valued(self, p) -> bool:
        """True when F has a hard sign at v = 0 (stick/slip must be resolved by the engine)."""
        return self.hard_sign and p.smoothing.sign == "exact"

    def breakaway(self, p) -> float:
        """Largest force the contact holds at v = 0 (0 for a model that does not stick)."""
        return 0.0

    # ------------------------------------------------------------------ design
    def design_smoothing(self, sm: Smoothing) -> Smoothing:
        """The smoothing an augmented design applies to this model (its own fields of ``sm``).

        Raises DesignError when a piece the model needs smoothed (a sign, |v|) is left exact: the design
        model must be differentiable at the origin.
        """
        if self.design_refused:
            raise DesignError(self.design_refused)
        if "sign" in self.smoothing_fields:
            if sm.sign == "exact":
                raise DesignError("augmented design of a hard sign needs smoothing.sign = sigmoid or dirac")
            return Smoothing(sign=sm.sign, a=sm.a)
        if "abs" in self.smoothing_fields:
            if sm.abs == "exact":
                raise DesignError(f"augmented {self.label} design needs smoothing.abs = sqrt (|v| → sqrt(v²+ε))")
            return Smoothing(abs="sqrt", eps=sm.eps)
        return Smoothing()

    def design_needs(self) -> tuple[str, str] | None:
        """(smoothing field, what it must be) for an augmented design, or None (nothing to smooth)."""
        if "sign" in self.smoothing_fields:
            return "sign", "sigmoid or dirac"
        if "abs" in self.smoothing_fields:
            return "abs", "sqrt (|v| ≈ sqrt(v²+ε))"
        return None

    def __repr__(self) -> str:
        return f"<friction model {self.name}>"


__all__ = ["Param", "FrictionModel"]
