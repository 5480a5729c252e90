"""Velocity PI over a staircase of set-points (:class:`fricctl.control.velocity_pi.VelocityPI`): the F–v map."""

from __future__ import annotations

from fricctl.experiment.controllers.base import Controller, ControllerInfo


class VelocityPIKind(Controller):
    """u = kp (v_ref − v) + ki ∫(v_ref − v) dt; scipy engine only."""

    name = "velocity_pi"

    def check(self, cfg) -> str | None:
        if cfg.plant.kind == "cartpole":  # it holds the cart's speed: the pendulum would fall
            return ("velocity_pi runs on the block plant or the cart with its pendulum locked "
                    "(plant.kind: cartpole_locked), not on the swinging cart-pole")
        return None

    def design(self, cfg) -> ControllerInfo:
        c = cfg.controller
        return ControllerInfo(self.name, attrs={"kp": c.kp, "ki": c.ki})

    def block(self, cfg, info: ControllerInfo):
        from fricctl.control.velocity_pi import VelocityPI

        c = cfg.controller
        # v is state 2 of the cart-pole [p, θ, v, ω], state 1 of a block [x, v]
        return VelocityPI(c.kp, c.ki, c.v_min, c.v_max, c.steps, c.dwell, c.alternate, c.travel,
                          vel_index=2 if cfg.plant.kind == "cartpole" else 1)

    def identification(self, c) -> str:
        return "the F–v map (held speeds)"


CONTROLLER = VelocityPIKind()
