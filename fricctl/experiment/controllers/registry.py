"""The controllers by kind: :data:`CONTROLLERS` maps each ``controller.kind`` to its declaration.

An unknown kind is a :class:`fricctl.errors.ConfigError` with the closest kinds ("did you mean"); a config
never reaches it (pydantic's discriminated union refuses the kind first). Adding a controller: a module
beside this one with a ``CONTROLLER`` object, its import here, and its config model in the
``ControllerConfig`` union (docs/architecture.md § How to add a controller).
"""

from __future__ import annotations

import difflib

from fricctl.errors import ConfigError
from fricctl.experiment.controllers import lqr, noc, none, open_loop, velocity_pi
from fricctl.experiment.controllers.base import Controller

#: kind → controller, in the order of the config reference
CONTROLLERS: dict[str, Controller] = {m.CONTROLLER.name: m.CONTROLLER for m in (lqr, noc, open_loop, velocity_pi, none)}


def names() -> tuple[str, ...]:
    """The controller kinds, in the registry's order."""
    return tuple(CONTROLLERS)


def get(kind: str) -> Controller:
    """The declaration of a controller kind; ConfigError with the closest kinds for an unknown one."""
    c = CONTROLLERS.get(kind)
    if c is None:
        close = difflib.get_close_matches(str(kind), names(), n=2, cutoff=0.6)
        hint = f" (did you mean {' or '.join(repr(k) for k in close)}?)" if close else ""
        raise ConfigError(f"unknown controller kind {kind!r}{hint}; known: {', '.join(names())}")
    return c


def of(cfg) -> Controller:
    """The declaration of a config's controller."""
    return get(cfg.controller.kind)


def feedback() -> tuple[str, ...]:
    """The kinds of state feedback designed on the design model (LQR, NOC)."""
    return tuple(n for n, c in CONTROLLERS.items() if c.feedback)


__all__ = ["CONTROLLERS", "names", "get", "of", "feedback"]
