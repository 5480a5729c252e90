"""The metric registry: one name, unit and short header per metric key, for every table and axis.

The CLI summary, the AAD before/after table, the report's tables and figure axes all take their
labels from here, so a metric is named the same way everywhere. The definitions of the metrics
themselves are in :mod:`fricctl.analysis.metrics` (docs/physics.md § Metrics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Metric:
    """How a metric is shown: ``label`` = "name [unit]" in full tables, ``short`` in narrow ones."""

    key: str
    name: str
    unit: str = ""
    short: str = ""
    description: str = ""

    @property
    def label(self) -> str:
        return f"{self.name} [{self.unit}]" if self.unit else self.name

    @property
    def header(self) -> str:
        """Short header for narrow (terminal) tables."""
        return self.short or self.label


_ALL = [
    Metric("status", "status", short="status", description="run outcome (fricctl.sim.status.Status)"),
    Metric("stabilized", "stabilized", short="stab", description="reached t_final inside the bounds, ended in the ball"),
    Metric("converged", "converged", short="conv", description="state norm below converged_tol at the end"),
    Metric("ise_position", "∫(p_ref−p)² dt", "m² s", "ISE_p[m²s]", "integral squared position error"),
    Metric("ise_angle", "∫θ² dt", "rad² s", "ISE_θ[rad²s]", "integral squared pendulum angle"),
    Metric("cost", "cost J", short="J", description="∫ xᵀQx + uᵀRu dt on the design state"),
    Metric("predicted_cost", "predicted V(x0)", short="V(x0)", description="the design's value function at x0"),
    Metric("control_energy", "∫u² dt", "N² s", "∫u²[N²s]", "integral squared applied force"),
    Metric("steady_state_error", "steady-state error", "m", "sse[m]", "mean |p_ref − p| over the tail"),
    Metric("lc_amplitude", "limit cycle p", "m", "lc_p[m]", "half peak-to-peak of p over the tail"),
    Metric("lc_amplitude_detrended", "limit cycle p, detrended", "m", "lc_p detr.[m]",
           "half peak-to-peak of p over the tail after removing a linear drift"),
    Metric("p_drift", "p drift over the tail", "m", "drift[m]", "slope of the tail's linear fit × its length"),
    Metric("lc_amplitude_theta", "limit cycle θ", "rad", "lc_θ[rad]", "half peak-to-peak of θ over the tail"),
    Metric("lc_frequency_hz", "limit-cycle freq", "Hz", "f_lc[Hz]", "dominant frequency of p over the tail"),
    Metric("stuck_fraction", "time stuck", "fraction", "stuck", "share of the save grid spent in a stick phase"),
    Metric("before_lc_amplitude", "limit cycle p before", "m", "lc_p before"),
    Metric("after_lc_amplitude", "limit cycle p after", "m", "lc_p after"),
    Metric("lc_amplitude_reduction", "limit cycle before/after", short="lc before/after"),
    Metric("before_ise_position", "∫(p_ref−p)² dt before", "m² s", "ISE_p before"),
    Metric("after_ise_position", "∫(p_ref−p)² dt after", "m² s", "ISE_p after"),
]

#: Every known metric by key.
METRICS: dict[str, Metric] = {m.key: m for m in _ALL}


def metric(key: str) -> Metric:
    """The registry entry of ``key`` (an unknown key gets its own name and no unit)."""
    return METRICS.get(key) or Metric(key, key)


def label(key: str) -> str:
    """"name [unit]" of a metric key."""
    return metric(key).label


def header(key: str) -> str:
    """Short header of a metric key (terminal tables)."""
    return metric(key).header


def fmt(value, spec: str = "{:.4g}") -> str:
    """A metric value as text: numbers by ``spec``, anything else (bool, str, None) as str."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return str(value)
    try:
        return spec.format(value)
    except (ValueError, TypeError):
        return str(value)



def number(value) -> float | None:
    """A metric value as a finite float; None when it is missing, not a number, NaN or infinite."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def is_numeric_column(col) -> bool:
    """Whether a table column (pandas Series) holds numbers or booleans rather than labels."""
    import pandas as pd

    return bool(pd.api.types.is_numeric_dtype(col) or pd.api.types.is_bool_dtype(col))


__all__ = ["Metric", "METRICS", "metric", "label", "header", "fmt", "number", "is_numeric_column"]
