r"""Batched engine: many cart-pole problems of equal structure integrated at once (compiled).

Used by sweeps for grids of initial conditions and parameter sets. The input is a list of
:class:`fricctl.sim.problem.Problem` with one :func:`fricctl.sim.problem.structure_key` (same
friction model and smoothing, controller kind and design-state size, z source, time grid);
numbers (masses, friction levels, gains K, p_ref, initial states, bounds, u_max) may differ from
row to row. Each row is integrated on its own, rows in parallel threads, by the compiled adaptive
Dormand–Prince 5(4) pair of :mod:`fricctl.sim.batch.compiled` (RMS error per step ≤ 1 with the scale
atol + rtol·|x|; steps at most ``solver.max_step``, default :data:`MAX_STEP`; the save grid filled
from the continuous extension, as scipy's dense output does).

Hard (set-valued) friction uses the stick/slip modes of the scipy event engine
(:mod:`fricctl.sim.scipy_engine`): slip with F = s L(v) + F_v v until s·v = 0; stick with v ≡ 0, p
frozen and the holding force F_st = a₀/(a₀ − a₁) (a₀ = p̈(F = 0), a₁ = p̈(F = 1)) until
|F_st| = F_break; each event located by the Illinois method on the step length, the mode
re-resolved by the Moreau rule (stick iff |F_st| ≤ F_break, else slip in the direction sign(F_st)).

Divergence (|θ| or |p| beyond the bounds) and non-finite values stop the row with a status, as in
the scipy engine, which this engine is tested against (``tests/test_batch.py``). Each row comes back
as the same :class:`fricctl.sim.result.SimResult` the scipy engine returns, with the method and
tolerances actually used in ``options``.

(The former fixed-step numpy RK4 engine, a third copy of the control law and the stick force, was
removed: numba is a required dependency, so it was only a fallback.)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

import fricctl.physics.friction as fr
from fricctl.control.feedback import StateFeedback
from fricctl.errors import NotBatchable, UserError
from fricctl.control.law import holding_force
from fricctl.physics.plant import CartPoleParams, cartpole_accel
from fricctl.sim.problem import Problem, structure_key
from fricctl.sim.sampled.hold import HeldCommand
from fricctl.sim.result import SimResult
from fricctl.sim.status import Status

#: Largest step of the compiled engine unless the problem's solver.max_step is set (s).
MAX_STEP = 0.1

#: Engines of :func:`run_batch`.
ENGINES = ("auto", "numba")


def check_batchable(problem: Problem) -> None:
    """Raise NotBatchable for a problem the compiled engine cannot integrate."""
    if problem.plant.kind != "cartpole":
        raise NotBatchable("block plant")
    law = problem.plant.friction.law
    if not law.batchable:
        raise NotBatchable(f"friction model {law.name} (the batched engine's generated code does not know it yet)")
    if problem.compensators:
        if law.n_states > 1:
            raise NotBatchable(f"compensator with friction model {law.name} ({law.n_states} friction states: the "
                               "compensators' generated code takes one)")
        if law.row_param_names():
            raise NotBatchable(f"compensator with friction model {law.name} (parameters of its own per row: "
                               f"{', '.join(law.row_param_names()[:3])}…; the compensators' generated code reads the "
                               "shared ones)")
        if problem.sampled is not None:
            raise NotBatchable("compensator in a sampled loop (run at the samples: fricctl.sim.sampled)")
        from fricctl.sim.batch.compgen import structure

        structure(problem)  # NotBatchable for a block the compiled engine does not know
    if problem.plant.disturbance is not None:
        raise NotBatchable("external disturbance")
    c = problem.controller
    if c is not None and not isinstance(c, (StateFeedback, HeldCommand)):
        raise NotBatchable(f"controller {getattr(c, 'kind', type(c).__name__)}")


def _stack_dataclass(objs, cls, **fixed):
    """One dataclass whose float fields are arrays over the batch (non-float fields from ``fixed``)."""
    names = [f for f in cls.__dataclass_fields__ if f not in fixed]
    return cls(**{n: np.array([getattr(o, n) for o in objs], dtype=float) for n in names}, **fixed)


@dataclass
class _Rows:
    """Per-row parameters of the batch (arrays of shape (B,), K of shape (n_design, B))."""

    cp: CartPoleParams
    fp: fr.FrictionParams
    K: np.ndarray | None
    p_ref: np.ndarray
    u_max: np.ndarray
    k_obs: np.ndarray
    theta_bound: np.ndarray
    pos_bound: np.ndarray


class BatchLoop:
    """A list of problems of one structure, as the per-row arrays the compiled engine reads.

    Attributes read by :mod:`fricctl.sim.batch.compiled`: ``B, n, rows`` (``.cp``, ``.fp``,
    ``.p_ref``, ``.k_obs``, ``.K`` (n_design, B), ``.u_max``, ``.theta_bound``, ``.pos_bound``),
    :meth:`initial_state`, ``n_design, ctrl_kind, policy, model, smoothing, observer, max_events``.
    """

    def __init__(self, problems: list[Problem]):
        if not problems:
            raise ValueError("empty batch")
        for p in problems:
            check_batchable(p)
        if len({structure_key(p) for p in problems}) != 1:
            raise ValueError("problems of a batch must share structure_key (structure)")
        p0 = problems[0]
        self.problems = problems
        self.B = len(problems)
        fps = [p.plant.friction for p in problems]
        self.model = fps[0].model
        #: the friction model's structure (GMS: its N), part of the generated code's key; empty for the others
        self.friction_shape = tuple(sorted(fps[0].law.structure(fps[0]).items()))
        #: (B, m) the model's own per-row numbers after codegen.PARAM_NAMES in P (GMS: k_i, α_i, C); m = 0 mostly
        self.friction_rows = np.array([fp.law.row_params(fp) for fp in fps], float).reshape(len(fps), -1)
        self.smoothing = fps[0].smoothing
        self.set_valued = fps[0].is_set_valued
        ctrls = [p.controller for p in problems]
        c0 = ctrls[0]
        self.ctrl_kind = "none" if c0 is None else c0.kind
        self.n_design = 0 if c0 is None else c0.n_design
        self.z_source = c0.z_source if c0 is not None and self.n_design == 5 else None
        self.observer = self.z_source == "observer"
        self.policy = c0.policy if c0 is not None else None
        K = None if c0 is None else np.stack([np.asarray(c.K, float) for c in ctrls], axis=1)
        cp = _stack_dataclass([p.plant.params for p in problems], CartPoleParams)
        fp = _stack_dataclass(fps, fr.FrictionParams, model=self.model, smoothing=self.smoothing)
        umax = np.array([p.actuator.u_max if p.actuator.u_max is not None else np.inf for p in problems], float)
        self.rows = _Rows(
            cp, fp, K, np.array([c.p_ref if c is not None else 0.0 for c in ctrls], float), umax,
            np.array([c.observer_gain if c is not None else 0.0 for c in ctrls], float),
            np.array([p.bounds.theta for p in problems], float),
            np.array([p.bounds.p_stop for p in problems], float),
        )
        self.names = p0.state_names
        self.n = len(self.names)
        self.n_plant = len(p0.plant.state_names)
        self.n_ctrl = c0.n_states if c0 is not None else 0
        self.block_sizes = [b.n_states for b in p0.compensators]
        from fricctl.sim.batch.compgen import layout

        #: the compensators' generated part (fricctl.sim.batch.compgen.CompLayout), None without any
        self.comp = layout(problems)
        self.horizon = p0.horizon
        self.max_step = MAX_STEP if p0.solver.max_step is None else p0.solver.max_step
        #: stick/slip switch budget of the batch: the smallest of its problems'
        self.max_events = int(min(p.solver.max_events for p in problems))

    def comp_function(self, hard: bool):
        """The compensators' compiled ``comp`` (:func:`fricctl.sim.batch.compgen.compiled`) of this batch."""
        from fricctl.sim.batch.compgen import compiled

        return compiled(self.comp, self.model, self.smoothing, hard, self.n_plant, self.n_ctrl, self.block_sizes)

    def initial_state(self) -> np.ndarray:
        """(n, B): each problem's X(0) = [plant x0 | controller state (ẑ = 0)]."""
        return np.stack([p.initial_state() for p in self.problems], axis=1)


@dataclass
class BatchResult:
    """Samples of all rows on the shared save grid (NaN after a row stopped)."""

    t: np.ndarray  # (n_save,)
    x: np.ndarray  # (B, n_save, n)
    u: np.ndarray  # (B, n_save)
    stuck: np.ndarray  # (B, n_save) bool
    status: list  # Status per row
    message: list
    t_end: np.ndarray  # (B,)
    x_end: np.ndarray  # (B, n) last state reached
    n_switches: np.ndarray  # (B,)
    n_steps: np.ndarray  # (B,)
    names: tuple
    wall_time: float
    options: dict = field(default_factory=dict)  # method, rtol, atol, max_step actually used
    loop: BatchLoop = field(repr=False, default=None)
    engine: str = "numba"
    n_jac: np.ndarray | None = None  # (B,) Jacobian evaluations per row (the implicit method; None: explicit)
    n_lu: np.ndarray | None = None  # (B,) LU factorisations per row
    info: list = field(default_factory=list)  # per row, e.g. the track side and time of hit_track_limit

    @property
    def step(self) -> float:
        """Mean accepted step over the batch (s)."""
        return float(np.mean(self.t_end / np.maximum(self.n_steps, 1)))

    def sim_result(self, b: int) -> SimResult:
        """Row b as a :class:`SimResult` (same conventions as the scipy engine; ``u`` applied force)."""
        ok = np.isfinite(self.x[b, :, 0])
        n = int(np.count_nonzero(ok))
        if ok[:n].all():  # the usual case: finite up to where the row stopped, NaN after (views, no copies)
            tt, xx, ss, uu = self.t[:n], self.x[b, :n], self.stuck[b, :n], self.u[b, :n]
        else:
            tt, xx, ss, uu = self.t[ok], self.x[b, ok], self.stuck[b, ok], self.u[b, ok]
        st = self.status[b]
        if st is not Status.SUCCESS and (tt.size == 0 or self.t_end[b] > tt[-1]) and np.all(np.isfinite(self.x_end[b])):
            tt = np.append(tt, self.t_end[b])
            xx = np.vstack([xx, self.x_end[b][None]])
            ss = np.append(ss, False)
            uu = np.append(uu, uu[-1] if uu.size else 0.0)
        fric = np.full(tt.size, np.nan)
        if self.loop is not None and self.loop.comp is not None:  # an oracle compensator's F, as the scipy engine stores it
            fric = friction_samples(self.loop.problems[b], xx, uu, ss)
        opts = dict(self.options)
        if self.n_jac is not None:  # the implicit method's work on this row
            opts.update(n_jac=int(self.n_jac[b]), n_lu=int(self.n_lu[b]))
        return SimResult(t=tt, x=xx, friction=fric, stuck=ss, status=st,
                         message=self.message[b], t_end=float(self.t_end[b]), n_steps=int(self.n_steps[b]),
                         n_switches=int(self.n_switches[b]), wall_time=self.wall_time / max(len(self.status), 1),
                         options=opts, names=self.names, u=uu, x_end=self.x_end[b].copy(),
                         info=dict(self.info[b]) if self.info else {})


def friction_samples(problem: Problem, x: np.ndarray, u: np.ndarray, stuck: np.ndarray) -> np.ndarray:
    """The friction force at saved samples (n_t,): the plant's law at x (smooth), s L(v) + F_v v with
    s = sign(v) while slipping, the holding force F_st = a₀/(a₀ − a₁) (:func:`fricctl.control.law.holding_force`)
    while stuck (hard friction), as the scipy engine records it."""
    fp = problem.plant.friction
    v = x[:, 2]
    if not fp.is_set_valued:
        return np.broadcast_to(np.asarray(fr.friction_force(v, problem.plant.friction_state(x), fp), float),
                               v.shape).copy()
    F = np.sign(v) * fr.stribeck_level(v, fp) + fp.F_v * v
    if stuck.any():
        xs, us = x[stuck], u[stuck]
        a0 = cartpole_accel(xs[:, 1], xs[:, 3], us, 0.0, problem.plant.params)[0]
        a1 = cartpole_accel(xs[:, 1], xs[:, 3], us, 1.0, problem.plant.params)[0]
        F[stuck] = holding_force(a0, a1)
    return F


def run_batch(problems: list[Problem], *, engine: str = "auto", rtol: float = 1e-7, atol: float = 1e-9,
              method: str = "auto") -> BatchResult:
    """Integrate problems of one structure on their (shared) save grid.

    Parameters
    ----------
    problems : list of Problem
        Sharing :func:`fricctl.sim.problem.structure_key`; cart-pole, no compensator, no disturbance.
    engine : {"auto", "numba"}
        The compiled Dormand–Prince engine (both names; "numpy" was removed).
    rtol, atol : float
        Tolerances of the error control (the problems' own ``solver.rtol/atol`` belong to the scipy
        engine; sweeps pass ``batch.rtol/atol``).
    method : {"auto", "dopri5", "rodas4"}
        The explicit Dormand–Prince 5(4) or the implicit Rodas4 (smooth friction without compensators);
        ``auto`` picks by the stiffness estimate of :func:`fricctl.sim.batch.stiffness.choose` (stored
        with the result: ``options["method"]``, ``options["stiffness"]``).

    Returns
    -------
    BatchResult
        ``sim_result(b)`` gives row b as a :class:`SimResult`.
    """
    if engine not in ENGINES:
        if engine == "numpy":
            raise UserError("engine 'numpy' (the fixed-step RK4 batch integrator) was removed: use 'numba' "
                            "(the default, 'auto') or 'scipy'")
        raise UserError(f"engine must be auto or numba, not {engine!r}")
    t0 = time.perf_counter()
    loop = BatchLoop(problems)
    from fricctl.sim.batch.stiffness import choose

    method, stiff = choose(loop, method, rtol)
    hz = loop.horizon
    T, dts, n_save = hz.t_final, hz.dt_save, hz.n_save
    hmax = loop.max_step
    nsw = np.zeros(loop.B, int)
    out_st = np.zeros((loop.B, n_save), bool)
    if loop.set_valued:
        out_x, out_u, out_st, status, message, t_end, x_end, nst, nsw = _run_batch_numba_hard(
            loop, dts, n_save, T, rtol, atol, hmax)
    else:
        out_x, out_u, status, message, t_end, x_end, nst = _run_batch_numba(loop, dts, n_save, T, rtol, atol, hmax,
                                                                            method=method)
    label = ("rodas4(3)-numba" if method == "rodas4" else "dopri5(4)-numba") + ("+stick/slip" if loop.set_valued else "")
    counts = getattr(loop, "implicit_counts", None)
    status, message, info = [Status.of(s) for s in status], list(message), [{} for _ in problems]
    for b, pb in enumerate(problems):  # |p| stopped at an end stop of the track: hit_track_limit
        hit = pb.bounds.track_hit(x_end[b, 0], t_end[b], x_end[b, 1]) if status[b] is Status.DIVERGED else None
        if hit is not None:
            status[b], message[b], info[b] = Status.HIT_TRACK_LIMIT, hit[0], hit[1]
    return BatchResult(t=hz.t_save, x=out_x, u=out_u, stuck=out_st, status=status, info=info,
                       message=message, t_end=t_end, x_end=x_end, n_switches=np.asarray(nsw),
                       n_steps=np.asarray(nst), names=loop.names, wall_time=time.perf_counter() - t0,
                       options={"method": label, "rtol": float(rtol), "atol": float(atol), "max_step": float(hmax),
                                "max_events": loop.max_events, **stiff.options()},
                       loop=loop, engine="numba", n_jac=None if counts is None else counts[0],
                       n_lu=None if counts is None else counts[1])


def simulate_batch(problems: list[Problem], **kw) -> list[SimResult]:
    """:func:`run_batch` (same keywords), one :class:`SimResult` per problem."""
    res = run_batch(problems, **kw)
    return [res.sim_result(b) for b in range(res.loop.B)]


__all__ = ["BatchLoop", "BatchResult", "run_batch", "simulate_batch", "check_batchable", "NotBatchable", "friction_samples",
           "numba_available", "MAX_STEP", "ENGINES"]


from fricctl.sim.batch.compiled import _run_batch_numba, _run_batch_numba_hard, numba_available  # noqa: E402
