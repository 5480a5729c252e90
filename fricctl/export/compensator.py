r"""A run's compensator with a state, as C: today the LuGre observer (docs/compensators.md § lugre_observer).

The C functions reproduce, operation for operation, what fricctl's sampled loop does at a sample
instant :math:`t_k` (:class:`fricctl.sim.sampled.compensation.DiscreteCompensators` over
:class:`fricctl.control.compensators.LuGreObserver`), on the design state
:math:`x_d = [\hat p - p_{ref}, \hat\theta, \hat v, \hat\omega]` of the controller:

.. math::

    g(\hat v) &= \big(F_c + (F_s - F_c)\,e^{-(\hat v/v_s)^2}\big)/\sigma_0, \qquad
    \dot{\hat z}_k = \hat v - |\hat v|\,\hat z_k / g(\hat v) - k\,e, \quad e = \hat p - p_{ref},\\
    u_{s,k} &= \sigma_0 \hat z_k + \sigma_1 \dot{\hat z}_k + (\sigma_2 - F_{v,d})\,\hat v, \qquad
    \hat z_{k+1} = \hat z_k + T\,\dot{\hat z}_k \quad\text{(forward Euler over the period T)},

and the command :math:`\mathrm{sat}(u(x_d) + u_{s,k})` (the saturation, when the run had ``u_max``,
is of the sum, as the loop's). The numbers are those of the block the run built
(:data:`fricctl.experiment.compensate.BUILDERS`), so the export cannot drift from the simulation.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from fricctl.errors import UserError

#: Compensator kinds that have a C export.
C_COMPENSATORS = ("lugre_observer",)


@dataclass
class LuGreObserverExport:
    """The numbers of a run's LuGre observer-compensator block, and the sample period it is stepped at.

    Attributes
    ----------
    sigma0, sigma1, F_c, F_s, v_s, F_v : float
        The observer's LuGre estimate (N/m, N·s/m, N, N, m/s, N·s/m).
    gain : float
        Error injection k (1/s) of :math:`-k e`.
    design_F_v : float
        Viscous coefficient the controller's design already contains (N·s/m).
    z0 : float
        :math:`\\hat z(0)` (m).
    period : float or None
        Sample period T (s) of the run's rig (None: a continuous-time run; the C then needs
        ``-DFRICCTL_COMPENSATOR_T=...``).
    """

    sigma0: float
    sigma1: float
    F_c: float
    F_s: float
    v_s: float
    F_v: float
    gain: float
    design_F_v: float
    z0: float
    period: float | None
    kind: str = "lugre_observer"
    state_names: tuple = ("lugre_zhat",)

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @classmethod
    def from_block(cls, blk, period: float | None) -> LuGreObserverExport:
        """From a :class:`fricctl.control.compensators.LuGreObserver` block."""
        est = blk.estimate
        if est.smoothing.abs != "exact":
            raise UserError("export: a LuGre observer with a smoothed |v| has no C export")
        return cls(sigma0=float(est.sigma0), sigma1=float(est.sigma1), F_c=float(est.F_c), F_s=float(est.F_s),
                   v_s=float(est.v_s), F_v=float(est.F_v), gain=float(blk.gain), design_F_v=float(blk.design_F_v),
                   z0=float(blk.z0), period=period)


def from_run(rf, design_model: str | None):
    """The C-exportable compensator of run file ``rf`` (:class:`LuGreObserverExport`), or None when the
    run has no compensator or one without a C export (the header then names it as not exported)."""
    comp = rf.config.get("compensator")
    items = comp if isinstance(comp, list) else [comp or {}]
    kinds = [str(c.get("kind", "none")) for c in items if isinstance(c, dict) and c.get("kind", "none") != "none"]
    if kinds != ["lugre_observer"]:
        return None
    from fricctl.api.config import as_config
    from fricctl.experiment.compensate import BUILDERS

    cfg, _ = as_config(rf.config)
    info = SimpleNamespace(design_model=SimpleNamespace(kind=design_model))  # what design_viscous reads
    c = cfg.compensators[0]
    blk = BUILDERS[c.kind](cfg, c, None, info)
    period = 1.0 / cfg.rig.sampling.rate_hz if cfg.rig.sampled else None  # the driver's T (sampled_spec)
    return LuGreObserverExport.from_block(blk, period)


def c_section(comp: LuGreObserverExport, num, saturated: bool) -> str:
    """The C text of the compensator (after ``fricctl_policy``; ``num``: the header's number writer)."""
    if comp.period is None:
        period = ("#ifndef FRICCTL_COMPENSATOR_T\n"
                  "#error \"the run was continuous-time: define FRICCTL_COMPENSATOR_T, the rig's sample period [s]\"\n"
                  "#endif")
        t_note = "the run was continuous-time: define it (-DFRICCTL_COMPENSATOR_T=...) as the rig's period"
    else:
        period = f"#ifndef FRICCTL_COMPENSATOR_T\n#define FRICCTL_COMPENSATOR_T {num(comp.period)}\n#endif"
        t_note = f"the run's rig: {1.0 / comp.period:.10g} Hz"
    sat = ("""
#if FRICCTL_SATURATED
    if (u > fricctl_u_max) {
        u = fricctl_u_max;
    } else if (u < -fricctl_u_max) {
        u = -fricctl_u_max;
    }
#endif""" if saturated else "")
    return f"""
/* ---- compensator: LuGre observer (Canudas de Wit et al. 1995), fricctl's 'lugre_observer' -------------
 * One state, the bristle estimate zhat [m], stepped at the sample instants t_k = k T as fricctl's
 * sampled loop steps it (forward Euler over the sample period), on the same x as fricctl_policy:
 *   e = x[0] = p - p_ref,   v = x[2]
 *   g(v)       = (F_c + (F_s - F_c) exp(-(v/v_s)^2)) / sigma0                    [m]
 *   zhat'_k    = v - |v| zhat_k / g(v) - k e                                      [m/s]
 *   u_s,k      = sigma0 zhat_k + sigma1 zhat'_k + (F_v - F_v,design) v           [N]
 *   zhat_k+1   = zhat_k + T zhat'_k
 * Per sample, one call gives the whole command (the saturation, if any, is of the sum):
 *   fricctl_compensator_state s;  fricctl_compensator_init(&s);             (once)
 *   double u = fricctl_control(&s, x);                                     (every sample, N)
 * T = FRICCTL_COMPENSATOR_T [s] ({t_note}). Needs <math.h> (link with -lm).
 */
#include <math.h>

#define FRICCTL_COMPENSATOR_LUGRE_OBSERVER 1
#define FRICCTL_COMPENSATOR_N_STATES {comp.n_states}
{period}

/* the compensator's state: x[0] = zhat [m] */
typedef struct {{
    double x[FRICCTL_COMPENSATOR_N_STATES];
}} fricctl_compensator_state;

static const char *const fricctl_compensator_state_names[FRICCTL_COMPENSATOR_N_STATES] = {{"{comp.state_names[0]}"}};

/* the observer's LuGre estimate, k and the design's viscous coefficient */
static const double fricctl_comp_sigma0 = {num(comp.sigma0)};  /* N/m */
static const double fricctl_comp_sigma1 = {num(comp.sigma1)};  /* N s/m */
static const double fricctl_comp_F_c = {num(comp.F_c)};  /* N */
static const double fricctl_comp_F_s = {num(comp.F_s)};  /* N */
static const double fricctl_comp_v_s = {num(comp.v_s)};  /* m/s */
static const double fricctl_comp_F_v = {num(comp.F_v)};  /* N s/m (sigma2) */
static const double fricctl_comp_gain = {num(comp.gain)};  /* 1/s */
static const double fricctl_comp_design_F_v = {num(comp.design_F_v)};  /* N s/m */
static const double fricctl_comp_z0 = {num(comp.z0)};  /* m */

static inline void fricctl_compensator_init(fricctl_compensator_state *s)
{{
    s->x[0] = fricctl_comp_z0;
}}

/* zhat' = v - |v| zhat / g(v) - k e */
static inline double fricctl_compensator_rate(const fricctl_compensator_state *s, const double x[FRICCTL_N_STATES])
{{
    const double v = x[2];
    const double r = v / fricctl_comp_v_s;  /* r * r: the correctly rounded square (numpy's r ** 2, libm's pow,
                                                differs in the last bit for ~0.1 % of r) */
    const double g = (fricctl_comp_F_c + (fricctl_comp_F_s - fricctl_comp_F_c) * exp(-(r * r))) / fricctl_comp_sigma0;
    return v - fabs(v) * s->x[0] / g - fricctl_comp_gain * x[0];
}}

/* u_s,k [N] at this sample (the state is not changed) */
static inline double fricctl_compensator_output(const fricctl_compensator_state *s, const double x[FRICCTL_N_STATES])
{{
    return fricctl_comp_sigma0 * s->x[0] + fricctl_comp_sigma1 * fricctl_compensator_rate(s, x)
        + (fricctl_comp_F_v - fricctl_comp_design_F_v) * x[2];
}}

/* zhat_k+1 = zhat_k + T zhat'_k (call once per sample, after fricctl_compensator_output) */
static inline void fricctl_compensator_update(fricctl_compensator_state *s, const double x[FRICCTL_N_STATES])
{{
    s->x[0] = s->x[0] + FRICCTL_COMPENSATOR_T * fricctl_compensator_rate(s, x);
}}

/* u_s,k [N], then the state advanced to t_k+1 */
static inline double fricctl_compensator_step(fricctl_compensator_state *s, const double x[FRICCTL_N_STATES])
{{
    const double u_s = fricctl_compensator_output(s, x);
    fricctl_compensator_update(s, x);
    return u_s;
}}

/* the command of one sample [N]: sat(u(x) + u_s,k), the compensator's state advanced (u(x): the law's
   demand before its saturation, fricctl_policy_unsaturated above) */
static inline double fricctl_control(fricctl_compensator_state *s, const double x[FRICCTL_N_STATES])
{{
    double u = fricctl_policy_unsaturated(x);
    u += fricctl_compensator_step(s, x);{sat}
    return u;
}}
"""


__all__ = ["C_COMPENSATORS", "LuGreObserverExport", "c_section", "from_run"]
