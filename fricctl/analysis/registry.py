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
    Metric("slow_fraction", "time at |v| < 1e-4 m/s", "fraction", "slow",
           "share of the time with contact speed below 1e-4 m/s (v linear between samples): stuck, one definition "
           "for every friction model"),
    Metric("n_breakaways", "breakaways", short="n_brk", description="number of stick phases (|v| < 1e-4 m/s for "
           "≥ 0.01 s) that end before t_final"),
    Metric("first_breakaway_time", "first breakaway", "s", "t_brk[s]",
           "first sample with |v| ≥ 1e-4 m/s after a stick phase (NaN: none)"),
    Metric("stick_slip_period", "stick-slip period", "s", "T_ss[s]",
           "median interval between successive breakaways (NaN: fewer than two)"),
    Metric("before_lc_amplitude", "limit cycle p before", "m", "lc_p before"),
    Metric("after_lc_amplitude", "limit cycle p after", "m", "lc_p after"),
    Metric("lc_amplitude_reduction", "limit cycle before/after", short="lc before/after",
           description="stored in AAD run files; every table shows its reciprocal, lc_amplitude_ratio"),
    Metric("lc_amplitude_ratio", "limit cycle after/before", short="lc after/before",
           description="after_lc_amplitude / before_lc_amplitude: the AAD tables' after/before column"),
    Metric("before_ise_position", "∫(p_ref−p)² dt before", "m² s", "ISE_p before"),
    Metric("after_ise_position", "∫(p_ref−p)² dt after", "m² s", "ISE_p after"),
    Metric("peak_force", "peak |u|", "N", "max|u|[N]", "largest applied force over the run"),
    Metric("lc_frequency_theta_hz", "limit-cycle freq θ", "Hz", "f_lc θ[Hz]", "dominant frequency of θ over the tail"),
    Metric("final_position", "final position p", "m", "p(T)[m]", "cart position at the end of the run"),
    Metric("max_abs_position", "max |p|", "m", "max|p|[m]", "largest cart excursion"),
    Metric("settle_time_1cm", "time to stay within 1 cm", "s", "t_1cm[s]",
           "time after which |p − p_ref| stays below 1 cm (inf: outside at the end)"),
    Metric("residual", "residual lc + |sse|", "m", "resid[m]",
           "limit-cycle amplitude of p plus |steady-state error| (the compensator benchmark's residual)"),
    Metric("max_abs_theta", "max |θ|", "rad", "max|θ|[rad]", "largest pole angle"),
    Metric("saturated_fraction", "time saturated", "fraction", "sat", "share of the samples whose command was "
           "clipped by the limit (u_max, or V_max with a motor); sampled loops"),
    Metric("peak_voltage", "peak |V|", "V", "max|V|[V]", "largest applied motor voltage; sampled loops with a motor"),
    Metric("peak_command", "peak |command| before saturation", "N or V", "max|cmd|",
           "largest command the controller asked for; sampled loops"),
    Metric("est_error_p", "RMS p̂ − p", "m", "err p̂[m]", "RMS estimation error of p at the samples; sampled loops"),
    Metric("est_error_theta", "RMS θ̂ − θ", "rad", "err θ̂[rad]", "RMS estimation error of θ at the samples"),
    Metric("est_error_v", "RMS v̂ − v", "m/s", "err v̂[m/s]", "RMS estimation error of v at the samples"),
    Metric("est_error_omega", "RMS ω̂ − ω", "rad/s", "err ω̂[rad/s]", "RMS estimation error of ω at the samples"),
    Metric("dev_p", "max_t |p − p*| (p*: reference run)", "m", "dev_p[m]", "deviation from the study's reference trajectory"),
    Metric("dev_theta", "max_t |θ − θ*| (θ*: reference run)", "rad", "dev_θ[rad]",
           "deviation of θ from the study's reference trajectory"),
    Metric("tail_roundoff_sensitive", "tail set by round-off", short="≈round-off",
           description="a tail metric differs beyond its bound between rtol and rtol/1000 (simulation.roundoff_check)"),
    Metric("wall_time", "wall time", "s", "wall[s]", "computing time of the point"),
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


@dataclass(frozen=True)
class Field:
    """How a swept config field is shown on an axis or in a legend: ``name`` and ``unit``."""

    name: str
    unit: str = ""

    @property
    def label(self) -> str:
        return f"{self.name} [{self.unit}]" if self.unit else self.name


#: Unit of the smoothing parameter a: tanh(a v/2) takes a in s/m, erf(v/a) takes a in m/s (docs/physics.md).
A_UNIT = "s/m sigmoid, m/s Dirac"

#: Config fields that sweeps vary, by dotted key (an unknown field is named by its last two parts).
FIELDS: dict[str, Field] = {
    "plant.initial.theta": Field("initial pole angle θ0", "rad"),
    "plant.initial.omega": Field("initial angular velocity ω0", "rad/s"),
    "plant.initial.p": Field("initial position p0", "m"),
    "plant.initial.v": Field("initial velocity v0", "m/s"),
    "plant.M": Field("cart mass M", "kg"),
    "plant.m": Field("pole mass m", "kg"),
    "plant.l": Field("pole length l", "m"),
    "plant.friction.model": Field("friction model"),
    "plant.friction.F_c": Field("Coulomb level F_c", "N"),
    "plant.friction.F_s": Field("static level F_s", "N"),
    "plant.friction.sigma0": Field("bristle stiffness σ0", "N/m"),
    "plant.friction.sigma1": Field("bristle damping σ1", "N s/m"),
    "plant.friction.smooth_plant.sign": Field("plant sign"),
    "plant.friction.smooth_plant.a": Field("plant smoothing a", A_UNIT),
    "controller.kind": Field("controller"),
    "controller.order": Field("NOC order"),
    "controller.design.model": Field("design model"),
    "controller.design.smoothing.sign": Field("design sign smoothing"),
    "controller.design.smoothing.a": Field("smoothing a", A_UNIT),
    "controller.design.smoothing.eps": Field("smoothing ε", "m²/s²"),
    "controller.design.z_source": Field("z source"),
    "compensator.kind": Field("compensator"),
    "cart_mass_scale": Field("cart mass M: truth / design"),
    "pole_mass_scale": Field("pole mass m: truth / design"),
}

#: How category values read in a legend (kinds are acronyms).
_VALUE_NAMES = {"lqr": "LQR", "noc": "NOC", "aad": "AAD", "none": "none", "open_loop": "open loop"}


def _model_label(value) -> str | None:
    """A friction model's declared label (``lugre`` → ``LuGre``, ``gms`` → ``GMS``), None for an unknown name or
    the frictionless model (whose label reads "no" in "no friction", not as a value)."""
    from fricctl.errors import FricctlError
    from fricctl.physics.models import registry as models

    try:
        m = models.get(str(value))
    except (FricctlError, KeyError, ValueError):
        return None
    return None if m.frictionless else m.label


def field(key: str) -> Field:
    """The registry entry of a config field (a friction parameter not listed: its declared symbol and unit; another
    unknown one gets its last two dotted parts as its name)."""
    if key in FIELDS:
        return FIELDS[key]
    parts = str(key).split(".")
    if len(parts) == 3 and parts[:2] == ["plant", "friction"]:  # a friction parameter: its declaration's symbol, unit
        from fricctl.physics.models.params import PARAMS

        q = PARAMS.get(parts[2])
        if q is not None:
            return Field(f"friction {q.sym}", q.unit)
    return Field(" ".join(parts[-2:]).replace("_", " "))


def field_label(key: str) -> str:
    """"name [unit]" of a config field, for an axis."""
    return field(key).label


def value_text(value, key: str | None = None) -> str:
    """A category value as a legend shows it (``lqr`` → ``LQR``; numbers with 4 significant digits); the value of
    a friction-model field (``key`` ending in ``friction.model`` or ``friction_model``) by the model's label."""
    if isinstance(value, float):
        return f"{value:.4g}"
    if key is not None and str(key).endswith(("friction.model", "friction_model")):
        label = _model_label(value)
        if label:
            return label
    return _VALUE_NAMES.get(str(value), str(value))


def series_label(keys, values) -> str:
    """Legend text of one series: ``controller LQR, compensator AAD`` (field names, not dotted keys)."""
    return ", ".join(f"{field(k).name} {value_text(v, k)}" for k, v in zip(keys, values))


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


__all__ = ["Metric", "METRICS", "metric", "label", "header", "fmt", "number", "is_numeric_column", "Field", "FIELDS",
           "field", "field_label", "value_text", "series_label"]
