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
from fricctl.export.controller import Controller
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


def load_controller(result: str | Path) -> Controller:
    """The state-feedback controller stored in a run file (ResultFileError / UserError otherwise)."""
    from fricctl.io.runfile import file_kind, read_run

    if file_kind(result) != "run":
        raise UserError(f"{result}: is a sweep result; export takes the result of one run (`fricctl run`)")
    return Controller.from_run(read_run(result))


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


def export(result: str | Path, fmt: str, output: str | Path | None = None, force: bool = False) -> Path:
    """Write the controller of run file ``result`` as ``fmt`` to ``output`` (default: next to it).

    The input is checked first, and the file is renamed into place only when complete, so a bad
    input or a failed write leaves nothing behind.
    """
    if fmt not in FORMATS:
        raise UserError(f"--format {fmt}: unknown format (expected one of {', '.join(FORMATS)})")
    ctrl = load_controller(result)
    return write(ctrl, fmt, output if output is not None else default_output(result, fmt), result, force)


__all__ = [
    "FORMATS",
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
