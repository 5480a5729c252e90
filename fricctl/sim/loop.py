"""Closed-loop assembly: truth plant + controller (+ compensator) → one vector field.

The full simulated state is ``X = [plant | controller | compensator]``:

* plant: cart-pole [p, θ, v, ω] (+ z for LuGre), or block [x, v] (+ z);
* controller: the LuGre observer state ẑ when the design model feeds back z with
  ``z_source = observer`` (docs/physics.md § Smooth approximations: ẑ' = v − |v| ẑ / g(v) − k e, e = p − p_ref);
* compensator: e.g. the AAD's parameters θ and observer filter (``fricctl.control.aad``).

``rhs(t, X, F)`` takes the friction force as an argument so the simulator can impose the stick
force or the slip force of a set-valued model; for smooth models ``friction_force(t, X)`` gives F.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

import fricctl.physics.friction as fr
from fricctl.physics.plant import BlockParams, CartPoleParams, block_accel, cartpole_accel
from fricctl.sim.scipy_engine import SetValuedFriction, SmoothFriction


class Compensator(Protocol):
    """A block with internal state that adds to the control: u = u_ctrl + output."""

    n_states: int

    def initial_state(self) -> np.ndarray: ...

    def output(self, t: float, xp: np.ndarray, xs: np.ndarray) -> float: ...

    def derivative(self, t: float, xp: np.ndarray, xs: np.ndarray, u: float, F: float) -> np.ndarray: ...


@dataclass
class StateFeedback:
    """u = policy(x_d), x_d = [p − p_ref, θ, v, ω (, z or ẑ)] — LQR (u = Kx) or NOC."""

    policy: Callable[[np.ndarray], float]
    n_design: int  # 4, or 5 when z is fed back
    z_source: str | None = None  # "oracle" | "observer" | None
    friction: fr.FrictionParams | None = None  # for the observer's g(v)
    observer_gain: float = 0.0
    p_ref: float = 0.0
    label: str = "lqr"

    @property
    def n_states(self) -> int:
        return 1 if (self.n_design == 5 and self.z_source == "observer") else 0

    def initial_state(self) -> np.ndarray:
        return np.zeros(self.n_states)

    def output(self, t, xp, xc) -> float:
        xd = np.empty(self.n_design)
        xd[0] = xp[0] - self.p_ref
        xd[1:4] = xp[1:4]
        if self.n_design == 5:
            xd[4] = xp[4] if self.z_source == "oracle" else xc[0]
        return float(self.policy(xd))

    def derivative(self, t, xp, xc, u) -> np.ndarray:
        if self.n_states == 0:
            return np.zeros(0)
        v, zh = xp[2], xc[0]
        e = xp[0] - self.p_ref
        # standard LuGre observer (Canudas de Wit et al. 1995): ẑ' = v − |v| ẑ / g(v) − k e
        return np.array([fr.lugre_zdot(v, zh, self.friction) - self.observer_gain * e])


@dataclass
class OpenLoop:
    """u(t): constant, step, ramp or sine (identification experiments)."""

    signal: str = "constant"
    amplitude: float = 0.0
    t_start: float = 0.0
    rate: float = 0.0
    frequency_hz: float = 0.0
    offset: float = 0.0
    n_states: int = 0
    label: str = "open_loop"

    def initial_state(self):
        return np.zeros(0)

    def output(self, t, xp, xc) -> float:
        if self.signal == "constant":
            return self.amplitude + self.offset
        if self.signal == "step":
            return self.offset + (self.amplitude if t >= self.t_start else 0.0)
        if self.signal == "ramp":
            return self.offset + self.rate * max(t - self.t_start, 0.0)
        return self.offset + self.amplitude * np.sin(2 * np.pi * self.frequency_hz * t)

    def derivative(self, t, xp, xc, u):
        return np.zeros(0)


@dataclass
class ClosedLoop:
    """Everything the simulator needs for one run."""

    kind: str  # "cartpole" | "block"
    params: CartPoleParams | BlockParams
    friction: fr.FrictionParams
    controller: object | None = None
    compensator: Compensator | None = None
    u_max: float | None = None
    plant_names: tuple[str, ...] = ()
    #: where each block's states sit in X: {"plant": slice, "controller": slice, "compensator": slice}
    layout: dict = field(default_factory=dict)

    def __post_init__(self):
        base = ("p", "theta", "v", "omega") if self.kind == "cartpole" else ("x", "v")
        if self.friction.model == "lugre":
            base = base + ("z",)
        self.plant_names = base
        npl = len(base)
        nc = self.controller.n_states if self.controller is not None else 0
        ns = self.compensator.n_states if self.compensator is not None else 0
        self.layout = {"plant": slice(0, npl), "controller": slice(npl, npl + nc),
                       "compensator": slice(npl + nc, npl + nc + ns)}

    # -- layout
    @property
    def n_plant(self) -> int:
        return len(self.plant_names)

    @property
    def names(self) -> tuple[str, ...]:
        nc = self.layout["controller"].stop - self.layout["controller"].start
        ns = self.layout["compensator"].stop - self.layout["compensator"].start
        comp_names = tuple(getattr(self.compensator, "state_names", [f"comp{i}" for i in range(ns)]))
        return self.plant_names + tuple(f"zhat{i}" if nc == 1 else f"ctrl{i}" for i in range(nc)) + comp_names

    @property
    def vel_index(self) -> int:
        return 2 if self.kind == "cartpole" else 1

    @property
    def pos_index(self) -> int:
        return 0

    def initial_state(self, plant_x0) -> np.ndarray:
        parts = [np.asarray(plant_x0, dtype=float)]
        if self.controller is not None:
            parts.append(self.controller.initial_state())
        if self.compensator is not None:
            parts.append(self.compensator.initial_state())
        return np.concatenate(parts)

    # -- signals
    def control(self, t, X) -> tuple[float, float, float]:
        """(u applied, u of the controller, u of the compensator)."""
        xp, xc, xs = X[self.layout["plant"]], X[self.layout["controller"]], X[self.layout["compensator"]]
        uc = self.controller.output(t, xp, xc) if self.controller is not None else 0.0
        us = self.compensator.output(t, xp, xs) if self.compensator is not None else 0.0
        u = uc + us
        if self.u_max is not None:
            u = float(np.clip(u, -self.u_max, self.u_max))
        return u, uc, us

    def rhs(self, t, X, F) -> np.ndarray:
        xp, xc, xs = X[self.layout["plant"]], X[self.layout["controller"]], X[self.layout["compensator"]]
        u, _, _ = self.control(t, X)
        dX = np.empty_like(X)
        if self.kind == "cartpole":
            pdd, thdd = cartpole_accel(xp[1], xp[3], u, F, self.params)
            dX[0], dX[1], dX[2], dX[3] = xp[2], xp[3], pdd, thdd
            vi = 2
        else:
            dX[0] = xp[1]
            dX[1] = block_accel(t, xp[0], u, F, self.params)
            vi = 1
        if self.friction.model == "lugre":
            dX[vi + (2 if self.kind == "cartpole" else 1)] = fr.lugre_zdot(xp[vi], xp[-1], self.friction)
        if self.controller is not None and self.controller.n_states:
            dX[self.layout["controller"]] = self.controller.derivative(t, xp, xc, u)
        if self.compensator is not None and self.compensator.n_states:
            dX[self.layout["compensator"]] = self.compensator.derivative(t, xp, xs, u, F)
        return dX

    def friction_spec(self) -> SetValuedFriction | SmoothFriction:
        p = self.friction
        vi = self.vel_index
        if p.is_set_valued:
            return SetValuedFriction(level=lambda v: float(fr.stribeck_level(v, p)), F_v=p.F_v, breakaway=p.breakaway)
        if p.model == "lugre":
            return SmoothFriction(lambda t, X: float(fr.lugre_force(X[vi], X[self.n_plant - 1], p)))
        return SmoothFriction(lambda t, X: float(fr.static_friction(X[vi], p)))
