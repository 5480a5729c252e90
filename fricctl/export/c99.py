r"""The controller as a self-contained C99 header: ``static const`` tables and one ``fricctl_policy``.

.. code-block:: c

    #include "controller.h"
    double x[FRICCTL_N_STATES] = {p - fricctl_p_ref, theta, v, omega};
    double u = fricctl_policy(x);   /* N, saturated to |u| <= u_max when the run had a u_max */

``fricctl_policy`` evaluates :math:`u = \mathrm{sat}(\sum_k c_k \prod_i x_i^{e_{ki}})` term by term
(powers by repeated multiplication, no libm), the same law as
:meth:`fricctl.export.controller.Controller.policy`. Every number is written with 17 significant
digits, which a C compiler reads back to the same float64.
"""

from __future__ import annotations

import re

import numpy as np

from fricctl.errors import UserError
from fricctl.export.compensator import c_section
from fricctl.export.controller import SAMPLING, SIGN_CONVENTION, Controller
from fricctl.version import __version__


def _num(v: float) -> str:
    if not np.isfinite(v):
        raise UserError(f"cannot export a non-finite coefficient ({v}) to C")
    return f"{float(v):.17g}"


def _rows(values, per_line: int = 4, indent: str = "    ") -> str:
    items = [v if isinstance(v, str) else _num(v) for v in values]
    lines = [", ".join(items[i:i + per_line]) for i in range(0, len(items), per_line)]
    return (",\n" + indent).join(lines)


def _comment(text: str) -> str:
    """Text safe inside a C block comment."""
    return re.sub(r"\*/", "* /", str(text))


def to_c_header(ctrl: Controller) -> bytes:
    """The header text (UTF-8; ASCII except in comments)."""
    E, c = ctrl.monomials()
    n, M = ctrl.n, len(c)
    x_def = ", ".join("p - p_ref" if s == "p" else s for s in ctrl.state_names)
    units = ", ".join(f"{s} [{u}]" for s, u in zip(ctrl.state_names, ctrl.units))
    d = ctrl.design
    src = ctrl.source
    vlim = d.get("voltage_limit")
    sat = (f"none in the law: the run's motor loop limits the amplifier voltage to |V| <= {_num(vlim)} V\n"
           " *   (rig.motor.V_max) and never clips the force (controller.u_max has no effect there); apply that\n"
           " *   limit where the force becomes a voltage" if vlim is not None
           else "none (the run had no controller.u_max)" if ctrl.u_max is None
           else f"|u| <= u_max = {_num(ctrl.u_max)} N")
    exps = ",\n    ".join("{" + ", ".join(str(int(e)) for e in row) + "}" for row in E)
    names = ", ".join(f'"{s}"' for s in ctrl.state_names)
    z_note = f"\n * {_comment(d['z_note'])}" if "z_note" in d else ""
    cc = ctrl.compensator_c
    comp = ("" if ctrl.compensator == "none" else
            f"\n * The run also had a '{ctrl.compensator}' compensator, which is NOT part of this law." if cc is None else
            f"\n * The run also had a '{cc.kind}' compensator: it is exported below (fricctl_compensator_*, and\n"
            f" *   fricctl_control for the law plus the compensator).")
    contained = ("C99, self-contained (no #include needed)" if cc is None else
                 "C99; the compensator needs <math.h> (included; link with -lm)")
    out = f"""/* fricctl controller export (fricctl {__version__}): {ctrl.kind.upper()} of order {ctrl.order}
 * run {_comment(src.get('name', '?'))} from {_comment(src.get('file', '?'))}, created {_comment(src.get('created', '?'))},
 * config sha256 {src.get('config_sha256', '?')}.
 *
 * Law:   u = sat( sum_k fricctl_coefficients[k] * prod_i x[i]^fricctl_exponents[k][i] )   [N]
 * State: x = [{x_def}]   ({units})
 * Signs: {_comment(SIGN_CONVENTION)}
 * Saturation: {sat}
 * Sample rate: {_comment(ctrl.sampling if ctrl.sample_rate_hz else 'none. ' + SAMPLING)}
 * Design model: {_comment(d.get('model'))}, smoothing {_comment(d.get('smoothing'))}, friction model {_comment(d.get('friction_model'))},
 *   plant {_comment(d.get('plant_kind'))}, parameters {_comment(d.get('parameters'))},
 *   friction parameters {_comment(d.get('friction_parameters'))}.{z_note}{comp}
 *
 * {contained}. All definitions are static, so the header can be
 * included in several translation units.
 */
#ifndef FRICCTL_POLICY_H
#define FRICCTL_POLICY_H

#define FRICCTL_N_STATES {n}
#define FRICCTL_N_TERMS {M}
#define FRICCTL_ORDER {ctrl.order}
#define FRICCTL_SATURATED {0 if ctrl.u_max is None else 1}

/* design-state names, in the order of x */
static const char *const fricctl_state_names[FRICCTL_N_STATES] = {{{names}}};

/* position reference p_ref [m]: x[0] = p - fricctl_p_ref */
static const double fricctl_p_ref = {_num(ctrl.p_ref)};

/* actuator limit u_max [N] ({'unused: no saturation' if ctrl.u_max is None else 'applied by fricctl_policy'}) */
static const double fricctl_u_max = {_num(ctrl.u_max) if ctrl.u_max is not None else '-1.0'};

/* LQR gains K (u = K x at degree 1) */
static const double fricctl_K[FRICCTL_N_STATES] = {{{_rows(ctrl.K[0])}}};

/* exponents of each term of u, degrees 1..{ctrl.order} in order */
static const unsigned char fricctl_exponents[FRICCTL_N_TERMS][FRICCTL_N_STATES] = {{
    {exps}
}};

/* coefficient of each term [N / (unit of the monomial)] */
static const double fricctl_coefficients[FRICCTL_N_TERMS] = {{
    {_rows(c)}
}};

/* the law without its saturation: sum_k c_k prod_i x[i]^e_ki [N] */
static inline double fricctl_policy_unsaturated(const double x[FRICCTL_N_STATES])
{{
    double u = 0.0;
    int k, i, e;
    for (k = 0; k < FRICCTL_N_TERMS; ++k) {{
        double term = fricctl_coefficients[k];
        for (i = 0; i < FRICCTL_N_STATES; ++i) {{
            for (e = 0; e < fricctl_exponents[k][i]; ++e) {{
                term *= x[i];
            }}
        }}
        u += term;
    }}
    return u;
}}

/* u(x) [N] for the design state x (see the top of this file) */
static inline double fricctl_policy(const double x[FRICCTL_N_STATES])
{{
    double u = fricctl_policy_unsaturated(x);
#if FRICCTL_SATURATED
    if (u > fricctl_u_max) {{
        u = fricctl_u_max;
    }} else if (u < -fricctl_u_max) {{
        u = -fricctl_u_max;
    }}
#endif
    return u;
}}
{'' if cc is None else c_section(cc, _num, ctrl.u_max is not None)}
#endif /* FRICCTL_POLICY_H */
"""
    return out.encode()


__all__ = ["to_c_header"]
