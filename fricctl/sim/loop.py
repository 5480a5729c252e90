"""A :class:`fricctl.sim.problem.Problem` assembled into one vector field for the scipy engine.

The full state is ``X = [plant | controller | compensators…]`` (``Problem.layout``):

* plant: cart-pole [p, θ, v, ω] or block [x, v], then the friction model's state (LuGre's z);
* controller: e.g. the LuGre observer state ẑ of :class:`fricctl.control.feedback.StateFeedback`;
* compensators: e.g. the AAD's parameters θ and observer filter (:mod:`fricctl.control.aad`).

``rhs(t, X, F)`` takes the friction force as an argument so the simulator can impose the stick
force or the slip force of a set-valued model; :meth:`ClosedLoop.friction_spec` says how F is
determined (:class:`SetValuedFriction` or :class:`SmoothFriction`). The plant sees F + d_ext(t)
when the problem carries a disturbance.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from fricctl.control import law
from fricctl.control.feedback import StateFeedback  # noqa: F401  (re-exported)
from fricctl.control.open_loop import OpenLoop  # noqa: F401  (re-exported)
from fricctl.physics.plant import block_accel, cartpole_accel
from fricctl.sim.problem import Problem


@dataclass(frozen=True)
class SetValuedFriction:
    """Hard friction F ∈ L(v)·Sign(v) + F_v v with break-away level ``breakaway`` = L(0)."""

    level: Callable[[float], float]
    F_v: float
    breakaway: float


@dataclass(frozen=True)
class SmoothFriction:
    """Friction as a function of the (full) state: F = force(t, X)."""

    force: Callable[[float, np.ndarray], float]


class ClosedLoop:
    """The vector field, control signal and friction law of a problem."""

    def __init__(self, problem: Problem):
        self.problem = problem
        pl = problem.plant
        self.kind, self.params, self.friction = pl.kind, pl.params, pl.friction
        self.controller = problem.controller
        self.compensators = problem.compensators
        self.u_max = problem.actuator.u_max
        self.disturbance = pl.disturbance
        self.plant_names = pl.state_names
        self.layout = problem.layout
        self.names = problem.state_names
        self.vel_index = pl.vel_index
        self.pos_index = pl.pos_index
        self._comp_slices = [self.layout[k] for k in list(self.layout)[2:]]
        self.friction_law = pl.friction.law  # the friction model object (fricctl/physics/models/)
        zs = pl.friction_states
        # where its state sits in X (the plant comes first): an index for one state (the laws take a scalar z),
        # the slice for N (GMS: the laws take the N values), None for a memoryless model
        self._zi = None if zs.stop == zs.start else (zs.start if zs.stop - zs.start == 1 else zs)

    @property
    def n_plant(self) -> int:
        return len(self.plant_names)

    # -- signals
    def control(self, t, X) -> tuple[float, float, float]:
        """(u applied, u of the controller, u of the compensators), u = sat(u_ctrl + Σ u_comp)."""
        xp, xc = X[self.layout["plant"]], X[self.layout["controller"]]
        uc = self.controller.output(t, xp, xc) if self.controller is not None else 0.0
        us = 0.0
        for blk, sl in zip(self.compensators, self._comp_slices):
            us += blk.output(t, xp, X[sl])
        u = uc + us
        if self.u_max is not None:
            u = float(law.saturate(u, self.u_max))
        return u, uc, us

    def rhs(self, t, X, F) -> np.ndarray:
        if self.disturbance is not None:
            F = F + self.disturbance(t)
        xp, xc = X[self.layout["plant"]], X[self.layout["controller"]]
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
        if self._zi is not None:  # ż of the friction model's state (LuGre's bristles, GMS's elements)
            dX[self._zi] = self.friction_law.rate(xp[vi], xp[self._zi], self.friction)
        if self.controller is not None and self.controller.n_states:
            dX[self.layout["controller"]] = self.controller.derivative(t, xp, xc, u)
        for blk, sl in zip(self.compensators, self._comp_slices):
            if blk.n_states:
                dX[sl] = blk.derivative(t, xp, X[sl], u, F)
        return dX

    def friction_spec(self) -> SetValuedFriction | SmoothFriction:
        p, fl = self.friction, self.friction_law
        vi, zi = self.vel_index, self._zi
        if p.is_set_valued:  # F ∈ L(v) Sign(v) + F_v v
            return SetValuedFriction(level=lambda v: float(fl.level(v, p)), F_v=p.F_v, breakaway=p.breakaway)
        if zi is not None:  # F(v, z)
            return SmoothFriction(lambda t, X: float(fl.force(X[vi], X[zi], p)))
        return SmoothFriction(lambda t, X: float(fl.force(X[vi], None, p)))


__all__ = ["ClosedLoop", "SetValuedFriction", "SmoothFriction", "StateFeedback", "OpenLoop"]
