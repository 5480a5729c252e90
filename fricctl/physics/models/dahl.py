r"""Dahl friction (Dahl 1968; α = 1): the presliding spring that saturates at the Coulomb level.

Dahl's law dF/dx = σ0 (1 − (F/F_c) sgn ẋ)^α, with α = 1 (the usual choice; the only one implemented), written
with the deflection z = F_D/σ0 (m) as the state:

.. math::

    F = σ_0 z + F_v v,\qquad \dot z = v - \frac{σ_0 |v|}{F_c} z

It is LuGre with g(v) = F_c/σ0 (no Stribeck drop, F_s = F_c) and σ1 = 0 (DESIGN §13). From rest under
monotone loading F_D(x) = F_c (1 − e^{−σ0 x/F_c}); in steady sliding z = (F_c/σ0) sign(v) and F is the
Coulomb force F_c sign(v) + F_v v, the limit the model tends to as σ0 → ∞ (tests/test_dahl.py). No stiction:
the contact never sticks (no stick/slip events), it creeps in presliding. |v| may be smoothed as
sqrt(v² + ε) (``smoothing.abs``).

``fricctl identify --model dahl`` fits it by LuGre's two-step route: the coulomb map (F_c, F_v) from
sliding plateaus, then σ0 alone by output error on a pre-sliding record through the LuGre block with the
parameters this model fixes (``lugre_fixed``: F_s = F_c, σ1 = 0; docs/identify.md).

Both engines run it from this declaration alone: the scipy engine's loop and the batched engine's generated
vector field ask the model object for F and ż (tests/test_batch.py checks that they agree).
"""

from __future__ import annotations

from fricctl.physics.models import params as P
from fricctl.physics.models.base import FrictionModel
from fricctl.physics.ops import NUMPY, smooth_abs


def dahl_zdot(v, z, p, ops=NUMPY, smoothing=None):
    """ż = v − σ0 |v| z / F_c (m/s): the deflection relaxes to (F_c/σ0) sign(v) over a distance F_c/σ0."""
    s = p.smoothing if smoothing is None else smoothing
    return v - smooth_abs(v, s, ops) * z / (p.F_c / p.sigma0)


def dahl_force(v, z, p, ops=NUMPY, smoothing=None):
    """F = σ0 z + F_v v (N)."""
    return p.sigma0 * z + p.F_v * v


class Dahl(FrictionModel):
    """The Dahl model with α = 1: one state z, smooth, its steady-sliding force the Coulomb model's."""

    name = "dahl"
    label = "Dahl"
    params = (P.F_c.tightened(strict=True, why="the presliding force saturates at F_c: ż divides by F_c"),
              P.sigma0, P.F_v)
    states = ("z",)
    state_units = ("m",)
    smoothing_fields = frozenset({"abs", "eps"})
    stiff = True  # rate σ0 |v| / F_c: about 2e4 1/s at σ0 = 1e5 N/m, v = 0.1 m/s
    steady_map = "coulomb"  # ż = 0: z = (F_c/σ0) sign(v), F = F_c sign(v) + F_v v
    batchable = True  # tests/test_batch.py
    seconds_per_second = 0.05
    identifiable = True  # fricctl identify: the coulomb map from sliding plateaus, then σ0 by output error
    # LuGre with g(v) = F_c/σ0 and no bristle damping: the identify output-error step runs the LuGre block with
    # these fixed and ln σ0 free (v_s is immaterial once F_s = F_c; any positive value)
    lugre_fixed = {"F_s": "F_c", "v_s": P.v_s.default, "sigma1": 0.0}
    # not among --model auto's candidates: its map is the coulomb one auto fits already, and a further
    # output-error fit would change auto's candidate tables on the shipped records (docs/identify.md)
    auto_candidate = False

    def level(self, v, p, ops=NUMPY):
        return p.F_c + 0 * v  # steady-sliding level σ0 |z_ss| = F_c

    def force(self, v, z, p, ops=NUMPY, smoothing=None):
        return dahl_force(v, z, p, ops, smoothing)

    def rate(self, v, z, p, ops=NUMPY, smoothing=None):
        return dahl_zdot(v, z, p, ops, smoothing)


MODEL = Dahl()
