r"""``fricctl identify --model gms``: the exponential map from sliding plateaus, then the element stiffnesses of
a presliding record (the two-step route, like LuGre's, with a linear second step).

**Step 1** (static map): the plateaus of the velocity staircase → F_c, F_s, v_s, F_v (the exponential map, GMS's
steady-sliding curve: :func:`fricctl.identify.dynamic.plateaus`, :func:`fricctl.identify.static.fit_map`).

**Step 2** (presliding): along each presliding record, the friction force is

.. math::

    F[n] = u[n] − m\,\hat a[n] − F_v \hat v[n]        \quad(\text{or the measured } F \text{ column} − F_v \hat v)

(v̂, â: :func:`fricctl.identify.dynamic.derivatives`; F_v from step 1), and the element stiffnesses k ≥ 0 are
the non-negative least squares of Z k ≈ F, Z the play operators of x = p − p[0] at the fixed break points
of :func:`fricctl.identify.maxwell.break_points` (each record from rest, its elements unloaded). The last
element (Δ = ∞) is the pure spring: every element whose break point the strokes never reach, lumped.

**Statistics.** The residuals of a record are correlated in time (the contact's own smoothing, the derivative
filter, a periodic forcing), so the standard errors of the free elements (k_i > 0, NNLS's passive set) are
Newey–West's (:func:`fricctl.identify.uncertainty.summarize` with ``hac``) for the least squares on those
columns. An element at the bound k = 0 has no linearised interval: it is flagged ``at_bound: lower`` with the
one-sided [0, 1.96 se] of the unconstrained least squares. ``--bootstrap N`` refits N moving-block bootstrap
replicates of the residuals (blocks of the Newey–West bandwidth; columns fixed: they depend on x alone) and
gives percentile intervals for every element.

**The config.** α_i = k_i Δ_i / F_s (:func:`fricctl.identify.maxwell.shares`), the pure spring the rest of F_s;
elements at k = 0 are left out of ``plant.friction`` (a config's k_i > 0). C is not determined by a presliding
record (the fit is the C → ∞ limit): the config's default is written, and the FIT says so.
"""

from __future__ import annotations

import time

import numpy as np

from fricctl.errors import UserError
from fricctl.identify.data import Data
from fricctl.identify.dynamic import MIN_PLATEAUS, T_MIN, classify, derivatives
from fricctl.identify.lsq import LsqResult
from fricctl.identify.maxwell import break_points, largest_stroke, play, shares
from fricctl.identify.result import ModelFit, Step, finish, map_step
from fricctl.identify.static import steady_map
from fricctl.identify.uncertainty import FitStats, bandwidth, summarize
from fricctl.physics.models.gms import MAX_ELEMENTS
from fricctl.physics.models.params import C as C_PARAM

#: elements of ``--model gms`` without ``--elements``
DEFAULT_ELEMENTS = 4
#: |v̂| / v_s above which a presliding record warns (s(v) falls below F_s by (v/v_s)² of F_s − F_c)
SLOW = 0.1
METHOD = "play operators at fixed break points, NNLS"


def check_elements(n) -> int:
    """``--elements`` N (1 … 20), or a one-line UserError naming the option and its bound."""
    if isinstance(n, float) and not n.is_integer():
        raise UserError(f"--elements {n:g}: not a whole number; 1 ≤ elements ≤ {MAX_ELEMENTS}")
    if not 1 <= int(n) <= MAX_ELEMENTS:
        raise UserError(f"--elements {n}: outside the bound 1 ≤ elements ≤ {MAX_ELEMENTS} (the GMS model "
                        "declares 1 to 20 elements, one state each)")
    return int(n)


def presliding_force(d: Data, mass: float, F_v: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, F, v̂) of a presliding record: x = p − p[0], F the friction force without its viscous part."""
    v, a, _ = derivatives(d)
    F = d["F"] if d.has("F") else d["u"] - mass * a
    return d["p"] - d["p"][0], F - F_v * v, v


def _block_bootstrap(Z, yhat, resid, n_boot, seed, block):
    """Moving-block bootstrap of the residuals (blocks of ``block`` samples, centred), NNLS refits: (n_boot, N)."""
    from scipy.optimize import nnls

    rng = np.random.default_rng(seed)
    e = resid - resid.mean()
    n = e.size
    block = int(min(max(block, 1), n))
    nb = -(-n // block)
    out = np.empty((n_boot, Z.shape[1]))
    for b in range(n_boot):
        starts = rng.integers(0, n - block + 1, size=nb)
        estar = np.concatenate([e[s:s + block] for s in starts])[:n]
        out[b] = nnls(Z, yhat + estar)[0]
    return out


def _stats(Z, y, k, names, n_boot, seed) -> FitStats:
    """Statistics of the NNLS fit (see the module docstring)."""
    r = Z @ k - y
    free = k > 0
    n, N = Z.shape
    se = np.full(N, np.nan)
    corr = np.full((N, N), np.nan)
    np.fill_diagonal(corr, 1.0)
    warnings = []
    if free.any():
        sf = summarize(r, Z[:, free], [nm for nm, f in zip(names, free) if f], k[free], hac=True)
        se[free] = sf.stderr
        idx = np.flatnonzero(free)
        corr[np.ix_(idx, idx)] = sf.corr
        warnings += sf.warnings
    if (~free).any():  # the unconstrained least squares' se for the one-sided interval at the bound
        su = summarize(r, Z, names, k, hac=True)
        se[~free] = su.stderr[~free]
    st = summarize(r, Z, names, k)  # n, dof, rss, rms, singular values
    lo = np.where(free, k - 1.96 * se, 0.0)
    hi = k + 1.96 * se
    lo[free] = np.maximum(lo[free], 0.0)  # k ≥ 0 (NNLS): an interval reaching below 0 is cut there
    st.stderr, st.ci_low, st.ci_high, st.corr = se, lo, hi, corr
    st.at_bound = [None if f else "lower" for f in free]
    st.interval_method = ["linearised (Newey–West)" if f else "one-sided [0, 1.96 se] (at the NNLS bound k = 0)"
                          for f in free]
    st.ranges = [(0.0, float("inf"))] * N
    st.warnings = warnings + [f"{nm}: at the bound k = 0 (the record puts no stiffness at this break point): left "
                              "out of plant.friction" for nm, f in zip(names, free) if not f]
    if n_boot:
        block = bandwidth(r)
        draws = _block_bootstrap(Z, Z @ k, r, n_boot, seed, block)
        q_lo, q_hi = np.percentile(draws, [2.5, 97.5], axis=0)
        st.bootstrap = {nm: (float(a), float(b)) for nm, a, b in zip(names, q_lo, q_hi)}
        st.bootstrap.update(n=int(n_boot), seed=int(seed), draws=draws,
                            kind=f"moving-block bootstrap of the residuals (blocks of {block} samples), NNLS refits, "
                                 "percentile interval")
    return st


def identify_gms(datas: list[Data], model: str, mass: float | None, elements: int, n_boot: int, seed: int,
                 intervals: str = "auto"):
    """The two-step GMS route (the module docstring) of ``model`` (a model declaring ``identify_route``
    ``"elements"``: GMS) on the time series ``datas``."""
    n_el = check_elements(elements)
    mass, notes, V, F, SD, sliding, records, still, methods = classify(datas, mass)
    if still and not records:
        raise UserError(f"{still[0]}: --model gms: the body does not move measurably in this record (p spans fewer "
                        "than 20 resolution steps): no presliding motion, so the element stiffnesses cannot be "
                        "determined; use a larger force below break-away (configs/identify/gms_presliding.yaml)")
    if not V:
        raise UserError(f"{datas[0].path}: --model gms: no steady sliding plateaus (≥ {MIN_PLATEAUS} runs of one "
                        f"velocity sign longer than {T_MIN:g} s), so F_s (for the shares α_i) and F_c, v_s, F_v "
                        "cannot be fitted; give the velocity staircase record too (configs/identify/staircase.yaml)")
    if not records:
        raise UserError(f"{sliding[0]}: --model gms: these records slide only (velocity plateaus); the element "
                        "stiffnesses need a presliding record (slow strokes below break-away, from rest: "
                        "configs/identify/gms_presliding.yaml) as a further DATA file, or use --model exponential")
    if still:
        notes.append(f"{', '.join(still)}: p moves by fewer than 20 steps of its resolution: not used")
    V, F, SD = np.concatenate(V), np.concatenate(F), np.concatenate(SD)
    SD = SD if np.all(SD > 0) else None
    method = ("plateaus of steady sliding → (v̄, F̄ = mean(u − m â)) → nonlinear least squares; "
              + "; ".join(sorted(methods)))
    st = map_step(V, F, steady_map(model), n_boot, seed, sliding[0], method, sliding, sigma=SD, intervals=intervals)
    static = st.fit.stats.as_dict()

    t0 = time.perf_counter()
    parts = [presliding_force(d, mass, static["F_v"]) for d, *_ in records]
    stroke = max(largest_stroke(x) for x, _, _ in parts)
    D = break_points(parts[0][0], n_el, stroke=stroke)
    Z = np.concatenate([play(x, D) for x, _, _ in parts])
    y = np.concatenate([f for _, f, _ in parts])
    from scipy.optimize import nnls

    k, _ = nnls(Z, y)
    names = [f"k_{i + 1}" for i in range(n_el)]
    stats = _stats(Z, y, k, names, n_boot, seed)
    vmax = max(float(np.max(np.abs(v))) for _, _, v in parts)
    if vmax > SLOW * static["v_s"]:
        stats.warnings.append(f"the presliding record reaches |v| = {vmax:.3g} m/s, {vmax / static['v_s']:.2f} v_s: "
                              "the fit assumes s(v) = F_s (|v| ≪ v_s); a slower record fits the thresholds better")
    try:
        alpha = shares(k, D, static["F_s"])
    except ValueError as exc:
        raise UserError(f"{records[0][0].path}: --model gms: {exc} of the static map: the presliding record is not "
                        "below break-away (it slides), or the two records are not of one contact") from None
    keep = k > 0
    if np.isinf(D[-1]) and not keep[-1] and alpha[np.isfinite(D)].sum() < 1 - 1e-9:
        raise UserError(f"{records[0][0].path}: --model gms: the fitted pure spring (the elements the strokes do not "
                        f"break) is 0 N/m, but the thresholds k_i Δ_i sum to {alpha[np.isfinite(D)].sum() * static['F_s']:.4g}"
                        f" N < F_s = {static['F_s']:.4g} N: no element could hold the rest; take strokes nearer "
                        "break-away, or fewer --elements")
    a_cfg = alpha[keep]
    a_cfg[-1] = 1.0 - float(np.sum(a_cfg[:-1]))  # Σ α = 1 to the last bit (a config checks it to 1e-9)
    friction = {"model": model, **{n: float(static[n]) for n in ("F_c", "F_s", "v_s", "F_v")},
                "elements": int(keep.sum()), "k": [float(x) for x in k[keep]], "alpha": [float(x) for x in a_cfg],
                "C": float(C_PARAM.default)}
    resid = Z @ k - y
    r = LsqResult(names, k, stats, 1, "scipy.optimize.nnls", True, time.perf_counter() - t0)
    fin = [None if not np.isfinite(x) else float(x) for x in D]
    extra = {
        "elements": n_el,
        "break_points_m": fin,
        "largest_stroke_m": float(stroke),
        "thresholds_N": [None if d is None else float(ki * d) for ki, d in zip(k, fin)],
        "shares": [float(a) for a in alpha],
        "shares_sum": float(np.sum(alpha)),
        "elements_in_config": [int(i) + 1 for i in np.flatnonzero(keep)],
        "C": (f"not determined by a presliding record (the play operators are the C → ∞ limit of the GMS slip law): "
              f"plant.friction.C is the model's default {C_PARAM.default:g} N/s"),
        "interval": ("free elements: linearised with Newey–West (HAC) standard errors of the least squares on the "
                     "passive set; an element at k = 0: one-sided [0, 1.96 se] of the unconstrained least squares"
                     + ("; bootstrap95: moving-block residual bootstrap" if n_boot else "")),
    }
    pts = {"t": np.concatenate([d["t"] for d, *_ in records]), "x": np.concatenate([x for x, _, _ in parts]),
           "F": y, "F_fit": y + resid,
           "record": np.concatenate([np.full(d.n, i) for i, (d, *_r) in enumerate(records)])}
    pre = Step("presliding", f"{METHOD} (scipy.optimize.nnls) on F = u − m â − F_v v̂ (a measured F column where "
               f"given), x = p − p[0] from rest; " + "; ".join(sorted(methods)), [str(d.path) for d, *_ in records], r, "N",
               fixed={n: float(static[n]) for n in ("F_s", "F_v")}, points=pts,
               blocks=[(y.size, float(resid @ resid))], extra=extra)
    notes.append("gms: C (the slip law's attraction rate) is not fitted: the presliding fit is its C → ∞ limit")
    mf = ModelFit(model, {**static, **stats.as_dict()}, [st, pre], notes=list(st.fit.notes), friction=friction)
    return finish(datas, {model: mf}, model, mass, notes, {"presliding": "scipy.optimize.nnls (Lawson–Hanson)"})


__all__ = ["identify_gms", "check_elements", "presliding_force", "DEFAULT_ELEMENTS", "METHOD"]
