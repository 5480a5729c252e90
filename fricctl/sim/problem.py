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

**The discrete side** (``Problem.sampled``, a :class:`fricctl.sim.sampled.spec.SampledSpec`; None:
continuous loop): the controller, sensors, velocity estimator, delay and motor run at the sample
instants t_k = kT only, written once in numpy over the rows of a batch
(:mod:`fricctl.sim.sampled`). Their memory is not part of X: both engines integrate each interval
[t_k, t_{k+1}] of the continuous plant with the held command u = K_0 + K_1 v
(:class:`fricctl.sim.sampled.hold.HeldCommand`) as the controller, restarting at every t_k from the
state reached (the stick/slip mode re-resolved there). Nothing in the continuous part changes.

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
    """The truth plant: cart-pole [p, θ, v, ω] or block [x, v] (+ the friction model's state, as LuGre's z).

    ``x0`` is the plant's initial state in that order (the friction state included: :attr:`friction_states`). ``disturbance``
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
    def mechanical_names(self) -> tuple[str, ...]:
        """The mechanical states: cart-pole [p, θ, v, ω] or block [x, v]."""
        return ("p", "theta", "v", "omega") if self.kind == "cartpole" else ("x", "v")

    @property
    def state_names(self) -> tuple[str, ...]:
        """The mechanical states, then the friction model's own (its ``states``: LuGre's z)."""
        return self.mechanical_names + tuple(self.friction.law.states)

    @property
    def friction_states(self) -> slice:
        """Where the friction model's internal state sits in x_p (an empty slice for a memoryless model)."""
        n = len(self.mechanical_names)
        return slice(n, n + self.friction.law.n_states)

    def friction_state(self, xp):
        """The friction state of x_p (rows or one state) as the model's laws take it: x_p[…, z] for one
        state, the slice for several, 0.0 for none."""
        sl = self.friction_states
        n = sl.stop - sl.start
        if n == 0:
            return 0.0
        return xp[..., sl.start] if n == 1 else xp[..., sl]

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
    """|θ| ≥ theta or |p| ≥ position ends the run with status ``diverged`` (θ: cart-pole only);
    |p| ≥ track (the end stops of a finite track, ±track from its centre) with ``hit_track_limit``."""

    theta: float = np.inf
    position: float = np.inf
    track: float = np.inf

    @property
    def p_stop(self) -> float:
        """The position bound the engines watch: min(position, track)."""
        return min(self.position, self.track)

    def track_hit(self, p_end: float, t_end: float, theta_end: float = 0.0):
        """(message, info) if a run that stopped as ``diverged`` at (t_end, p_end) reached an end
        stop of the track (side +1 right, −1 left), else None (the status is then ``diverged``)."""
        if not (self.track <= self.position and abs(p_end) >= self.track * (1 - 1e-6) and abs(theta_end) < self.theta):
            return None
        side = 1 if p_end > 0 else -1
        msg = (f"the cart hit the {'right' if side > 0 else 'left'} end stop (p = {side * self.track:+g} m) "
               f"at t = {t_end:.6g} s")
        return msg, {"track_side": side, "track_time": float(t_end)}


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
    #: the discrete controller side (fricctl.sim.sampled.spec.SampledSpec); None: continuous loop
    sampled: object | None = None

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
            return {1: self.bounds.theta, 0: self.bounds.p_stop}
        return {0: self.bounds.p_stop}


def structure_key(problem: Problem) -> tuple:
    """Equal keys: the problems can be integrated as one batch (same layout, blocks and grid).

    The NOC policy is shared by a batch, so it enters by identity.
    """
    c = problem.controller
    ctrl = None if c is None else (c.kind, getattr(c, "n_design", 0), getattr(c, "z_source", None),
                                   id(c.policy) if getattr(c, "policy", None) is not None else None)
    f = problem.plant.friction
    shape = tuple(sorted(f.law.structure(f).items()))  # GMS: its N (a different state layout); () for the others
    key = (problem.plant.kind, f.model, f.smoothing, ctrl, tuple(type(b).__name__ for b in problem.compensators),
           problem.plant.disturbance is not None, problem.horizon) + ((shape,) if shape else ())
    return key if problem.sampled is None else key + (problem.sampled.key(),)


__all__ = ["Problem", "Plant", "Actuator", "Horizon", "Bounds", "ContinuousBlock", "structure_key"]
