"""Round-off check: re-run an experiment at a tighter tolerance and flag tail metrics that move.

With set-valued friction and continuous control on the ideal rig, the cart can creep to a stick
point where the stuck-cart loop is unstable (docs/physics.md § Round-off sensitivity); a
perturbation of order 1e-16 then decides when it breaks away, and the tail metrics are set by
round-off rather than by physics. The check runs the same experiment (same engine and method) at
``rtol/1000, atol/1000`` and compares each tail metric ``m`` of the two runs against

    |m₁ − m₂| ≤ max(abs_floor(m), REL_BOUND · max(|m₁|, |m₂|))

A metric outside its bound is *flagged*: set by round-off, not a finding.
"""

from __future__ import annotations

import math

from fricctl.analysis.registry import fmt, label
from fricctl.experiment.controllers import registry as controllers

#: Tail metrics compared, with their absolute floor (metric units): 1 mm, 1 mrad, 0.02 Hz.
TAIL_METRICS = {
    "steady_state_error": 1e-3,
    "lc_amplitude": 1e-3,
    "lc_amplitude_detrended": 1e-3,
    "lc_amplitude_theta": 1e-3,
    "final_position": 1e-3,
    "lc_frequency_hz": 0.02,
}
#: Relative part of the bound (of the larger magnitude of the two values).
REL_BOUND = 0.10
#: The check's tolerances are the run's divided by this.
TIGHTEN = 1000.0
#: scipy clips rtol below 100·eps; stay above it.
RTOL_MIN = 1e-13

#: What the flag means, for the summary and the report.
FOOTNOTE = "≈: set by round-off (differs by more than max(floor, 10 %) between rtol {a:g} and {b:g}); not a finding"


def wanted(cfg, in_sweep: bool = False) -> tuple[bool, str]:
    """Whether ``simulation.roundoff_check`` runs the check for ``cfg``, and why (stored with the result)."""
    mode = cfg.simulation.roundoff_check
    if mode == "on":
        return True, "on (asked)"
    if mode == "off":
        return False, "off (asked)"
    if in_sweep:
        return False, "auto: off in sweeps (one extra run per point; set roundoff_check: on to ask)"
    hard = cfg.plant.friction.to_params().is_set_valued
    if not hard:
        return False, "auto: off (smooth friction: no stick point whose break-away round-off decides)"
    if cfg.plant.kind != "cartpole" or not controllers.get(cfg.controller.kind).feedback:
        return False, "auto: off (no stabilising feedback of the cart-pole: no unstable stuck-cart loop)"
    if cfg.rig.sampled:
        return False, "auto: off (sampled-data loop: sampling and sensors, not round-off, perturb the stick phase)"
    return True, "auto: on (set-valued friction, continuous feedback: a stuck cart's loop is unstable)"


def tight_config(cfg):
    """``cfg`` at the check's tolerances (rtol/1000, atol/1000, same method), the check itself off."""
    s = cfg.simulation
    sim = s.model_copy(update={"rtol": max(s.rtol / TIGHTEN, RTOL_MIN), "atol": s.atol / TIGHTEN,
                               "roundoff_check": "off"})
    return cfg.model_copy(update={"simulation": sim})


def within(a, b, floor: float) -> bool:
    """Whether two values of a metric agree within ``max(floor, REL_BOUND·max(|a|, |b|))`` (NaN = NaN)."""
    try:
        a, b = float(a), float(b)
    except (TypeError, ValueError):
        return a == b
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= max(floor, REL_BOUND * max(abs(a), abs(b)))


def compare(met1: dict, met2: dict) -> list[str]:
    """The tail metrics outside their bound between two runs' metrics.

    The limit-cycle frequency is compared only when either run has a limit cycle above 1 mm (the
    dominant frequency of a cart at rest is that of its noise).
    """
    cycling = any(abs(float(m.get("lc_amplitude", 0.0) or 0.0)) > TAIL_METRICS["lc_amplitude"] for m in (met1, met2))
    out = []
    for k, floor in TAIL_METRICS.items():
        if k not in met1 or k not in met2 or (k == "lc_frequency_hz" and not cycling):
            continue
        if not within(met1[k], met2[k], floor):
            out.append(k)
    return out


def check(res, run) -> dict:
    """Re-run ``res.config`` at the tighter tolerance with ``run(cfg)``; the ``/roundoff`` group of the result.

    Returns ``{"attrs", "metrics", "table", "warning"}``: attrs hold both runs' solver settings, every
    compared metric at both tolerances (``<key>.run``, ``<key>.check``), the bound and the flagged keys;
    metrics hold ``tail_roundoff_sensitive`` (merged into the run's metrics).
    """
    tight = run(tight_config(res.config))
    m1, m2 = res.metrics, tight.metrics
    flagged = compare(m1, m2)
    s1, s2 = res.sim, tight.sim
    attrs = {
        "mode": res.config.simulation.roundoff_check,
        "bound": f"|m_run - m_check| <= max(floor, {REL_BOUND:g} * max(|m_run|, |m_check|))",
        "rel_bound": REL_BOUND,
        "method": str(s1.options.get("method")),
        "rtol_run": float(s1.options.get("rtol")), "atol_run": float(s1.options.get("atol")),
        "rtol_check": float(s2.options.get("rtol")), "atol_check": float(s2.options.get("atol")),
        "method_check": str(s2.options.get("method")),
        "status_check": str(s2.status), "nfev_check": int(s2.nfev), "wall_time_check": float(tight.wall_time),
        "compared": [k for k in TAIL_METRICS if k in m1 and k in m2],
        "flagged": flagged or "none",
    }
    for k in attrs["compared"]:
        attrs[f"{k}.run"], attrs[f"{k}.check"], attrs[f"{k}.floor"] = m1[k], m2[k], TAIL_METRICS[k]
    complete = str(s2.status) == str(s1.status)
    out = {"attrs": attrs, "metrics": {"tail_roundoff_sensitive": bool(flagged) or not complete}}
    rows = [f"round-off check: rtol {attrs['rtol_run']:g} vs {attrs['rtol_check']:g} ({attrs['method']}), "
            f"bound max(floor, {REL_BOUND:.0%})"]
    for k in attrs["compared"]:
        mark = "  ≈ flagged" if k in flagged else ""
        rows.append(f"  {label(k):<28} {fmt(m1[k], '{:.4g}'):>10} vs {fmt(m2[k], '{:.4g}'):>10}{mark}")
    out["table"] = "\n".join(rows)
    if not complete:
        out["warning"] = (f"round-off check run ended {s2.status} (the run {s1.status}): tail metrics not confirmed")
    elif flagged:
        out["warning"] = ("tail metrics set by round-off, not findings: " + ", ".join(flagged)
                          + f" (differ between rtol {attrs['rtol_run']:g} and {attrs['rtol_check']:g})")
    return out


def flagged_keys(source) -> set[str]:
    """The flagged metric keys of a result's ``/roundoff`` attrs (a dict; empty when not checked)."""
    v = (source or {}).get("flagged", "none")
    if isinstance(v, str):
        return set() if v in ("none", "") else {v}
    return {str(x.decode() if isinstance(x, bytes) else x) for x in v}


__all__ = ["TAIL_METRICS", "REL_BOUND", "TIGHTEN", "FOOTNOTE", "wanted", "tight_config", "within", "compare", "check",
           "flagged_keys"]
