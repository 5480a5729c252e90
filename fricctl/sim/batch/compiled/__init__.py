"""Compiled (numba) batch engine: adaptive Dormand–Prince 5(4) per row, rows in parallel threads.

See :mod:`fricctl.sim.batch` for the method. The package:

* :mod:`.tableau` — the Dormand–Prince coefficients (A, B, C, E, P as scipy's ``RK45``);
* :mod:`.dopri` — stage sums, error norm, step-size factor, continuous extension, bound crossing;
* :mod:`.field` — the row's closed-loop vector field (control law of :mod:`fricctl.control.law`,
  smooth or stick/slip friction), the physics taken as first-class compiled functions;
* :mod:`.stepper`, :mod:`.events`, :mod:`.stickslip` — one step, event location (Illinois), modes;
* :mod:`.record` — the parameter record: the columns of a row's P by name;
* :mod:`.signature` — the entry points' grouped arguments and their types;
* :mod:`.engine` — the row integrator and its entry point, compiled for four kinds (rows lo ≤ b < hi, the GIL released);
* :mod:`.rodas_tableau`, :mod:`.rodas`, :mod:`.implicit` — the implicit Rodas4 method for stiff smooth
  loops (docs/solvers.md): coefficients, Jacobian/LU/step arithmetic, its row integrator and entry point;
* :mod:`.threads` — the rows of a batch spread over threads;
* :mod:`.build` — the entry points compiled once per install (announced, locked, verified), and
  :func:`~.build.integrate`, the one call from Python (a :class:`RowProblem`);
* :mod:`.codegen` — the generated physics (sympy → source in the cache folder);
* :mod:`.outcomes` — outcome codes → run status and message.

This module is the glue from a :class:`fricctl.sim.batch.BatchLoop` to the kernel; numba is only
imported when a batch runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fricctl.control.law import monomial_table
from fricctl.errors import NotBatchable
from fricctl.sim.batch.compiled.outcomes import SUCCESS, outcome
from fricctl.sim.batch.compiled.record import Record
from fricctl.sim.batch.compiled.record import rows as record_rows


def numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover
        return False
    return True


def _policy_table(policy, nd: int):
    """Monomial table (exponents (M, n) int, coefficients (M,)) of a NOC policy, checked against
    ``policy(x)`` at random states (NotBatchable if they differ)."""
    exps, coef = monomial_table(policy)
    if exps.shape[1] != nd:
        raise NotBatchable(f"NOC policy has {exps.shape[1]} states, expected {nd}")
    x = np.random.default_rng(1).uniform(-0.3, 0.3, (8, nd))
    mine = (np.prod(x[:, None, :] ** exps[None], axis=2) @ coef)
    ref = np.asarray(policy(x), float).reshape(8, -1)[:, 0]
    if not np.allclose(mine, ref, rtol=1e-9, atol=1e-12):
        raise NotBatchable("NOC policy table does not reproduce policy(x)")
    return exps, coef


def law_arrays(loop):
    """``(ctrl, K (B, nd), exps, coef)`` of a batch's control law: ctrl 0 none, 1 LQR, 2 polynomial, 3 held."""
    B, nd = loop.B, loop.n_design
    if loop.ctrl_kind == "none":
        ctrl, K = 0, np.zeros((B, 1))
    elif loop.ctrl_kind == "held":  # u = K_0 + K_1 v between two samples (fricctl.sim.sampled)
        ctrl, K = 3, np.ascontiguousarray(loop.rows.K.T, dtype=float)
    elif loop.policy is not None:
        ctrl, K = 2, np.zeros((B, nd))
    else:
        ctrl, K = 1, np.ascontiguousarray(loop.rows.K.T, dtype=float)
    if ctrl == 2:
        exps, coef = _policy_table(loop.policy, nd)
    else:
        exps, coef = np.zeros((1, max(nd, 1)), np.int64), np.zeros(1)
    return ctrl, K, exps, coef


@dataclass
class RowProblem:
    """One call of the compiled integrator: a batch's rows as the grouped arguments of the entry points
    (:mod:`.signature`), the generated functions of its structure, and the parameter record P follows.

    Built by :meth:`of`; run by :func:`fricctl.sim.batch.compiled.build.integrate`, which picks the entry point
    of ``(hard, with_comp, method)``. The outputs (``out``) are filled in place."""

    hard: bool
    with_comp: bool
    method: str
    functions: tuple  # (deriv, accel, level, comp or jac)
    rows: tuple
    ctl: tuple
    tol: tuple
    limits: tuple
    out: tuple
    record: Record

    @property
    def n_rows(self) -> int:
        return self.rows[0].shape[0]

    @classmethod
    def of(cls, loop, hard: bool, dts, n_save, rtol, atol, hmax, max_steps, max_events, method="dopri5"):
        """The problem of batch ``loop`` (:class:`fricctl.sim.batch.BatchLoop`) for ``hard`` friction."""
        import fricctl.sim.batch.compiled.codegen as codegen  # noqa: PLR0402 (not through the package: no cycle)
        from fricctl.sim.batch.compiled import field

        R = loop.rows
        B, n = loop.B, loop.n
        P, rec = record_rows(loop, hard)
        X0 = loop.initial_state().T
        cl = getattr(loop, "comp", None)  # the compensators (fricctl.sim.batch.compgen), None: none
        umax = R.u_max
        extra = field.no_comp
        if cl is not None:
            extra = loop.comp_function(hard)
            umax = np.full(B, np.inf)  # the law's demand unsaturated: u = sat(u_c + u_s) at P[u_max]
            if cl.time:  # t as the last state
                X0 = np.hstack([X0, np.zeros((B, 1))])
                n = n + 1
        nd = loop.n_design
        ctrl, K, exps, coef = law_arrays(loop)
        observer = bool(loop.observer) and not hard
        shape = getattr(loop, "friction_shape", ())
        deriv, accel, level = codegen.physics(loop.model, loop.smoothing, observer, hard, shape)
        if method == "rodas4":
            if hard or cl is not None:
                raise NotBatchable("the implicit method integrates smooth friction without compensators")
            extra = codegen.jacobian(loop.model, loop.smoothing, observer, shape)
        c = np.ascontiguousarray
        rows = (c(X0, dtype=float), P, c(K, dtype=float), c(umax, dtype=float), c(R.theta_bound, dtype=float),
                c(R.pos_bound, dtype=float))
        ctl = (int(ctrl), int(max(nd, 1)), 5 if observer else 4, c(exps), c(coef, dtype=float))
        i64 = np.int64
        out = (np.full((B, n_save, n), np.nan), np.full((B, n_save), np.nan), np.zeros((B, n_save), np.bool_),
               np.zeros(B, i64), np.zeros(B), np.zeros((B, n)), np.zeros(B, i64), np.zeros(B, i64), np.zeros(B, i64),
               np.zeros(B, i64))
        return cls(hard, cl is not None, method, (deriv, accel, level, extra), rows, ctl,
                   (float(rtol), float(atol), float(hmax), float(dts)), (int(n_save), int(max_steps), int(max_events)),
                   out, rec)


def _run(loop, hard: bool, dts, n_save, T, rtol, atol, hmax, max_steps, max_events, method="dopri5"):
    """Run the kernel on a batch; returns the per-row arrays and the (status, message) lists (and, for the
    implicit ``method``, the per-row Jacobian and LU counts in ``loop.implicit_counts``)."""
    from fricctl.sim.batch.compiled.build import integrate

    R = loop.rows
    prob = RowProblem.of(loop, hard, dts, n_save, rtol, atol, hmax, max_steps, max_events, method)
    integrate(prob)
    out_x, out_u, out_st, code, t_end, x_end, n_steps, n_sw, n_jac, n_lu = prob.out
    if method == "rodas4":
        loop.implicit_counts = (n_jac, n_lu)
    if out_x.shape[2] != loop.n:  # the time state is not part of the result
        out_x, x_end = out_x[:, :, :loop.n], x_end[:, :loop.n]
    statuses, messages = [], []
    for b in range(loop.B):
        st, msg = outcome(code[b], t=t_end[b], theta_bound=R.theta_bound[b], pos_bound=R.pos_bound[b],
                          max_steps=max_steps, max_events=max_events)
        if code[b] == SUCCESS:
            t_end[b] = T
        statuses.append(st)
        messages.append(msg)
    return out_x, out_u, out_st, statuses, messages, t_end, x_end, n_steps, n_sw


def _run_batch_numba(loop, dts: float, n_save: int, T: float, rtol: float, atol: float, hmax: float,
                     max_steps: int = 2_000_000, method: str = "dopri5"):
    """Smooth friction, compiled (``method`` dopri5 or rodas4). Returns (x, u, statuses, messages, t_end,
    x_end, n_steps)."""
    out_x, out_u, _, statuses, messages, t_end, x_end, n_steps, _ = _run(
        loop, False, dts, n_save, T, rtol, atol, hmax, max_steps, 0, method)
    return out_x, out_u, statuses, messages, t_end, x_end, n_steps


def _run_batch_numba_hard(loop, dts: float, n_save: int, T: float, rtol: float, atol: float, hmax: float,
                          max_steps: int = 2_000_000):
    """Hard friction, compiled: per row DP5 between events, events located by the Illinois method.
    Returns (x, u, stuck, statuses, messages, t_end, x_end, n_steps, n_switches)."""
    return _run(loop, True, dts, n_save, T, rtol, atol, hmax, max_steps, int(loop.max_events))


__all__ = ["RowProblem", "_run_batch_numba", "_run_batch_numba_hard", "numba_available"]
