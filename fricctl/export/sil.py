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
``skipped`` — never a pass. By default both loops read unquantised encoders (``encoders``); with
``floor`` a third run, the Python loop with every command moved by one ulp, measures how much the
loop itself amplifies round-off. docs/export.md § Verify in the loop.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from fricctl.errors import UserError
from fricctl.export.ccompile import FLAGS, SKIP_REASON, build_shared, find_compiler
from fricctl.export.silreport import TOLERANCE, SilReport, report_path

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


def _python_side(encoders: str, ulp: bool = False):
    """The driver's ``discrete`` hook of the reference: the Python blocks, the check's encoders.
    ``ulp``: every command of the law moved up by one unit in the last place (the round-off floor)."""
    sens = _sensor_side(encoders)

    def wrap(ctrl, comps, sensors):
        if ulp:
            law = ctrl.law
            ctrl.law = lambda xhat, xp: np.nextafter(law(xhat, xp), np.inf)  # u_k → u_k (1 + ~2^-52)
        return ctrl, comps, sens(sensors)

    return wrap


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
    """Per-state max |Δx|, max |Δx|/scale and the first t where |Δx|/scale > TOLERANCE, over the save grid
    (a shorter run is a failure)."""
    states = []
    same = ref.x.shape == cr.x.shape  # the last row of a stopped run is its stop time's state: compared too
    for i, name in enumerate(names):
        a = ref.x[:, i]
        scale = float(np.nanmax(np.abs(a))) if a.size else 0.0
        scale = scale if scale > 0 and np.isfinite(scale) else 1.0
        t_over = None
        if same:
            d = np.abs(cr.x[:, i] - a)
            mx = float(np.max(d)) if np.all(np.isfinite(d)) else float("inf")
            over = np.flatnonzero(~(d / scale <= TOLERANCE))
            t_over = float(ref.t[over[0]]) if over.size else None
        else:
            mx = float("inf")
        states.append({"name": name, "unit": units.get(name, ""), "scale": scale, "max_abs": mx, "max_rel": mx / scale,
                       "t_exceed": t_over})
    return states, same


def verify(result: str | Path, header: str | Path | bytes | None = None, cc: str | os.PathLike | None = None,
           encoders: str = "exact", floor: bool = False) -> SilReport:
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
    floor : bool
        Also run the Python loop with every command moved by one ulp and report its difference to
        the reference the same way (``SilReport.floor``): the loop's own round-off floor. A loop that
        amplifies round-off (stick-slip over a long horizon, a quantised loop) has a floor above the
        tolerance, and then no C code short of bit-identical commands can pass; the check still fails.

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
    fl = simulate_sampled(problem, engine="scipy", discrete=_python_side(encoders, ulp=True)) if floor else None
    names = list(ref.names)
    units = {**STATE_UNITS, **{n: "m" for n in names if n.endswith("zhat")}}  # a bristle estimate is a deflection
    rep.states, same = _compare(ref, cr, names, units)
    rep.max_rel = max(s["max_rel"] for s in rep.states)
    if fl is not None:
        fs, _ = _compare(ref, fl, names, units)
        over = [s["t_exceed"] for s in fs if s["t_exceed"] is not None]
        rep.floor = {"max_rel": max(s["max_rel"] for s in fs), "t_exceed": min(over) if over else None,
                     "states": {s["name"]: s["max_rel"] for s in fs}}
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
        if rep.floor and rep.floor["max_rel"] > TOLERANCE:
            reasons.append(f"the loop itself amplifies round-off (its 1-ulp floor: {rep.floor['max_rel']:.3g})")
        if encoders == "run" and any(rep.quantisation) and rep.command["max_abs"] <= 1e-12 * max(scale, 1e-300):
            reasons.append(f"the commands differ by {rep.command['max_abs']:.3g} {rep.command['unit']} at most (round-off), "
                           f"grown below one encoder count; --verify-encoders exact checks the code")
    rep.status = "fail" if reasons else "pass"
    rep.reason = "; ".join(reasons)
    rep.wall_time_s = round(time.perf_counter() - t0, 3)
    return rep


__all__ = ["ENCODERS", "SHIM", "TOLERANCE", "SilReport", "report_path", "verify"]  # the report: .silreport
