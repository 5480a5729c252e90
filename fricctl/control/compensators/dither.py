r"""Dither: a sinusoid added to the command (docs/compensators.md § dither).

.. math:: u_d(t) = A \sin(2\pi f t + \varphi)

A fast dither keeps the contact moving through v = 0 (it "smooths" the friction seen by the slow
loop); the classic reference is Armstrong-Hélouvry, Dupont and Canudas de Wit (1994), § 5.2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import fricctl.physics.friction as fr
from fricctl.control.compensators.base import Stateless
from fricctl.control.declared import Declared, Number


def dither_force(t, amplitude, frequency_hz, phase, ops=fr.NUMPY):
    r"""u_d = A sin(2π f t + φ) (N)."""
    return amplitude * ops.sin(2 * np.pi * frequency_hz * t + phase)


@dataclass
class Dither(Stateless, Declared):
    """Dither block (no states).

    Parameters
    ----------
    amplitude : float
        A (N), ≥ 0. A = 0 is the uncompensated loop exactly.
    frequency_hz : float
        f (Hz).
    phase : float
        φ (rad).
    """

    amplitude: float
    frequency_hz: float
    phase: float = 0.0
    name = "dither"

    reads_time = True

    def numbers(self):
        return Number("amplitude"), Number("frequency_hz"), Number("phase")

    def force(self, t, xp, xs, u_c, ops=fr.NUMPY):
        return dither_force(t, self.amplitude, self.frequency_hz, self.phase, ops)

    def rates(self, t, xp, xs, u, F, ops=fr.NUMPY):
        return []

    def output(self, t, xp, xs) -> float:
        return float(self.force(t, xp, xs, 0.0))


__all__ = ["Dither", "dither_force"]
