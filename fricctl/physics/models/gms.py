r"""Generalized Maxwell-slip friction (GMS; Al-Bender, Lampaert, Swevers, IEEE TAC 50(11), 2005).

N elementary slip-blocks in parallel on the contact; element i is a spring of stiffness k_i whose deflection
z_i (m) is its state, so its force is F_i = k_i z_i. With the Stribeck curve
s(v) = F_c + (F_s − F_c) e^{−(v/v_s)²} and the element's share α_i of it (Σ α_i = 1):

.. math::

    F = \sum_i k_i z_i + F_v v,\qquad
    \dot z_i = \begin{cases} v & \text{stick} \\
      \dfrac{C}{k_i}\Big(α_i\,\mathrm{sign}(v) - \dfrac{k_i z_i}{s(v)}\Big) & \text{slip}\end{cases}

The slip law is the paper's dF_i/dt = sgn(v) C (α_i − F_i/s(v)) written with the *signed* Stribeck curve
(F_i/(sgn(v) s(v))), i.e. dF_i/dt = C (α_i sgn(v) − F_i/s(v)): a slipping element's force tends to
α_i s(v) sgn(v) with the time constant s(v)/C, in both directions (the unsigned form printed in some
copies has the fixed point +α_i s(v) for v < 0 too, so a negative stroke drifts: the "two forms" that circulate).
C is an attraction rate in N/s.

The mode is decided by the current state, with no discrete per-element flag: element i slips while
k_i |z_i| ≥ α_i s(v) and z_i v > 0 (its spring is at its threshold and loaded further), and sticks
otherwise (below its threshold, or v reversed: z_i v ≤ 0). This is the paper's switching (stick → slip at
|F_i| = α_i s(v), slip → stick at a velocity reversal), except that an element whose threshold rises above
its force while slipping (|v| falling, s(v) rising) sticks at once and reloads at k_i v rather than at the
slip law's rate C(...): both bring F_i back onto α_i s(v). As C → ∞ each element is the classic Maxwell-slip
element (a Prandtl–Ishlinskii play operator: z_i clamps at ±α_i s(v)/k_i), whence the non-local memory of
presliding hysteresis (a closed inner loop is forgotten: the wiping-out property, tests/test_gms.py).

The right-hand side is discontinuous on each element's threshold (ż_i jumps from v to ≈ 0); both engines
integrate it as it is (adaptive steps, the error control rejecting the steps across a switch; the
counts are in docs/physics.md § Generalized Maxwell-slip). No element damping (the paper's optional σ1,i) and no smoothing: an
augmented design of GMS is refused (:attr:`GMS.design_refused`).

Parameters: ``elements`` N (1–20), ``k`` (N/m per element) and ``alpha`` (shares summing to 1), each a list of N;
without lists, N equal stiffnesses k_i = σ0/N (σ0 the total presliding stiffness Σ k_i) and shares α_i =
2i/(N(N+1)), i.e. evenly spaced break points Δ_i = α_i F_s/k_i, a concave piecewise-linear virgin curve
F(x) = Σ k_i min(x, Δ_i) from slope σ0 to F_s at Δ_N. The model object of a record with N elements is
:meth:`GMS.specialised` (its ``states`` z_1..z_N).
"""

from __future__ import annotations

import functools

import numpy as np

from fricctl.physics.models import params as P
from fricctl.physics.models.base import FrictionModel
from fricctl.physics.models.stribeck import stribeck_curve
from fricctl.physics.ops import NUMPY

#: the largest N the model declares (each element is one state of the ODE)
MAX_ELEMENTS = int(P.elements.upper)
#: width of the stick → slip transition, a fraction of the threshold: the slip law's weight rises from 0 at
#: k_i |z_i| = (1 − RAMP) α_i s(v) to 1 at the threshold (a continuous right-hand side; see :func:`element_rate`)
RAMP = 0.02


def default_elements(n: int, sigma0) -> tuple[tuple, tuple]:
    """(k, α) of N generated elements: k_i = σ0/N, α_i = 2i/(N(N+1)) (break points Δ_i ∝ i)."""
    return (sigma0 / n,) * n, tuple(2.0 * (i + 1) / (n * (n + 1)) for i in range(n))


def element_rate(ki, ai, zi, v, s, sg, C, ops=NUMPY):
    r"""ż_i of one element (or of the elements along an array's last axis).

    While loading (z_i v > 0): :math:`(1 − b) v + b (C/k_i)(α_i \mathrm{sign}(v) − k_i z_i/s(v))`, the stick
    rate v and the slip law blended by the weight b of the load r = k_i |z_i| / (α_i s(v)), which rises linearly
    from 0 at r = 1 − RAMP to 1 at the threshold r = 1 (a continuous, Lipschitz field: v for r ≤ 1 − RAMP,
    the slip law for r ≥ 1). v while unloading (z_i v ≤ 0)."""
    r = ki * ops.abs(zi) / (ai * s)
    b = ops.clip((r - (1 - RAMP)) / RAMP, 0, 1)
    slip = (C / ki) * (ai * sg - ki * zi / s)
    return ops.where(zi * v > 0, (1 - b) * v + b * slip, v + 0 * zi)  # loading only while z_i v > 0 (v ≠ 0)


def _vector(z, ops) -> bool:
    """True for N states as a numpy array (last axis), not a scalar z of one element."""
    return ops.name == "numpy" and not isinstance(z, (list, tuple)) and np.ndim(z) >= 1


def _split(z, n: int) -> list:
    """The element states of z: a list of N (sympy), the last axis of an array (numpy rows), a scalar (N = 1)."""
    if isinstance(z, (list, tuple)):
        return list(z)
    if n == 1 and getattr(z, "ndim", 0) == 0:
        return [z]
    return [z[..., i] for i in range(n)]


class GMS(FrictionModel):
    """The generalized Maxwell-slip model: N elements (states z_1..z_N), Stribeck thresholds, viscous F_v."""

    name = "gms"
    aliases = ("maxwell_slip",)
    label = "GMS"
    params = (P.F_c.tightened(strict=True, why="the slip law divides by the Stribeck curve s(v) ≥ F_c"),
              P.F_s, P.v_s, P.F_v, P.sigma0, P.elements, P.k, P.alpha, P.C)
    # stiff (method auto: LSODA, or Radau by the batched engine's estimate): a slipping element relaxes at C/s(v)
    # (230 1/s at C = 100 N/s, s = F_c) and the transition band at v/(RAMP Δ_i); measured on configs/gms.yaml,
    # 5 s: LSODA 1595 steps, 0.65 s; Radau 1011, 1.6 s; DOP853 2349, 3.9 s (docs/physics.md § Generalized Maxwell-slip)
    stiff = True
    steady_map = "exponential"  # steady sliding: every element at α_i s(v) sign(v), F = s(v) sign(v) + F_v v
    batchable = True  # tests/test_batch.py, tests/test_gms.py
    seconds_per_second = 0.1
    # fricctl identify --model gms (fricctl/identify/gms.py): the exponential map from sliding plateaus, then the
    # element stiffnesses of a presliding record by NNLS on play operators (fricctl.identify.maxwell); by name only
    identifiable = True
    auto_candidate = False
    identify_route = "elements"
    design_refused = ("an augmented design of the gms model is not available (its N element switches have no "
                      "smooth approximation declared): use controller.design.model viscous or nominal")

    def __init__(self, n: int = int(P.elements.default)):
        self.n = n
        self.states = tuple(f"z_{i + 1}" for i in range(n))
        self.state_units = ("m",) * n

    # ------------------------------------------------------------------ N from the record
    def count(self, p) -> int:
        """N of a record: the length of its k or alpha list, else its ``elements``."""
        for lst in (p.k, p.alpha):
            if len(lst):
                return len(lst)
        return int(p.elements)

    def specialised(self, p) -> GMS:
        return _of(self.count(p))

    def elements_of(self, p) -> tuple[tuple, tuple]:
        """(k_1..k_N, α_1..α_N) of a record: its lists, else :func:`default_elements`."""
        n = self.n
        dk, da = default_elements(n, p.sigma0)
        return (tuple(p.k) if len(p.k) else dk), (tuple(p.alpha) if len(p.alpha) else da)

    def structure(self, p) -> dict:
        return {"elements": self.n}

    def row_params(self, p) -> tuple:
        k, a = self.elements_of(p)
        return (*k, *a, p.C)

    def row_param_names(self) -> tuple[str, ...]:
        return (*(f"k_{i + 1}" for i in range(self.n)), *(f"alpha_{i + 1}" for i in range(self.n)), "C")

    def with_row_symbols(self, S: dict) -> dict:
        n = self.n
        return {"k": tuple(S[f"k_{i + 1}"] for i in range(n)), "alpha": tuple(S[f"alpha_{i + 1}"] for i in range(n)),
                "C": S["C"], "elements": n}

    def check(self, p) -> str | None:
        why = super().check(p)
        if why:
            return why
        n = self.count(p)
        if not 1 <= n <= MAX_ELEMENTS:
            return P.elements.violation(n, self.name)
        if len(p.k) and len(p.alpha) and len(p.k) != len(p.alpha):
            return f"k has {len(p.k)} entries and alpha {len(p.alpha)}: one stiffness and one share per element"
        if int(p.elements) != n:
            return f"elements is {int(p.elements)} but the k/alpha lists have {n} entries"
        if len(p.alpha) and abs(sum(p.alpha) - 1.0) > 1e-9:
            return f"the shares alpha sum to {sum(p.alpha):.12g}, not 1 (Σ α_i = 1: element i holds α_i s(v))"
        return None

    # ------------------------------------------------------------------ the laws
    def level(self, v, p, ops=NUMPY):
        return stribeck_curve(v, p, ops)  # steady sliding: Σ α_i s(v) = s(v)

    def force(self, v, z, p, ops=NUMPY, smoothing=None):
        k, _ = self.elements_of(p)
        if _vector(z, ops):  # numpy, the N states along the last axis: one product over the elements
            return p.F_v * v + np.sum(np.asarray(k, float) * z, axis=-1)
        F = p.F_v * v
        for ki, zi in zip(k, _split(z, self.n)):
            F = F + ki * zi
        return F

    def rate(self, v, z, p, ops=NUMPY, smoothing=None):
        k, a = self.elements_of(p)
        s = stribeck_curve(v, p, ops)
        # sign(v) where the slip law applies (z_i v > 0, so v ≠ 0): ±1 as a piecewise constant, whose sympy
        # derivative is 0 (sign's is a DiracDelta, which the batched engine's Jacobian cannot print)
        sg = ops.where(v > 0, 1 + 0 * v, -1 + 0 * v)
        if _vector(z, ops):  # the same law over the elements' axis (numpy broadcasting)
            v_, s_, sg_ = (np.asarray(x, float)[..., None] for x in (v, s, sg))
            return element_rate(np.asarray(k, float), np.asarray(a, float), z, v_, s_, sg_, p.C, ops)
        out = [element_rate(ki, ai, zi, v, s, sg, p.C, ops) for ki, ai, zi in zip(k, a, _split(z, self.n))]
        if isinstance(z, (list, tuple)):
            return out
        return out[0]  # one element, a scalar z

    def breakaway(self, p) -> float:
        return 0.0  # presliding: the springs carry any load below s(0) with a deflection (no hard stick)


@functools.lru_cache(maxsize=None)
def _of(n: int) -> GMS:
    return MODEL if n == MODEL.n else GMS(n)


MODEL = GMS()
