r"""Software-in-the-loop check of the C export: the compiled header closes the sampled loop.

:func:`verify` compiles the C header of a run (:mod:`fricctl.export.c99`) with the system compiler
into a shared library (:mod:`fricctl.export.ccompile`), loads it with :mod:`ctypes` and runs the
run's sampled-data loop (:func:`fricctl.sim.sampled.driver.simulate_sampled`, scipy engine, the
rig's sample rate, the run's horizon) twice:

* **reference**: the Python sampled controller (``DiscreteController.law`` and the compensator
  blocks), with the run's stored gains / NOC coefficients;
* **C**: the same loop — plant, sensors, motor, saturation, delay, hold unchanged — with the control
  computation replaced (the ``discrete`` seam of the driver) by one call per sample of
  ``fricctl_policy(x)`` or, with a compensator, ``fricctl_control(&s, x)``, its state ``s`` owned by C.

The report is, per state i of the saved trajectory,

.. math:: \delta_i = \max_t |x^{C}_i(t) - x^{py}_i(t)| \,/\, s_i, \qquad s_i = \max_t |x^{py}_i(t)|

(:math:`s_i = 1` for a state that stays 0), and the check passes when :math:`\max_i \delta_i \le`
:data:`TOLERANCE` = 1e-9 and both runs end alike. Without a C compiler the status is
``skipped`` — never a pass. docs/export.md § Verify in the loop.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from fricctl.errors import UserError
from fricctl.export.ccompile import FLAGS, SKIP_REASON, build_shared, find_compiler

#: Largest trajectory difference, relative to each state's scale, that passes.
TOLERANCE = 1e-9

#: The report's ``format`` (its first key; ``fricctl export`` replaces its own earlier report).
REPORT_FORMAT = "fricctl-sil-report"

#: Exports the header's static functions for ctypes (the header is ``controller.h`` next to it).
SHIM = r"""#include "controller.h"
int fricctl_sil_n_states(void) { return FRICCTL_N_STATES; }
double fricctl_sil_policy(const double *x) { return fricctl_policy(x); }
#ifdef FRICCTL_COMPENSATOR_N_STATES
int fricctl_sil_comp_n(void) { return FRICCTL_COMPENSATOR_N_STATES; }
int fricctl_sil_comp_size(void) { return (int)sizeof(fricctl_compensator_state); }
void fricctl_sil_comp_init(void *s) { fricctl_compensator_init((fricctl_compensator_state *)s); }
double fricctl_sil_control(void *s, const double *x) { return fricctl_control((fricctl_compensator_state *)s, x); }
void fricctl_sil_comp_read(const void *s, double *out)
{
    int i;
    for (i = 0; i < FRICCTL_COMPENSATOR_N_STATES; ++i) {
        out[i] = ((const fricctl_compensator_state *)s)->x[i];
    }
}
#else
int fricctl_sil_comp_n(void) { return 0; }
#endif
"""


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
    states: list = field(default_factory=list)  # {name, unit, scale, max_abs, max_rel}
    max_rel: float | None = None
    command: dict = field(default_factory=dict)  # max |Δ| of the applied command (N, or V with a motor)
    runs: dict = field(default_factory=dict)  # status of the reference and the C run
    reference_vs_stored: float | None = None  # max |Δx| of the Python re-run against the run file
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
                 f"  {'state':<12} {'unit':<6} {'scale':>11} {'max |dx|':>11} {'relative':>11}  vs {self.tolerance:g}"]
        for s in self.states:
            rel = np.inf if s["max_rel"] is None else s["max_rel"]
            ok = "ok" if rel <= self.tolerance else "FAIL"
            lines.append(f"  {s['name']:<12} {s['unit']:<6} {s['scale']:>11.4g} {_g(s['max_abs']):>11} "
                         f"{_g(s['max_rel']):>11}  {ok}")
        if self.command:
            lines.append(f"  command: max |du| = {_g(self.command['max_abs'])} {self.command['unit']}")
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


def _stub_policy(ctrl):
    """The stored NOC polynomial in the shape :func:`fricctl.control.law.monomial_table` reads."""
    if ctrl.kind != "noc":
        return None
    return SimpleNamespace(u_terms={d: SimpleNamespace(exponents=e, coeffs=np.asarray(c, float)[:, None])
                                    for d, (e, c) in sorted(ctrl.u_terms.items())})


def _problem(cfg, ctrl):
    """The run's sampled loop with the Python controller of the stored gains / coefficients."""
    from fricctl.control.feedback import StateFeedback
    from fricctl.experiment.build import build_problem
    from fricctl.experiment.compensate import build_blocks

    block = StateFeedback(K=np.asarray(ctrl.K, float)[0], n_design=ctrl.n, policy=_stub_policy(ctrl), z_source=None,
                          friction=cfg.plant.friction.to_params(), observer_gain=0.0, p_ref=cfg.metrics.p_ref,
                          label=ctrl.kind)
    info = SimpleNamespace(design_model=SimpleNamespace(kind=ctrl.design.get("model")), arrays=dict(ctrl.attrs))
    return build_problem(cfg, block, build_blocks(cfg, block, info))


#: ``encoders`` of :func:`verify`.
ENCODERS = ("exact", "run")


def _sensor_side(encoders: str):
    """The encoders of the check: ``exact`` sets the quantum q of y = q round(x/q) to 0 (everything else of
    the sensors, the velocity estimator's gains included, stays the run's); ``run`` keeps them."""

    def wrap(sensors):
        if encoders == "exact":
            sensors.q = np.zeros_like(sensors.q)
        return sensors

    return wrap


def _python_side(encoders: str):
    """The driver's ``discrete`` hook of the reference: the Python blocks, the check's encoders."""
    sens = _sensor_side(encoders)
    return lambda ctrl, comps, sensors: (ctrl, comps, sens(sensors))


def _c_side(lib, nd: int, n_comp: int, encoders: str):
    """The driver's ``discrete`` hook: the control computation by the compiled library (one row)."""
    xbuf = (ctypes.c_double * nd)()
    sbuf = None
    if n_comp:
        sbuf = ctypes.create_string_buffer(lib.fricctl_sil_comp_size())
        lib.fricctl_sil_comp_init(sbuf)
        out = (ctypes.c_double * n_comp)()

    sens = _sensor_side(encoders)

    def wrap(ctrl, comps, sensors):
        if ctrl.B != 1:
            raise ValueError("the SIL hook runs one row")
        p_ref = ctrl.p_ref

        def law(xhat, xp):
            # x_d = [p̂ − p_ref, θ̂, v̂, ω̂], built as DiscreteController.law builds it
            xbuf[0] = float(xhat[0, 0] - p_ref[0])
            for i in range(1, 4):
                xbuf[i] = float(xhat[0, i])
            u = lib.fricctl_sil_control(sbuf, xbuf) if n_comp else lib.fricctl_sil_policy(xbuf)
            return np.array([u])

        ctrl.law = law
        if n_comp:  # fricctl_control already holds u_s,k and steps the state: the Python blocks go quiet
            comps.output = lambda t, xhat: np.zeros(1)
            comps.advance = lambda *a, **k: None

            def state():
                lib.fricctl_sil_comp_read(sbuf, out)
                return np.array([out[:]], float)

            comps.state = state
        return ctrl, comps, sens(sensors)

    return wrap


def _load(lib_path: Path):
    lib = ctypes.CDLL(str(lib_path))
    lib.fricctl_sil_policy.restype = ctypes.c_double
    lib.fricctl_sil_policy.argtypes = [ctypes.POINTER(ctypes.c_double)]
    lib.fricctl_sil_n_states.restype = ctypes.c_int
    lib.fricctl_sil_comp_n.restype = ctypes.c_int
    if lib.fricctl_sil_comp_n():
        lib.fricctl_sil_comp_size.restype = ctypes.c_int
        lib.fricctl_sil_control.restype = ctypes.c_double
        lib.fricctl_sil_control.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double)]
        lib.fricctl_sil_comp_init.argtypes = [ctypes.c_void_p]
        lib.fricctl_sil_comp_read.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double)]
    return lib


def _check_supported(ctrl, cfg, source) -> None:
    if ctrl.compensator != "none" and ctrl.compensator_c is None:
        raise UserError(f"{source}: verify: the run's compensator '{ctrl.compensator}' has no C export (only "
                        f"lugre_observer has): the C loop would not be the run's")
    if ctrl.n != 4:
        raise UserError(f"{source}: verify: a design with {ctrl.n} states (the ẑ observer of an augmented LuGre "
                        f"design) is not in the C export; verify takes 4-state designs")
    if not cfg.rig.sampled:
        raise UserError(f"{source}: verify closes the loop at the rig's sample rate, and this run is continuous-time "
                        f"(no rig.sampling.rate_hz): run it with a rig (e.g. rig.preset: quanser_ip02) first")


def _compare(ref, cr, names, units):
    """Per-state max |Δx| and max |Δx|/scale over the save grid (NaN-safe: a shorter run is a failure)."""
    states = []
    same = ref.x.shape == cr.x.shape  # the last row of a stopped run is its stop time's state: compared too
    for i, name in enumerate(names):
        a = ref.x[:, i]
        scale = float(np.nanmax(np.abs(a))) if a.size else 0.0
        scale = scale if scale > 0 and np.isfinite(scale) else 1.0
        if same:
            d = np.abs(cr.x[:, i] - a)
            mx = float(np.max(d)) if np.all(np.isfinite(d)) else float("inf")
        else:
            mx = float("inf")
        states.append({"name": name, "unit": units.get(name, ""), "scale": scale, "max_abs": mx, "max_rel": mx / scale})
    return states, same


def verify(result: str | Path, header: str | Path | bytes | None = None, cc: str | os.PathLike | None = None,
           encoders: str = "exact") -> SilReport:
    """Close the run's sampled loop with its compiled C export and compare with the Python controller.

    Parameters
    ----------
    result : path
        Run file (``fricctl run``) of an lqr or noc controller on a sampled rig (``rig.sampling.rate_hz``).
    header : path or bytes, optional
        The C header to check (default: the export of ``result``, :func:`fricctl.export.c99.to_c_header`).
    cc : str, optional
        The compiler (path or name); default ``$CC``, then cc, gcc, clang on PATH.
    encoders : {"exact", "run"}
        ``exact`` (default): both runs read unquantised encoders (the run's noise, estimator and
        everything else kept). A quantised loop does not see a difference below one count, so a
        round-off difference of the commands (1 ulp: the C's repeated products against numpy's
        powers) grows there at the pendulum's open-loop rate, about :math:`e^{5.5 t}`, and the
        check would measure that rather than the code. ``run``: the run's encoders (a pass then
        needs bit-identical commands; the reference is then also compared with the run file).

    Returns
    -------
    SilReport
        ``status`` ``pass`` / ``fail``, or ``skipped`` (no compiler found) with the reason.

    Raises
    ------
    UserError
        Not a run file, an unsupported run, a named compiler that does not exist, a compile error
        (the compiler's first error line).
    """
    from fricctl.api.config import as_config
    from fricctl.export.c99 import to_c_header
    from fricctl.export.controller import STATE_UNITS, load_controller
    from fricctl.io.runfile import read_run
    from fricctl.sim.sampled.driver import simulate_sampled

    t0 = time.perf_counter()
    if encoders not in ENCODERS:
        raise UserError(f"verify: encoders {encoders!r}: expected one of {', '.join(ENCODERS)}")
    ctrl = load_controller(result)
    if header is None:
        data = to_c_header(ctrl)
    elif isinstance(header, bytes):
        data = header
    else:
        try:
            data = Path(header).read_bytes()
        except OSError as exc:
            raise UserError(f"{header}: cannot read the header ({exc.strerror or exc})") from None
    cfg, _ = as_config(read_run(result).config)
    _check_supported(ctrl, cfg, result)
    comp = ctrl.compensator_c.kind if ctrl.compensator_c is not None else "none"
    rep = SilReport(status="skipped", reason=SKIP_REASON, result=str(result), controller=f"{ctrl.kind} order {ctrl.order}",
                    compensator=comp, header_sha256=hashlib.sha256(data).hexdigest(),
                    sample_rate_hz=float(cfg.rig.sampling.rate_hz), horizon_s=float(cfg.simulation.t_final),
                    load_average=[round(v, 2) for v in os.getloadavg()], encoders=encoders,
                    quantisation=[float(cfg.rig.sensors.resolution_p or 0.0), float(cfg.rig.sensors.resolution_theta or 0.0)])
    compiler = find_compiler(cc)
    if compiler is None:
        return rep
    rep.compiler = {"path": compiler.path, "version": compiler.version, "flags": [*FLAGS, "-lm"],
                    "found_by": compiler.source}
    problem = _problem(cfg, ctrl)
    with tempfile.TemporaryDirectory(prefix="fricctl-sil-") as tmp:
        lib = _load(build_shared(compiler, data, SHIM, Path(tmp)))
        if lib.fricctl_sil_n_states() != ctrl.n:
            raise UserError(f"verify: the header has {lib.fricctl_sil_n_states()} states, the run's controller {ctrl.n}")
        n_comp = lib.fricctl_sil_comp_n()
        if n_comp != (ctrl.compensator_c.n_states if ctrl.compensator_c is not None else 0):
            raise UserError("verify: the header's compensator is not the run's")
        ref = simulate_sampled(problem, engine="scipy", discrete=_python_side(encoders))
        cr = simulate_sampled(problem, engine="scipy", discrete=_c_side(lib, ctrl.n, n_comp, encoders))
    names = list(ref.names)
    units = {**STATE_UNITS, **{n: "m" for n in names if n.endswith("zhat")}}  # a bristle estimate is a deflection
    rep.states, same = _compare(ref, cr, names, units)
    rep.max_rel = max(s["max_rel"] for s in rep.states)
    rep.n_samples = int(ref.sampled["t"].size)
    rep.runs = {"python": f"{ref.status.value}: {ref.message}", "c": f"{cr.status.value}: {cr.message}"}
    a_ref, a_c = ref.sampled["applied"], cr.sampled["applied"]
    rep.command = {"max_abs": float(np.max(np.abs(a_c - a_ref))) if a_ref.shape == a_c.shape else float("inf"),
                   "unit": "V" if ref.sampled.get("voltage") else "N"}
    rf = read_run(result)
    if (encoders == "run" or not any(rep.quantisation)) and rf.state.shape == ref.x.shape:
        rep.reference_vs_stored = float(np.nanmax(np.abs(rf.state - ref.x))) if ref.x.size else 0.0
    reasons = []
    if same and ref.t.size:
        rep.runs["max_dt_s"] = float(np.max(np.abs(cr.t - ref.t)))  # only a stopped run's end time can move
    if not same or ref.status is not cr.status:
        reasons.append(f"the runs differ in length or end ({rep.runs['python']} vs {rep.runs['c']})")
    if rep.max_rel > TOLERANCE:
        worst = max(rep.states, key=lambda s: s["max_rel"])
        reasons.append(f"worst state {worst['name']}")
        scale = float(np.max(np.abs(a_ref))) if a_ref.size else 0.0
        if encoders == "run" and any(rep.quantisation) and rep.command["max_abs"] <= 1e-12 * max(scale, 1e-300):
            reasons.append(f"the commands differ by {rep.command['max_abs']:.3g} {rep.command['unit']} at most (round-off), "
                           f"grown below one encoder count; --verify-encoders exact checks the code")
    rep.status = "fail" if reasons else "pass"
    rep.reason = "; ".join(reasons)
    rep.wall_time_s = round(time.perf_counter() - t0, 3)
    return rep


__all__ = ["ENCODERS", "SHIM", "TOLERANCE", "SilReport", "report_path", "verify"]
