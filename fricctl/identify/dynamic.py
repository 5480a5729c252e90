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


def _oe_solve(records, mass, static, y, x0, lo, hi):
    """Minimise Σ(p_sim − y)² over φ = (ln σ0, ln σ1); returns (LsqResult, residual, Jacobian in φ)."""
    cache: dict = {}
    # step-size rule: twice the fastest measured speed (a candidate far off may move faster: see sims)
    vmaxes = [_vmax(d) for d, *_ in records]

    def sims(phi_rows: np.ndarray) -> np.ndarray:
        """Concatenated p_sim of every record for each row of ln(σ0), ln(σ1): (n, K)."""
        s0, s1 = np.exp(phi_rows[:, 0]), np.exp(phi_rows[:, 1])
        P = np.concatenate([simulate_lugre(t, u, mass, static, s0, s1, x0=p[0], vmax=vm)
                            for (_, t, u, p), vm in zip(records, vmaxes)])
        return np.where(np.isfinite(P), P, 1e3)  # a candidate the fixed step cannot follow: a huge residual

    slices = record_slices(records)

    def both(phi):
        key = tuple(phi)
        if key not in cache:  # r and J from one vectorised pass over the 5 central-difference candidates
            h = 1e-4
            rows = [phi] + [phi + h * e for e in np.eye(2)] + [phi - h * e for e in np.eye(2)]
            P = demean(sims(np.asarray(rows)) - y[:, None], slices)
            J = np.column_stack([(P[:, 1 + i] - P[:, 3 + i]) / (2 * h) for i in range(2)])
            cache.clear()
            cache[key] = (P[:, 0], J)
        return cache[key]

    r = fit_lsq(lambda phi: both(phi)[0], x0, ["sigma0", "sigma1"], lo, hi, jac=lambda phi: both(phi)[1])
    resid, J = both(r.x)
    return r, resid, J


def _oe_step(records, mass, static, n_boot, seed, C_s=None) -> Step:
    """σ0, σ1 of LuGre by output error on ``records`` [(Data, t, u, p)], static parameters fixed."""
    names = ["sigma0", "sigma1"]
    y = np.concatenate([p for *_, p in records])
    x0 = _oe_start(records, mass, static)
    # σ0 within 1e-3 … 1e3 × the quasi-static start value, σ1 within 1e-6 … 1e3 × its start (a record the
    # stiffest candidate would not deflect measurably has been refused before: see moving())
    lo, hi = x0 + np.log([1e-3, 1e-6]), x0 + np.log([1e3, 1e3])
    r, resid, Jphi = _oe_solve(records, mass, static, y, x0, lo, hi)
    theta = np.exp(r.x)
    vmaxes = [_vmax(d) for d, *_ in records]
    cov, shares = covariance(records, mass, static, r.x, resid, Jphi, vmaxes, seed)
    if C_s is not None:
        C_st = static_cov(records, mass, static, C_s, r.x, Jphi, vmaxes)
        cov = cov + C_st
        shares["static step"] = np.sqrt(np.diag(C_st)).tolist()
    sides = ["lower" if x - a < 1e-6 else "upper" if b - x < 1e-6 else None for x, a, b in zip(r.x, lo, hi)]
    stats = summarize(resid, Jphi / theta, names, theta, cov=cov,
                      at_bound=[n for n, side in zip(names, sides) if side])
    clip(stats, [PARAMS[n] for n in names], sides)
    if n_boot:
        stats.bootstrap = _oe_bootstrap(records, mass, static, y + resid, resid, r.x, lo, hi, n_boot, seed)
    r.stats, r.x = stats, theta
    pts = {"t": np.concatenate([t for _, t, _, _ in records]), "p": y, "p_sim": y + resid,
           "record": np.concatenate([np.full(t.size, i) for i, (_, t, _, _) in enumerate(records)])}
    return Step("output error", "LuGre block simulated with the measured u (numpy RK4 over candidates); "
                "residual p_sim − p", [str(d.path) for d, *_ in records], r, "m", fixed=dict(static), points=pts,
                blocks=[(y.size, float(resid @ resid))], uncertainty=shares)


def _oe_bootstrap(records, mass, static, yhat, resid, phi, lo, hi, n_boot, seed) -> dict:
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
    traj = [trajectory(yhat[sl], resid[sl], contact_band(t, mass, np.exp(phi))) for sl, (_, t, *_r) in zip(slices, records)]
    samples = []
    for _ in range(n_boot):
        ystar = yhat.copy()
        for sl, q, p_est in zip(slices, qs, traj):
            e = resid[sl] - resid[sl].mean()
            ystar[sl] += (quantisation_errors(p_est, q, rng, 1)[:, 0] if q > 0
                          else rng.choice(e, size=e.size, replace=True))
        recs = [(d, t, lowpass(t, uf + rng.normal(0, su, uf.size)) if su > 0 else uf, p)
                for (d, t, uf, p), su in zip(records, sd_u)]
        r, _, _ = _oe_solve(recs, mass, static, ystar, phi, lo, hi)
        samples.append(np.exp(r.x))
    q_lo, q_hi = np.percentile(np.asarray(samples), [2.5, 97.5], axis=0)
    theta = np.exp(phi)
    out = {n: (float(2 * th - b), float(2 * th - a)) for n, th, a, b in zip(("sigma0", "sigma1"), theta, q_lo, q_hi)}
    out["n"], out["seed"] = int(n_boot), int(seed)
    # the replicates reflected about the estimate, 2θ̂ − θ*: the distribution whose percentiles are the basic
    # interval above (fricctl tune draws from it)
    out["draws"] = 2 * theta[None, :] - np.asarray(samples, dtype=float)
    out["kind"] = ("basic (reverse percentile); input noise redrawn; output: a new encoder offset where p is "
                   "quantised, else the residuals resampled")
    return out


def _oe_start(records, mass, static) -> np.ndarray:
    """Start: σ0 from the quasi-static deflection p − p₀ ≈ u/σ0 (least squares), σ1 = 2 √(σ0 m) (ζ ≈ 1)."""
    num = sum(float(np.sum(u * (p - p[0]))) for _, _, u, p in records)
    den = sum(float(np.sum((p - p[0]) ** 2)) for _, _, u, p in records)
    s0 = num / den if den > 0 and num > 0 else 1e3
    s0 = float(np.clip(s0, 1.0, 1e8))
    return np.log([s0, 2 * np.sqrt(s0 * mass)])


def moving(d: Data, counts: int = 20) -> bool:
    """True if p spans more than ``counts`` steps of its resolution (the smallest non-zero |Δp|)."""
    dp = np.abs(np.diff(d["p"]))
    dp = dp[dp > 0]
    if dp.size == 0:
        return False
    return bool(np.ptp(d["p"]) > counts * float(np.min(dp)))


def identify_series(datas: list[Data], model: str, mass: float | None, n_boot: int, seed: int,
                    intervals: str = "auto"):
    """The time-series route for ``model`` (or each candidate, ``auto``); ``intervals`` those of the static
    map step (:func:`fricctl.identify.static.fit_map`)."""
    runs = [d.mass for d in datas if d.mass is not None]
    if mass is None and runs:
        mass = runs[0]
    mass = check_mass(mass, datas[0].path)
    notes = [n for d in datas for n in d.notes]
    V, F, SD, sliding, records, still, methods = [], [], [], [], [], [], set()
    # the parameters of the model's state (LuGre: σ0 and σ1), which only a pre-sliding record determines
    dyn = " and ".join(q.sym for q in state_params(model)) if model != "auto" else ""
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
        with_state = tuple(n for n, m in registry.MODELS.items() if m.identifiable and state_params(n))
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
        if m == "lugre":
            sst = st.fit.stats
            C_s = sst.corr * np.outer(sst.stderr, sst.stderr)
            steps.append(_oe_step(records, mass, params, n_boot, seed, C_s=C_s))
            params.update(steps[-1].fit.stats.as_dict())
        elif records and model == "auto":  # the same records predicted by the hard model: the criteria compare like with like
            steps.append(_static_prediction_step(records, mass, m, params))
        fits[m] = ModelFit(m, params, steps, notes=list(st.fit.notes))
    solver = {"output_error": "numpy RK4, fixed step, h·λ ≤ 0.25", "hard models": "scipy DOP853 rtol 1e-8 atol 1e-10 "
              "(fricctl.sim.scipy_engine, stick/slip events)"}
    return finish(datas, fits, model, mass, notes, solver)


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
