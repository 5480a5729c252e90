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


# --------------------------------------------------------------------------- numba engine
#
# For smooth friction the per-row RK4 loop is compiled with numba. The compiled vector field is
# *generated* from the same fricctl.physics.plant / fricctl.physics.friction functions evaluated over sympy
# symbols (parameters symbolic too), then printed as Python source and jitted — so the physics
# still has a single definition. Hard (set-valued) friction uses the numpy engine above.

_PARAM_NAMES = ("M", "m", "l", "J", "g", "b_p", "F_c", "F_s", "v_s", "F_v", "sigma0", "sigma1",
                "a_p", "eps_p", "p_ref", "k_obs")
_KERNELS: dict = {}


def numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover
        return False
    return True


def _generated_deriv_source(model: str, smoothing: fr.Smoothing, observer: bool) -> str:
    """Python source of ``deriv(x, u, P, out)`` for a smooth-friction cart-pole loop."""
    import sympy as sp
    from sympy.printing.pycode import pycode

    S = {n: sp.Symbol(f"P_{n}", real=True) for n in _PARAM_NAMES}
    p, th, v, om, z, zh, u = sp.symbols("x_p x_th x_v x_om x_z x_zh u_in", real=True)
    cp = CartPoleParams(M=S["M"], m=S["m"], l=S["l"], J=S["J"], g=S["g"], b_p=S["b_p"])
    sm = replace(smoothing, a=S["a_p"] if smoothing.sign != "exact" else smoothing.a,
                 eps=S["eps_p"] if smoothing.abs != "exact" else smoothing.eps)
    fp = fr.FrictionParams(model=model, F_c=S["F_c"], F_s=S["F_s"], v_s=S["v_s"], F_v=S["F_v"],
                           sigma0=S["sigma0"], sigma1=S["sigma1"], smoothing=sm)
    if fp.is_set_valued:
        raise NotBatchable("set-valued friction has no smooth vector field")
    F = fr.friction_force(v, z, fp, fr.SYMPY) if model != "none" else sp.Integer(0)
    pdd, thdd = cartpole_accel(th, om, u, F, cp, fr.SYMPY)
    exprs = [v, om, pdd, thdd]
    if model == "lugre":
        exprs.append(fr.lugre_zdot(v, z, fp, fr.SYMPY))
    if observer:
        exprs.append(fr.lugre_zdot(v, zh, fp, fr.SYMPY) - S["k_obs"] * (p - S["p_ref"]))
    exprs = [sp.sympify(e) for e in exprs]
    repl, red = sp.cse(exprs, symbols=sp.numbered_symbols("c_"))
    xs = ["x_p", "x_th", "x_v", "x_om"] + (["x_z"] if model == "lugre" else []) + (["x_zh"] if observer else [])
    lines = ["def deriv(x, u_in, P, out):"]
    lines += [f"    {name} = x[{i}]" for i, name in enumerate(xs)]
    lines += [f"    P_{n} = P[{i}]" for i, n in enumerate(_PARAM_NAMES)]
    for s, e in repl:
        lines.append(f"    {s} = {pycode(e)}")
    for i, e in enumerate(red):
        lines.append(f"    out[{i}] = {pycode(e)}")
    return "\n".join(lines) + "\n"


#: Dormand–Prince continuous extension and bound-crossing search, shared by both kernel templates
_DP5_DENSE = """
@numba.njit(cache=True)
def dense(x, hh, th, K1, K2, K3, K4, K5, K6, K7, out):
    # Dormand-Prince continuous extension (the P matrix of scipy's RK45): x(t + th hh)
    t1 = th
    t2 = th * th
    t3 = t2 * th
    t4 = t3 * th
    b1 = t1 - 2.8535800653862835 * t2 + 3.0717434641059005 * t3 - 1.1270175653862835 * t4
    b3 = 4.023133379230305 * t2 - 6.249321565289 * t3 + 2.675424484351598 * t4
    b4 = -3.7324019615885042 * t2 + 10.068970589843675 * t3 - 5.685526961588504 * t4
    b5 = 2.5548038301849423 * t2 - 6.399112377351017 * t3 + 3.5219323679207912 * t4
    b6 = -1.3744241142186024 * t2 + 3.272657752246729 * t3 - 1.7672812570757455 * t4
    b7 = 1.3824689317781436 * t2 - 3.764937863556287 * t3 + 2.382468931778144 * t4
    for i in range(x.shape[0]):
        out[i] = x[i] + hh * (b1 * K1[i] + b3 * K3[i] + b4 * K4[i] + b5 * K5[i] + b6 * K6[i] + b7 * K7[i])


@numba.njit(cache=True)
def first_crossing(x, hh, K1, K2, K3, K4, K5, K6, K7, thb, pb, tmp):
    # fraction th in (0, 1] of the step where |theta| = thb or |p| = pb first (bisection on the
    # continuous extension); 2.0 when neither bound is reached at the end of the step
    dense(x, hh, 1.0, K1, K2, K3, K4, K5, K6, K7, tmp)
    if abs(tmp[1]) < thb and abs(tmp[0]) < pb:
        return 2.0
    lo, hi = 0.0, 1.0
    for it in range(50):
        mid = 0.5 * (lo + hi)
        dense(x, hh, mid, K1, K2, K3, K4, K5, K6, K7, tmp)
        if abs(tmp[1]) >= thb or abs(tmp[0]) >= pb:
            hi = mid
        else:
            lo = mid
    return hi
"""


_KERNEL_TEMPLATE = """
import math
import numba
import numpy as np

{deriv}

{dp5}
@numba.njit(cache=True)
def xd_of(x, i, p_ref, nd, observer):
    if i == 0:
        return x[0] - p_ref
    if i == 4 and observer:
        return x[5]
    return x[i]


@numba.njit(cache=True)
def control(x, P, ctrl, K, nd, observer, exps, coef, umax):
    if ctrl == 0:
        return 0.0
    u = 0.0
    if ctrl == 1:
        for i in range(nd):
            u += K[i] * xd_of(x, i, P[14], nd, observer)
    else:
        for k in range(coef.shape[0]):
            term = coef[k]
            for i in range(nd):
                e = exps[k, i]
                if e > 0:
                    term *= xd_of(x, i, P[14], nd, observer) ** e
            u += term
    if u > umax:
        u = umax
    elif u < -umax:
        u = -umax
    return u


@numba.njit(cache=True)
def rhs(x, P, ctrl, K, nd, observer, exps, coef, ub, out):
    deriv(x, control(x, P, ctrl, K, nd, observer, exps, coef, ub), P, out)


@numba.njit(cache=True)
def integrate_row(b, X0, P, K, umax, thb, pb, rtol, atol, hmax, dts, n_save, max_steps, ctrl, nd, observer,
                  exps, coef, out_x, out_u, status, t_end, x_end, n_steps):
    # Dormand-Prince 5(4), local extrapolation, FSAL; steps end exactly on the save grid
    n = X0.shape[1]
    x = X0[b].copy()
    K1 = np.empty(n); K2 = np.empty(n); K3 = np.empty(n); K4 = np.empty(n)
    K5 = np.empty(n); K6 = np.empty(n); K7 = np.empty(n); xt = np.empty(n); xn = np.empty(n)
    Pb = P[b]
    Kb = K[b]
    ub = umax[b]
    for i in range(n):
        out_x[b, 0, i] = x[i]
    out_u[b, 0] = control(x, Pb, ctrl, Kb, nd, observer, exps, coef, ub)
    rhs(x, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K1)
    st = 0
    t = 0.0
    h = min(hmax, 1e-3)
    steps = 0
    j = 1
    while j < n_save:
        t_fin = (n_save - 1) * dts
        last = False
        hh = h
        if t + hh >= t_fin - 1e-12 * dts:
            hh = t_fin - t
            last = True
        for i in range(n):
            xt[i] = x[i] + hh * (0.2 * K1[i])
        rhs(xt, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K2)
        for i in range(n):
            xt[i] = x[i] + hh * (3.0 / 40.0 * K1[i] + 9.0 / 40.0 * K2[i])
        rhs(xt, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K3)
        for i in range(n):
            xt[i] = x[i] + hh * (44.0 / 45.0 * K1[i] - 56.0 / 15.0 * K2[i] + 32.0 / 9.0 * K3[i])
        rhs(xt, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K4)
        for i in range(n):
            xt[i] = x[i] + hh * (19372.0 / 6561.0 * K1[i] - 25360.0 / 2187.0 * K2[i] + 64448.0 / 6561.0 * K3[i]
                                 - 212.0 / 729.0 * K4[i])
        rhs(xt, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K5)
        for i in range(n):
            xt[i] = x[i] + hh * (9017.0 / 3168.0 * K1[i] - 355.0 / 33.0 * K2[i] + 46732.0 / 5247.0 * K3[i]
                                 + 49.0 / 176.0 * K4[i] - 5103.0 / 18656.0 * K5[i])
        rhs(xt, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K6)
        for i in range(n):
            xn[i] = x[i] + hh * (35.0 / 384.0 * K1[i] + 500.0 / 1113.0 * K3[i] + 125.0 / 192.0 * K4[i]
                                 - 2187.0 / 6784.0 * K5[i] + 11.0 / 84.0 * K6[i])
        rhs(xn, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K7)
        err = 0.0
        finite = True
        for i in range(n):
            e = hh * (71.0 / 57600.0 * K1[i] - 71.0 / 16695.0 * K3[i] + 71.0 / 1920.0 * K4[i]
                      - 17253.0 / 339200.0 * K5[i] + 22.0 / 525.0 * K6[i] - 1.0 / 40.0 * K7[i])
            sc = atol + rtol * max(abs(x[i]), abs(xn[i]))
            err += (e / sc) ** 2
            if not np.isfinite(xn[i]):
                finite = False
        err = math.sqrt(err / n)
        steps += 1
        if steps > max_steps:
            st = 4
            break
        if not finite or not np.isfinite(err):
            if hh < 1e-10:
                st = 3
                t = t + hh
                for i in range(n):
                    x[i] = xn[i]
                break
            h = 0.25 * hh
            continue
        if err > 1.0:
            h = hh * max(0.2, 0.9 * err ** -0.2)
            if h < 1e-12:
                st = 5
                break
            continue
        # accept; save points inside the step come from the continuous extension
        t_new = t_fin if last else t + hh
        fc = first_crossing(x, hh, K1, K2, K3, K4, K5, K6, K7, thb[b], pb[b], xt)
        if fc <= 1.0:  # a divergence bound is crossed inside the step: stop there
            t_new = t + fc * hh
            dense(x, hh, fc, K1, K2, K3, K4, K5, K6, K7, xn)
            st = 1 if abs(xn[1]) >= thb[b] else 2
        while j < n_save and j * dts <= t_new + 1e-12 * dts:
            dense(x, hh, (j * dts - t) / hh, K1, K2, K3, K4, K5, K6, K7, xt)
            for i in range(n):
                out_x[b, j, i] = xt[i]
            out_u[b, j] = control(xt, Pb, ctrl, Kb, nd, observer, exps, coef, ub)
            j += 1
        t = t_new
        for i in range(n):
            x[i] = xn[i]
            K1[i] = K7[i]
        if st != 0:
            break
        fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
        if not last or hh >= h:
            h = min(hmax, hh * fac)
    status[b] = st
    t_end[b] = t
    n_steps[b] = steps
    for i in range(n):
        x_end[b, i] = x[i]


@numba.njit(parallel=True, cache=True)
def integrate(X0, P, K, umax, thb, pb, rtol, atol, hmax, dts, n_save, max_steps, ctrl, nd, observer, exps, coef,
              out_x, out_u, status, t_end, x_end, n_steps):
    for b in numba.prange(X0.shape[0]):
        integrate_row(b, X0, P, K, umax, thb, pb, rtol, atol, hmax, dts, n_save, max_steps, ctrl, nd, observer,
                      exps, coef, out_x, out_u, status, t_end, x_end, n_steps)
"""


def _generated_hard_source(model: str) -> str:
    """Python source of ``accel(th, om, u, F, P, out)`` and ``level(v, P)`` (hard friction), generated
    from fricctl.physics.plant.cartpole_accel and fricctl.physics.friction.stribeck_level over sympy."""
    import sympy as sp
    from sympy.printing.pycode import pycode

    S = {n: sp.Symbol(f"P_{n}", real=True) for n in _PARAM_NAMES}
    th, om, u, F, v = sp.symbols("x_th x_om u_in F_in x_v", real=True)
    cp = CartPoleParams(M=S["M"], m=S["m"], l=S["l"], J=S["J"], g=S["g"], b_p=S["b_p"])
    fp = fr.FrictionParams(model=model, F_c=S["F_c"], F_s=S["F_s"], v_s=S["v_s"], F_v=S["F_v"],
                           sigma0=S["sigma0"], sigma1=S["sigma1"])
    pdd, thdd = cartpole_accel(th, om, u, F, cp, fr.SYMPY)
    L = sp.sympify(fr.stribeck_level(v, fp, fr.SYMPY))
    unpack = [f"    P_{n} = P[{i}]" for i, n in enumerate(_PARAM_NAMES)]
    repl, red = sp.cse([pdd, thdd], symbols=sp.numbered_symbols("c_"))
    lines = ["@numba.njit(cache=True)", "def accel(x_th, x_om, u_in, F_in, P, out):"] + unpack
    lines += [f"    {a} = {pycode(e)}" for a, e in repl]
    lines += [f"    out[0] = {pycode(red[0])}", f"    out[1] = {pycode(red[1])}", "",
              "@numba.njit(cache=True)", "def level(x_v, P):"] + unpack + [f"    return {pycode(L)}", ""]
    return "\n".join(lines) + "\n"


_HARD_TEMPLATE = """
import math
import numba
import numpy as np

{gen}

{dp5}
@numba.njit(cache=True)
def control(x, P, ctrl, K, nd, exps, coef, umax):
    if ctrl == 0:
        return 0.0
    u = 0.0
    if ctrl == 1:
        u = K[0] * (x[0] - P[14])
        for i in range(1, nd):
            u += K[i] * x[i]
    else:
        for k in range(coef.shape[0]):
            term = coef[k]
            for i in range(nd):
                e = exps[k, i]
                if e > 0:
                    xi = x[0] - P[14] if i == 0 else x[i]
                    term *= xi ** e
            u += term
    if u > umax:
        u = umax
    elif u < -umax:
        u = -umax
    return u


@numba.njit(cache=True)
def stick_force(x, P, ctrl, K, nd, exps, coef, umax, acc):
    # x[2] must be 0; F_st = a0 / (a0 - a1), a0 = p''(F=0), a1 = p''(F=1)
    u = control(x, P, ctrl, K, nd, exps, coef, umax)
    accel(x[1], x[3], u, 0.0, P, acc)
    a0 = acc[0]
    accel(x[1], x[3], u, 1.0, P, acc)
    return a0 / (a0 - acc[0]), u


@numba.njit(cache=True)
def rhs(x, mode, P, ctrl, K, nd, exps, coef, umax, acc, out):
    if mode == 0:
        v0 = x[2]
        x[2] = 0.0
        Fst, u = stick_force(x, P, ctrl, K, nd, exps, coef, umax, acc)
        accel(x[1], x[3], u, Fst, P, acc)
        x[2] = v0
        out[0] = 0.0
        out[1] = x[3]
        out[2] = 0.0
        out[3] = acc[1]
    else:
        u = control(x, P, ctrl, K, nd, exps, coef, umax)
        F = mode * level(x[2], P) + P[9] * x[2]
        accel(x[1], x[3], u, F, P, acc)
        out[0] = x[2]
        out[1] = x[3]
        out[2] = acc[0]
        out[3] = acc[1]


@numba.njit(cache=True)
def dp5(x, K1, hh, mode, P, ctrl, K, nd, exps, coef, umax, acc, W, xn, K7, rtol, atol):
    # one Dormand-Prince 5(4) step from x (K1 = f(x)); returns the RMS error norm; xn, K7 = f(xn)
    n = x.shape[0]
    K2 = W[0]; K3 = W[1]; K4 = W[2]; K5 = W[3]; K6 = W[4]; xt = W[5]
    for i in range(n):
        xt[i] = x[i] + hh * (0.2 * K1[i])
    rhs(xt, mode, P, ctrl, K, nd, exps, coef, umax, acc, K2)
    for i in range(n):
        xt[i] = x[i] + hh * (3.0 / 40.0 * K1[i] + 9.0 / 40.0 * K2[i])
    rhs(xt, mode, P, ctrl, K, nd, exps, coef, umax, acc, K3)
    for i in range(n):
        xt[i] = x[i] + hh * (44.0 / 45.0 * K1[i] - 56.0 / 15.0 * K2[i] + 32.0 / 9.0 * K3[i])
    rhs(xt, mode, P, ctrl, K, nd, exps, coef, umax, acc, K4)
    for i in range(n):
        xt[i] = x[i] + hh * (19372.0 / 6561.0 * K1[i] - 25360.0 / 2187.0 * K2[i] + 64448.0 / 6561.0 * K3[i]
                             - 212.0 / 729.0 * K4[i])
    rhs(xt, mode, P, ctrl, K, nd, exps, coef, umax, acc, K5)
    for i in range(n):
        xt[i] = x[i] + hh * (9017.0 / 3168.0 * K1[i] - 355.0 / 33.0 * K2[i] + 46732.0 / 5247.0 * K3[i]
                             + 49.0 / 176.0 * K4[i] - 5103.0 / 18656.0 * K5[i])
    rhs(xt, mode, P, ctrl, K, nd, exps, coef, umax, acc, K6)
    for i in range(n):
        xn[i] = x[i] + hh * (35.0 / 384.0 * K1[i] + 500.0 / 1113.0 * K3[i] + 125.0 / 192.0 * K4[i]
                             - 2187.0 / 6784.0 * K5[i] + 11.0 / 84.0 * K6[i])
    rhs(xn, mode, P, ctrl, K, nd, exps, coef, umax, acc, K7)
    err = 0.0
    for i in range(n):
        e = hh * (71.0 / 57600.0 * K1[i] - 71.0 / 16695.0 * K3[i] + 71.0 / 1920.0 * K4[i]
                  - 17253.0 / 339200.0 * K5[i] + 22.0 / 525.0 * K6[i] - 1.0 / 40.0 * K7[i])
        sc = atol + rtol * max(abs(x[i]), abs(xn[i]))
        err += (e / sc) ** 2
    return math.sqrt(err / n)


@numba.njit(cache=True)
def event_fn(x, mode, P, ctrl, K, nd, exps, coef, umax, acc):
    # slip: s v (a zero crossing ends the slip); stick: |F_st| - F_break (positive: break away)
    if mode != 0:
        return mode * x[2]
    v0 = x[2]
    x[2] = 0.0
    Fst, u = stick_force(x, P, ctrl, K, nd, exps, coef, umax, acc)
    x[2] = v0
    return abs(Fst) - level(0.0, P)


@numba.njit(cache=True)
def resolve(x, P, ctrl, K, nd, exps, coef, umax, acc):
    # set-valued friction at v = 0: stick iff |F_st| <= F_break, else slip towards sign(F_st)
    if x[2] > 0.0:
        return 1
    if x[2] < 0.0:
        return -1
    Fst, u = stick_force(x, P, ctrl, K, nd, exps, coef, umax, acc)
    if abs(Fst) <= level(0.0, P):
        return 0
    return 1 if Fst > 0 else -1


@numba.njit(cache=True)
def integrate_row(b, X0, P, K, umax, thb, pb, rtol, atol, hmax, dts, n_save, max_steps, max_events, ctrl, nd,
                  exps, coef, out_x, out_u, out_st, status, t_end, x_end, n_steps, n_sw):
    n = X0.shape[1]
    x = X0[b].copy()
    K1 = np.empty(n); K7 = np.empty(n); xn = np.empty(n); xe = np.empty(n); Ke = np.empty(n)
    W = np.empty((6, n))
    acc = np.empty(2)
    Pb = P[b]; Kb = K[b]; ub = umax[b]
    mode = resolve(x, Pb, ctrl, Kb, nd, exps, coef, ub, acc)
    for i in range(n):
        out_x[b, 0, i] = x[i]
    out_u[b, 0] = control(x, Pb, ctrl, Kb, nd, exps, coef, ub)
    out_st[b, 0] = mode == 0
    rhs(x, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc, K1)
    st = 0
    t = 0.0
    h = min(hmax, 1e-3)
    steps = 0
    sw = 0
    j = 1
    while j < n_save:
        t_fin = (n_save - 1) * dts
        last = False
        hh = h
        if t + hh >= t_fin - 1e-12 * dts:
            hh = t_fin - t
            last = True
        err = dp5(x, K1, hh, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc, W, xn, K7, rtol, atol)
        steps += 1
        if steps > max_steps:
            st = 4
            break
        if not np.isfinite(err):
            if hh < 1e-10:
                st = 3
                break
            h = 0.25 * hh
            continue
        if err > 1.0:
            h = hh * max(0.2, 0.9 * err ** -0.2)
            if h < 1e-12:
                st = 5
                break
            continue
        g0 = event_fn(x, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc)
        g1 = event_fn(xn, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc)
        crossed = (mode != 0 and g1 <= 0.0) or (mode == 0 and g1 > 0.0)
        if crossed:
            # locate the event by the secant (Illinois) method on the step length
            lo, hi, glo, ghi = 0.0, hh, g0, g1
            tau = hh
            for it in range(40):
                tau = hi - ghi * (hi - lo) / (ghi - glo) if ghi != glo else 0.5 * (lo + hi)
                if tau <= lo or tau >= hi:
                    tau = 0.5 * (lo + hi)
                dp5(x, K1, tau, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc, W, xe, Ke, rtol, atol)
                ge = event_fn(xe, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc)
                same = (mode != 0 and ge > 0.0) or (mode == 0 and ge <= 0.0)
                if same:
                    lo, glo = tau, ge
                    ghi *= 0.5
                else:
                    hi, ghi = tau, ge
                    glo *= 0.5
                if hi - lo <= 1e-12 + 1e-10 * hh:
                    break
            dp5(x, K1, hi, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc, W, xe, Ke, rtol, atol)
            while j < n_save and j * dts <= t + hi + 1e-12 * dts:
                dense(x, hi, (j * dts - t) / hi, K1, W[0], W[1], W[2], W[3], W[4], Ke, W[5])
                for i in range(n):
                    out_x[b, j, i] = W[5, i]
                out_u[b, j] = control(W[5], Pb, ctrl, Kb, nd, exps, coef, ub)
                out_st[b, j] = mode == 0
                j += 1
            t = t + hi
            for i in range(n):
                x[i] = xe[i]
            if mode != 0:
                x[2] = 0.0  # the slip ended at v = 0
            else:
                x[2] = 0.0
            new = resolve(x, Pb, ctrl, Kb, nd, exps, coef, ub, acc)
            if mode == 0 and new == 0:  # numerically at the threshold: break away towards sign(F_st)
                Fst, u = stick_force(x, Pb, ctrl, Kb, nd, exps, coef, ub, acc)
                new = 1 if Fst > 0 else -1
            if new != mode:
                sw += 1
            mode = new
            rhs(x, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc, K1)
            if sw > max_events:
                st = 6
                break
            continue
        t_new = t_fin if last else t + hh
        fc = first_crossing(x, hh, K1, W[0], W[1], W[2], W[3], W[4], K7, thb[b], pb[b], W[5])
        if fc <= 1.0:  # a divergence bound is crossed inside the step: stop there
            t_new = t + fc * hh
            dense(x, hh, fc, K1, W[0], W[1], W[2], W[3], W[4], K7, xn)
            st = 1 if abs(xn[1]) >= thb[b] else 2
        while j < n_save and j * dts <= t_new + 1e-12 * dts:
            dense(x, hh, (j * dts - t) / hh, K1, W[0], W[1], W[2], W[3], W[4], K7, W[5])
            for i in range(n):
                out_x[b, j, i] = W[5, i]
            out_u[b, j] = control(W[5], Pb, ctrl, Kb, nd, exps, coef, ub)
            out_st[b, j] = mode == 0
            j += 1
        t = t_new
        for i in range(n):
            x[i] = xn[i]
            K1[i] = K7[i]
        if st != 0:
            break
        fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
        if not last or hh >= h:
            h = min(hmax, hh * fac)
    status[b] = st
    t_end[b] = t
    n_steps[b] = steps
    n_sw[b] = sw
    for i in range(n):
        x_end[b, i] = x[i]


@numba.njit(parallel=True, cache=True)
def integrate(X0, P, K, umax, thb, pb, rtol, atol, hmax, dts, n_save, max_steps, max_events, ctrl, nd, exps, coef,
              out_x, out_u, out_st, status, t_end, x_end, n_steps, n_sw):
    for b in numba.prange(X0.shape[0]):
        integrate_row(b, X0, P, K, umax, thb, pb, rtol, atol, hmax, dts, n_save, max_steps, max_events, ctrl, nd,
                      exps, coef, out_x, out_u, out_st, status, t_end, x_end, n_steps, n_sw)
"""


def _kernel_dir():
    import os
    from pathlib import Path

    d = Path(os.environ.get("FRICCTL_CACHE", Path.home() / ".cache" / "fricctl")) / "kernels"
    d.mkdir(parents=True, exist_ok=True)
    return d


def _kernel(model: str, smoothing: fr.Smoothing, observer: bool, hard: bool = False):
    """Compiled integrator for one structure. The generated module is written to
    ``~/.cache/fricctl/kernels/<hash>.py`` (``$FRICCTL_CACHE``) so numba's on-disk cache
    compiles it once per machine, not once per process."""
    key = (model, smoothing, observer, hard)
    if key in _KERNELS:
        return _KERNELS[key]
    import importlib
    import os

    if hard:
        src = _HARD_TEMPLATE.format(gen=_generated_hard_source(model), dp5=_DP5_DENSE)
    else:
        src = _KERNEL_TEMPLATE.format(deriv="@numba.njit(cache=True)\n" + _generated_deriv_source(model, smoothing, observer),
                                      dp5=_DP5_DENSE)
    digest = hashlib.sha256(src.encode()).hexdigest()[:16]
    path = _kernel_dir() / f"k_{digest}.py"
    if not path.exists():
        tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
        tmp.write_text(src)
        os.replace(tmp, path)
    import sys

    # numba's cache must be able to re-import the module by name, so the folder goes on sys.path
    if str(path.parent) not in sys.path:
        sys.path.append(str(path.parent))
    mod = importlib.import_module(path.stem)
    _KERNELS[key] = mod.integrate
    return mod.integrate


def _policy_table(policy, nd: int):
    """Monomial table (exponents (M, n) int, coefficients (M,)) of a NOC policy from its public
    ``u_terms``; checked against ``policy(x)`` at random states (NotBatchable if they differ)."""
    terms = list(policy.u_terms.values())
    exps = np.ascontiguousarray(np.vstack([np.asarray(t.exponents, np.int64) for t in terms]))
    coef = np.ascontiguousarray(np.concatenate([np.asarray(t.coeffs, float).reshape(len(t.exponents), -1)[:, 0]
                                                for t in terms]))
    if exps.shape[1] != nd:
        raise NotBatchable(f"NOC policy has {exps.shape[1]} states, expected {nd}")
    x = np.random.default_rng(1).uniform(-0.3, 0.3, (8, nd))
    mine = (np.prod(x[:, None, :] ** exps[None], axis=2) @ coef)
    ref = np.asarray(policy(x), float).reshape(8, -1)[:, 0]
    if not np.allclose(mine, ref, rtol=1e-9, atol=1e-12):
        raise NotBatchable("NOC policy table does not reproduce policy(x)")
    return exps, coef


def _run_batch_numba(loop: BatchLoop, dts: float, n_save: int, T: float, rtol: float, atol: float, hmax: float,
                     max_steps: int = 2_000_000):
    R = loop.rows
    B, n = loop.B, loop.n
    cols = [R.cp.M, R.cp.m, R.cp.l, R.cp.J, R.cp.g, R.cp.b_p, R.fp.F_c, R.fp.F_s, R.fp.v_s, R.fp.F_v,
            R.fp.sigma0, R.fp.sigma1, np.full(B, float(loop.smoothing.a)), np.full(B, float(loop.smoothing.eps)),
            R.p_ref, R.k_obs]
    P = np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(c, float), (B,)) for c in cols], axis=1))
    X0 = np.ascontiguousarray(loop.initial_state().T)
    nd = loop.n_design
    if loop.ctrl_kind == "none":
        ctrl, K = 0, np.zeros((B, 1))
    elif loop.policy is not None:
        ctrl, K = 2, np.zeros((B, nd))
    else:
        ctrl, K = 1, np.ascontiguousarray(R.K.T)
    if ctrl == 2:
        exps, coef = _policy_table(loop.policy, nd)
    else:
        exps, coef = np.zeros((1, max(nd, 1)), np.int64), np.zeros(1)
    kern = _kernel(loop.model, loop.smoothing, loop.observer)
    out_x = np.full((B, n_save, n), np.nan)
    out_u = np.full((B, n_save), np.nan)
    status = np.zeros(B, np.int64)
    t_end = np.zeros(B)
    x_end = np.zeros((B, n))
    n_steps = np.zeros(B, np.int64)
    kern(X0, P, K, R.u_max.astype(float), R.theta_bound.astype(float), R.pos_bound.astype(float), float(rtol),
         float(atol), float(hmax), float(dts), int(n_save), int(max_steps), int(ctrl), int(max(nd, 1)),
         bool(loop.observer), exps, coef, out_x, out_u, status, t_end, x_end, n_steps)
    st_names, msgs = [], []
    for b in range(B):
        s = int(status[b])
        if s == 0:
            st_names.append("success"); msgs.append("reached t_final")  # noqa: E702
            t_end[b] = T
        elif s == 3:
            st_names.append("nonfinite"); msgs.append(f"non-finite state at t = {t_end[b]:.6g} s")  # noqa: E702
        elif s == 1:
            st_names.append("diverged"); msgs.append(f"|theta| reached the bound {R.theta_bound[b]:g} at t = {t_end[b]:.4g} s")  # noqa: E702
        elif s == 2:
            st_names.append("diverged"); msgs.append(f"|p| reached the bound {R.pos_bound[b]:g} at t = {t_end[b]:.4g} s")  # noqa: E702
        elif s == 4:
            st_names.append("failed"); msgs.append(f"step budget of {max_steps} exhausted at t = {t_end[b]:.4g} s")  # noqa: E702
        else:
            st_names.append("failed"); msgs.append(f"step size underflow at t = {t_end[b]:.4g} s")  # noqa: E702
    return out_x, out_u, st_names, msgs, t_end, x_end, n_steps


def _run_batch_numba_hard(loop: BatchLoop, dts: float, n_save: int, T: float, rtol: float, atol: float, hmax: float,
                          max_steps: int = 2_000_000):
    """Hard friction, compiled: per row DP5 between events, events located by the Illinois method."""
    R = loop.rows
    B, n = loop.B, loop.n
    cols = [R.cp.M, R.cp.m, R.cp.l, R.cp.J, R.cp.g, R.cp.b_p, R.fp.F_c, R.fp.F_s, R.fp.v_s, R.fp.F_v,
            R.fp.sigma0, R.fp.sigma1, np.zeros(B), np.zeros(B), R.p_ref, R.k_obs]
    P = np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(c, float), (B,)) for c in cols], axis=1))
    X0 = np.ascontiguousarray(loop.initial_state().T)
    nd = loop.n_design
    if loop.ctrl_kind == "none":
        ctrl, K = 0, np.zeros((B, 1))
    elif loop.policy is not None:
        ctrl, K = 2, np.zeros((B, nd))
    else:
        ctrl, K = 1, np.ascontiguousarray(R.K.T)
    if ctrl == 2:
        exps, coef = _policy_table(loop.policy, nd)
    else:
        exps, coef = np.zeros((1, max(nd, 1)), np.int64), np.zeros(1)
    kern = _kernel(loop.model, loop.smoothing, False, hard=True)
    out_x = np.full((B, n_save, n), np.nan)
    out_u = np.full((B, n_save), np.nan)
    out_st = np.zeros((B, n_save), np.bool_)
    status = np.zeros(B, np.int64)
    t_end = np.zeros(B)
    x_end = np.zeros((B, n))
    n_steps = np.zeros(B, np.int64)
    n_sw = np.zeros(B, np.int64)
    max_events = int(min(c.simulation.max_events for c in loop.cfgs))
    kern(X0, P, K, R.u_max.astype(float), R.theta_bound.astype(float), R.pos_bound.astype(float), float(rtol),
         float(atol), float(hmax), float(dts), int(n_save), int(max_steps), max_events, int(ctrl), int(max(nd, 1)),
         exps, coef, out_x, out_u, out_st, status, t_end, x_end, n_steps, n_sw)
    st_names, msgs = [], []
    for b in range(B):
        s = int(status[b])
        if s == 0:
            st_names.append("success"); msgs.append("reached t_final")  # noqa: E702
            t_end[b] = T
        elif s == 1:
            st_names.append("diverged"); msgs.append(f"|theta| reached the bound {R.theta_bound[b]:g} at t = {t_end[b]:.4g} s")  # noqa: E702
        elif s == 2:
            st_names.append("diverged"); msgs.append(f"|p| reached the bound {R.pos_bound[b]:g} at t = {t_end[b]:.4g} s")  # noqa: E702
        elif s == 3:
            st_names.append("nonfinite"); msgs.append(f"non-finite state at t = {t_end[b]:.6g} s")  # noqa: E702
        elif s == 6:
            st_names.append("event_budget"); msgs.append(f"more than {max_events} stick/slip switches by t = {t_end[b]:.4g} s")  # noqa: E702
        elif s == 4:
            st_names.append("failed"); msgs.append(f"step budget of {max_steps} exhausted at t = {t_end[b]:.4g} s")  # noqa: E702
        else:
            st_names.append("failed"); msgs.append(f"step size underflow at t = {t_end[b]:.4g} s")  # noqa: E702
    return out_x, out_u, out_st, st_names, msgs, t_end, x_end, n_steps, n_sw
