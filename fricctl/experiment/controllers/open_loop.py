"""Open-loop force u(t) (:class:`fricctl.control.open_loop.OpenLoop`), for identification experiments."""

from __future__ import annotations

from fricctl.experiment.controllers.base import Controller, ControllerInfo


class OpenLoopKind(Controller):
    """u(t) = offset + signal(t): constant, step, ramp or sine; scipy engine only."""

    name = "open_loop"
    unsampled = "an open-loop signal is not sampled"

    def design(self, cfg) -> ControllerInfo:
        return ControllerInfo(self.name, attrs={"signal": cfg.controller.signal})

    def block(self, cfg, info: ControllerInfo):
        from fricctl.control.open_loop import OpenLoop

        c = cfg.controller
        return OpenLoop(c.signal, c.amplitude, c.t_start, c.rate, c.frequency_hz, c.offset)

    def identification(self, c) -> str:
        # a force ramp shows the break-away force; a small sine the pre-sliding loop
        return {"ramp": "break-away (force ramp)", "sine": "pre-sliding (sinusoidal force)"}.get(
            getattr(c, "signal", ""), "")


CONTROLLER = OpenLoopKind()
