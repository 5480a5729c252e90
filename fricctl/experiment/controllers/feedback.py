"""State feedback designed on the design model (LQR and NOC share it): u = K x or the NOC policy u(x).

:class:`FeedbackController` designs the LQR of the design model's linearisation (with the motor, ZOH or the
integral state of an ``integral`` compensator: LQI) and builds the
:class:`fricctl.control.feedback.StateFeedback` block; a subclass adds its policy in :meth:`FeedbackController.policy`.
"""

from __future__ import annotations

import time

from fricctl.errors import DesignError
from fricctl.experiment.controllers.base import Controller, ControllerInfo


class FeedbackController(Controller):
    """LQR on the design model's linearisation; a subclass may replace u = K x by a policy."""

    feedback = True
    batchable = True
    law_code = 1  # u = K x

    def check(self, cfg) -> str | None:
        if cfg.plant.kind != "cartpole":  # designed on the cart-pole's model
            return f"the {cfg.plant.kind} plant takes only 'open_loop', 'velocity_pi' or 'none' controllers"
        return None

    def policy(self, cfg, dm, Q, R, attrs: dict, groups: dict):
        """The policy replacing u = K x (None: the linear law); may add to ``attrs`` and ``groups``."""
        return None

    def design(self, cfg) -> ControllerInfo:
        from fricctl.design.lqr import lqi, lqr
        from fricctl.experiment.controllers.design import discretized_lqr, make_design_model, motor_design_model

        c = cfg.controller
        t0 = time.perf_counter()
        dm = make_design_model(cfg)
        n = dm.n
        Q, R = c.Q_matrix(n), c.R_matrix()
        A, B = dm.linearize()
        A, B = motor_design_model(cfg, A, B)
        integral = next((x for x in cfg.compensators if x.kind == "integral"), None)
        extra_arrays = {}
        disc: dict = {}
        try:
            if integral is None:
                K, P, E = lqr(A, B, Q, R)
                K, P, E, disc = discretized_lqr(cfg, A, B, Q, R, (K, P, E))
            else:  # LQI: ξ = ∫(p − p_ref) dt as an extra design state; the state part K_x is the controller's gain
                K, K_i, P, E = lqi(A, B, Q, R, integral.q_i, index=0)
                extra_arrays["K_i"] = K_i
        except DesignError as exc:  # name the config section the error is about
            raise DesignError(f"controller: {exc}") from None
        attrs = {
            "design_model": dm.kind,
            "smoothing": dm.smoothing,
            "design_friction_model": dm.friction_model,
            "design_states": list(dm.state_names),
            "order": 1,
        }
        attrs.update(disc)
        if integral is not None:
            attrs["integral"] = "LQI: u = K x + K_i ∫(p − p_ref) dt; P and the eigenvalues are the augmented design's"
        groups: dict = {}
        pol_obj = self.policy(cfg, dm, Q, R, attrs, groups)
        attrs["design_time"] = time.perf_counter() - t0
        if pol_obj is not None:
            dt = getattr(pol_obj, "design_time", None)
            for k in ("expansion", "recursion", "total"):
                if hasattr(dt, k):
                    attrs[f"design_time_{k}"] = float(getattr(dt, k))
        if n == 5 and c.design.z_source:
            attrs["z_source"] = c.design.z_source
        return ControllerInfo(
            kind=c.kind,
            arrays={"A": A, "B": B, "K": K, "P": P, "Q": Q, "R": R, "closed_loop_eigenvalues": E, **extra_arrays},
            attrs=attrs, groups=groups, policy=pol_obj, design_model=dm,
        )

    def block(self, cfg, info: ControllerInfo):
        """:class:`fricctl.control.feedback.StateFeedback`; p_ref and the observer's plant friction are the
        run's (``cfg``), so one design (``info``) serves configs that differ only in those."""
        import numpy as np

        from fricctl.control.feedback import StateFeedback
        from fricctl.experiment.controllers.design import design_friction

        c = cfg.controller
        n = info.design_model.n
        return StateFeedback(
            K=np.asarray(info.arrays["K"])[0], n_design=n, policy=info.policy,
            z_source=c.design.z_source if n == 5 else None, friction=design_friction(cfg),
            observer_gain=c.design.observer_gain, p_ref=cfg.metrics.p_ref, label=c.kind,
        )

    def batch_structure(self, cfg) -> tuple[int, str | None]:
        f = cfg.plant.friction
        aug_z = cfg.controller.design.model == "augmented" and f.law.n_states > 0  # the design has the friction state z
        n_design = 4 + f.law.n_states if aug_z else 4
        return n_design, (cfg.controller.design.z_source if aug_z else None)
