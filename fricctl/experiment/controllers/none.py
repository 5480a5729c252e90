"""No controller: u = 0 (the batched engine's law code 0)."""

from __future__ import annotations

from fricctl.experiment.controllers.base import Controller


class NoController(Controller):
    """u = 0: the block is None on both engines."""

    name = "none"
    batchable = True
    law_code = 0


CONTROLLER = NoController()
