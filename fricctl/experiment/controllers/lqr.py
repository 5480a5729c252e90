"""LQR: u = K x, K by Riccati on the design model's linearisation (:func:`fricctl.design.lqr.lqr`)."""

from __future__ import annotations

from fricctl.experiment.controllers.feedback import FeedbackController


class LQRController(FeedbackController):
    """The linear state feedback of :class:`FeedbackController` (law code 1)."""

    name = "lqr"
    lqi = True  # the integral compensator's state augments its design
    zoh = True  # rig.sampling.discretize: zoh → the LQR of the ZOH model (fricctl.experiment.controllers.design)


CONTROLLER = LQRController()
