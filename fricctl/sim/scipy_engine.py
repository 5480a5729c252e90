"""Single-run simulator: scipy ``solve_ivp`` with exact stick/slip switching.

A hard sign(v) makes v = 0 a set-valued point. It is never integrated blindly through an adaptive
solver (that chatters, crawls and creeps). Instead the run is split into phases, each a smooth ODE
restarted at an event (the Karnopp / Otter–Elmqvist–Mattsson stick/slip state machine):

* **slip** with direction s = ±1: F = s·L(v) + F_v v, L the sliding level (F_c, or the Stribeck
  curve), until s·v crosses zero (event, direction −1);
* **stick**: v ≡ 0 and p fixed; the friction force is whatever holds the body still,
  F_stick = a₀ / c with a₀ = v̇(F = 0) and c = −∂v̇/∂F > 0 (the accelerations are affine in F);
  it lasts while |F_stick| ≤ F_break (F_s for Stribeck, F_c for Coulomb); the event
  |F_stick| = F_break starts a slip in the direction s = sign(F_stick).

At every velocity zero crossing the state machine decides: stick if |F_stick| ≤ F_break, else
reverse. A force below the break-away level therefore produces no motion at all.

Smooth models (none, viscous, smoothed, LuGre) are one ODE. Divergence (|θ| or |p| above a
bound), solver failure, non-finite values, the stick/slip switch budget and the wall-clock budget
all end the run with a status and message — never a crash or a hang.
"""

from __future__ import annotations

import time as _time
from typing import Callable

import numpy as np

from fricctl.control.law import holding_force
from fricctl.sim.loop import ClosedLoop, SetValuedFriction, SmoothFriction
from fricctl.sim.problem import Problem
from fricctl.sim.result import SimResult, SolverOptions
from fricctl.sim.status import Status


class _Abort(Exception):
    def __init__(self, status: Status, message: str):
        super().__init__(message)
        self.status = status
        self.message = message


#: scipy's explicit Runge–Kutta methods: a timeout with one of them is often stiffness (the message says so).
EXPLICIT_METHODS = ("RK45", "RK23", "DOP853")


class _Guard:
    """Wraps a vector field: counts calls, checks the wall clock and finiteness.

    It does not abort the solver from inside (that would throw away the whole phase's
    trajectory): a timeout arms the terminal event :meth:`event`, which ends the integration at
    the next accepted step, and a non-finite derivative is handed back to the solver, which
    rejects the step (a transient overflow in a trial step is survived) or gives up. Only if
    the solver keeps calling regardless is the run aborted outright.
    """

    HARD_LIMIT = 5000  # calls after a timeout, or non-finite calls, before an outright abort

    def __init__(self, fun, t_wall0: float, budget: float):
        self.fun, self.t0, self.budget, self.calls = fun, t_wall0, budget, 0
        self.stop: tuple[Status, str] | None = None
        self.t_stop = np.inf
        self.n_after = 0
        self.n_nonfinite = 0
        self.nonfinite: str | None = None

    def __call__(self, t, x):
        self.calls += 1
        if self.stop is None:
            if self.calls % 200 == 0 and _time.perf_counter() - self.t0 > self.budget:
                self.stop = (Status.TIMEOUT, f"wall-clock budget of {self.budget:g} s exhausted at t = {t:.6g} s")
                self.t_stop = t
        else:
            self.n_after += 1
            if self.n_after > self.HARD_LIMIT:
                raise _Abort(*self.stop)
        dx = self.fun(t, x)
        if not np.all(np.isfinite(dx)):
            self.n_nonfinite += 1
            if self.nonfinite is None:
                self.nonfinite = f"non-finite state derivative at t = {t:.6g} s"
            if self.n_nonfinite > self.HARD_LIMIT:
                raise _Abort(Status.NONFINITE, self.nonfinite)
        return dx

    def event(self, t, x):
        """Terminal event: positive until the budget is exhausted, then crosses zero at t_stop."""
        return 1.0 if self.stop is None else float(self.t_stop - t)

    event.terminal = True


def _bound_events(bounds: dict[int, float]):
    evs = []
    for i, b in bounds.items():
        def ev(t, x, i=i, b=b):
            return b - abs(x[i])
        ev.terminal = True
        ev.direction = -1
        ev.bound = (i, b)
        evs.append(ev)
    return evs


def simulate(problem: Problem) -> SimResult:
    """Run a problem with the event-driven scipy engine.

    Returns the :class:`SimResult` on the problem's save grid, with the applied force ``u`` and its
    parts ``u_controller``, ``u_compensator`` (before saturation) on the same samples.
    """
    loop = ClosedLoop(problem)
    pl = problem.plant
    sim = solve(loop.rhs, problem.initial_state(), problem.horizon.t_final, loop.friction_spec(),
                vel_index=pl.vel_index, pos_index=pl.pos_index, t_save=problem.horizon.t_save,
                options=problem.solver, bounds=problem.state_bounds, names=loop.names)
    U = np.array([loop.control(t, x) for t, x in zip(sim.t, sim.x)]) if sim.t.size else np.zeros((0, 3))
    sim.names = loop.names
    sim.u, sim.u_controller, sim.u_compensator = U[:, 0], U[:, 1], U[:, 2]
    mark_track_hit(sim, problem.bounds, pl.pos_index, 1 if pl.kind == "cartpole" else None)
    return sim


def mark_track_hit(sim: SimResult, bounds, pos_index: int, theta_index: int | None) -> None:
    """A ``diverged`` run that stopped at an end stop of the track becomes ``hit_track_limit``
    (:meth:`fricctl.sim.problem.Bounds.track_hit`: time and side in ``sim.info``)."""
    if sim.status is not Status.DIVERGED or sim.x_end is None:
        return
    th = sim.x_end[theta_index] if theta_index is not None else 0.0
    hit = bounds.track_hit(sim.x_end[pos_index], sim.t_end, th)
    if hit is not None:
        sim.status, sim.message = Status.HIT_TRACK_LIMIT, hit[0]
        sim.info.update(hit[1])


def solve(
    rhs: Callable[[float, np.ndarray, float], np.ndarray],
    x0,
    t_final: float,
    friction: SetValuedFriction | SmoothFriction,
    *,
    vel_index: int,
    pos_index: int,
    t_save: np.ndarray | None = None,
    options: SolverOptions = SolverOptions(),
    bounds: dict[int, float] | None = None,
    names: tuple[str, ...] | None = None,
    t0: float = 0.0,
) -> SimResult:
    """Integrate ẋ = rhs(t, x, F) from x0 over [0, t_final].

    Parameters
    ----------
    rhs : callable
        Full closed-loop vector field given the friction force F (N) as a third argument.
    friction : SetValuedFriction or SmoothFriction
        How F is determined. Set-valued friction triggers the stick/slip state machine.
    vel_index, pos_index : int
        Index of the contact's sliding velocity and position in x.
    t_save : array, optional
        Save grid (default 1001 points).
    bounds : dict, optional
        {state index: bound}; |x_i| reaching a bound ends the run with status ``diverged``.
    t0 : float
        Start time (the save grid must lie in [t0, t_final]); a sampled-data loop chains intervals.
    """
    t0_wall = _time.perf_counter()
    x = np.array(x0, dtype=float)
    t_save = np.linspace(0.0, t_final, 1001) if t_save is None else np.asarray(t_save, dtype=float)
    n = x.size
    bounds = bounds or {}
    names = names or tuple(f"x{i}" for i in range(n))
    bound_evs = _bound_events(bounds)
    out_x = np.full((t_save.size, n), np.nan)
    out_F = np.full(t_save.size, np.nan)
    out_stuck = np.zeros(t_save.size, dtype=bool)
    stats = {"nfev": 0, "njev": 0, "nlu": 0, "n_steps": 0}
    status, message = Status.SUCCESS, "reached t_final"
    n_switches = 0
    t = t0
    filled = np.zeros(t_save.size, dtype=bool)
    guards: list[_Guard] = []
    halt: list[tuple[Status, str]] = []  # (status, message) when a guard ended the last phase

    from scipy.integrate import solve_ivp  # imported when used: with scipy.optimize and scipy.special, 0.3 s that
    # a batched sweep's processes never need

    def _solve(fun, t_start, x_start, events):
        g = _Guard(fun, t0_wall, options.max_wall_time)
        guards.append(g)
        kw = {}
        if options.max_step is not None:
            kw["max_step"] = options.max_step
        # the guard's event goes first: _which_bound counts the bound events from the end
        sol = solve_ivp(
            g, (t_start, t_final), x_start, method=options.method, rtol=options.rtol, atol=options.atol,
            dense_output=True, events=[g.event, *(events or [])], **kw,
        )
        stats["nfev"] += sol.nfev
        stats["njev"] += sol.njev
        stats["nlu"] += sol.nlu
        stats["n_steps"] += max(len(sol.t) - 1, 0)
        halt.clear()
        bad = ~np.all(np.isfinite(sol.y), axis=0)
        if bad.any():  # a solver that stepped on through NaN (LSODA does): keep what was finite
            k = max(int(np.argmax(bad)), 1)
            sol.t, sol.y = sol.t[:k], sol.y[:, :k]
            halt.append((Status.NONFINITE, g.nonfinite or f"non-finite state at t = {sol.t[-1]:.6g} s"))
        elif g.stop is not None and sol.status == 1 and sol.t_events[0].size:
            halt.append(g.stop)
        elif sol.status == -1 and g.nonfinite is not None:
            halt.append((Status.NONFINITE, f"{g.nonfinite} ({sol.message})"))
        return sol

    def _fill(sol, t_a, t_b, force_of, stuck):
        if sol.sol is None:
            return
        mask = (t_save >= t_a) & (t_save <= t_b) & ~filled
        if not mask.any():
            return
        if len(sol.sol.interpolants) == 0 or sol.t.size < 2:
            # the solver failed on its first step (or every step but the start was non-finite):
            # only the start point is known, the dense output has no segment to evaluate
            mask &= t_save == t_a
            xs = np.repeat(sol.y[:, :1].T, int(mask.sum()), axis=0)
        else:
            xs = sol.sol(t_save[mask]).T
        out_x[mask] = xs
        out_F[mask] = [force_of(tt, xx) for tt, xx in zip(t_save[mask], xs)]
        out_stuck[mask] = stuck
        filled[mask] = True

    def _which_bound(sol):
        for k, ev in enumerate(bound_evs, start=len(sol.t_events) - len(bound_evs)):
            if sol.t_events[k].size:
                i, b = ev.bound
                return f"|{names[i]}| reached the bound {b:g} at t = {sol.t_events[k][0]:.4g} s"
        return None

    try:
        if isinstance(friction, SmoothFriction):
            fun = lambda tt, xx: rhs(tt, xx, friction.force(tt, xx))  # noqa: E731
            sol = _solve(fun, t0, x, bound_evs)
            _fill(sol, t0, sol.t[-1], friction.force, False)
            t = sol.t[-1]
            x = sol.y[:, -1].copy()
            if halt:
                status, message = halt[0]
            elif sol.status == -1:
                status, message = Status.FAILED, sol.message
            elif sol.status == 1:
                status, message = Status.DIVERGED, _which_bound(sol)
        else:
            vi = vel_index

            def stick_force(tt, xx):
                xx = xx.copy()
                xx[vi] = 0.0
                a0 = rhs(tt, xx, 0.0)[vi]
                a1 = rhs(tt, xx, 1.0)[vi]
                return holding_force(a0, a1)

            def stick_rhs(tt, xx):
                xx = xx.copy()
                xx[vi] = 0.0
                dx = rhs(tt, xx, stick_force(tt, xx))
                dx[vi] = 0.0
                dx[pos_index] = 0.0
                return dx

            def slip_force(s):
                return lambda tt, xx: s * friction.level(xx[vi]) + friction.F_v * xx[vi]

            def decide(tt, xx):
                Fst = stick_force(tt, xx)
                if abs(Fst) <= friction.breakaway:
                    return 0
                return 1 if Fst > 0 else -1

            mode = (1 if x[vi] > 0 else -1) if x[vi] != 0 else decide(t0, x)
            if mode != 0 and x[vi] == 0:
                pass  # starts slipping from rest
            while True:
                if mode == 0:
                    x[vi] = 0.0

                    # a hair above the level, so the slip that follows starts with a strictly
                    # positive acceleration (root finding lands within tolerance of the threshold)
                    thr = friction.breakaway * (1 + 1e-9) + 1e-12

                    def brk(tt, xx, thr=thr):
                        return abs(stick_force(tt, xx)) - thr

                    brk.terminal, brk.direction = True, 1
                    sol = _solve(stick_rhs, t, x, [brk, *bound_evs])
                    _fill(sol, t, sol.t[-1], stick_force, True)
                else:
                    s = mode
                    Ff = slip_force(s)

                    def fun(tt, xx, Ff=Ff):
                        return rhs(tt, xx, Ff(tt, xx))

                    def vzero(tt, xx, s=s):
                        return s * xx[vi]

                    vzero.terminal, vzero.direction = True, -1
                    sol = _solve(fun, t, x, [vzero, *bound_evs])
                    _fill(sol, t, sol.t[-1], Ff, False)
                t = float(sol.t[-1])
                x = sol.y[:, -1].copy()
                if halt:
                    status, message = halt[0]
                    break
                if sol.status == -1:
                    status, message = Status.FAILED, sol.message
                    break
                if sol.status == 0:
                    break
                b = _which_bound(sol)
                if b is not None:
                    status, message = Status.DIVERGED, b
                    break
                n_switches += 1
                if n_switches > options.max_events:
                    status = Status.EVENT_BUDGET
                    message = f"more than {options.max_events} stick/slip switches by t = {t:.4g} s (Zeno-like chattering?)"
                    break
                # the guard's clock check is per phase (every 200 calls); many short phases
                # would never trip it, so the budget is also checked at every switch
                if _time.perf_counter() - t0_wall > options.max_wall_time:
                    status = Status.TIMEOUT
                    message = f"wall-clock budget of {options.max_wall_time:g} s exhausted at t = {t:.6g} s"
                    break
                x[vi] = 0.0
                if mode == 0:  # break-away event: slip in the direction of the holding force
                    mode = 1 if stick_force(t, x) > 0 else -1
                else:  # velocity zero crossing: stick, or reverse
                    mode = decide(t, x)
    except _Abort as ab:
        status, message = ab.status, ab.message
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        status, message = Status.FAILED, f"{type(exc).__name__}: {exc}"
        seen = [g.nonfinite for g in guards if g.nonfinite]
        if seen:  # e.g. BDF's LU factorisation refusing a NaN Jacobian
            status, message = Status.NONFINITE, f"{seen[-1]} ({message})"

    if status is Status.TIMEOUT and str(options.method).upper() in EXPLICIT_METHODS:
        message += (f"; {options.method} is an explicit method, which takes tiny steps on a stiff problem (a large "
                    "LuGre sigma0, a stiff design): try simulation.method: Radau, BDF or LSODA")
    # a phase cut short by the guard or an exception reported no nfev of its own: count the calls
    if status in (Status.TIMEOUT, Status.NONFINITE, Status.FAILED):
        stats["nfev"] = max(stats["nfev"], sum(g.calls for g in guards))
    keep = filled.copy()
    # trajectory ends where the run ended; the last sample is the last state reached
    last = np.flatnonzero(keep)
    upto = (last[-1] + 1) if last.size else 0
    if status is not Status.SUCCESS or upto < t_save.size:
        tt = np.append(t_save[:upto][keep[:upto]], t)
        xx = np.vstack([out_x[:upto][keep[:upto]], x[None, :]])
        FF = np.append(out_F[:upto][keep[:upto]], np.nan)
        ss = np.append(out_stuck[:upto][keep[:upto]], False)
        if tt.size > 1 and tt[-1] <= tt[-2]:
            tt, xx, FF, ss = tt[:-1], xx[:-1], FF[:-1], ss[:-1]
    else:
        tt, xx, FF, ss = t_save, out_x, out_F, out_stuck
    return SimResult(
        t=tt, x=xx, friction=FF, stuck=ss, status=status, message=message, t_end=float(t),
        n_switches=n_switches, wall_time=_time.perf_counter() - t0_wall,
        options=options.as_dict(), x_end=x.copy(), **stats,
    )


__all__ = ["simulate", "solve", "SimResult", "SolverOptions", "SetValuedFriction", "SmoothFriction"]
