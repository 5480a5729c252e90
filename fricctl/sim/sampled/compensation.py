r"""Compensator blocks at the sample instants of a sampled-data loop (docs/rig.md § Compensators, sampled).

The blocks are the continuous ones (the ContinuousBlock protocol of :mod:`fricctl.control.compensators`
and :mod:`fricctl.control.aad`: ``output(t, x_p, x_s)``, ``derivative(t, x_p, x_s, u, F)``), one
definition for the continuous and the sampled loop. At :math:`t_k` for every row:

.. math::

    u_{s,k} = \sum_i \mathrm{output}_i(t_k, \hat x_k, x_{s,i,k}), \qquad
    x_{s,i,k+1} = x_{s,i,k} + T\,\mathrm{derivative}_i(t_k, \hat x_k, x_{s,i,k}, u_k, F_k)

(forward Euler over the sample period) with :math:`\hat x_k = [\hat p, \hat\theta, \hat v, \hat\omega]`
the measured / estimated state (never the true one), :math:`u_{s,k}` added to the controller's
command before the delay, saturation and hold, and :math:`u_k` the force the held command applies
(:meth:`fricctl.sim.sampled.controller.DiscreteController.step`, key ``force``). :math:`F_k` is the
plant's friction law at the *true* state x(t_k) (:func:`true_friction`) — read only by an oracle block (the AAD with
``source: oracle``; idealised), NaN for the others, which never read it. The blocks are per-row
objects (rows of a batch may differ in their parameters): this layer loops over rows.
"""

from __future__ import annotations

import numpy as np

import fricctl.physics.friction as fr


def true_friction(fp: fr.FrictionParams, v, z):
    """The plant's friction law at the true state (LuGre: σ0 z + σ1 ż + σ2 v; a static model: its value at
    v, so a stuck set-valued contact reads F(0), not its constraint force): the oracle's F_k."""
    return fr.friction_force(v, z, fp)


class DiscreteCompensators:
    """The compensator blocks of B rows (``problem.compensators`` of each), stepped at the samples.

    Parameters
    ----------
    problems : list of Problem
        Rows of one structure: the same block kinds in the same order.
    T : float
        Sample period (s).
    """

    def __init__(self, problems, T: float):
        self.T = T
        self.blocks = [tuple(p.compensators) for p in problems]
        self.active = bool(self.blocks and self.blocks[0])
        self.states = [[np.asarray(b.initial_state(), float).copy() for b in row] for row in self.blocks]
        self.names = tuple(nm for b in (self.blocks[0] if self.active else ()) for nm in b.state_names)
        self.oracle = [any(getattr(b, "source", None) == "oracle" for b in row) for row in self.blocks]
        self.friction = [(p.plant.friction, p.plant.vel_index, p.plant) for p in problems]

    def output(self, t: float, xhat) -> np.ndarray:
        """u_s,k (B,) of x̂_k (B, 4)."""
        out = np.zeros(len(self.blocks))
        for b, (row, xs) in enumerate(zip(self.blocks, self.states)):
            out[b] = sum(float(blk.output(t, xhat[b], s)) for blk, s in zip(row, xs))
        return out

    def true_friction(self, b: int, xp) -> float:
        """F_k of row b (:func:`true_friction` at x(t_k))."""
        fp, vi, plant = self.friction[b]
        return float(true_friction(fp, xp[vi], plant.friction_state(xp)))

    def advance(self, t: float, xhat, u, xp, rows) -> None:
        """Forward Euler x_s ← x_s + T·derivative(t_k, x̂_k, x_s, u_k, F_k) for the running rows."""
        for b in rows:
            F = self.true_friction(b, xp[b]) if self.oracle[b] else np.nan
            for i, (blk, s) in enumerate(zip(self.blocks[b], self.states[b])):
                if blk.n_states:
                    self.states[b][i] = s + self.T * np.asarray(blk.derivative(t, xhat[b], s, float(u[b]), F), float)

    def state(self) -> np.ndarray:
        """x_s (B, n_s): every row's block states, concatenated in block order."""
        if not self.names:
            return np.zeros((len(self.blocks), 0))
        return np.stack([np.concatenate(xs) for xs in self.states])


__all__ = ["DiscreteCompensators", "true_friction"]
