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
``source: oracle``; idealised), NaN for the others, which never read it.

The blocks are per-row objects (rows of a batch may differ in their parameters). Rows whose blocks share
their structure (:mod:`fricctl.control.declared`: a block's declared structure and numbers, as the
compiled engine reads them) are evaluated together: each block's laws ``force``/``rates`` (the same laws
its ``output``/``derivative`` evaluate) run once over :data:`fricctl.control.compensators.ops.ROWS` on a
copy of the block whose numbers are float arrays over the rows (:func:`fricctl.control.declared.symbolic`;
:class:`_Stack`). Blocks that declare ``stacks = False`` (the feedforward's break-away assist reads the
controller's demand through a callable, the adaptive Coulomb block its acceleration model through one) make
the whole batch loop over rows, calling each block's ``output``/``derivative``: the same laws, one row at a
time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import fricctl.physics.friction as fr
from fricctl.control import declared
from fricctl.control.compensators.ops import ROWS, Rows, stack_rows


def true_friction(fp: fr.FrictionParams, v, z):
    """The plant's friction law at the true state (LuGre: σ0 z + σ1 ż + σ2 v; a static model: its value at
    v, so a stuck set-valued contact reads F(0), not its constraint force): the oracle's F_k."""
    return fr.friction_force(v, z, fp)


def _entries(a) -> np.ndarray:
    """Object array of Rows over the leading axis of a (n, B) float array: a law's vector over rows."""
    out = np.empty(a.shape[0], dtype=object)
    out[:] = [Rows(r) for r in a]
    return out


def _values(x, n: int) -> np.ndarray:
    """A law's result over rows (a Rows, or a number shared by the rows) as a float array (n,)."""
    return np.broadcast_to(np.asarray(x.a if isinstance(x, Rows) else x, float), (n,))


#: Batches of at least this many rows evaluate their blocks stacked (fewer: row by row, which costs less
#: than the stacked path's per-operation overhead; the two give the same numbers bit for bit).
STACK_ROWS = 16


@dataclass
class _Stack:
    """Rows of one block structure: row 0's blocks (their structure and laws), each block's numbers as Rows
    (a float where the rows share it) and states (n_i, B_g)."""

    rows: np.ndarray  # indices into the batch
    blocks: list
    S: list  # per block: name → Rows or float
    xs: list  # per block: (n_i, B_g) float
    oracle: bool

    def bound(self, S: list) -> list:
        """The blocks with the numbers ``S`` (:func:`fricctl.control.declared.symbolic`)."""
        return [declared.symbolic(b, Si.__getitem__) for b, Si in zip(self.blocks, S)]

    def subset(self, m: np.ndarray) -> list:
        """S of the rows ``m`` (a boolean mask over the stack's rows)."""
        return [{k: Rows(v.a[m]) if isinstance(v, Rows) else v for k, v in S.items()} for S in self.S]


class DiscreteCompensators:
    """The compensator blocks of B rows (``problem.compensators`` of each), stepped at the samples.

    Parameters
    ----------
    problems : list of Problem
        Rows of one structure: the same block kinds in the same order.
    T : float
        Sample period (s).
    stacked : bool, optional
        Evaluate rows of one block structure together (module docstring); False: row by row (the reference
        the stacked path is checked against); None: stacked from :data:`STACK_ROWS` rows.
    """

    def __init__(self, problems, T: float, stacked: bool | None = None):
        self.T = T
        self.blocks = [tuple(p.compensators) for p in problems]
        self.active = bool(self.blocks and self.blocks[0])
        self.states = [[np.asarray(b.initial_state(), float).copy() for b in row] for row in self.blocks]
        self.names = tuple(nm for b in (self.blocks[0] if self.active else ()) for nm in b.state_names)
        self.oracle = [any(getattr(b, "source", None) == "oracle" for b in row) for row in self.blocks]
        self.friction = [(p.plant.friction, p.plant.vel_index, p.plant) for p in problems]
        if stacked is None:
            stacked = len(problems) >= STACK_ROWS
        self.stacks = self._stack() if stacked and self.active else None
        self._subsets: dict = {}

    def _stack(self):
        """The :class:`_Stack` of each block structure, or None if a block does not stack."""
        from fricctl.errors import NotBatchable

        if not all(getattr(b, "stacks", False) for row in self.blocks for b in row):
            return None
        try:
            vals = [[declared.values(b) for b in row] for row in self.blocks]
            keys = [tuple(declared.key(b) for b in row) for row in self.blocks]
        except NotBatchable:
            return None
        groups: dict = {}
        for b, k in enumerate(keys):
            groups.setdefault(k, []).append(b)
        out = []
        for idx in groups.values():
            row0 = self.blocks[idx[0]]
            S = [{k: stack_rows([vals[b][i][k] for b in idx]) for k in vals[idx[0]][i]} for i in range(len(row0))]
            xs = [np.stack([self.states[b][i] for b in idx], axis=1) for i in range(len(row0))]
            out.append(_Stack(np.asarray(idx), list(row0), S, xs, self.oracle[idx[0]]))
        self._bound_all = [g.bound(g.S) for g in out]
        return out

    def output(self, t: float, xhat) -> np.ndarray:
        """u_s,k (B,) of x̂_k (B, 4)."""
        out = np.zeros(len(self.blocks))
        if self.stacks is not None:
            for g, blocks in zip(self.stacks, self._bound_all):
                xp = _entries(xhat[g.rows].T)
                total = 0
                for blk, xs in zip(blocks, g.xs):
                    total = total + blk.force(t, xp, _entries(xs), 0.0, ROWS)
                out[g.rows] = _values(total, g.rows.size)
            return out
        for b, (row, xs) in enumerate(zip(self.blocks, self.states)):
            out[b] = sum(float(blk.output(t, xhat[b], s)) for blk, s in zip(row, xs))
        return out

    def true_friction(self, b: int, xp) -> float:
        """F_k of row b (:func:`true_friction` at x(t_k))."""
        fp, vi, plant = self.friction[b]
        return float(true_friction(fp, xp[vi], plant.friction_state(xp)))

    def advance(self, t: float, xhat, u, xp, rows) -> None:
        """Forward Euler x_s ← x_s + T·derivative(t_k, x̂_k, x_s, u_k, F_k) for the running rows."""
        if self.stacks is not None:
            run = np.zeros(len(self.blocks), bool)
            run[list(rows)] = True
            for j, g in enumerate(self.stacks):
                m = run[g.rows]
                if not m.any():
                    continue
                r = g.rows[m]
                key = (j, r.tobytes())
                if key not in self._subsets:  # changes only when a row leaves
                    self._subsets = {k: v for k, v in self._subsets.items() if k[0] != j}
                    self._subsets[key] = self._bound_all[j] if m.all() else g.bound(g.subset(m))
                blocks = self._subsets[key]
                F = Rows(np.array([self.true_friction(b, xp[b]) for b in r])) if g.oracle else np.nan
                xpr, ur = _entries(xhat[r].T), Rows(np.asarray(u, float)[r])
                for blk, xs in zip(blocks, g.xs):
                    if not xs.shape[0]:
                        continue
                    x_m = xs[:, m]
                    rates = blk.rates(t, xpr, _entries(x_m), ur, F, ROWS)
                    xs[:, m] = x_m + self.T * np.stack([_values(d, r.size) for d in rates])
            return
        for b in rows:
            F = self.true_friction(b, xp[b]) if self.oracle[b] else np.nan
            for i, (blk, s) in enumerate(zip(self.blocks[b], self.states[b])):
                if blk.n_states:
                    self.states[b][i] = s + self.T * np.asarray(blk.derivative(t, xhat[b], s, float(u[b]), F), float)

    def state(self) -> np.ndarray:
        """x_s (B, n_s): every row's block states, concatenated in block order."""
        if not self.names:
            return np.zeros((len(self.blocks), 0))
        if self.stacks is not None:
            out = np.empty((len(self.blocks), len(self.names)))
            for g in self.stacks:
                out[g.rows] = np.concatenate(g.xs, axis=0).T
            return out
        return np.stack([np.concatenate(xs) for xs in self.states])


__all__ = ["DiscreteCompensators", "true_friction"]
