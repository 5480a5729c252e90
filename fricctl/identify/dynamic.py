"""Time series → friction: sliding plateaus for the static map, output error for LuGre's σ0, σ1.

**Derivatives.** Without a ``v`` column, v̂ and â are the first and second derivatives of a local
cubic least-squares fit of p over a centred window (Savitzky–Golay, ``scipy.signal.savgol_filter``,
window ``WINDOW_S``); this needs uniform sampling.

**Sliding plateaus** (static step). A plateau is a maximal run of samples with one sign of v̂,
|v̂| > ``V_FLOOR``, lasting at least ``T_MIN``; its steady part is the longest run where v̂ (averaged over
``SMOOTH_S``) stays within max(``DRIFT``·|median|, 4 × its noise) of the plateau's median (this cuts
the transients after and before a set-point change). The second half [t_a, t_b] of the steady part
gives one map point::

    v̄ = (p(t_b) − p(t_a)) / (t_b − t_a),      F̄ = mean(u) − m (v̂(t_b) − v̂(t_a)) / (t_b − t_a)

(F̄ = mean(F) with a measured ``F`` column), i.e. F = u − m a averaged; a plateau whose v̂ drifts
by more than ``DRIFT`` of v̄ between the quarters of that half is not steady and is dropped.
Each point's standard deviation, from the plateau's own samples, weights the map fit::

    sd(F̄)² = Var(mean u) + 2 m² Var(v̂) / T²      (Var(mean u): Bartlett long-run variance, N samples)

The plateaus differ in length (N ∝ 1/log-speed step, 400 … 2400 samples here), so their F̄ differ
in noise by 2–3×: an unweighted fit with one s² would give F_c (set by the short, fast plateaus)
too narrow an interval and F_s (the long, slow ones) too wide a one.

**Output error** (dynamic step, LuGre). The records without plateaus (pre-sliding, break-away) are
simulated with the measured u(t) (low-passed, :func:`filtered_u`; linear between samples) from rest
(x, v, z) = (p₀, 0, 0), each record's residual mean removed (:func:`demean`: p₀ is measured to q/2
only), for many candidate (σ0, σ1) at once: a fixed-step classical Runge–Kutta over numpy arrays of
candidates (the plant and friction functions of :mod:`fricctl.physics`, so one definition), with
substeps so that h·λ ≤ 0.25 for the fastest rate λ of the candidates. σ0, σ1 minimise
Σ (p_sim − p)², with the static parameters fixed at the first step's values (two-step route:
their uncertainty is propagated into σ0, σ1's covariance, linearised:
:func:`fricctl.identify.oecov.static_cov`). The fit runs in ln σ; its covariance is that of
:mod:`fricctl.identify.oecov` (the residuals' HAC plus the encoder's and the force sensor's errors,
which the residuals cannot show). The simulators are in :mod:`fricctl.identify.blocksim`.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

import fricctl.physics.models.registry as registry
from fricctl.errors import UserError
from fricctl.identify.blocksim import demean, filtered_u, lowpass, record_slices, simulate_lugre, simulate_static
from fricctl.identify.data import Data, check_mass
from fricctl.identify.edges import clip
from fricctl.identify.lsq import fit_lsq
from fricctl.identify.oecov import (contact_band, covariance, noise_sd, quantisation_errors, resolution, static_cov,
                                   trajectory)
from fricctl.identify.result import ModelFit, Step, finish, map_step
from fricctl.identify.static import MAP_PARAMS, state_params, steady_map
from fricctl.identify.uncertainty import mean_variance, summarize
from fricctl.physics.models.params import PARAMS

WINDOW_S = 0.05  # Savitzky–Golay window (s)
V_FLOOR = 1e-3  # |v̂| above which a sample counts as sliding (m/s)
T_MIN = 0.5  # shortest plateau (s)
SMOOTH_S = 0.2  # moving average of v̂ for the steadiness test (s)
DRIFT = 0.05  # largest relative change of v̂ across a plateau's steady half
MIN_PLATEAUS = 3  # a record with fewer plateaus is a pre-sliding / break-away record
DERIVATIVE_METHOD = (f"Savitzky–Golay cubic, window {WINDOW_S * 1e3:g} ms (first and second derivative of p)")


def derivatives(d: Data) -> tuple[np.ndarray, np.ndarray, str]:
    """(v̂, â, method) of a time series (see the module docstring)."""
    t, p = d["t"], d["p"]
    dt = np.diff(t)
    h = float(np.median(dt))
    if np.max(np.abs(dt - h)) > 1e-6 * max(h, 1e-12) + 1e-9:
        i = int(np.argmax(np.abs(dt - h))) + 1
        where = f"row {d.rows[i]}" if d.rows is not None else f"sample {i}"
        raise UserError(f"{d.path}: {where}, column 't': not uniformly sampled (step {dt[i - 1]:g} s, median {h:g} s); "
                        "the Savitzky–Golay derivative needs a uniform grid (or give a 'v' column)")
    w = max(5, int(round(WINDOW_S / h)) | 1)
    if p.size < w + 2:
        raise UserError(f"{d.path}: {p.size} samples: fewer than the {w + 2} the derivative window needs")
    a = scipy.signal.savgol_filter(p, w, 3, deriv=2, delta=h)
    if d.has("v"):
        return d["v"], a, f"v: the file's column; a: {DERIVATIVE_METHOD}"
    return scipy.signal.savgol_filter(p, w, 3, deriv=1, delta=h), a, DERIVATIVE_METHOD


def plateaus(d: Data, mass: float) -> tuple[np.ndarray, np.ndarray, list, int, np.ndarray]:
    """Map points (v̄, F̄) of the steady sliding plateaus, their sample ranges, the number dropped, sd(F̄)."""
    t, p, u = d["t"], d["p"], d["u"]
    v, _, _ = derivatives(d)
    s = np.where(np.abs(v) > V_FLOOR, np.sign(v), 0.0)
    edges = np.flatnonzero(np.diff(s) != 0) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [s.size]])
    V, F, ranges, dropped, SD = [], [], [], 0, []
    h = float(np.median(np.diff(t)))
    w = max(3, int(round(SMOOTH_S / h)))
    vs = np.convolve(v, np.ones(w) / w, mode="same")  # v̂ averaged over SMOOTH_S: the steadiness test's noise
    for i0, i1 in zip(starts, ends):
        if s[i0] == 0 or t[i1 - 1] - t[i0] < T_MIN:
            continue
        seg = vs[i0:i1]
        med = float(np.median(seg))
        noise = 1.4826 * float(np.median(np.abs(np.diff(seg)))) * np.sqrt(w)
        steady = np.abs(seg - med) <= max(DRIFT * abs(med), 4 * noise)
        r0, r1 = _longest_run(steady)
        i0, i1 = i0 + r0, i0 + r1
        if t[i1 - 1] - t[i0] < T_MIN:
            dropped += 1
            continue
        ia = (i0 + i1) // 2
        ib = i1 - 1
        T = t[ib] - t[ia]
        vbar = (p[ib] - p[ia]) / T
        q = (ib - ia) // 4
        drift = abs(np.mean(vs[ib - q:ib + 1]) - np.mean(vs[ia:ia + q + 1]))
        if q < 2 or drift > DRIFT * abs(vbar):
            dropped += 1
            continue
        if d.has("F"):
            Fbar = float(np.mean(d["F"][ia:ib + 1]))
            var = mean_variance(d["F"][ia:ib + 1])
        else:
            Fbar = float(np.mean(u[ia:ib + 1]) - mass * (v[ib] - v[ia]) / T)
            var = mean_variance(u[ia:ib + 1]) + 2 * mass ** 2 * float(np.var(v[ia:ib + 1])) / T ** 2
        SD.append(np.sqrt(var))
        V.append(vbar)
        F.append(Fbar)
        ranges.append((int(ia), int(ib)))
    return np.asarray(V), np.asarray(F), ranges, dropped, np.asarray(SD)


def _longest_run(mask: np.ndarray) -> tuple[int, int]:
    """[start, end) of the longest run of True in ``mask`` ((0, 0) if none)."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    if starts.size == 0:
        return 0, 0
    k = int(np.argmax(ends - starts))
    return int(starts[k]), int(ends[k])


# --------------------------------------------------------------------------- the two-step route


def _vmax(d: Data) -> float:
    """Speed bound of the step-size rule: twice the fastest measured speed, + 1 mm/s."""
    return 2 * float(np.max(np.abs(derivatives(d)[0]))) + 1e-3


#: LuGre's static parameters (its steady map's), which the block simulation reads
STATIC_PARAMS = ("F_c", "F_s", "v_s", "F_v")
#: the parameters of LuGre's state, which the output-error step fits (those a model does not fix)
OE_PARAMS = ("sigma0", "sigma1")
#: the solver's box about the start: (low, high) factor of each, σ0 1e-3 … 1e3 ×, σ1 1e-6 … 1e3 × its start
OE_BOX = {"sigma0": (1e-3, 1e3), "sigma1": (1e-6, 1e3)}


def oe_free(fixed: dict | None = None) -> list:
    """The free output-error parameters (in :data:`OE_PARAMS` order) given the model's fixed LuGre ones."""
    return [n for n in OE_PARAMS if n not in (fixed or {})]


def _full(phi_rows: np.ndarray, fixed: dict | None = None):
    """(σ0, σ1) arrays (K,) of the rows of the free ln-parameters, a fixed one at its value."""
    phi_rows = np.atleast_2d(phi_rows)
    cols = iter(range(phi_rows.shape[1]))
    fixed = fixed or {}
    return tuple(np.full(phi_rows.shape[0], float(fixed[n])) if n in fixed else np.exp(phi_rows[:, next(cols)])
                 for n in OE_PARAMS)


def lugre_ties(model: str) -> tuple[dict, dict]:
    """(ties, fixed) of ``model``'s declared ``lugre_fixed``: the LuGre static parameters it fixes {name: value
    or the name of the map parameter it equals} (Dahl: F_s = F_c, any v_s), and the state ones {name: value}
    (Dahl: σ1 = 0); both empty for LuGre."""
    lf = registry.get(model).lugre_fixed or {}
    return ({n: v for n, v in lf.items() if n in STATIC_PARAMS}, {n: float(v) for n, v in lf.items() if n in OE_PARAMS})


def lugre_static(ties: dict, params: dict) -> dict:
    """The LuGre static parameters (F_c, F_s, v_s, F_v) the block runs with: the fitted map's ``params``, with
    the ``ties`` of :func:`lugre_ties`."""
    def value(n):
        v = ties.get(n, n)
        return params[v] if isinstance(v, str) else v
    return {n: value(n) for n in STATIC_PARAMS}


def _oe_solve(records, mass, static, y, x0, lo, hi, fixed=None):
    """Minimise Σ(p_sim − y)² over φ = ln of the free parameters (σ0, σ1 but those ``fixed``: {name: value});
    returns (LsqResult, residual, Jacobian in φ)."""
    cache: dict = {}
    # step-size rule: twice the fastest measured speed (a candidate far off may move faster: see sims)
    vmaxes = [_vmax(d) for d, *_ in records]
    free = oe_free(fixed)
    k = len(free)

    def sims(phi_rows: np.ndarray) -> np.ndarray:
        """Concatenated p_sim of every record for each row of the free ln-parameters: (n, K)."""
        s0, s1 = _full(phi_rows, fixed)
        P = np.concatenate([simulate_lugre(t, u, mass, static, s0, s1, x0=p[0], vmax=vm)
                            for (_, t, u, p), vm in zip(records, vmaxes)])
        return np.where(np.isfinite(P), P, 1e3)  # a candidate the fixed step cannot follow: a huge residual

    slices = record_slices(records)

    def both(phi):
        key = tuple(phi)
        if key not in cache:  # r and J from one vectorised pass over the 5 central-difference candidates
            h = 1e-4
            rows = [phi] + [phi + h * e for e in np.eye(k)] + [phi - h * e for e in np.eye(k)]
            P = demean(sims(np.asarray(rows)) - y[:, None], slices)
            J = np.column_stack([(P[:, 1 + i] - P[:, 1 + k + i]) / (2 * h) for i in range(k)])
            cache.clear()
            cache[key] = (P[:, 0], J)
        return cache[key]

    r = fit_lsq(lambda phi: both(phi)[0], x0, free, lo, hi, jac=lambda phi: both(phi)[1])
    resid, J = both(r.x)
    return r, resid, J


def _oe_step(records, mass, static, n_boot, seed, C_s=None, fixed=None, map_names=None, ties=None,
             block="LuGre block", shown=None) -> Step:
    """σ0, σ1 of LuGre by output error on ``records`` [(Data, t, u, p)], static parameters fixed.

    ``fixed`` {name: value}: σ0 or σ1 held (Dahl: σ1 = 0), the others fitted; ``static`` the LuGre static
    parameters the block runs with, made of the map step's parameters ``map_names`` (``C_s``'s order; default
    the four static ones) with ``ties`` (:func:`lugre_static`); ``shown`` the fixed parameters reported.
    """
    names = oe_free(fixed)
    y = np.concatenate([p for *_, p in records])
    x0 = _oe_start(records, mass, static, fixed)
    if len(names) == 1:  # one free parameter (Dahl's σ0): the start refined on a coarse grid (one simulation)
        x0 = _oe_grid(records, mass, static, y, x0, fixed)
    # σ0 within 1e-3 … 1e3 × the quasi-static start value, σ1 within 1e-6 … 1e3 × its start (a record the
    # stiffest candidate would not deflect measurably has been refused before: see moving())
    lo, hi = x0 + np.log([OE_BOX[n][0] for n in names]), x0 + np.log([OE_BOX[n][1] for n in names])
    r, resid, Jphi = _oe_solve(records, mass, static, y, x0, lo, hi, fixed)
    theta = np.exp(r.x)
    full = np.array([a[0] for a in _full(r.x, fixed)])
    vmaxes = [_vmax(d) for d, *_ in records]
    cov, shares = covariance(records, mass, static, r.x, resid, Jphi, vmaxes, seed, full=full)
    if C_s is not None:
        C_st = static_cov(records, mass, static, C_s, r.x, Jphi, vmaxes, full=full, names=map_names,
                          ties=ties)
        cov = cov + C_st
        shares["static step"] = np.sqrt(np.diag(C_st)).tolist()
    sides = ["lower" if x - a < 1e-6 else "upper" if b - x < 1e-6 else None for x, a, b in zip(r.x, lo, hi)]
    stats = summarize(resid, Jphi / theta, names, theta, cov=cov,
                      at_bound=[n for n, side in zip(names, sides) if side])
    clip(stats, [PARAMS[n] for n in names], sides)
    if n_boot:
        stats.bootstrap = _oe_bootstrap(records, mass, static, y + resid, resid, r.x, lo, hi, n_boot, seed, fixed)
    r.stats, r.x = stats, theta
    pts = {"t": np.concatenate([t for _, t, _, _ in records]), "p": y, "p_sim": y + resid,
           "record": np.concatenate([np.full(t.size, i) for i, (_, t, _, _) in enumerate(records)])}
    return Step("output error", f"{block} simulated with the measured u (numpy RK4 over candidates); "
                "residual p_sim − p", [str(d.path) for d, *_ in records], r, "m",
                fixed=dict(static) if shown is None else dict(shown), points=pts,
                blocks=[(y.size, float(resid @ resid))], uncertainty=shares)


def _oe_bootstrap(records, mass, static, yhat, resid, phi, lo, hi, n_boot, seed, fixed=None) -> dict:
    """Bootstrap of the output error with noise in the input as well as the output.

    Replicate b refits y* = ŷ + e* driven by u* = lowpass(u_f + ε*), ε* ~ N(0, σ̂_u²), σ̂_u² the
    variance of the measured u above the filter's cutoff scaled to the full band (the force noise's
    effect on σ0, errors in variables, is not in the position residuals). e* is, in a record whose p
    lies on an encoder's lattice (step q), a new quantisation error e*_q of the estimated trajectory
    at a random offset (:mod:`fricctl.identify.oecov`): resampling the residuals would break the
    pattern that repeats in every period of a periodic forcing; in other records, the record's
    centred residuals resampled. The force noise's effect is partly a bias, which the replicates
    repeat; so the interval is the basic (reverse-percentile) one, [2θ̂ − q_{97.5}, 2θ̂ − q_{2.5}]
    (Davison & Hinkley, *Bootstrap Methods and their Application*, 1997, § 5.2), which corrects for it.
    """
    rng = np.random.default_rng(seed)
    slices = record_slices(records)
    sd_u = [noise_sd(t, d["u"], uf) for d, t, uf, _ in records]
    qs = [resolution(d["p"]) for d, *_ in records]
    full = [a[0] for a in _full(phi, fixed)]
    traj = [trajectory(yhat[sl], resid[sl], contact_band(t, mass, full)) for sl, (_, t, *_r) in zip(slices, records)]
    samples = []
    for _ in range(n_boot):
        ystar = yhat.copy()
        for sl, q, p_est in zip(slices, qs, traj):
            e = resid[sl] - resid[sl].mean()
            ystar[sl] += (quantisation_errors(p_est, q, rng, 1)[:, 0] if q > 0
                          else rng.choice(e, size=e.size, replace=True))
        recs = [(d, t, lowpass(t, uf + rng.normal(0, su, uf.size)) if su > 0 else uf, p)
                for (d, t, uf, p), su in zip(records, sd_u)]
        r, _, _ = _oe_solve(recs, mass, static, ystar, phi, lo, hi, fixed)
        samples.append(np.exp(r.x))
    q_lo, q_hi = np.percentile(np.asarray(samples), [2.5, 97.5], axis=0)
    theta = np.exp(phi)
    out = {n: (float(2 * th - b), float(2 * th - a)) for n, th, a, b in zip(oe_free(fixed), theta, q_lo, q_hi)}
    out["n"], out["seed"] = int(n_boot), int(seed)
    # the replicates reflected about the estimate, 2θ̂ − θ*: the distribution whose percentiles are the basic
    # interval above (fricctl tune draws from it)
    out["draws"] = 2 * theta[None, :] - np.asarray(samples, dtype=float)
    out["kind"] = ("basic (reverse percentile); input noise redrawn; output: a new encoder offset where p is "
                   "quantised, else the residuals resampled")
    return out


def _oe_start(records, mass, static, fixed=None) -> np.ndarray:
    """Start: σ0 from the quasi-static deflection p − p₀ ≈ u/σ0 (least squares), σ1 = 2 √(σ0 m) (ζ ≈ 1);
    the free ones of them (ln)."""
    num = sum(float(np.sum(u * (p - p[0]))) for _, _, u, p in records)
    den = sum(float(np.sum((p - p[0]) ** 2)) for _, _, u, p in records)
    s0 = num / den if den > 0 and num > 0 else 1e3
    s0 = float(np.clip(s0, 1.0, 1e8))
    start = np.log([s0, 2 * np.sqrt(s0 * mass)])
    return start if not fixed else start[[OE_PARAMS.index(n) for n in oe_free(fixed)]]


#: the start's grid for a one-parameter output error: start × 10^GRID_DECADES (half decades)
GRID_DECADES = np.arange(-3.0, 1.01, 0.5)


def _oe_grid(records, mass, static, y, x0, fixed) -> np.ndarray:
    """The best of the start × 10^GRID_DECADES for a fit with one free parameter (σ0 of Dahl).

    The quasi-static start p − p₀ ≈ u/σ0 fails for a contact that creeps (Dahl: no stiction, the record
    drifts over the periods, so Σ u (p − p₀) may even be negative) and near the contact's resonance; from
    a start far too stiff the fit walks further up (measured: σ0 = 1e3 → 3e4 N/m on a 121 N/m record).
    One vectorised simulation of the grid's candidates picks the start instead."""
    phis = x0[0] + np.log(10.0) * GRID_DECADES
    s0, s1 = _full(phis[:, None], fixed)
    R = np.concatenate([simulate_lugre(t, u, mass, static, s0, s1, x0=p[0], vmax=_vmax(d)) for d, t, u, p in records])
    R = demean(np.where(np.isfinite(R), R, 1e3) - y[:, None], record_slices(records))
    return np.array([phis[int(np.argmin(np.sum(R * R, axis=0)))]])


def moving(d: Data, counts: int = 20) -> bool:
    """True if p spans more than ``counts`` steps of its resolution (the smallest non-zero |Δp|)."""
    dp = np.abs(np.diff(d["p"]))
    dp = dp[dp > 0]
    if dp.size == 0:
        return False
    return bool(np.ptp(d["p"]) > counts * float(np.min(dp)))


def classify(datas: list[Data], mass: float | None):
    """Sort the time series: records with sliding plateaus (their map points), records that move without
    plateaus (pre-sliding, break-away: ``records`` [(Data, t, filtered u, p)]) and records that do not move
    measurably (``still``); returns (mass, notes, V, F, SD, sliding, records, still, derivative methods)."""
    runs = [d.mass for d in datas if d.mass is not None]
    if mass is None and runs:
        mass = runs[0]
    mass = check_mass(mass, datas[0].path)
    notes = [n for d in datas for n in d.notes]
    V, F, SD, sliding, records, still, methods = [], [], [], [], [], [], set()
    for d in datas:
        v, Fp, ranges, dropped, sd = plateaus(d, mass)
        methods.add(derivatives(d)[2])
        if v.size >= MIN_PLATEAUS:
            V.append(v)
            F.append(Fp)
            SD.append(sd)
            sliding.append(str(d.path))
            if dropped:
                notes.append(f"{d.path}: {dropped} plateau(s) not steady (v̂ drifts > {DRIFT:.0%}) dropped")
        elif moving(d):
            records.append((d, d["t"], filtered_u(d), d["p"]))
        else:
            still.append(str(d.path))
    return mass, notes, V, F, SD, sliding, records, still, methods


def identify_series(datas: list[Data], model: str, mass: float | None, n_boot: int, seed: int,
                    intervals: str = "auto"):
    """The time-series route for ``model`` (or each candidate, ``auto``); ``intervals`` those of the static
    map step (:func:`fricctl.identify.static.fit_map`)."""
    mass, notes, V, F, SD, sliding, records, still, methods = classify(datas, mass)
    # the parameters of the model's state (LuGre: σ0 and σ1), which only a pre-sliding record determines
    dyn = " and ".join(q.sym for q in state_params(model)) if model != "auto" else ""
    if still:
        notes.append(f"{', '.join(still)}: p moves by fewer than 20 steps of its resolution: a contact too stiff "
                     "(or a force below break-away of a static model) for σ0, σ1 to be determined from it")
        if dyn and not records:
            raise UserError(f"{still[0]}: --model {model}: the body does not move measurably in this record "
                            f"(p spans fewer than 20 resolution steps), so {dyn} cannot be determined; use a "
                            f"larger force below break-away, or --model {steady_map(model)}")
    if not V:
        raise UserError(f"{datas[0].path}: no steady sliding plateaus (≥ {MIN_PLATEAUS} runs of one velocity sign "
                        f"longer than {T_MIN:g} s): the static map cannot be fitted; give the velocity staircase "
                        "record (configs/identify/staircase.yaml)")
    V, F, SD = np.concatenate(V), np.concatenate(F), np.concatenate(SD)
    SD = SD if np.all(SD > 0) else None  # noise-free data: unweighted
    method = "plateaus of steady sliding → (v̄, F̄ = mean(u − m â)) → nonlinear least squares; " + "; ".join(sorted(methods))
    src = sliding[0]
    if dyn and not records:
        raise UserError(f"{src}: --model {model}: these records slide only (velocity plateaus); {dyn} need a "
                        "pre-sliding or break-away record without plateaus (configs/identify/presliding_sine.yaml, "
                        f"breakaway_ramp.yaml): give it as a further DATA file, or use --model {steady_map(model)}")
    if model == "auto":
        # the static maps; a model with a state only with a record that determines its state's parameters
        with_state = tuple(n for n, m in registry.MODELS.items()
                           if m.identifiable and m.auto_candidate and state_params(n))
        cands = tuple(MAP_PARAMS) + (with_state if records else ())
        if not records:
            notes.append("auto: no pre-sliding / break-away record: LuGre is not a candidate (its steady-state map "
                         "is the exponential one; σ0, σ1 are not determined by sliding plateaus)")
    else:
        cands = (model,)
    fits = {}
    for m in cands:
        st = map_step(V, F, m, n_boot, seed, src, method, sliding, sigma=SD, intervals=intervals)
        params = st.fit.stats.as_dict()
        steps = [st]
        if state_params(m):  # LuGre, or LuGre with parameters fixed (Dahl): output error through the LuGre block
            sst = st.fit.stats
            C_s = sst.corr * np.outer(sst.stderr, sst.stderr)
            ties, fixed = lugre_ties(m)
            mdl = registry.get(m)
            held = [f"{PARAMS[n].sym} = {PARAMS[v].sym if isinstance(v, str) else f'{v:g}'}"
                    for n, v in {**ties, **fixed}.items() if n != "v_s"]
            block = f"{mdl.label} block" + (f" (the LuGre block with {', '.join(held)})" if held else "")
            steps.append(_oe_step(records, mass, lugre_static(ties, params) if ties else params, n_boot, seed,
                                  C_s=C_s, fixed=fixed or None, map_names=tuple(MAP_PARAMS[steady_map(m)]),
                                  ties=ties, block=block, shown=params))
            params.update(steps[-1].fit.stats.as_dict())
        elif records and model == "auto":  # the same records predicted by the hard model: the criteria compare like with like
            steps.append(_static_prediction_step(records, mass, m, params))
        fits[m] = ModelFit(m, params, steps, notes=list(st.fit.notes) + _map_mismatch(V, F, m, st, src, method, sliding,
                                                                                       SD))
    solver = {"output_error": "numpy RK4, fixed step, h·λ ≤ 0.25", "hard models": "scipy DOP853 rtol 1e-8 atol 1e-10 "
              "(fricctl.sim.scipy_engine, stick/slip events)"}
    return finish(datas, fits, model, mass, notes, solver)


#: a constrained map (Dahl's F_s = F_c) whose residual RMS is this many times the exponential map's is said to
#: misfit the plateaus (a Stribeck drop it cannot follow)
MISFIT_RATIO = 3.0


def _map_mismatch(V, F, m, st, src, method, sliding, SD) -> list[str]:
    """A note when a model with fixed LuGre parameters (Dahl) fits the sliding plateaus much worse than the
    exponential map: the data show what the fixed parameters leave out (empty otherwise)."""
    ties, fixed = lugre_ties(m) if state_params(m) else ({}, {})
    richest = max(MAP_PARAMS, key=lambda n: len(MAP_PARAMS[n]))  # the map with the most parameters (the Stribeck one)
    if not (ties or fixed) or steady_map(m) == richest:
        return []
    ref = map_step(V, F, richest, 0, 0, src, method, sliding, sigma=SD, intervals=False)
    mine, best = st.fit.stats.rms, ref.fit.stats.rms
    if not (np.isfinite(mine) and np.isfinite(best)) or mine <= MISFIT_RATIO * max(best, 1e-12):
        return []
    full = next((n for n, mm in registry.MODELS.items() if mm.lugre_fixed == {}), None)  # LuGre itself: nothing fixed
    held = ", ".join(f"{PARAMS[n].sym} = {PARAMS[v].sym if isinstance(v, str) else f'{v:g}'}"
                     for n, v in {**ties, **fixed}.items() if n != "v_s" and n in MAP_PARAMS[richest])
    return [f"the plateaus fit the {richest} map with residual RMS {best:.3g} N against {mine:.3g} N for "
            f"{registry.get(m).label}'s {steady_map(m)} map: a Stribeck drop this model leaves out ({held}); "
            f"its fitted parameters describe another contact" + (f" (try --model {full})" if full else "")]


def _static_prediction_step(records, mass, model, params) -> Step:
    """The pre-sliding / break-away records predicted by a hard static model (no parameter fitted)."""
    from fricctl.identify.lsq import LsqResult

    y = np.concatenate([p for *_, p in records])
    psim = np.concatenate([simulate_static(t, u, mass, model, params, x0=p[0]) for _, t, u, p in records])
    resid = demean(psim - y, record_slices(records))
    psim = y + resid
    stats = summarize(resid, np.zeros((resid.size, 0)), [], [])
    r = LsqResult([], np.zeros(0), stats, 1, "prediction", True, 0.0)
    return Step("prediction", f"{model} block (hard stick/slip) simulated with the measured u", [str(d.path) for d, *_ in records],
                r, "m", fixed=dict(params), points={"t": np.concatenate([t for _, t, _, _ in records]), "p": y, "p_sim": psim},
                blocks=[(y.size, float(resid @ resid))])


__all__ = ["identify_series", "plateaus", "derivatives", "simulate_lugre", "simulate_static", "DERIVATIVE_METHOD"]
