"""Parameters at or near the bounds of their physical range: flagged, and given intervals that respect it.

A linearised interval θ̂ ± t·se assumes an interior optimum; at a bound (F_c = 0, v_s → 0, F_s = F_c)
the optimum is not a stationary point and the interval is meaningless, and near one it may leave the
range (v_s ∈ [−0.11, 1.49] m/s). For each parameter of a fit (:func:`apply`):

* ``at_bound`` = "lower" / "upper" when the estimate is within a tolerance of that end of its range,
  |θ̂ − b| ≤ 1e-6 · se (1e-6 · |θ̂| when se is not finite), in the solver's coordinates (F_s at
  ΔF = F_s − F_c = 0 is "lower": F_s = F_c);
* the intervals of **every** parameter of the fit are the **profile likelihood**'s
  (:mod:`fricctl.identify.profile`) when one parameter is at a bound, when a linearised interval
  leaves its range, when an ``at_least`` offset's does (F_s − F_c ± t·se reaching 0), when a standard
  error is infinite (a flat direction), or with ``intervals="profile"``; else the linearised ones
  (unchanged numbers for a fit away from its bounds). All of them, because a bound active for one
  parameter shapes the others' intervals (F_c held at 0 limits how far F_v may rise);
* a profile interval is searched inside the range only: an end where the profile is still below the
  cut is the bound itself ("at bound", a one-sided interval).

The physical range of each parameter is its declaration's (:class:`fricctl.physics.models.base.Param`:
``lower``, ``upper``, ``strict``; ``at_least`` gives F_s ≥ F_c ≥ 0), never re-listed here.
"""

from __future__ import annotations

import numpy as np

from fricctl.identify.profile import Problem, interval, scale_of, threshold

#: the values of ``--intervals``
METHODS = ("auto", "profile")
#: relative tolerance (of the standard error) within which an estimate counts as at its bound
AT_BOUND_TOL = 1e-6


def physical_ranges(params, fit_lower) -> list[tuple[float, float]]:
    """(low, high) of each declared parameter: its bounds; an ``at_least`` one its base's lower bound."""
    names = [q.name for q in params]
    out = []
    for q in params:
        lo = q.lower
        if q.at_least in names:
            lo = max(lo, params[names.index(q.at_least)].lower)
        out.append((float(lo), float(q.upper)))
    return out


def flags(stats, prob: Problem) -> list:
    """Per parameter None | "lower" | "upper": the estimate within tolerance of a bound of the φ box."""
    out = []
    for k in range(prob.phi.size):
        se = stats.stderr[k]
        tol = AT_BOUND_TOL * (se if np.isfinite(se) and se > 0 else max(abs(stats.values[k]), 1e-9))
        if prob.phi[k] - prob.lower[k] <= tol:
            out.append("lower")
        elif prob.upper[k] - prob.phi[k] <= tol:
            out.append("upper")
        else:
            out.append(None)
    return out


def apply(stats, prob: Problem, ranges, params, method: str = "auto") -> None:
    """Flag parameters at their bounds and replace the intervals that need it by profile ones (in place).

    ``ranges``: (low, high) per parameter (:func:`physical_ranges`); ``params``: the declarations
    (their symbols and units in the warnings).
    """
    n = len(stats.names)
    stats.at_bound = flags(stats, prob)
    stats.interval_method = ["linearised"] * n
    stats.ranges = [tuple(r) for r in ranges]
    stats.lin_low, stats.lin_high = stats.ci_low.copy(), stats.ci_high.copy()
    q = threshold(stats.dof)
    scale = scale_of(prob, stats.dof)
    near = [bool(stats.at_bound[k]) or _leaves(stats, k, ranges[k], params[k]) for k in range(n)]
    crossing = _offset_crossing(stats, prob, q)
    if not (method == "profile" or any(near) or crossing or not np.all(np.isfinite(stats.stderr))):
        return  # a fit away from its bounds: the linearised intervals, as before
    # a bound active (or nearly) for one parameter shapes the others' profiles too (F_c = 0 limits F_v):
    # every parameter of the fit gets its profile interval
    for k, name in enumerate(stats.names):
        lo, hi = ranges[k]
        se = stats.stderr[k]
        leaves = _leaves(stats, k, ranges[k], params[k])
        step = se if np.isfinite(se) and se > 0 else max(abs(stats.values[k]), 1e-6) * 0.1
        a, b, notes = interval(prob, k, step, q, scale)
        flo, fhi = prob.theta_range(k)
        a = lo if a <= flo else a  # the solver's strict bound (v_s ≥ 1e-9) is the range's end (v_s > 0)
        b = hi if b >= fhi else b
        stats.ci_low[k], stats.ci_high[k] = max(a, lo), min(b, hi)
        stats.interval_method[k] = "profile"
        stats.warnings.extend(notes)
        unit = params[k].unit
        side = stats.at_bound[k]
        if side:  # the "poorly determined" warning of a ± interval says nothing more here
            stats.warnings = [w for w in stats.warnings if not w.startswith(f"{name}: poorly determined")]
            b_val = lo if side == "lower" else hi
            what = f"{params[k].at_least}" if side == "lower" and params[k].at_least and k in prob.offsets else f"{b_val:g} {unit}"
            stats.warnings.append(f"{name}: at its {side} bound ({name} = {what}): the 95 % interval "
                                  f"[{_g(stats.ci_low[k])}, {_g(stats.ci_high[k])}] is the profile likelihood's, "
                                  "one-sided at the bound (a linearised ± interval is not valid there)")
        elif leaves:
            stats.warnings.append(f"{name}: near its bound: the linearised interval [{stats.lin_low[k]:.4g}, "
                                  f"{stats.lin_high[k]:.4g}] leaves the physical range {params[k].bound}; the "
                                  f"profile-likelihood interval [{_g(stats.ci_low[k])}, {_g(stats.ci_high[k])}] "
                                  "is reported")
        if k in crossing and not side:
            j = prob.offsets[k]
            stats.warnings.append(f"{name}: near its bound {stats.names[j]}: the linearised interval of {name} − "
                                  f"{stats.names[j]} = {crossing[k][0]:.4g} ± {crossing[k][1]:.3g} reaches 0; the "
                                  f"profile-likelihood interval [{_g(stats.ci_low[k])}, {_g(stats.ci_high[k])}] is "
                                  "reported")
    stats.profile = {"cut": round(q, 6), "convention": "(L(θ_k fixed, others re-fitted) − L_min)/s² ≤ "
                     "F(1, n−p; 0.95) = t²(0.975, n−p), s² the residual variance of the fit "
                     "(Bates & Watts 1988 § 6.1; χ²₁ = 3.84 as n → ∞), truncated to the physical range",
                     "loss": prob.loss}


def snap_bootstrap(stats) -> None:
    """A bootstrap interval's end within tolerance of the range's bound is the bound (in place).

    Replicates refitted at a bound land there only to the solver's precision (F_c* = 1e-20 N, v_s* at
    the solver's 1e-9 m/s for v_s > 0): the percentile then excludes the bound by a rounding error,
    and a true value at the bound is never covered.
    """
    for k, n in enumerate(stats.names):
        if n not in stats.bootstrap or not stats.ranges:
            continue
        lo, hi = stats.bootstrap[n]
        rlo, rhi = stats.ranges[k]
        se = stats.stderr[k]
        tol = max(AT_BOUND_TOL * (se if np.isfinite(se) and se > 0 else abs(stats.values[k])), 1e-8 if rlo == 0 else 0)
        stats.bootstrap[n] = (rlo if lo - rlo <= tol else lo, rhi if rhi - hi <= tol else hi)


def clip(stats, params, sides) -> None:
    """A route without profile intervals (output error, whose covariance is not the residuals'): flag the
    parameters at a bound of the solver's box (``sides``: None | "lower" | "upper" each) and cut a
    linearised interval that leaves the physical range at its bound, saying so (in place)."""
    stats.at_bound = list(sides)
    stats.interval_method = ["linearised"] * len(stats.names)
    stats.ranges = [(float(q.lower), float(q.upper)) for q in params]
    for k, (q, (lo, hi)) in enumerate(zip(params, stats.ranges)):
        if stats.ci_low[k] < lo or stats.ci_high[k] > hi:
            was = (stats.ci_low[k], stats.ci_high[k])
            stats.ci_low[k], stats.ci_high[k] = max(stats.ci_low[k], lo), min(stats.ci_high[k], hi)
            stats.interval_method[k] = "linearised, cut at the bound"
            stats.warnings.append(f"{stats.names[k]}: the linearised interval [{was[0]:.4g}, {was[1]:.4g}] leaves "
                                  f"the physical range {q.bound}: cut there (not a profile interval; treat its "
                                  "end at the bound as one-sided)")


def _leaves(stats, k: int, rng, q) -> bool:
    """The linearised interval of parameter k leaves its range (reaches a strict bound)."""
    lo, hi = rng
    return bool(stats.ci_low[k] < lo or stats.ci_high[k] > hi or (q.strict and stats.ci_low[k] <= lo))


def _offset_crossing(stats, prob: Problem, q: float) -> dict:
    """{k: (d, half)} for an ``at_least`` parameter whose offset d = θ_k − θ_j (F_s − F_c ≥ 0) has a
    linearised interval d ± √q·se(d) reaching 0: near its bound, though θ_k's own interval is in range."""
    out = {}
    for k, j in prob.offsets.items():
        se_k, se_j, r = stats.stderr[k], stats.stderr[j], stats.corr[k, j]
        if not (np.isfinite(se_k) and np.isfinite(se_j) and np.isfinite(r)):
            continue
        d = stats.values[k] - stats.values[j]
        half = np.sqrt(q * max(se_k ** 2 + se_j ** 2 - 2 * r * se_k * se_j, 0.0))
        if d - half <= 0:
            out[k] = (float(d), float(half))
    return out


def _g(x: float) -> str:
    return "∞" if x == np.inf else "−∞" if x == -np.inf else f"{x:.4g}"


__all__ = ["apply", "snap_bootstrap", "clip", "scale_of", "flags", "physical_ranges", "METHODS", "AT_BOUND_TOL"]
