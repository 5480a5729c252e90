r"""The controller side of a sampled-data loop, one step at a sample instant, vectorised over rows.

docs/rig.md § Sampled-data loop. At :math:`t_k` for every row:

1. sensors and velocity estimate → :math:`\hat x_k = [\hat p, \hat\theta, \hat v, \hat\omega]`
   (:mod:`fricctl.sim.sampled.sensors`);
2. the design state :math:`x_d = [\hat p - p_{ref}, \hat\theta, \hat v, \hat\omega\ (, z)]` and the
   control law of :mod:`fricctl.control.law` (LQR :math:`u = K x_d` or the NOC polynomial), the
   same functions the continuous engines use, broadcast over the batch axis;
3. the LuGre ẑ observer :math:`\dot{\hat z} = \hat v - |\hat v|\hat z/g(\hat v) - k e` discretised
   by forward Euler at the sample period: :math:`\hat z_{k+1} = \hat z_k + T\,\dot{\hat z}_k`
   (the oracle z source reads the plant's true z(t_k): idealised);
4. the actuator command: a force u_k plus the compensators' u_s,k (:mod:`fricctl.sim.sampled.compensation`),
   saturated to u_max, or a voltage (ideal motor inversion
   :math:`V = (u + b\hat v)/a`, or the law's output itself in voltage-command mode), saturated to
   V_max; then a delay of d whole samples (FIFO, zeros before the first command) and an optional
   slew limit :math:`|c_k - c_{k-1}| \le \Delta`;
5. held until :math:`t_{k+1}` (:mod:`fricctl.sim.sampled.hold`).
"""

from __future__ import annotations

from collections import deque

import numpy as np

import fricctl.physics.friction as fr
from fricctl.control import law
from fricctl.control.observer import observer_rate
from fricctl.sim.sampled.motor import force_to_voltage, held_law, motor_gains


def _stack_friction(fps):
    names = [f for f in fr.FrictionParams.__dataclass_fields__ if f not in ("model", "smoothing")]
    return fr.FrictionParams(**{n: np.array([getattr(p, n) for p in fps], float) for n in names},
                             model=fps[0].model, smoothing=fps[0].smoothing)


class DiscreteController:
    """Steps 2–4 of the module docstring for B rows of one structure.

    Parameters
    ----------
    controllers : list of StateFeedback or None
        One per row (a shared NOC policy).
    specs : list of SampledSpec
    u_max : array (B,)
        Force limit (∞: none).
    """

    def __init__(self, controllers, specs, u_max):
        c0, s0 = controllers[0], specs[0]
        self.B = len(specs)
        self.T = s0.period
        self.none = c0 is None
        self.u_max = np.asarray(u_max, float)
        self.motor = s0.motor is not None
        self.voltage = s0.command == "voltage"
        self.a, self.b, self.v_max = motor_gains([s.motor for s in specs])
        self.slew = np.array([s.slew for s in specs], float)
        self.fifo = deque([np.zeros(self.B)] * s0.delay)
        self.prev = None
        self.z_source = None
        if self.none:
            return
        self.nd = c0.n_design
        self.K = np.stack([np.asarray(c.K, float) for c in controllers], axis=1)  # (nd, B)
        self.p_ref = np.array([c.p_ref for c in controllers], float)
        self.table = law.monomial_table(c0.policy) if c0.policy is not None else None
        self.z_source = c0.z_source if self.nd == 5 else None
        if self.z_source == "observer":
            self.fp = _stack_friction([c.friction for c in controllers])
            self.k_obs = np.array([c.observer_gain for c in controllers], float)
            self.zhat = np.zeros(self.B)

    def law(self, xhat, xp) -> np.ndarray:
        """u_k (B,) of the estimate x̂ (B, 4) (and, for the oracle z, the true state xp (B, n))."""
        if self.none:
            return np.zeros(self.B)
        xd = np.empty((self.nd, self.B))
        xd[0] = xhat[:, 0] - self.p_ref
        xd[1:4] = xhat[:, 1:4].T
        if self.nd == 5:
            xd[4] = self.zhat if self.z_source == "observer" else xp[:, 4]
        if self.table is None:
            return np.asarray(law.linear_law(self.K, xd), float) * np.ones(self.B)
        return np.asarray(law.polynomial_law(self.table[0], self.table[1], xd), float) * np.ones(self.B)

    def step(self, xhat, xp, u_comp=None) -> dict:
        """One sample: the law, ẑ update, command, delay, slew. ``u_comp`` (B,): the compensators'
        force at this sample (:mod:`fricctl.sim.sampled.compensation`), added to the law's output
        before the command (in voltage-command mode as the voltage u_comp/a). Returns the signals of
        this sample (``u``: law output; ``cmd``: command before, ``cmd_sat`` after saturation;
        ``applied``: the held command after delay and slew; ``K``: the held law (2, B); ``force``: the force the
        held command gives at v = v̂, for the observer)."""
        u = self.law(xhat, xp)
        if self.z_source == "observer":
            vh = xhat[:, 2]
            zdot = observer_rate(vh, xhat[:, 0] - self.p_ref, self.zhat, self.fp, self.k_obs)  # ẑ' = ż(v̂, ẑ) − k e
            self.zhat = self.zhat + self.T * zdot
        if u_comp is not None:
            u_tot = u + (u_comp / self.a if self.motor and self.voltage else u_comp)
        else:
            u_tot = u
        if self.motor:
            cmd = u_tot if self.voltage else force_to_voltage(u_tot, xhat[:, 2], self.a, self.b)
            cmd_sat = np.clip(cmd, -self.v_max, self.v_max)
        else:
            cmd = u_tot
            cmd_sat = np.clip(cmd, -self.u_max, self.u_max)
        self.fifo.append(cmd_sat)
        applied = self.fifo.popleft()
        if self.prev is not None and np.any(np.isfinite(self.slew)):
            applied = self.prev + np.clip(applied - self.prev, -self.slew, self.slew)
        self.prev = applied
        force = self.a * applied - self.b * xhat[:, 2] if self.motor else applied
        return {"u": u, "cmd": cmd, "cmd_sat": cmd_sat, "applied": applied, "force": force,
                "K": held_law(applied, self.a, self.b, self.motor)}


__all__ = ["DiscreteController"]
