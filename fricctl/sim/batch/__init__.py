r"""Vectorised fixed-step integrator: many cart-pole closed loops advanced at once.

Used by sweeps (``fricctl.sweep``) for grids of initial conditions and parameter sets. Every
array carries the batch along its last axis; the physics is the *same* code the single-run
path uses — :func:`fricctl.physics.plant.cartpole_accel` and the functions of :mod:`fricctl.physics.friction`
evaluated elementwise on numpy arrays (parameter dataclasses whose fields are arrays of the batch
size). Nothing is re-derived here.

State rows ``X[k, b]``: ``p, θ, v, ω`` (+ ``z`` for a LuGre plant) (+ ``ẑ`` for the LuGre observer
of an augmented design with ``z_source: observer``). Controller: ``u = K x_d`` (LQR, K per row)
or a vectorised NOC policy ``u = π(x_d)`` on ``(batch, n)`` arrays, with
``x_d = [p − p_ref, θ, v, ω (, z or ẑ)]``, optionally saturated, ``|u| ≤ u_max``.

Smooth friction (none, viscous, smoothed plant, LuGre)
------------------------------------------------------
Classical RK4 with a fixed step ``h`` that divides ``dt_save``:

.. math:: X_{k+1} = X_k + \tfrac h6 (k_1 + 2k_2 + 2k_3 + k_4).

LuGre with σ0 = 121 N/m, σ1 = 70 N s/m is mildly stiff (stick-phase rate ≈ σ1 (J+ml²)/D ≈ 110 s⁻¹,
bristle rate |v| σ0 / F_c at speed); the default ``h = 1 ms`` keeps RK4 well inside its stability
region for |v| ≲ 2 m/s. A row whose state turns non-finite is stopped with status ``nonfinite``.

Hard (set-valued) friction: stick/slip time stepping
----------------------------------------------------
Each row has a mode ``s ∈ {−1, 0, +1}`` (slip left / stick / slip right). The accelerations are
affine in the friction force F, with :math:`c = -\partial \ddot p / \partial F = (J+ml^2)/D > 0`.

* **slip** (s ≠ 0): RK4 with :math:`F = s\,L(v) + F_v v` (L = F_c, or the Stribeck curve).
* **stick** (s = 0): v ≡ 0, p frozen, θ and ω integrated by RK4 with the holding force
  :math:`F_{st} = a_0 / c`, :math:`a_0 = \ddot p(F = 0)`.
* **set-valued resolution at v = 0** (the Moreau / Stewart–Trinkle rule): with
  :math:`w = v_k + h\,\ddot p(F = F_v v_k)`, the row sticks if :math:`|w| \le h\,c\,F_{break}` and
  otherwise slips with :math:`s = \operatorname{sign}(w)` and friction at the level. At
  :math:`v_k = 0` this is :math:`|F_{st}| \le F_{break}`.
* **events inside a step** are located by linear interpolation, giving a fraction τ of the step:
  a slipping row whose velocity changes sign (:math:`\tau = v_k/(v_k - v_{k+1})`), or a stuck row
  whose holding force exceeds the break-away level
  (:math:`g = |F_{st}| - F_{break}`, :math:`\tau = g_k/(g_k - g_{k+1})`). The step is redone as
  RK4 over τh in the old mode, the mode is re-resolved by the rule above, and RK4 continues over
  (1−τ)h in the new mode. So smooth phases are fourth order and each switch costs an
  O(h²) timing error (one event per row per step; a second one waits for the next step).

Compiled engine (numba)
-----------------------
With numba installed (the default engine ``auto``) each row is integrated on its own, rows in
parallel threads, by an adaptive Dormand–Prince 5(4) pair (RMS error per step ≤ 1 with the scale
atol + rtol·|x|). For hard friction the
same stick/slip modes are used, with each event (s·v = 0 in slip, |F_st| = F_break in stick) located
to ~1e-10 of the step by the Illinois method on the DP5 step length, and the mode re-resolved by the
rule above — the event-driven scheme of ``fricctl.sim.scipy_engine``, compiled. Steps are at most
``simulation.max_step`` (default :data:`MAX_STEP`) long; the save grid is filled from the
Dormand–Prince continuous extension (4th order), as scipy's dense output does. The compiled vector fields
are generated from fricctl.physics.plant / fricctl.physics.friction over sympy (no equation is re-typed here) and
cached on disk (``~/.cache/fricctl/kernels``, ``$FRICCTL_CACHE``); the first use of a structure
compiles for 10–40 s, later processes load it in about a second.

Divergence (|θ| or |p| beyond the configured bounds) and non-finite values stop the row with a
status, exactly like the single-run path (``fricctl.sim.scipy_engine``), which this integrator is tested
against (``tests/test_batch.py``: max |p| and |θ| deviation on the save grid, per friction model).
"""

from __future__ import annotations

from fricctl.errors import NotBatchable  # noqa: F401  (re-exported)
import hashlib
import json
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

import fricctl.physics.friction as fr
from fricctl.experiment.config import CartPolePlant, Config
from fricctl.physics.plant import CartPoleParams, cartpole_accel
from fricctl.sim.scipy_engine import SimResult

#: Largest step of the adaptive (numba) engine unless simulation.max_step is set (s).
MAX_STEP = 0.1

#: Default RK4 step (s) per plant friction model.
DEFAULT_STEP = {"none": 2e-3, "viscous": 2e-3, "coulomb": 1e-3, "exponential": 1e-3, "lugre": 1e-3}


# --------------------------------------------------------------------------- grouping


def _design_key(cfg: Config) -> str:
    """Hash of everything the controller design depends on (plant without initial state)."""
    d = cfg.model_dump(mode="json")
    pl = dict(d["plant"])
    pl.pop("initial", None)
    return hashlib.sha256(json.dumps([d["controller"], pl], sort_keys=True).encode()).hexdigest()[:16]


def batch_key(cfg: Config) -> tuple:
    """Rows with equal keys can be integrated in one batch; raises NotBatchable otherwise.

    The key holds the structure (friction model and plant smoothing, controller kind and design
    state size, z source, time grid). Numeric parameters (masses, friction levels, gains,
    initial states, bounds) may differ from row to row. A NOC policy is shared by the batch, so
    NOC rows also key on their design.
    """
    if not isinstance(cfg.plant, CartPolePlant):
        raise NotBatchable("block plant")
    if cfg.compensator.kind != "none":
        raise NotBatchable(f"compensator {cfg.compensator.kind}")
    c = cfg.controller
    if c.kind not in ("lqr", "noc", "none"):
        raise NotBatchable(f"controller {c.kind}")
    f = cfg.plant.friction
    sp = f.smooth_plant.model_dump(mode="json") if f.smooth_plant else None
    n_design, z_source = 0, None
    if c.kind in ("lqr", "noc"):
        aug_lugre = c.design.model == "augmented" and f.model == "lugre"
        n_design = 5 if aug_lugre else 4
        z_source = c.design.z_source if aug_lugre else None
    s = cfg.simulation
    key = (f.model, json.dumps(sp, sort_keys=True), c.kind, n_design, z_source, s.t_final, s.dt_save)
    if c.kind == "noc":
        key = key + (_design_key(cfg),)
    return key


# --------------------------------------------------------------------------- parameters


_DESIGN_CACHE: dict = {}


def design_for(cfg: Config):
    """``build_controller`` memoised on the design-relevant part of the config."""
    from fricctl.experiment.run import build_controller

    k = _design_key(cfg)
    if k not in _DESIGN_CACHE:
        if len(_DESIGN_CACHE) > 256:
            _DESIGN_CACHE.clear()
        _DESIGN_CACHE[k] = build_controller(cfg)
    return _DESIGN_CACHE[k]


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

    def take(self, idx) -> "_Rows":
        def t(dc):
            kw = {k: (v[idx] if isinstance(v, np.ndarray) else v) for k, v in dc.__dict__.items()}
            return replace(dc, **kw)

        return _Rows(t(self.cp), t(self.fp), None if self.K is None else self.K[:, idx], self.p_ref[idx],
                     self.u_max[idx], self.k_obs[idx], self.theta_bound[idx], self.pos_bound[idx])


# --------------------------------------------------------------------------- the batch system


class BatchLoop:
    """Closed-loop vector field over a batch (rows share ``batch_key``)."""

    def __init__(self, cfgs: list[Config]):
        if not cfgs:
            raise ValueError("empty batch")
        keys = {batch_key(c) for c in cfgs}
        if len(keys) != 1:
            raise ValueError("rows of a batch must share batch_key (structure)")
        c0 = cfgs[0]
        self.cfgs = cfgs
        self.max_events = int(min(c.simulation.max_events for c in cfgs))
        self.B = len(cfgs)
        self.model = c0.plant.friction.model
        fps = [c.plant.friction.to_params() for c in cfgs]
        self.smoothing = fps[0].smoothing
        self.set_valued = fps[0].is_set_valued
        self.lugre = self.model == "lugre"
        ck = c0.controller.kind
        self.ctrl_kind = ck
        infos = [design_for(c)[1] for c in cfgs] if ck in ("lqr", "noc") else [None] * self.B
        self.infos = infos
        self.n_design = 0 if ck == "none" else int(infos[0].arrays["K"].shape[1])
        self.z_source = c0.controller.design.z_source if self.n_design == 5 else None
        self.observer = self.z_source == "observer"
        self.policy = infos[0].policy if ck == "noc" else None
        K = None
        if ck in ("lqr", "noc"):
            K = np.stack([np.asarray(i.arrays["K"], float)[0] for i in infos], axis=1)
        # parameters of the truth plant (the design used cfg.controller.design.nominal, if any)
        cps = [c.plant.to_params() for c in cfgs]
        cp = _stack_dataclass(cps, CartPoleParams)
        fp = _stack_dataclass(fps, fr.FrictionParams, model=self.model, smoothing=self.smoothing)
        umax = np.array([getattr(c.controller, "u_max", None) or np.inf for c in cfgs], float)
        self.rows = _Rows(
            cp, fp, K, np.array([c.metrics.p_ref for c in cfgs], float), umax,
            np.array([getattr(getattr(c.controller, "design", None), "observer_gain", 0.0) for c in cfgs], float),
            np.array([c.simulation.theta_bound for c in cfgs], float),
            np.array([c.simulation.position_bound for c in cfgs], float),
        )
        self.n_plant = 5 if self.lugre else 4
        self.n = self.n_plant + (1 if self.observer else 0)
        self.names = ("p", "theta", "v", "omega") + (("z",) if self.lugre else ()) + (("zhat0",) if self.observer else ())

    # -- initial state
    def initial_state(self) -> np.ndarray:
        X = np.zeros((self.n, self.B))
        for b, c in enumerate(self.cfgs):
            ic = c.plant.initial
            X[:4, b] = ic.p, ic.theta, ic.v, ic.omega
            if self.lugre:
                X[4, b] = ic.z
        return X

    # -- control
    def control(self, X, R: _Rows) -> np.ndarray:
        if self.ctrl_kind == "none":
            return np.zeros(X.shape[1])
        xd = X[: self.n_design].copy()
        xd[0] -= R.p_ref
        if self.n_design == 5 and self.observer:
            xd[4] = X[5]
        if self.policy is not None:
            u = np.asarray(self.policy(xd.T), float).reshape(X.shape[1], -1)[:, 0]
        else:
            u = np.einsum("ib,ib->b", R.K, xd)
        return np.clip(u, -R.u_max, R.u_max)

    # -- friction
    def smooth_force(self, X, R: _Rows) -> np.ndarray:
        v = X[2]
        if self.lugre:
            return fr.lugre_force(v, X[4], R.fp)
        return fr.static_friction(v, R.fp)

    def stick_force(self, X, u, R: _Rows) -> np.ndarray:
        """Force that holds the cart (v = 0): F_st = a0 / c, a0 = p̈(F=0), c = a0 − p̈(F=1)."""
        a0, _ = cartpole_accel(X[1], X[3], u, 0.0, R.cp)
        a1, _ = cartpole_accel(X[1], X[3], u, 1.0, R.cp)
        return a0 / (a0 - a1)

    def deriv(self, X, R: _Rows, mode=None) -> np.ndarray:
        """Ẋ. ``mode`` (hard friction only): −1/+1 slip, 0 stick (v and p frozen, F = F_st)."""
        if mode is not None:
            X = X.copy()
            X[2] = np.where(mode == 0, 0.0, X[2])
        u = self.control(X, R)
        v = X[2]
        if mode is None:
            F = self.smooth_force(X, R)
        else:
            F_slip = mode * fr.stribeck_level(v, R.fp) + R.fp.F_v * v
            F = np.where(mode == 0, self.stick_force(X, u, R), F_slip)
        pdd, thdd = cartpole_accel(X[1], X[3], u, F, R.cp)
        dX = np.empty_like(X)
        dX[0], dX[1], dX[2], dX[3] = v, X[3], pdd, thdd
        if mode is not None:
            st = mode == 0
            dX[0] = np.where(st, 0.0, dX[0])
            dX[2] = np.where(st, 0.0, dX[2])
        if self.lugre:
            dX[4] = fr.lugre_zdot(v, X[4], R.fp)
        if self.observer:
            dX[5] = fr.lugre_zdot(v, X[5], R.fp) - R.k_obs * (X[0] - R.p_ref)
        return dX

    def rk4(self, X, h, R: _Rows, mode=None) -> np.ndarray:
        k1 = self.deriv(X, R, mode)
        k2 = self.deriv(X + 0.5 * h * k1, R, mode)
        k3 = self.deriv(X + 0.5 * h * k2, R, mode)
        k4 = self.deriv(X + h * k3, R, mode)
        return X + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)

    def resolve(self, X, R: _Rows) -> np.ndarray:
        """Set-valued friction at v = 0 (rows with v ≠ 0 keep sign(v)): the Moreau rule.

        w = v + h p̈(F = F_v v) and stick iff |w| ≤ h c F_break; at v = 0 and for any h this is
        |F_st| ≤ F_break, and the slip direction is sign(F_st).
        """
        Xs = X.copy()
        Xs[2] = 0.0
        u = self.control(Xs, R)
        Fst = self.stick_force(Xs, u, R)
        br = R.fp.F_s if self.model == "exponential" else R.fp.F_c
        m = np.where(np.abs(Fst) <= br, 0, np.sign(Fst)).astype(float)
        return np.where(X[2] != 0.0, np.sign(X[2]), m)

    def break_margin(self, X, mode, R: _Rows) -> np.ndarray:
        """g = |F_st| − F_break for stuck rows (positive: the contact breaks away)."""
        u = self.control(X, R)
        br = R.fp.F_s if self.model == "exponential" else R.fp.F_c
        return np.abs(self.stick_force(X, u, R)) - br


# --------------------------------------------------------------------------- result


@dataclass
class BatchResult:
    """Samples of all rows on the shared save grid (NaN after a row stopped)."""

    t: np.ndarray  # (n_save,)
    x: np.ndarray  # (B, n_save, n)
    u: np.ndarray  # (B, n_save)
    stuck: np.ndarray  # (B, n_save) bool
    status: list
    message: list
    t_end: np.ndarray  # (B,)
    x_end: np.ndarray  # (B, n) last state reached
    n_switches: np.ndarray  # (B,)
    names: tuple
    step: float
    wall_time: float
    loop: BatchLoop = field(repr=False, default=None)
    engine: str = "numpy"

    def sim_result(self, b: int) -> SimResult:
        """Row b as a :class:`fricctl.sim.scipy_engine.SimResult` (same conventions as the scipy path)."""
        ok = np.isfinite(self.x[b, :, 0])
        tt, xx, ss, uu = self.t[ok], self.x[b, ok], self.stuck[b, ok], self.u[b, ok]
        st = self.status[b]
        if st != "success" and (tt.size == 0 or self.t_end[b] > tt[-1]) and np.all(np.isfinite(self.x_end[b])):
            tt = np.append(tt, self.t_end[b])
            xx = np.vstack([xx, self.x_end[b][None]])
            ss = np.append(ss, False)
            uu = np.append(uu, uu[-1] if uu.size else 0.0)
        opts = {"method": f"batch-rk4-{self.engine}" + ("+stick/slip" if self.loop.set_valued else ""), "rtol": np.nan,
                "atol": np.nan, "max_step": self.step}
        return SimResult(t=tt, x=xx, friction=np.full(tt.size, np.nan), stuck=ss, status=st,
                         message=self.message[b], t_end=float(self.t_end[b]), n_steps=int(round(self.t_end[b] / self.step)),
                         n_switches=int(self.n_switches[b]), wall_time=self.wall_time / max(len(self.status), 1),
                         options=opts), uu


def run_batch(cfgs: list[Config], step: float | None = None, compact: float = 0.7, engine: str = "auto",
              rtol: float = 1e-7, atol: float = 1e-9) -> BatchResult:
    """Integrate all rows (same ``batch_key``) on the save grid of the first config.

    Parameters
    ----------
    cfgs : list of Config
        Validated configs sharing :func:`batch_key`.
    step : float, optional
        RK4 step (s); rounded down so that it divides ``dt_save``. Default :data:`DEFAULT_STEP`,
        or ``simulation.max_step`` when that is smaller.
    compact : float
        numpy engine: when the fraction of rows still running drops below this, finished rows
        are dropped from the arrays the integrator works on.
    engine : {"auto", "numpy", "numba"}
        ``numpy``: the fixed-step RK4 above (with the stick/slip time stepping for hard friction),
        all rows at once. ``numba``: each row integrated by an adaptive Dormand–Prince 5(4) pair
        (error per step ≤ atol + rtol·|x| in the RMS norm, save grid from the continuous extension;
        hard friction with located stick/slip events), rows in parallel
        threads. ``auto``: numba when installed, else numpy.
    rtol, atol : float
        Tolerances of the numba engine.

    Returns
    -------
    BatchResult
    """
    t0 = time.perf_counter()
    loop = BatchLoop(cfgs)
    s = cfgs[0].simulation
    T, dts = s.t_final, s.dt_save
    h = DEFAULT_STEP[loop.model] if step is None else float(step)
    if step is None and s.max_step is not None:
        h = min(h, s.max_step)
    sub = max(1, int(math.ceil(dts / h - 1e-9)))
    h = dts / sub
    n_save = int(round(T / dts)) + 1
    t_save = np.linspace(0.0, T, n_save)
    B, n = loop.B, loop.n
    out_x = np.full((B, n_save, n), np.nan)
    out_u = np.full((B, n_save), np.nan)
    out_st = np.zeros((B, n_save), bool)
    status = ["success"] * B
    message = ["reached t_final"] * B
    t_end = np.full(B, T)
    x_end = np.full((B, n), np.nan)
    nsw = np.zeros(B, int)

    if engine not in ("auto", "numpy", "numba"):
        raise ValueError(f"engine must be auto, numpy or numba, not {engine!r}")
    use_numba = engine != "numpy" and (engine == "numba" or numba_available())
    if use_numba and loop.set_valued:
        hmax = MAX_STEP if s.max_step is None else s.max_step
        out_x, out_u, out_st, status, message, t_end, x_end, nst, nsw = _run_batch_numba_hard(
            loop, dts, n_save, T, rtol, atol, hmax)
        return BatchResult(t=t_save, x=out_x, u=out_u, stuck=out_st, status=status, message=message, t_end=t_end,
                           x_end=x_end, n_switches=nsw, names=loop.names,
                           step=float(np.mean(t_end / np.maximum(nst, 1))),
                           wall_time=time.perf_counter() - t0, loop=loop, engine="numba")
    if use_numba:
        hmax = MAX_STEP if s.max_step is None else s.max_step
        out_x, out_u, status, message, t_end, x_end, nst = _run_batch_numba(loop, dts, n_save, T, rtol, atol, hmax)
        return BatchResult(t=t_save, x=out_x, u=out_u, stuck=out_st, status=status, message=message, t_end=t_end,
                           x_end=x_end, n_switches=nsw, names=loop.names, step=float(np.mean(t_end / np.maximum(nst, 1))),
                           wall_time=time.perf_counter() - t0, loop=loop, engine="numba")

    X = loop.initial_state()
    act = np.arange(B)
    R = loop.rows
    mode = loop.resolve(X, R) if loop.set_valued else None

    def save(j, X, R, mode, act):
        out_x[act, j] = X.T
        out_u[act, j] = loop.control(X, R)
        if mode is not None:
            out_st[act, j] = mode == 0

    err_state = np.errstate(all="ignore")  # diverging rows overflow before they are stopped
    err_state.__enter__()
    try:
        act, X = _numpy_loop(loop, X, act, R, mode, save, n_save, sub, dts, h, compact, status, message, t_end,
                             x_end, nsw)
    finally:
        err_state.__exit__(None, None, None)
    x_end[act] = X.T
    return BatchResult(t=t_save, x=out_x, u=out_u, stuck=out_st, status=status, message=message, t_end=t_end,
                       x_end=x_end, n_switches=nsw, names=loop.names, step=h,
                       wall_time=time.perf_counter() - t0, loop=loop, engine="numpy")


def _numpy_loop(loop, X, act, R, mode, save, n_save, sub, dts, h, compact, status, message, t_end, x_end, nsw):
    save(0, X, R, mode, act)
    running = np.ones(act.size, bool)
    for j in range(1, n_save):
        for k in range(sub):
            t_new = (j - 1) * dts + (k + 1) * h
            if loop.set_valued:
                X, mode, sw = _hard_step(loop, X, mode, h, R)
                nsw[act] += sw
            else:
                X = loop.rk4(X, h, R)
            bad = ~np.all(np.isfinite(X), axis=0) & running
            div_th = (np.abs(X[1]) >= R.theta_bound) & running
            div_p = (np.abs(X[0]) >= R.pos_bound) & running
            if bad.any() or div_th.any() or div_p.any():
                ended = bad | div_th | div_p
                for i in np.flatnonzero(ended):
                    b = act[i]
                    t_end[b] = t_new
                    x_end[b] = X[:, i]
                    if bad[i]:
                        status[b], message[b] = "nonfinite", f"non-finite state at t = {t_new:.6g} s"
                    elif div_th[i]:
                        status[b], message[b] = "diverged", f"|theta| reached the bound {R.theta_bound[i]:g} at t = {t_new:.4g} s"
                    else:
                        status[b], message[b] = "diverged", f"|p| reached the bound {R.pos_bound[i]:g} at t = {t_new:.4g} s"
                running[ended] = False
            if running.sum() < compact * running.size:
                keep = np.flatnonzero(running)
                act, X, R = act[keep], X[:, keep], R.take(keep)
                mode = None if mode is None else mode[keep]
                running = np.ones(act.size, bool)
            if act.size == 0:
                break
        if act.size == 0:
            break
        if not running.all():
            keep = np.flatnonzero(running)
            act, X, R = act[keep], X[:, keep], R.take(keep)
            mode = None if mode is None else mode[keep]
            running = np.ones(act.size, bool)
        save(j, X, R, mode, act)
    return act, X


def _hard_step(loop: BatchLoop, X, mode, h, R: _Rows):
    """One stick/slip step (see module docstring). Returns (X, mode, switches per row)."""
    X1 = loop.rk4(X, h, R, mode)
    slip = mode != 0
    ev_slip = slip & (mode * X1[2] <= 0)
    g1 = np.where(slip, -1.0, 0.0)
    if (~slip).any():
        g1 = np.where(slip, -1.0, loop.break_margin(X1, mode, R))
    ev_stick = (~slip) & (g1 > 0)
    ev = ev_slip | ev_stick
    sw = np.zeros(X.shape[1], int)
    if not ev.any():
        return X1, mode, sw
    idx = np.flatnonzero(ev)
    Re = R.take(idx)
    Xe, me = X[:, idx], mode[idx]
    v0, v1 = Xe[2], X1[2, idx]
    with np.errstate(divide="ignore", invalid="ignore"):
        tau_slip = np.where(v0 != v1, v0 / (v0 - v1), 0.0)
        g0 = np.where(me == 0, loop.break_margin(Xe, me, Re), -1.0)
        tau_stick = np.where(g1[idx] != g0, g0 / (g0 - g1[idx]), 1.0)
    tau = np.clip(np.where(me != 0, tau_slip, tau_stick), 0.0, 1.0)
    Xa = loop.rk4(Xe, tau * h, Re, me)
    Xa[2] = np.where(me != 0, 0.0, Xa[2])  # a slip event ends at v = 0
    new = loop.resolve(Xa, Re)
    Xb = loop.rk4(Xa, (1.0 - tau) * h, Re, new)
    # a second event within the remainder: resolve at the step boundary (first order)
    back = (new != 0) & (new * Xb[2] < 0)
    if back.any():
        Xb[2] = np.where(back, 0.0, Xb[2])
        new = np.where(back, loop.resolve(Xb, Re), new)
    X1[:, idx] = Xb
    mode = mode.copy()
    mode[idx] = new
    sw[idx] = (new != me).astype(int)
    # stuck rows that broke away at the boundary of the remainder
    st = mode == 0
    if st.any():
        gb = loop.break_margin(X1, mode, R)
        brk = st & (gb > 0)
        if brk.any():
            mode = np.where(brk, loop.resolve(X1, R), mode)
            sw += brk.astype(int)
    return X1, mode, sw


# --------------------------------------------------------------------------- convenience


@dataclass
class BatchRun:
    """One row's outcome: the same fields the sweep stores for a single run."""

    sim: SimResult
    u: np.ndarray
    metrics: dict


def run_batch_metrics(cfgs: list[Config], step: float | None = None, engine: str = "auto", **kw
                      ) -> tuple[list[BatchRun], BatchResult]:
    """Integrate a batch (``run_batch(cfgs, step, engine=engine, **kw)``) and compute each row's
    metrics with :func:`fricctl.experiment.run.metrics_for`."""
    from fricctl.experiment.run import metrics_for

    res = run_batch(cfgs, step, engine=engine, **kw)
    out = []
    for b, cfg in enumerate(cfgs):
        sim, u = res.sim_result(b)
        info = res.loop.infos[b]
        if info is None:
            from fricctl.experiment.run import ControllerInfo

            info = ControllerInfo("none")
        met = metrics_for(cfg, sim, np.nan_to_num(u), info)
        out.append(BatchRun(sim, u, met))
    return out, res


from fricctl.sim.batch.compiled import _run_batch_numba, _run_batch_numba_hard, numba_available  # noqa: E402
