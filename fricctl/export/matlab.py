r"""The controller as a MATLAB ``.mat`` file (scipy.io.savemat, format 5).

Variables: ``K`` (1×n), ``P``, ``Q``, ``R``, ``A``, ``B``, ``closed_loop_eigenvalues``, the whole
polynomial as ``exponents`` (M×n) and ``coefficients`` (M×1) with ``degrees`` (M×1), the per-degree
terms in the struct ``u_terms.d1 … dN`` (fields ``exponents``, ``coefficients``), ``state_names``
and ``state_units`` (cell arrays), ``p_ref``, ``u_max`` (empty when there is no limit), the text
fields of the JSON export and the design summary as a struct. In MATLAB::

    c = load('controller.mat');
    u = sum(c.coefficients .* prod(x(:).' .^ double(c.exponents), 2));   % x = [p - p_ref, theta, v, omega]
    if ~isempty(c.u_max), u = min(max(u, -c.u_max), c.u_max); end
"""

from __future__ import annotations

import io

import numpy as np

from fricctl.export.controller import Controller
from fricctl.export.jsonfmt import describe


def _struct(d: dict) -> dict:
    """A dict made savemat-safe: None → empty, lists of str → cell arrays, nested dicts kept."""
    out = {}
    for k, v in d.items():
        if v is None:
            v = np.zeros((0, 0))
        elif isinstance(v, dict):
            v = _struct(v)
        elif isinstance(v, (list, tuple)) and v and all(isinstance(x, str) for x in v):
            v = np.array(v, dtype=object)
        elif isinstance(v, (list, tuple)) and any(x is None for x in v):
            v = np.array([np.nan if x is None else x for x in v], float)
        out[str(k)] = v
    return out


def to_mat(ctrl: Controller) -> bytes:
    """The .mat file's bytes."""
    import scipy.io

    E, c = ctrl.monomials()
    doc = describe(ctrl)
    data = {
        "K": ctrl.K, "P": ctrl.P, "Q": ctrl.Q, "R": ctrl.R, "A": ctrl.A, "B": ctrl.B,
        "closed_loop_eigenvalues": ctrl.eigenvalues.reshape(-1, 1),
        "exponents": E.astype(np.int32), "coefficients": c.reshape(-1, 1),
        "degrees": E.sum(axis=1).astype(np.int32).reshape(-1, 1),
        "u_terms": {f"d{d}": {"exponents": e.astype(np.int32), "coefficients": cc.reshape(-1, 1)}
                    for d, (e, cc) in sorted(ctrl.u_terms.items())},
        "state_names": np.array(ctrl.state_names, dtype=object),
        "state_units": np.array(ctrl.units, dtype=object),
        "p_ref": float(ctrl.p_ref),
        "u_max": np.zeros((0, 0)) if ctrl.u_max is None else float(ctrl.u_max),
        "kind": ctrl.kind, "order": int(ctrl.order),
        "law": doc["law"], "sign_convention": doc["sign_convention"], "sampling": doc["sampling"],
        "sample_rate_hz": np.zeros((0, 0)) if ctrl.sample_rate_hz is None else float(ctrl.sample_rate_hz),
        "design": _struct(doc["design"]),
        "source": _struct(doc["source"]),
    }
    if ctrl.V_terms:
        data["V_terms"] = {f"d{d}": {"exponents": e.astype(np.int32), "coefficients": cc.reshape(-1, 1)}
                           for d, (e, cc) in sorted(ctrl.V_terms.items())}
    buf = io.BytesIO()
    scipy.io.savemat(buf, data, format="5", long_field_names=True, do_compression=True, oned_as="row")
    return buf.getvalue()


__all__ = ["to_mat"]
