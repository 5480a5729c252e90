r"""The sampled-data loop: the discrete side at every t_k, the continuous plant in between.

docs/rig.md § Sampled-data loop. For k = 0, 1, …: the discrete side of every row
(:class:`~fricctl.sim.sampled.sensors.SensorBank`, :class:`~fricctl.sim.sampled.controller.DiscreteController`)
reads the true plant state x(t_k) and sets the held law u = K_0 + K_1 v; then the plant is
integrated over :math:`[t_k, \min(t_{k+1}, t_{final})]` with exact stick/slip, by

* ``engine="scipy"``: the event-driven :func:`fricctl.sim.scipy_engine.solve`, one row at a time;
* ``engine="batch"``: one call of the compiled kernel (:mod:`fricctl.sim.batch`) for all rows
  still running, control kind "held" (the per-sample Python cost is shared by the rows).

Each interval starts from the state the previous one reached (``x_end``, exact: a stuck contact has
v = 0 exactly and its mode is re-resolved under the new command). The save grid is filled at the
ticks h = min(T, dt_save) (one of T, dt_save must be a multiple of the other). A row stopped by a
bound, a track end or a solver failure keeps its status and leaves the loop.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from fricctl.errors import UserError
from fricctl.sim.loop import ClosedLoop
from fricctl.sim.problem import Horizon, Problem
from fricctl.sim.result import SimResult
from fricctl.sim.sampled.compensation import DiscreteCompensators
from fricctl.sim.sampled.controller import DiscreteController
from fricctl.sim.sampled.hold import HeldCommand
from fricctl.sim.sampled.sensors import SensorBank
from fricctl.sim.status import Status

#: Batches of at least this many running rows integrate each sample interval in parallel threads.
PARALLEL_ROWS = 256


def tick(T: float, dt_save: float) -> tuple[float, int]:
    """(h, save stride in ticks): h = min(T, dt_save); UserError unless one is a multiple of the other."""
    h, H = min(T, dt_save), max(T, dt_save)
    r = H / h
    if abs(r - round(r)) > 1e-9 * r:
        raise UserError(f"sample period {T:g} s and save step {dt_save:g} s: one must be a whole multiple "
                        "of the other")
    return h, int(round(dt_save / h))


class _ScipyIntervals:
    """Plant intervals by the scipy event engine, one row at a time."""

    def __init__(self, problems):
        self.loops = []
        for p in problems:
            q = replace(p, controller=HeldCommand(vel_index=p.plant.vel_index), compensators=(), sampled=None,
                        actuator=replace(p.actuator, u_max=None))
            self.loops.append(ClosedLoop(q))

    def run(self, rows, X, K, t_a, grid):
        """Integrate rows over [t_a, grid[-1]] from X (B, n) under the held laws K (2, B)."""
        from fricctl.sim.scipy_engine import solve

        m = grid.size
        n = X.shape[1]
        xs, stk = np.full((len(rows), m, n), np.nan), np.zeros((len(rows), m), bool)
        x_end, nst, nsw = np.empty((len(rows), n)), np.zeros(len(rows), int), np.zeros(len(rows), int)
        stops = {}
        for i, b in enumerate(rows):
            lp = self.loops[b]
            lp.controller.K = K[:, b].copy()
            pr = lp.problem
            sim = solve(lp.rhs, X[b], float(grid[-1]), lp.friction_spec(), vel_index=pr.plant.vel_index,
                        pos_index=pr.plant.pos_index, t_save=grid, options=pr.solver, bounds=pr.state_bounds,
                        names=lp.names, t0=t_a)
            k = min(sim.x.shape[0], m) if sim.success else 0
            xs[i, :k], stk[i, :k], x_end[i], nst[i], nsw[i] = sim.x[:k], sim.stuck[:k], sim.x_end, sim.n_steps, sim.n_switches
            if not sim.success:
                stops[b] = (sim.status, sim.message, sim.t_end)
        return xs, stk, x_end, nst, nsw, stops


class _BatchIntervals:
    """Plant intervals by the compiled kernel, all running rows in one call."""

    def __init__(self, problems, rtol, atol):
        from fricctl.sim.batch import BatchLoop

        self.plants = [replace(p, controller=HeldCommand(vel_index=p.plant.vel_index), compensators=(), sampled=None,
                               actuator=replace(p.actuator, u_max=None)) for p in problems]
        self.BatchLoop = BatchLoop
        self.rtol, self.atol = rtol, atol
        self.rows = None

    def _loop(self, rows):
        if self.rows != rows:  # rebuilt only when a row leaves
            self.loop = self.BatchLoop([self.plants[b] for b in rows])
            self.rows = rows
        return self.loop

    def run(self, rows, X, K, t_a, grid):
        from fricctl.sim.batch.compiled import threads

        # one short kernel call per sample: handing blocks to threads costs more than the rows' work of a
        # small batch, so small batches run in the calling thread (the setting is per calling thread)
        with threads.limited(1 if len(rows) < PARALLEL_ROWS else None):
            return self._run(rows, X, K, t_a, grid)

    def _run(self, rows, X, K, t_a, grid):
        from fricctl.sim.batch.compiled import _run_batch_numba, _run_batch_numba_hard

        loop = self._loop(list(rows))
        loop.rows.K = np.ascontiguousarray(K[:, rows])
        loop.initial_state = lambda: X[rows].T
        n_save = grid.size
        dts = (grid[-1] - grid[0]) / (n_save - 1)
        L = grid[-1] - t_a
        if loop.set_valued:
            xs, _u, st, status, msg, t_end, x_end, nst, nsw = _run_batch_numba_hard(
                loop, dts, n_save, L, self.rtol, self.atol, loop.max_step)
        else:
            xs, _u, status, msg, t_end, x_end, nst = _run_batch_numba(loop, dts, n_save, L, self.rtol, self.atol,
                                                                      loop.max_step)
            st, nsw = np.zeros(xs.shape[:2], bool), np.zeros(len(rows), int)
        stops = {b: (status[i], f"{msg[i]} (times relative to the sample at t = {t_a:.6g} s)", t_a + t_end[i])
                 for i, b in enumerate(rows) if status[i] is not Status.SUCCESS}  # the kernel's clock starts at 0
        for i in (i for i, b in enumerate(rows) if b in stops):
            xs[i] = np.nan  # a stopped row keeps only its end state
        return xs, st, x_end, nst, nsw, stops


def run_sampled(problems: list[Problem], *, engine: str = "scipy", rtol: float = 1e-7, atol: float = 1e-9,
                discrete=None) -> list[SimResult]:
    """Run sampled-data problems of one structure (``problem.sampled`` set on all).

    Parameters
    ----------
    engine : {"scipy", "batch"}
        Plant integrator between samples (see the module docstring).
    rtol, atol : float
        Tolerances of the batched kernel (the scipy engine takes each problem's ``solver``).
    discrete : callable, optional
        ``discrete(ctrl, comps, sensors) -> (ctrl, comps, sensors)``: replaces the control computation of
        the :class:`DiscreteController` and :class:`DiscreteCompensators` the loop builds (and may adjust
        its :class:`SensorBank`), everything else (plant, actuator, hold) unchanged — the seam of the
        software-in-the-loop check (:mod:`fricctl.export.sil`, the compiled C controller). None: the
        Python blocks.

    Returns
    -------
    list of SimResult
        On the save grid; ``sampled`` holds the signals at the sample instants: ``t``, ``x`` (true
        state), ``y`` (measured p, θ), ``xhat`` (estimated [p, θ, v, ω]), ``u`` (law output),
        ``cmd``, ``cmd_sat`` (command before / after saturation: N, or V with a motor), ``applied``
        (held command after delay and slew), ``voltage`` (bool); ``info`` the track side and time.
    """
    t_wall = time.perf_counter()
    p0 = problems[0]
    spec = p0.sampled
    T, hz = spec.period, p0.horizon
    h, stride = tick(T, hz.dt_save)
    t_final = hz.t_final
    n_k = int(np.ceil(t_final / T - 1e-9))
    if spec.delay >= n_k:
        raise UserError(f"control.delay_samples = {spec.delay} is not shorter than the run ({n_k} samples)")
    B = len(problems)
    n = len(p0.plant.state_names)  # the plant only: the discrete side keeps its own memory (ẑ)
    sensors = SensorBank([p.sampled.sensors for p in problems], T, n_k,
                         [(p.sampled.design_A, p.sampled.design_B) for p in problems])
    ctrl = DiscreteController([p.controller for p in problems], [p.sampled for p in problems],
                              [p.actuator.u_max if p.actuator.u_max is not None else np.inf for p in problems])
    comps = DiscreteCompensators(problems, T)
    if discrete is not None:
        ctrl, comps, sensors = discrete(ctrl, comps, sensors)
    n_c = p0.controller.n_states if (comps.active and p0.controller is not None) else 0
    n_s = n_c + len(comps.names)  # the discrete blocks' states on the save grid (ZOH of the sample values)
    plant = _BatchIntervals(problems, rtol, atol) if engine == "batch" else _ScipyIntervals(problems)
    n_tick = int(round(t_final / h))
    x_tick = np.full((B, n_tick + 1, n), np.nan)
    st_tick = np.zeros((B, n_tick + 1), bool)
    u_tick = np.full((B, n_tick + 1), np.nan)
    uc_tick = np.zeros((B, n_tick + 1))
    xs_tick = np.full((B, n_tick + 1, n_s), np.nan)
    X = np.stack([p.plant.x0 for p in problems])
    x_tick[:, 0] = X
    sig = {k: np.full((B, n_k), np.nan) for k in ("u", "u_comp", "cmd", "cmd_sat", "applied")}
    sig_s = np.full((B, n_k, n_s), np.nan)
    sig_x = np.full((B, n_k, n), np.nan)
    sig_y = np.full((B, n_k, 2), np.nan)
    sig_xh = np.full((B, n_k, 4), np.nan)
    status = [Status.SUCCESS] * B
    message = ["reached t_final"] * B
    t_end = np.full(B, t_final)
    n_steps = np.zeros(B, int)
    n_sw = np.zeros(B, int)
    running = list(range(B))
    vi = p0.plant.vel_index
    for k in range(n_k):
        t_a = k * T
        t_b = min((k + 1) * T, t_final)
        y, xh = sensors.estimate(k, X)
        if n_s:  # the blocks' states at t_k (before this sample's updates): ẑ_k, x_s,k
            zc = np.tile(ctrl.zhat[:, None], (1, n_c)) if n_c else np.zeros((B, 0))
            sig_s[:, k] = np.concatenate([zc, comps.state()], axis=1)
        u_comp = comps.output(t_a, xh) if comps.active else None
        s = ctrl.step(xh, X, u_comp)
        s["u_comp"] = np.zeros(B) if u_comp is None else u_comp
        sensors.update(xh, s["force"])
        if comps.active:
            comps.advance(t_a, xh, s["force"], X, running)
        for key in sig:
            sig[key][:, k] = s[key]
        sig_x[:, k], sig_y[:, k], sig_xh[:, k] = X, y, xh
        j_a, j_b = int(round(t_a / h)), int(round(t_b / h))
        grid = np.linspace(t_a, t_b, j_b - j_a + 1)
        xs, stk, xe, nst, nsw, stops = plant.run(running, X, s["K"], t_a, grid)
        r = np.asarray(running)
        x_tick[r, j_a:j_b + 1] = xs
        st_tick[r, j_a:j_b + 1] = stk
        u_tick[r, j_a:j_b + 1] = s["K"][0, r, None] + s["K"][1, r, None] * xs[:, :, vi]
        uc_tick[r, j_a:j_b + 1] = s["u_comp"][r, None]
        xs_tick[r, j_a:j_b + 1] = sig_s[r, k][:, None, :]
        n_steps[r] += nst
        n_sw[r] += nsw
        X[r] = xe
        for b, (stt, msg, te) in stops.items():
            status[b], message[b], t_end[b] = stt, msg, te
            running.remove(b)
        if not running:
            break
    out = []
    wall = time.perf_counter() - t_wall
    for b, p in enumerate(problems):
        keep = np.arange(0, n_tick + 1, stride)
        tt, xx, ss, uu = keep * h, x_tick[b, keep], st_tick[b, keep], u_tick[b, keep]
        us, xx = uc_tick[b, keep], np.concatenate([xx, xs_tick[b, keep]], axis=1)
        ok = np.isfinite(xx[:, 0])
        tt, xx, ss, uu, us = tt[ok], xx[ok], ss[ok], uu[ok], us[ok]
        if status[b] is not Status.SUCCESS and (tt.size == 0 or t_end[b] > tt[-1]):
            last = np.concatenate([X[b], xx[-1, n:] if xx.size else np.full(n_s, np.nan)])
            tt, xx = np.append(tt, t_end[b]), np.vstack([xx, last[None]])
            ss, uu = np.append(ss, False), np.append(uu, uu[-1] if uu.size else 0.0)
            us = np.append(us, us[-1] if us.size else 0.0)
        kk = np.isfinite(sig["u"][b])
        sampled = {"t": np.arange(n_k)[kk] * T, "x": sig_x[b, kk], "y": sig_y[b, kk], "xhat": sig_xh[b, kk],
                   **{key: v[b, kk] for key, v in sig.items()}, "voltage": ctrl.motor}
        if not comps.active:
            sampled.pop("u_comp")
        if n_s:
            sampled["blocks"] = sig_s[b, kk]  # controller (ẑ) and compensator states at t_k, as in ``names``
        opts = dict(p.solver.as_dict()) if engine == "scipy" else {
            "method": "dopri5(4)-numba", "rtol": float(rtol), "atol": float(atol)}
        opts.update({"sampled": True, "sample_period": T, "engine": engine})
        sim = SimResult(t=tt, x=xx, friction=np.full(tt.size, np.nan), stuck=ss, status=status[b], message=message[b],
                        t_end=float(t_end[b]), n_steps=int(n_steps[b]), n_switches=int(n_sw[b]), wall_time=wall / B,
                        options=opts, names=p.state_names if n_s else p.plant.state_names, u=uu, u_controller=uu - us,
                        u_compensator=us,
                        x_end=X[b].copy(), sampled=sampled)
        if sim.status is Status.DIVERGED:
            hit = p.bounds.track_hit(X[b, 0], t_end[b], X[b, 1] if p.plant.kind == "cartpole" else 0.0)
            if hit is not None:
                sim.status, sim.message, sim.info = Status.HIT_TRACK_LIMIT, hit[0], hit[1]
        out.append(sim)
    return out


def simulate_sampled(problem: Problem, engine: str = "scipy", **kw) -> SimResult:
    """One sampled-data problem (:func:`run_sampled` of one row)."""
    return run_sampled([problem], engine=engine, **kw)[0]


__all__ = ["run_sampled", "simulate_sampled", "tick"]
