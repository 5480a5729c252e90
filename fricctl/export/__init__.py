r"""Take a designed controller to a rig: JSON (any language), a C99 header, a MATLAB .mat file.

Every format holds the same law, on the design state :math:`x_d = [p - p_{ref}, \theta, v, \omega\ (, \hat z)]`:

.. math:: u = \mathrm{sat}\Big(\sum_k c_k \prod_i x_{d,i}^{e_{ki}}\Big), \qquad |u| \le u_{max},

with its gains (:math:`u = K x_d`, :math:`K = -R^{-1}B^TP`), the state order, names and units,
``p_ref``, ``u_max``, the sample rate (none: fricctl's controllers are continuous-time) and the
design model's summary. See docs/export.md.

>>> from fricctl.export import export
>>> export("results/fig1_noc.h5", "c", "controller.h")        # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path

from fricctl.errors import UserError
from fricctl.export.c99 import to_c_header
from fricctl.export.controller import Controller, load_controller
from fricctl.export.jsonfmt import describe, to_json
from fricctl.export.matlab import to_mat

#: format → (writer, file suffix)
FORMATS = {"json": (to_json, ".json"), "c": (to_c_header, ".h"), "mat": (to_mat, ".mat")}


def render(ctrl: Controller, fmt: str) -> bytes:
    """The bytes of ``ctrl`` in format ``fmt`` (``json``, ``c`` or ``mat``)."""
    if fmt not in FORMATS:
        raise UserError(f"--format {fmt}: unknown format (expected one of {', '.join(FORMATS)})")
    return FORMATS[fmt][0](ctrl)


def default_output(result: str | Path, fmt: str) -> Path:
    """``RESULT`` with the format's suffix (``results/x.h5`` → ``results/x.h``)."""
    return Path(result).with_suffix(FORMATS[fmt][1])


def write(ctrl: Controller, fmt: str, out: str | Path, source: str | Path, force: bool = False) -> Path:
    """Write ``ctrl`` as ``fmt`` to ``out`` atomically (``source``, the run file, is never overwritten; an
    existing file that is not an earlier export only with ``force``)."""
    from fricctl.io.atomic import atomic_write_bytes
    from fricctl.io.overwrite import check_replace_file
    from fricctl.io.paths import check_output

    data = render(ctrl, fmt)
    out = Path(out)
    check_output(out, source, what="result file")
    check_replace_file(out, "export", f"an exported controller ({fmt})", force)
    try:
        return atomic_write_bytes(out, data)
    except OSError as exc:
        raise UserError(f"{out}: cannot write ({exc.strerror or exc}); nothing was written") from None


def export(result: str | Path, fmt: str, output: str | Path | None = None, force: bool = False,
           verify: bool = False, cc: str | None = None, encoders: str = "exact") -> Path:
    """Write the controller of run file ``result`` as ``fmt`` to ``output`` (default: next to it).

    The input is checked first, and the file is renamed into place only when complete, so a bad
    input or a failed write leaves nothing behind. ``verify=True`` (``fmt="c"`` only) first runs
    :func:`fricctl.export.sil.verify` on the header (``cc``: the compiler) and stores its report next
    to it (``controller.h`` → ``controller.sil.json``, :meth:`~fricctl.export.sil.SilReport.load`;
    ``encoders``: ``exact`` or ``run``, see :func:`~fricctl.export.sil.verify`);
    a failed check raises :class:`VerifyFailed` after writing both, a skipped one (no compiler)
    warns with the reason.
    """
    if fmt not in FORMATS:
        raise UserError(f"--format {fmt}: unknown format (expected one of {', '.join(FORMATS)})")
    ctrl = load_controller(result)
    out = output if output is not None else default_output(result, fmt)
    if not verify:
        return write(ctrl, fmt, out, result, force)
    return write_verified(ctrl, out, result, force, cc, encoders=encoders)


def verify_and_write(ctrl: Controller, out, source, force: bool = False, cc=None, result=None, encoders="exact",
                     floor: bool = False):
    """(header path, SilReport, report path): the check first — a missing named compiler or a compile
    error raises and writes nothing — then the header and the report, whatever the outcome."""
    from fricctl.export.sil import report_path
    from fricctl.export.sil import verify as sil_verify
    from fricctl.io.overwrite import check_replace_file

    check_replace_file(report_path(out), "export", "a verify report", force)
    rep = sil_verify(result if result is not None else source, header=render(ctrl, "c"), cc=cc, encoders=encoders,
                     floor=floor)
    path = write(ctrl, "c", out, source, force)
    return path, rep, rep.write(report_path(path))


class VerifyFailed(UserError):
    """The software-in-the-loop check of a C export ran and failed (``report``: the SilReport)."""

    def __init__(self, message: str, report):
        super().__init__(message)
        self.report = report


def write_verified(ctrl: Controller, out: str | Path, source: str | Path, force: bool = False, cc=None,
                   result: str | Path | None = None, encoders: str = "exact") -> Path:
    """The C header of ``ctrl`` checked in the loop (:func:`fricctl.export.sil.verify` on run file
    ``result``, default ``source``), then written with its report (see :func:`export`)."""
    import warnings

    path, rep, rpath = verify_and_write(ctrl, out, source, force, cc, result, encoders)
    if rep.status == "skipped":
        warnings.warn(f"{path}: SIL verify skipped: {rep.reason}", RuntimeWarning, stacklevel=3)
    elif rep.status == "fail":
        raise VerifyFailed(f"{path}: SIL verify FAILED: max relative trajectory difference {rep.max_rel:.3g} > "
                           f"{rep.tolerance:g} ({rep.reason}); report {rpath}", rep)
    return path


__all__ = [
    "FORMATS",
    "VerifyFailed",
    "verify_and_write",
    "write_verified",
    "Controller",
    "default_output",
    "describe",
    "export",
    "load_controller",
    "render",
    "to_c_header",
    "to_json",
    "to_mat",
    "write",
]
