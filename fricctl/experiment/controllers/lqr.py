"""LQR: u = K x, K by Riccati on the design model's linearisation (:func:`fricctl.design.lqr.lqr`)."""

from __future__ import annotations

from fricctl.experiment.controllers.feedback import FeedbackController


class LQRController(FeedbackController):
    """The linear state feedback of :class:`FeedbackController` (law code 1)."""

    name = "lqr"


CONTROLLER = LQRController()
