"""Open-loop force signals for identification experiments: u(t) constant, step, ramp or sine."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class OpenLoop:
    """u(t) = offset + {amplitude | amplitude·1(t ≥ t_start) | rate·max(t − t_start, 0) | amplitude·sin 2πft}."""

    signal: str = "constant"
    amplitude: float = 0.0
    t_start: float = 0.0
    rate: float = 0.0
    frequency_hz: float = 0.0
    offset: float = 0.0
    n_states: int = 0
    label: str = "open_loop"
    kind: str = "open_loop"
    state_names: tuple = ()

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


__all__ = ["OpenLoop"]
