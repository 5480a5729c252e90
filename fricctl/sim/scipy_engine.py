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
    run = _Phases(x0, t_final, t_save, options, bounds or {}, names, t0)
    try:
        if isinstance(friction, SmoothFriction):
            _smooth(run, rhs, friction)
        else:
            _StickSlip(rhs, friction, vel_index, pos_index).run(run)
    except _Abort as ab:
        run.status, run.message = ab.status, ab.message
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        run.status, run.message = Status.FAILED, f"{type(exc).__name__}: {exc}"
        seen = [g.nonfinite for g in run.guards if g.nonfinite]
        if seen:  # e.g. BDF's LU factorisation refusing a NaN Jacobian
            run.status, run.message = Status.NONFINITE, f"{seen[-1]} ({run.message})"
    return run.result()


class _Phases:
    """One run as a chain of phases, each a ``solve_ivp`` call from one event to the next.

    It holds what the phases share: the current time and state (``t``, ``x``: where the last phase
    ended), the save grid as the phases fill it (state, friction force, stuck flag), the solver
    statistics, the guards of the vector field (:class:`_Guard`), the bound events, and the outcome
    (``status``, ``message``; ``reached t_final`` until something else ends the run).
    """

    def __init__(self, x0, t_final, t_save, options: SolverOptions, bounds: dict, names, t0: float):
        self.t0_wall = _time.perf_counter()
        self.x = np.array(x0, dtype=float)
        self.t = t0
        self.t_final = t_final
        self.t_save = np.linspace(0.0, t_final, 1001) if t_save is None else np.asarray(t_save, dtype=float)
        n = self.x.size
        self.options = options
        self.names = names or tuple(f"x{i}" for i in range(n))
        self.bound_evs = _bound_events(bounds)
        self.out_x = np.full((self.t_save.size, n), np.nan)
        self.out_F = np.full(self.t_save.size, np.nan)
        self.out_stuck = np.zeros(self.t_save.size, dtype=bool)
        self.filled = np.zeros(self.t_save.size, dtype=bool)
        self.stats = {"nfev": 0, "njev": 0, "nlu": 0, "n_steps": 0}
        self.status, self.message = Status.SUCCESS, "reached t_final"
        self.n_switches = 0
        self.guards: list[_Guard] = []
        self.halt: list[tuple[Status, str]] = []  # (status, message) when a guard ended the last phase

    def solve(self, fun, t_start, x_start, events):
        """One phase from (t_start, x_start) to t_final or the first terminal event."""
        from scipy.integrate import solve_ivp  # imported when used: with scipy.optimize and scipy.special, 0.3 s
        # that a batched sweep's processes never need

        opts = self.options
        g = _Guard(fun, self.t0_wall, opts.max_wall_time)
        self.guards.append(g)
        kw = {}
        if opts.max_step is not None:
            kw["max_step"] = opts.max_step
        # the guard's event goes first: which_bound counts the bound events from the end
        sol = solve_ivp(
            g, (t_start, self.t_final), x_start, method=opts.method, rtol=opts.rtol, atol=opts.atol,
            dense_output=True, events=[g.event, *(events or [])], **kw,
        )
        for k in ("nfev", "njev", "nlu"):
            self.stats[k] += getattr(sol, k)
        self.stats["n_steps"] += max(len(sol.t) - 1, 0)
        self.halt.clear()
        bad = ~np.all(np.isfinite(sol.y), axis=0)
        if bad.any():  # a solver that stepped on through NaN (LSODA does): keep what was finite
            k = max(int(np.argmax(bad)), 1)
            sol.t, sol.y = sol.t[:k], sol.y[:, :k]
            self.halt.append((Status.NONFINITE, g.nonfinite or f"non-finite state at t = {sol.t[-1]:.6g} s"))
        elif g.stop is not None and sol.status == 1 and sol.t_events[0].size:
            self.halt.append(g.stop)
        elif sol.status == -1 and g.nonfinite is not None:
            self.halt.append((Status.NONFINITE, f"{g.nonfinite} ({sol.message})"))
        return sol

    def fill(self, sol, t_a, t_b, force_of, stuck: bool) -> None:
        """The save-grid points of [t_a, t_b] not yet filled, from the phase's dense output."""
        if sol.sol is None:
            return
        ts = self.t_save
        mask = (ts >= t_a) & (ts <= t_b) & ~self.filled
        if not mask.any():
            return
        if len(sol.sol.interpolants) == 0 or sol.t.size < 2:
            # the solver failed on its first step (or every step but the start was non-finite):
            # only the start point is known, the dense output has no segment to evaluate
            mask &= ts == t_a
            xs = np.repeat(sol.y[:, :1].T, int(mask.sum()), axis=0)
        else:
            xs = sol.sol(ts[mask]).T
        self.out_x[mask] = xs
        self.out_F[mask] = [force_of(tt, xx) for tt, xx in zip(ts[mask], xs)]
        self.out_stuck[mask] = stuck
        self.filled[mask] = True

    def which_bound(self, sol) -> str | None:
        """The message of the bound event that ended the phase, None if none did."""
        for k, ev in enumerate(self.bound_evs, start=len(sol.t_events) - len(self.bound_evs)):
            if sol.t_events[k].size:
                i, b = ev.bound
                return f"|{self.names[i]}| reached the bound {b:g} at t = {sol.t_events[k][0]:.4g} s"
        return None

    def advance(self, sol) -> None:
        """The run continues from the phase's last point."""
        self.t = float(sol.t[-1])
        self.x = sol.y[:, -1].copy()

    def result(self) -> SimResult:
        """The run's :class:`SimResult`: the filled save grid, cut where the run ended, and its last state."""
        opts = self.options
        if self.status is Status.TIMEOUT and str(opts.method).upper() in EXPLICIT_METHODS:
            self.message += (f"; {opts.method} is an explicit method, which takes tiny steps on a stiff problem (a "
                             "large LuGre sigma0, a stiff design): try simulation.method: Radau, BDF or LSODA")
        # a phase cut short by the guard or an exception reported no nfev of its own: count the calls
        if self.status in (Status.TIMEOUT, Status.NONFINITE, Status.FAILED):
            self.stats["nfev"] = max(self.stats["nfev"], sum(g.calls for g in self.guards))
        keep, t, x = self.filled.copy(), self.t, self.x
        # trajectory ends where the run ended; the last sample is the last state reached
        last = np.flatnonzero(keep)
        upto = (last[-1] + 1) if last.size else 0
        if self.status is not Status.SUCCESS or upto < self.t_save.size:
            tt = np.append(self.t_save[:upto][keep[:upto]], t)
            xx = np.vstack([self.out_x[:upto][keep[:upto]], x[None, :]])
            FF = np.append(self.out_F[:upto][keep[:upto]], np.nan)
            ss = np.append(self.out_stuck[:upto][keep[:upto]], False)
            if tt.size > 1 and tt[-1] <= tt[-2]:
                tt, xx, FF, ss = tt[:-1], xx[:-1], FF[:-1], ss[:-1]
        else:
            tt, xx, FF, ss = self.t_save, self.out_x, self.out_F, self.out_stuck
        return SimResult(
            t=tt, x=xx, friction=FF, stuck=ss, status=self.status, message=self.message, t_end=float(t),
            n_switches=self.n_switches, wall_time=_time.perf_counter() - self.t0_wall,
            options=opts.as_dict(), x_end=x.copy(), **self.stats,
        )


def _smooth(run: _Phases, rhs, friction: SmoothFriction) -> None:
    """A smooth friction law: the whole run is one ODE, one phase."""
    fun = lambda tt, xx: rhs(tt, xx, friction.force(tt, xx))  # noqa: E731
    sol = run.solve(fun, run.t, run.x, run.bound_evs)
    run.fill(sol, run.t, sol.t[-1], friction.force, False)
    run.t = sol.t[-1]
    run.x = sol.y[:, -1].copy()
    if run.halt:
        run.status, run.message = run.halt[0]
    elif sol.status == -1:
        run.status, run.message = Status.FAILED, sol.message
    elif sol.status == 1:
        run.status, run.message = Status.DIVERGED, run.which_bound(sol)


class _StickSlip:
    """The Karnopp / Otter–Elmqvist–Mattsson stick/slip state machine of a set-valued friction law
    (module docstring): mode 0 sticks (v ≡ 0, p fixed, F the holding force), ±1 slips in that direction."""

    def __init__(self, rhs, friction: SetValuedFriction, vel_index: int, pos_index: int):
        self.rhs, self.friction, self.vi, self.pi = rhs, friction, vel_index, pos_index

    def stick_force(self, tt, xx):
        """F_stick = a₀ / c, the force that holds the contact still (accelerations affine in F)."""
        xx = xx.copy()
        xx[self.vi] = 0.0
        a0 = self.rhs(tt, xx, 0.0)[self.vi]
        a1 = self.rhs(tt, xx, 1.0)[self.vi]
        return holding_force(a0, a1)

    def stick_rhs(self, tt, xx):
        """ẋ while stuck: the holding force applied, v̇ = ṗ = 0."""
        xx = xx.copy()
        xx[self.vi] = 0.0
        dx = self.rhs(tt, xx, self.stick_force(tt, xx))
        dx[self.vi] = 0.0
        dx[self.pi] = 0.0
        return dx

    def slip_force(self, s):
        """F = s L(v) + F_v v while slipping in direction s."""
        fr_, vi = self.friction, self.vi
        return lambda tt, xx: s * fr_.level(xx[vi]) + fr_.F_v * xx[vi]

    def decide(self, tt, xx) -> int:
        """At rest: stick (0) if the holding force is within the break-away level, else slip its way."""
        Fst = self.stick_force(tt, xx)
        if abs(Fst) <= self.friction.breakaway:
            return 0
        return 1 if Fst > 0 else -1

    def phase(self, run: _Phases, mode: int):
        """Integrate one phase in ``mode`` until its event (break-away, or v crossing zero)."""
        vi = self.vi
        if mode == 0:
            run.x[vi] = 0.0
            # a hair above the level, so the slip that follows starts with a strictly
            # positive acceleration (root finding lands within tolerance of the threshold)
            thr = self.friction.breakaway * (1 + 1e-9) + 1e-12

            def brk(tt, xx, thr=thr):
                return abs(self.stick_force(tt, xx)) - thr

            brk.terminal, brk.direction = True, 1
            sol = run.solve(self.stick_rhs, run.t, run.x, [brk, *run.bound_evs])
            run.fill(sol, run.t, sol.t[-1], self.stick_force, True)
            return sol
        Ff = self.slip_force(mode)

        def fun(tt, xx, Ff=Ff):
            return self.rhs(tt, xx, Ff(tt, xx))

        def vzero(tt, xx, s=mode):
            return s * xx[vi]

        vzero.terminal, vzero.direction = True, -1
        sol = run.solve(fun, run.t, run.x, [vzero, *run.bound_evs])
        run.fill(sol, run.t, sol.t[-1], Ff, False)
        return sol

    def ended(self, run: _Phases, sol) -> bool:
        """Whether the phase that returned ``sol`` ends the run (and with which outcome)."""
        opts = run.options
        if run.halt:
            run.status, run.message = run.halt[0]
            return True
        if sol.status == -1:
            run.status, run.message = Status.FAILED, sol.message
            return True
        if sol.status == 0:
            return True
        b = run.which_bound(sol)
        if b is not None:
            run.status, run.message = Status.DIVERGED, b
            return True
        run.n_switches += 1
        if run.n_switches > opts.max_events:
            run.status = Status.EVENT_BUDGET
            run.message = (f"more than {opts.max_events} stick/slip switches by t = {run.t:.4g} s "
                           "(Zeno-like chattering?)")
            return True
        # the guard's clock check is per phase (every 200 calls); many short phases
        # would never trip it, so the budget is also checked at every switch
        if _time.perf_counter() - run.t0_wall > opts.max_wall_time:
            run.status = Status.TIMEOUT
            run.message = f"wall-clock budget of {opts.max_wall_time:g} s exhausted at t = {run.t:.6g} s"
            return True
        return False

    def run(self, run: _Phases) -> None:
        vi, x = self.vi, run.x
        mode = (1 if x[vi] > 0 else -1) if x[vi] != 0 else self.decide(run.t, x)  # from rest: stick or slip
        while True:
            sol = self.phase(run, mode)
            run.advance(sol)
            if self.ended(run, sol):
                return
            run.x[vi] = 0.0
            if mode == 0:  # break-away event: slip in the direction of the holding force
                mode = 1 if self.stick_force(run.t, run.x) > 0 else -1
            else:  # velocity zero crossing: stick, or reverse
                mode = self.decide(run.t, run.x)


__all__ = ["simulate", "solve", "SimResult", "SolverOptions", "SetValuedFriction", "SmoothFriction"]
