r"""The controller as one JSON document (for any language), and the plain description the MAT file shares.

The document holds the law :math:`u = \mathrm{sat}(\sum_k c_k \prod_i x_{d,i}^{e_{ki}})` per degree,
the gains, the state order, names and units, the sign convention, ``p_ref``, ``u_max``, the sample
rate (``null``: fricctl's controllers are continuous-time) and the design model's summary. Floats
are written with Python's shortest round-trip repr, so a reader gets the stored float64 back exactly.
"""

from __future__ import annotations

import json

import numpy as np

from fricctl.export.controller import SIGN_CONVENTION, Controller
from fricctl.version import __version__

FORMAT = "fricctl-controller"
FORMAT_VERSION = 1


def _plain(v):
    """numpy → JSON-able Python (complex as {"real", "imag"} lists)."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        if np.iscomplexobj(v):
            return {"real": v.real.tolist(), "imag": v.imag.tolist()}
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, float) and not np.isfinite(v):
        return None if np.isnan(v) else ("inf" if v > 0 else "-inf")
    return v


def describe(ctrl: Controller) -> dict:
    """Everything a rig needs to apply the controller, as plain Python (lists, floats, str, None)."""
    x_def = ["p - p_ref" if s == "p" else s for s in ctrl.state_names]
    doc = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "exported_by": f"fricctl {__version__}",
        "source": ctrl.source,
        "controller": {"kind": ctrl.kind, "order": ctrl.order, "compensator": ctrl.compensator,
                       "compensator_exported": False},
        "law": "u = sat(sum_k c_k prod_i x[i]^e[k][i]), sat(u) = min(max(u, -u_max), u_max) if u_max is set",
        "sign_convention": SIGN_CONVENTION,
        "state": {"n": ctrl.n, "names": ctrl.state_names, "definition": x_def, "units": ctrl.units},
        "input": {"name": "u", "unit": "N", "description": "horizontal force on the cart, positive towards +p"},
        "p_ref": ctrl.p_ref,
        "p_ref_unit": "m",
        "u_max": ctrl.u_max,
        "u_max_unit": "N",
        "saturation": ("none" if ctrl.u_max is None else f"|u| <= {ctrl.u_max!r} N")
                      + (f" (the motor loop limits the voltage to |V| <= {ctrl.design['voltage_limit']:g} V)"
                         if "voltage_limit" in ctrl.design else ""),
        "sample_rate_hz": ctrl.sample_rate_hz,
        "sampling": ctrl.sampling,
        "gains": {"K": ctrl.K[0], "K_unit": [_gain_unit(u) for u in ctrl.units]},
        "P": ctrl.P, "Q": ctrl.Q, "R": ctrl.R, "A": ctrl.A, "B": ctrl.B,
        "closed_loop_eigenvalues": ctrl.eigenvalues,
        "polynomial": [{"degree": d, "exponents": e, "coefficients": c} for d, (e, c) in sorted(ctrl.u_terms.items())],
        "value_function": [{"degree": d, "exponents": e, "coefficients": c} for d, (e, c) in sorted(ctrl.V_terms.items())],
        "design": ctrl.design,
    }
    return _plain(doc)


def to_json(ctrl: Controller) -> bytes:
    """The JSON document (UTF-8, indented, newline-terminated)."""
    return (json.dumps(describe(ctrl), indent=1, ensure_ascii=False, allow_nan=False) + "\n").encode()


__all__ = ["FORMAT", "FORMAT_VERSION", "describe", "to_json"]


def _gain_unit(state_unit: str) -> str:
    """Unit of the gain on a state of unit ``state_unit``: N per that unit, written without a
    double slash (N/(m/s) is N·s/m)."""
    if not state_unit:
        return "N"
    num, _, den = state_unit.partition("/")
    return f"N·{den}/{num}" if den else f"N/{num}"

