"""State feedback on the design state, with the LuGre observer (docs/physics.md § Controllers).

``u = π(x_d)``, ``x_d = [p − p_ref, θ, v, ω (, z or ẑ)]``: the LQR gain ``u = K x_d`` or a NOC
polynomial policy. With an augmented LuGre design (n_design = 5) the fifth entry is the plant's
bristle state (``z_source = "oracle"``) or the observer state ẑ (``"observer"``), a continuous
state of this block::

    ẑ' = v − |v| ẑ / g(v) − k e,   e = p − p_ref      (Canudas de Wit et al. 1995)

The block follows the continuous-block protocol of :mod:`fricctl.sim.problem`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import fricctl.physics.friction as fr
from fricctl.control import law
from fricctl.control.observer import observer_rate


@dataclass
class StateFeedback:
    """u = K x_d (``policy`` None) or u = policy(x_d) (NOC), x_d = [p − p_ref, θ, v, ω (, z or ẑ)].

    Parameters
    ----------
    K : array (n_design,)
        The LQR gain of the design (also kept for a NOC policy: its linear part).
    n_design : int
        4, or 5 when z is fed back.
    policy : callable, optional
        The NOC polynomial policy ``policy(x_d)`` (``fricctl.design.noc``); None for LQR.
    z_source : {"oracle", "observer", None}
    friction : FrictionParams, optional
        The plant friction whose g(v) the observer uses.
    observer_gain : float
        k of the observer.
    p_ref : float
        Position reference (m).
    """

    K: np.ndarray
    n_design: int
    policy: object | None = None
    z_source: str | None = None
    friction: fr.FrictionParams | None = None
    observer_gain: float = 0.0
    p_ref: float = 0.0
    label: str = "lqr"

    @property
    def kind(self) -> str:
        """"lqr" (gain) or "noc" (polynomial policy)."""
        return "lqr" if self.policy is None else "noc"

    @property
    def observer(self) -> bool:
        return self.n_design == 5 and self.z_source == "observer"

    @property
    def n_states(self) -> int:
        return 1 if self.observer else 0

    @property
    def state_names(self) -> tuple[str, ...]:
        return ("zhat0",) if self.observer else ()

    def initial_state(self) -> np.ndarray:
        return np.zeros(self.n_states)

    def design_state(self, xp, xc) -> np.ndarray:
        """x_d = [p − p_ref, θ, v, ω (, z or ẑ)] from the plant state xp and the block's state xc
        (:func:`fricctl.control.law.design_state` on x = [x_p | x_c])."""
        x = np.concatenate([xp, xc]) if self.observer else xp
        z_index = xp.size if self.observer else 4
        return law.design_state(x, self.p_ref, self.n_design, z_index, np.empty(self.n_design))

    def output(self, t, xp, xc) -> float:
        xd = self.design_state(xp, xc)
        if self.policy is None:
            # law.linear_law's u = Σ_i K_i x_d,i, evaluated by numpy's dot: its summation order is the
            # one the stored numbers were made with (the sequential loop moves the LuGre/LSODA runs by
            # up to 2e-7 relative: round-off amplified by the solver's step selection)
            return float(self.K @ xd)
        # the NOC policy's own numpy evaluation of u = Σ_k c_k Π_i x_d,i^e_ki (law.polynomial_law over
        # law.monomial_table(policy) is the same polynomial, summed in another order)
        return float(np.asarray(self.policy(xd)).reshape(-1)[0])

    def derivative(self, t, xp, xc, u) -> np.ndarray:
        if self.n_states == 0:
            return np.zeros(0)
        v, zh = xp[2], xc[0]
        e = xp[0] - self.p_ref
        return np.array([observer_rate(v, e, zh, self.friction, self.observer_gain)])  # ẑ' = ż(v, ẑ) − k e


__all__ = ["StateFeedback"]
