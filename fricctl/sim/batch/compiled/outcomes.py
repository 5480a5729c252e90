"""Outcome codes of the compiled integrator, and their run status and message: the one table.

A row stops with one integer code (:mod:`fricctl.sim.batch.compiled.engine`); :data:`OUTCOMES` maps it
to a :class:`fricctl.sim.status.Status` and a message template, filled by :func:`outcome`.
"""

from __future__ import annotations

from fricctl.sim.status import Status

SUCCESS = 0
BOUND_THETA = 1
BOUND_P = 2
NONFINITE = 3
STEP_BUDGET = 4
UNDERFLOW = 5
EVENT_BUDGET = 6
INTERRUPTED = 7
SINGULAR = 8

#: code → (status, message template); the template's fields are those of :func:`outcome`.
OUTCOMES = {
    SUCCESS: (Status.SUCCESS, "reached t_final"),
    BOUND_THETA: (Status.DIVERGED, "|theta| reached the bound {theta_bound:g} at t = {t:.4g} s"),
    BOUND_P: (Status.DIVERGED, "|p| reached the bound {pos_bound:g} at t = {t:.4g} s"),
    NONFINITE: (Status.NONFINITE, "non-finite state at t = {t:.6g} s"),
    STEP_BUDGET: (Status.FAILED, "step budget of {max_steps} exhausted at t = {t:.4g} s"),
    UNDERFLOW: (Status.FAILED, "step size underflow at t = {t:.4g} s"),
    EVENT_BUDGET: (Status.EVENT_BUDGET, "more than {max_events} stick/slip switches by t = {t:.4g} s"),
    SINGULAR: (Status.FAILED, "the implicit method's matrix I/(h gamma) - J is singular at t = {t:.4g} s (h < 1e-10 s)"),
    INTERRUPTED: (Status.PENDING, "interrupted at t = {t:.4g} s (Ctrl-C or SIGTERM): not computed"),
}


def outcome(code: int, **fields) -> tuple[Status, str]:
    """Status and message of outcome ``code``; ``fields``: t, theta_bound, pos_bound, max_steps,
    max_events (only those the template uses are needed)."""
    status, template = OUTCOMES[int(code)]
    return status, template.format(**fields)
