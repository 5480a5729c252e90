r"""The report of a software-in-the-loop check (:func:`fricctl.export.sil.verify`): data, table, JSON.

Stored next to the header (``controller.h`` → ``controller.sil.json``), strict JSON beginning with
``"format": "fricctl-sil-report"`` (so ``fricctl export`` replaces only its own earlier report).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from fricctl.errors import UserError

#: Largest trajectory difference, relative to each state's scale, that passes.
TOLERANCE = 1e-9

#: The report's ``format`` (its first key; ``fricctl export`` replaces its own earlier report).
REPORT_FORMAT = "fricctl-sil-report"

@dataclass
class SilReport:
    """The outcome of :func:`verify` (``status``: ``pass``, ``fail`` or ``skipped``), as stored in JSON."""

    status: str
    reason: str
    result: str
    controller: str
    compensator: str
    tolerance: float = TOLERANCE
    compiler: dict = field(default_factory=dict)
    sample_rate_hz: float | None = None
    horizon_s: float | None = None
    n_samples: int = 0
    engine: str = "scipy"
    encoders: str = "exact"  # exact: quantisation removed for the check; run: the run's
    quantisation: list = field(default_factory=list)  # the run's [q_p (m), q_theta (rad)] (0: none)
    states: list = field(default_factory=list)  # {name, unit, scale, max_abs, max_rel, t_exceed}
    max_rel: float | None = None
    command: dict = field(default_factory=dict)  # max |Δ| of the applied command (N, or V with a motor)
    runs: dict = field(default_factory=dict)  # status of the reference and the C run
    reference_vs_stored: float | None = None  # max |Δx| of the Python re-run against the run file
    floor: dict = field(default_factory=dict)  # the 1-ulp Python run against the reference (verify(floor=True))
    header_sha256: str = ""
    wall_time_s: float = 0.0
    load_average: list = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return self.status == "pass"

    def to_json(self) -> bytes:
        """Strict JSON (a difference that is not finite — a run that stopped early — is ``null``)."""
        return (json.dumps({"format": REPORT_FORMAT, **_finite(asdict(self))}, indent=2, allow_nan=False)
                + "\n").encode()

    @classmethod
    def load(cls, path: str | Path) -> SilReport:
        """A report written by :meth:`write`."""
        doc = json.loads(Path(path).read_text())
        if doc.pop("format", None) != REPORT_FORMAT:
            raise UserError(f"{path}: not a fricctl verify report")
        return cls(**doc)

    def write(self, path: str | Path) -> Path:
        """Write the JSON report atomically (temporary file, then renamed)."""
        from fricctl.io.atomic import atomic_write_bytes

        try:
            return atomic_write_bytes(Path(path), self.to_json())
        except OSError as exc:
            raise UserError(f"{path}: cannot write the verify report ({exc.strerror or exc})") from None

    def _encoders_text(self) -> str:
        q = self.quantisation or [0.0, 0.0]
        run = f"the run's: q_p = {q[0]:.4g} m, q_theta = {q[1]:.4g} rad" if any(q) else "the run's: unquantised"
        if self.encoders == "run" or not any(q):
            return f"as run ({run})"
        return f"unquantised for the check ({run}; --verify-encoders run keeps them)"

    def table(self) -> str:
        """The report as a few lines of text (a table of the states)."""
        if self.status == "skipped":
            return f"SIL verify skipped: {self.reason}"
        c = self.compiler
        lines = [f"SIL verify of {self.controller}{'' if self.compensator == 'none' else ' + ' + self.compensator}: "
                 f"{self.sample_rate_hz:g} Hz, horizon {self.horizon_s:g} s ({self.n_samples} samples), "
                 f"engine {self.engine}",
                 f"compiler {c.get('path')} ({c.get('version')}), flags {' '.join(c.get('flags', []))}",
                 f"encoders {self._encoders_text()}",
                 f"  {'state':<12} {'unit':<6} {'scale':>11} {'max |dx|':>11} {'relative':>11}  vs {self.tolerance:g}"
                 f"  {'first over':>10}"]
        for s in self.states:
            rel = np.inf if s["max_rel"] is None else s["max_rel"]
            ok = "ok" if rel <= self.tolerance else "FAIL"
            t_over = s.get("t_exceed")
            row = (f"  {s['name']:<12} {s['unit']:<6} {s['scale']:>11.4g} {_g(s['max_abs']):>11} "
                   f"{_g(s['max_rel']):>11}  {ok:<4}" + ("" if t_over is None else f"  {t_over:>8.4g} s"))
            lines.append(row.rstrip())
        if self.command:
            lines.append(f"  command: max |du| = {_g(self.command['max_abs'])} {self.command['unit']}")
        if self.floor:
            t_f = self.floor.get("t_exceed")
            lines.append(f"  round-off floor (the Python loop, every command +1 ulp): max relative "
                         f"{_g(self.floor['max_rel'])}" + ("" if t_f is None else f", over {self.tolerance:g} from t = {t_f:.4g} s"))
        verdict = "PASS" if self.passed else "FAIL"
        rel = "n/a" if self.max_rel is None and not self.states else _g(self.max_rel)
        lines.append(f"{verdict}: max relative trajectory difference {rel} (tolerance {self.tolerance:g})"
                     + ("" if self.passed and not self.reason else f"; {self.reason}"))
        return "\n".join(lines)


def _g(v) -> str:
    return "inf" if v is None or not np.isfinite(v) else f"{v:.3g}"


def _finite(obj):
    """``obj`` with every non-finite float replaced by None (JSON null)."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def report_path(header: str | Path) -> Path:
    """Where the report of ``header`` is stored: ``controller.h`` → ``controller.sil.json``."""
    return Path(header).with_suffix(".sil.json")


__all__ = ["REPORT_FORMAT", "TOLERANCE", "SilReport", "report_path"]
