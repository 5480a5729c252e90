"""Metrics, statistics, the objective and the constraints of ``fricctl tune``, and the ranking.

A tune metric is a column of the sweep table (the benchmark's names, :mod:`fricctl.analysis.registry`),
by a short name or its registry key; every one is "smaller is better":

========================  ==========================  ======
name                      sweep column                unit
========================  ==========================  ======
lc_amplitude              lc_amplitude                m
sse                       |steady_state_error|        m
effort                    control_energy (∫u² dt)     N² s
V_peak                    peak_voltage                V
F_peak                    peak_force                  N
saturated                 saturated_fraction          –
max_p                     max_abs_position            m
ise_position              ise_position                m² s
fail_fraction             (per candidate)             –
========================  ==========================  ======

Statistics over a candidate's N samples: ``median``, ``p90``, ``worst`` (the largest), ``mean``. A sample
that **fails** — its run ended early (end stop ``hit_track_limit``, ``diverged``, a solver failure, a design
error) or the command was clipped on more than ``saturation_limit`` of the samples — counts as +∞ in every
metric's statistics (``failed="inf"``, the default: a failed run has no steady state to measure, so the p90
is finite only when fewer than 10 % of the samples fail), or is left out of them (``failed="exclude"``).

Objective ``METRIC:STAT`` (minimised; default ``lc_amplitude:p90``). Constraints ``METRIC:STAT<=VALUE`` or
``METRIC<=VALUE`` (the statistic defaults to ``worst``: a constraint holds for every sample), also ``>=``;
``fail_fraction<=0.05`` takes no statistic.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from fricctl.errors import UserError

#: tune name → (sweep column, unit, description)
METRICS = {
    "lc_amplitude": ("lc_amplitude", "m", "limit-cycle amplitude of p (half peak-to-peak over the tail)"),
    "sse": ("steady_state_error", "m", "|steady-state error| of p over the tail"),
    "effort": ("control_energy", "N² s", "∫u² dt"),
    "V_peak": ("peak_voltage", "V", "peak |motor voltage|"),
    "F_peak": ("peak_force", "N", "peak |applied force|"),
    "saturated": ("saturated_fraction", "", "share of samples with the command clipped"),
    "max_p": ("max_abs_position", "m", "largest |p|"),
    "ise_position": ("ise_position", "m² s", "∫(p_ref − p)² dt"),
}
ALIASES = {col: name for name, (col, _, _) in METRICS.items()}
ALIASES.update({"steady_state_error": "sse", "control_energy": "effort", "peak_voltage": "V_peak",
                "peak_force": "F_peak", "saturated_fraction": "saturated", "max_abs_position": "max_p"})
FAIL = "fail_fraction"
STATS = ("median", "p90", "worst", "mean")
#: The statistic of a constraint written without one.
CONSTRAINT_STAT = "worst"


def metric_name(text: str, where: str) -> str:
    from fricctl.experiment.config.suggest import did_you_mean

    t = text.strip()
    if t == FAIL or t in METRICS:
        return t
    if t in ALIASES:
        return ALIASES[t]
    known = [FAIL, *METRICS, *ALIASES]
    raise UserError(f"{where}: {t!r} is not a tune metric{did_you_mean(t, known)} (known: {FAIL}, "
                    f"{', '.join(METRICS)})")


def _stat(text: str, where: str) -> str:
    from fricctl.experiment.config.suggest import did_you_mean

    t = text.strip()
    if t not in STATS:
        raise UserError(f"{where}: {t!r} is not a statistic{did_you_mean(t, STATS)} ({', '.join(STATS)})")
    return t


@dataclass(frozen=True)
class Statistic:
    """A statistic of a metric over a candidate's samples (``lc_amplitude:p90``; the failure share alone)."""

    metric: str
    stat: str

    @property
    def column(self) -> str:
        return FAIL if self.metric == FAIL else f"{self.metric}:{self.stat}"


@dataclass(frozen=True)
class Objective(Statistic):
    """What the ranking minimises."""

    @property
    def text(self) -> str:
        return self.column


def parse_objective(text: str) -> Objective:
    where = f"--objective {text}"
    m, sep, s = text.partition(":")
    name = metric_name(m, where)
    if name == FAIL:
        if sep:
            raise UserError(f"{where}: fail_fraction takes no statistic")
        return Objective(FAIL, "")
    if not sep:
        raise UserError(f"{where}: expected METRIC:STAT (e.g. lc_amplitude:p90; STAT one of {', '.join(STATS)})")
    return Objective(name, _stat(s, where))


@dataclass(frozen=True)
class Constraint(Statistic):
    """A bound a candidate's statistic must keep (``V_peak:worst<=10``)."""

    op: str
    value: float

    @property
    def text(self) -> str:
        return f"{self.column}{self.op}{self.value:g}"

    def holds(self, v: float) -> bool:
        if v is None or (isinstance(v, float) and math.isnan(v)):
            return False
        return v <= self.value if self.op == "<=" else v >= self.value


_CON = re.compile(r"^\s*([^<>=]+?)\s*(<=|>=|<|>|=<|=>)\s*([^<>=]+?)\s*$")


def parse_constraint(text: str) -> Constraint:
    where = f"--constraint {text}"
    m = _CON.match(text)
    if not m:
        raise UserError(f"{where}: expected METRIC[:STAT]<=VALUE (e.g. V_peak<=10, lc_amplitude:p90<=0.005)")
    lhs, op, rhs = m.groups()
    op = {"<": "<=", "=<": "<=", ">": ">=", "=>": ">="}.get(op, op)
    name, sep, s = lhs.partition(":")
    name = metric_name(name, where)
    if name == FAIL:
        if sep:
            raise UserError(f"{where}: fail_fraction takes no statistic")
        stat = ""
    else:
        stat = _stat(s, where) if sep else CONSTRAINT_STAT
    try:
        value = float(rhs)
    except ValueError:
        raise UserError(f"{where}: {rhs!r} is not a number") from None
    if not math.isfinite(value):
        raise UserError(f"{where}: {rhs!r} is not a finite number")
    return Constraint(name, stat, op, value)


def failures(df, saturation_limit: float) -> dict:
    """Per row: failed (bool array) and its kind (end stop, diverged, saturation, other)."""
    status = np.asarray(df["status"].astype(str))
    sat = np.asarray(df["saturated_fraction"], float) if "saturated_fraction" in df else np.zeros(len(df))
    endstop = status == "hit_track_limit"
    diverged = np.isin(status, ["diverged", "nonfinite", "failed"])
    ended = status != "success"
    other = ended & ~endstop & ~diverged
    saturation = ~ended & (np.nan_to_num(sat, nan=0.0) > saturation_limit)
    return {"failed": ended | saturation, "endstop": endstop, "diverged": diverged, "saturation": saturation,
            "other": other}


def values(df, name: str) -> np.ndarray:
    col = METRICS[name][0]
    if col not in df:
        return np.full(len(df), np.nan)
    v = np.asarray(df[col], float)
    return np.abs(v) if name == "sse" else v


def statistic(v: np.ndarray, stat: str) -> float:
    """``stat`` of the values ``v`` (inf for a failed sample); NaN when there are none."""
    v = v[~np.isnan(v)]
    if v.size == 0:
        return math.nan
    if stat == "median":
        return float(np.median(v))
    if stat == "p90":
        # the 90th percentile with numpy's default (linear) interpolation; inf values at the top stay inf
        s = np.sort(v)
        pos = 0.9 * (s.size - 1)
        lo, hi = int(math.floor(pos)), int(math.ceil(pos))
        if not math.isfinite(s[hi]):
            return math.inf if pos > lo or not math.isfinite(s[lo]) else float(s[lo])
        return float(s[lo] + (s[hi] - s[lo]) * (pos - lo))
    if stat == "worst":
        return float(np.max(v))
    return float(np.mean(v))


def summarise(df_c, saturation_limit: float, failed: str = "inf") -> dict:
    """Every metric's statistics of one candidate's rows, its failure counts and ``fail_fraction``."""
    f = failures(df_c, saturation_limit)
    out = {"n": int(len(df_c)), FAIL: float(np.mean(f["failed"])) if len(df_c) else math.nan,
           "n_endstop": int(f["endstop"].sum()), "n_diverged": int(f["diverged"].sum()),
           "n_saturation": int(f["saturation"].sum()), "n_other": int(f["other"].sum())}
    for name in METRICS:
        v = values(df_c, name)
        if failed == "inf":
            v = np.where(f["failed"], np.inf, v)
        else:
            v = v[~f["failed"]]
        for s in STATS:
            out[f"{name}:{s}"] = statistic(v, s)
    return out


def rank(rows: list[dict], objective: Objective, constraints: list[Constraint]) -> list[int]:
    """Indices of ``rows`` best first: the candidates meeting every constraint by the objective, then the
    others by the number of constraints they break and the objective (NaN last)."""
    def key(i):
        r = rows[i]
        broken = sum(not c.holds(r.get(c.column, math.nan)) for c in constraints)
        v = r.get(objective.column, math.nan)
        v = math.inf if v is None or math.isnan(v) else v
        return (broken > 0, broken, math.isnan(r.get(objective.column, math.nan) or math.nan), v, i)
    return sorted(range(len(rows)), key=key)


def feasible(row: dict, constraints: list[Constraint]) -> list[str]:
    """The constraints ``row`` breaks (their text); empty: it meets them all."""
    return [c.text for c in constraints if not c.holds(row.get(c.column, math.nan))]


__all__ = ["METRICS", "STATS", "FAIL", "Objective", "Constraint", "parse_objective", "parse_constraint", "summarise",
           "rank", "feasible", "statistic", "failures", "metric_name"]
