"""A closed loop described once, as plain data: the :class:`Problem` both engines run.

A problem is a set of blocks with typed signals, nothing else (no config, no design code)::

    Problem(plant=Plant(kind, params, friction, x0, disturbance),
            controller=StateFeedback(...) | OpenLoop(...) | None,
            compensators=(AADBlock(...), ...),
            actuator=Actuator(u_max),
            horizon=Horizon(t_final, dt_save),
            bounds=Bounds(theta, position),
            solver=SolverOptions(...))

Signals: the plant's state x_p (truth, with its friction force F); the controller and every
compensator read x_p (today the measurement is the true state: the next issue inserts a sensor
block between them) and output a force; u = u_ctrl + Σ u_comp, saturated by the actuator to
|u| ≤ u_max; the plant sees u and F + d_ext(t) (``Plant.disturbance``, an external force acting
like friction: the cart equation gets −d_ext).

**Continuous blocks** (the controller's observer, a compensator) contribute states and
derivatives through one small protocol, :class:`ContinuousBlock`: ``n_states``, ``state_names``,
``initial_state()``, ``output(t, x_p, x_s) -> float`` and ``derivative(t, x_p, x_s, u[, F])``.
The full state is ``X = [plant | controller | compensators…]`` in that order (:meth:`Problem.layout`).

**Discrete blocks** (next issue: sampled controllers and sensors, each at its own rate) will plug
in as a second protocol, ``DiscreteBlock``: ``period``, ``n_memory``, ``initial_memory()``,
``update(t_k, x_p, memory) -> memory`` and ``output(memory) -> float`` (zero-order hold). Their
memory is not part of X: the scipy engine will stop at every sample time t_k (a time event, as
the stick/slip events are now), update the memory and restart the phase; the batched engine will
do the same at its step boundaries. Nothing in the continuous part changes.

:func:`structure_key` says which problems the batched engine can stack: equal keys mean equal
state layout, block kinds and time grid; numbers (masses, friction levels, gains, initial states,
bounds, u_max) may differ from problem to problem.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

import fricctl.physics.friction as fr
from fricctl.physics.plant import BlockParams, CartPoleParams
from fricctl.sim.result import SolverOptions


class ContinuousBlock(Protocol):
    """A block with continuous states x_s that outputs a force (controller observer, compensator)."""

    n_states: int
    state_names: tuple[str, ...]

    def initial_state(self) -> np.ndarray: ...

    def output(self, t: float, xp: np.ndarray, xs: np.ndarray) -> float: ...

    def derivative(self, t: float, xp: np.ndarray, xs: np.ndarray, u: float, F: float) -> np.ndarray:
        """ẋ_s given the applied force u (and, for a compensator, the friction force F)."""


@dataclass
class Plant:
    """The truth plant: cart-pole [p, θ, v, ω] or block [x, v] (+ the LuGre bristle z).

    ``x0`` is the plant's initial state in that order (z included for LuGre). ``disturbance``
    d_ext(t) is an external force acting on the contact like friction (F + d_ext in the plant
    equation), e.g. an injected test signal; None for none.
    """

    kind: str  # "cartpole" | "block"
    params: CartPoleParams | BlockParams
    friction: fr.FrictionParams
    x0: np.ndarray
    disturbance: Callable[[float], float] | None = None

    def __post_init__(self):
        self.x0 = np.asarray(self.x0, dtype=float)
        if self.x0.size != len(self.state_names):
            raise ValueError(f"plant x0 has {self.x0.size} entries, expected {len(self.state_names)} "
                             f"({', '.join(self.state_names)})")

    @property
    def state_names(self) -> tuple[str, ...]:
        base = ("p", "theta", "v", "omega") if self.kind == "cartpole" else ("x", "v")
        return base + (("z",) if self.friction.model == "lugre" else ())

    @property
    def vel_index(self) -> int:
        """Index of the contact's sliding velocity in x_p."""
        return 2 if self.kind == "cartpole" else 1

    @property
    def pos_index(self) -> int:
        return 0


@dataclass(frozen=True)
class Actuator:
    """Force saturation |u| ≤ u_max (None: unsaturated)."""

    u_max: float | None = None


@dataclass(frozen=True)
class Horizon:
    """[0, t_final], saved on the uniform grid of spacing dt_save."""

    t_final: float
    dt_save: float

    @property
    def n_save(self) -> int:
        return int(round(self.t_final / self.dt_save)) + 1

    @property
    def t_save(self) -> np.ndarray:
        return np.linspace(0.0, self.t_final, self.n_save)


@dataclass(frozen=True)
class Bounds:
    """|θ| ≥ theta or |p| ≥ position ends the run with status ``diverged`` (θ: cart-pole only)."""

    theta: float = np.inf
    position: float = np.inf


@dataclass
class Problem:
    """One closed loop, as data (see the module docstring)."""

    plant: Plant
    controller: object | None = None
    compensators: tuple = ()
    actuator: Actuator = field(default_factory=Actuator)
    horizon: Horizon = field(default_factory=lambda: Horizon(10.0, 0.01))
    bounds: Bounds = field(default_factory=Bounds)
    solver: SolverOptions = field(default_factory=SolverOptions)

    def __post_init__(self):
        self.compensators = tuple(self.compensators)
        names = [getattr(c, "name", f"compensator{i}") for i, c in enumerate(self.compensators)]
        if len(set(names)) != len(names):
            raise ValueError(f"compensator names must be unique: {names}")

    # -- layout of X = [plant | controller | compensators…]
    @property
    def layout(self) -> dict[str, slice]:
        """Where each block's states sit in X: {"plant": …, "controller": …, <compensator name>: …}."""
        out = {}
        k = 0
        blocks = [("plant", len(self.plant.state_names)),
                  ("controller", self.controller.n_states if self.controller is not None else 0)]
        blocks += [(getattr(c, "name", f"compensator{i}"), c.n_states) for i, c in enumerate(self.compensators)]
        for name, n in blocks:
            out[name] = slice(k, k + n)
            k += n
        return out

    @property
    def state_names(self) -> tuple[str, ...]:
        names = self.plant.state_names
        if self.controller is not None:
            names = names + tuple(self.controller.state_names)
        for c in self.compensators:
            names = names + tuple(c.state_names)
        return names

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    def initial_state(self) -> np.ndarray:
        parts = [self.plant.x0]
        if self.controller is not None:
            parts.append(self.controller.initial_state())
        parts += [c.initial_state() for c in self.compensators]
        return np.concatenate(parts)

    @property
    def state_bounds(self) -> dict[int, float]:
        """{state index: bound} for the engines' divergence events."""
        if self.plant.kind == "cartpole":
            return {1: self.bounds.theta, 0: self.bounds.position}
        return {0: self.bounds.position}


def structure_key(problem: Problem) -> tuple:
    """Equal keys: the problems can be integrated as one batch (same layout, blocks and grid).

    The NOC policy is shared by a batch, so it enters by identity.
    """
    c = problem.controller
    ctrl = None if c is None else (c.kind, getattr(c, "n_design", 0), getattr(c, "z_source", None),
                                   id(c.policy) if getattr(c, "policy", None) is not None else None)
    f = problem.plant.friction
    return (problem.plant.kind, f.model, f.smoothing, ctrl, tuple(type(b).__name__ for b in problem.compensators),
            problem.plant.disturbance is not None, problem.horizon)


__all__ = ["Problem", "Plant", "Actuator", "Horizon", "Bounds", "ContinuousBlock", "structure_key"]
