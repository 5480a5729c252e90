r"""Which method a batch runs: the stiffness estimate behind ``batch.method: auto``.

The explicit Dormand–Prince 5(4) method is stable for :math:`h\lambda` inside a region that reaches
about −3.3 on the negative real axis, so a loop whose closed-loop Jacobian has spectral radius ρ cannot
take steps longer than about 3.3/ρ, whatever the accuracy asks. For LuGre the large eigenvalues are the
bristles': :math:`\sqrt{\sigma_0/M}` (the bristle spring against the cart mass) and, while sliding,
:math:`\sigma_0 |v| / g(v)` (the bristle relaxation) — 10⁴–10⁵ s⁻¹ for σ0 = 10⁵–10⁶ N/m.

The estimate (:func:`spectral_radius`): ρ = the largest :math:`|\lambda|` of the exact closed-loop
Jacobian (the generated one, :func:`fricctl.sim.batch.compiled.codegen.jac_source`, closed with the
law's gradient) over the batch's rows, at each row's initial state and at the same state sliding at
v = ±:data:`V_PROBE`. ``auto`` takes the implicit Rodas4 when ρ > :data:`RHO_STIFF` and the structure
allows it (smooth friction, no compensators), else Dormand–Prince. The threshold is measured
(``benchmarks/stiff.py``: the σ0 at which Rodas4 becomes the cheaper method; docs/solvers.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fricctl.errors import NotBatchable, UserError

#: the batched methods (``batch.method``)
METHODS = ("auto", "dopri5", "rodas4")
#: sliding speed of the probe states (m/s): a cart's typical speed in the paper's runs
V_PROBE = 0.1
#: rows probed in a large batch (evenly spaced): the rows of one structure differ in their initial states
MAX_PROBED = 32
#: ρ above which ``auto`` takes Rodas4 (s⁻¹): Dormand–Prince's stable step is then below 3.3/ρ ≈ 1.7 ms
RHO_STIFF = 2.0e3


@dataclass(frozen=True)
class Stiffness:
    """The choice made for a batch and why (stored with every row: :meth:`options`)."""

    method: str
    rho: float | None  # spectral-radius estimate (s⁻¹); None: not estimated (the method was given)
    reason: str

    def options(self) -> dict:
        out = {"method_choice": self.reason}
        if self.rho is not None:
            out["stiffness_rho"] = float(self.rho)
        return out


def implicit_refusal(loop) -> str | None:
    """Why the implicit method cannot integrate this batch (None: it can)."""
    if loop.set_valued:
        return ("set-valued friction runs on the event-driven explicit kernel (exact stick/slip has no "
                "Jacobian)")
    if getattr(loop, "comp", None) is not None:
        return "compensators have no generated Jacobian yet"
    return None


def spectral_radius(loop) -> float:
    """ρ of the closed-loop Jacobian over the rows' probe states (module docstring)."""
    import fricctl.sim.batch.compiled.codegen as codegen  # noqa: PLR0402
    from fricctl.control import law as L
    from fricctl.sim.batch.compiled import law_arrays
    from fricctl.sim.batch.compiled.record import rows

    jac = codegen.jacobian(loop.model, loop.smoothing, bool(loop.observer), getattr(loop, "friction_shape", ()))
    P, rec = rows(loop, False)
    i_pref = rec.index("p_ref")
    ctrl, K, exps, coef = law_arrays(loop)
    X0 = loop.initial_state().T
    n = X0.shape[1]
    nd = max(loop.n_design, 1)
    zi = 5 if loop.observer else 4
    umax = loop.rows.u_max
    rho = 0.0
    Jf = np.zeros((n, n + 1))
    for b in np.unique(np.linspace(0, loop.B - 1, min(loop.B, MAX_PROBED)).round().astype(int)):
        for v in (None, V_PROBE, -V_PROBE):
            x = X0[b].copy()
            if v is not None:
                x[2] = v
            xd = np.zeros(nd)
            g = np.zeros(n)
            if ctrl == 0:
                u = 0.0
            elif ctrl == 3:
                u = K[b, 0] + K[b, 1] * x[2]
                g[2] = K[b, 1]
            else:
                L.design_state(x, P[b, i_pref], loop.n_design, zi, xd)
                if ctrl == 1:
                    u = L.linear_law(K[b], xd)
                    gd = K[b]
                else:
                    u = L.polynomial_law(exps, coef, xd)
                    gd = L.polynomial_law_gradient(exps, coef, xd, np.zeros(nd))
                g[:4] = gd[:4]
                if loop.n_design == 5:
                    g[zi] += gd[4]
            if abs(u) > umax[b]:
                u, g = float(np.sign(u) * umax[b]), np.zeros(n)
            try:
                jac(np.ascontiguousarray(x), float(u), np.ascontiguousarray(P[b]), Jf)
            except ArithmeticError:  # a probe state where the field itself is not finite (g(v) → 0): no estimate there
                continue
            J = Jf[:, :n] + np.outer(Jf[:, n], g)
            if np.all(np.isfinite(J)):
                rho = max(rho, float(np.max(np.abs(np.linalg.eigvals(J)))))
    return rho


#: ρ above which dopri5, given explicitly, is warned about (its stable step below 3.3/ρ = 0.33 ms)
RHO_HOPELESS = 1.0e4
_WARNED: set = set()


def _warn_explicit(loop, rho: float) -> None:
    """One line on stderr (once per structure and process) when dopri5 was asked for a loop it can only
    creep through."""
    key = (loop.model, loop.smoothing, bool(loop.observer), round(float(np.log10(rho)), 1))
    if key in _WARNED:
        return
    _WARNED.add(key)
    from fricctl.sim.batch.compiled.build import say

    say(f"fricctl: warning: the closed loop is stiff (spectral radius {rho:.3g} 1/s): the explicit dopri5 steps "
        f"below about {3.3e3 / rho:.2g} ms and may take minutes per point; batch.method: rodas4 (or auto) "
        "integrates it implicitly (docs/solvers.md)")


def choose(loop, method: str, rtol: float) -> tuple[str, Stiffness]:
    """``(method, Stiffness)`` for a batch: ``method`` as given (checked), or ``auto``'s choice. dopri5 asked
    for a loop with ρ > :data:`RHO_HOPELESS` that rodas4 could integrate: a warning before the run."""
    if method not in METHODS:
        import difflib

        near = difflib.get_close_matches(str(method), METHODS, n=1)
        hint = f" (did you mean {near[0]}?)" if near else ""
        raise UserError(f"batch.method {method!r}: must be one of {', '.join(METHODS)}{hint}")
    refusal = implicit_refusal(loop)
    if method == "rodas4":
        if refusal is not None:
            raise UserError(f"batch.method rodas4 cannot run this structure: {refusal}; use dopri5 or auto")
        return "rodas4", Stiffness("rodas4", None, "given")
    rho = None
    if refusal is None:
        try:  # the estimate needs the exact Jacobian; a field sympy cannot differentiate in closed form has none
            rho = spectral_radius(loop)
        except NotBatchable as exc:
            rho, refusal = None, str(exc)
    if method == "dopri5":
        if rho is not None and rho > RHO_HOPELESS:
            _warn_explicit(loop, rho)
        return "dopri5", Stiffness("dopri5", rho, "given")
    if refusal is not None:
        return "dopri5", Stiffness("dopri5", None, f"auto: {refusal}")
    if rho > RHO_STIFF:
        return "rodas4", Stiffness("rodas4", rho, f"auto: stiff (rho = {rho:.3g} 1/s > {RHO_STIFF:g})")
    return "dopri5", Stiffness("dopri5", rho, f"auto: not stiff (rho = {rho:.3g} 1/s <= {RHO_STIFF:g})")


def scipy_method(loop) -> str | None:
    """The scipy engine's ``simulation.method: auto`` under the same rule: ``"Radau"`` for a loop with a
    stiff friction state (LuGre, Dahl) whose estimate ρ exceeds :data:`RHO_STIFF`, None otherwise (the
    engine's own choice stands: LSODA for a friction state, DOP853 without one). ``loop``: the problem as a
    one-row :class:`fricctl.sim.batch.BatchLoop` (:func:`fricctl.experiment.build.build_problem` makes it for
    a cart-pole loop with a stiff friction state and no compensators: the structures whose Jacobian is
    generated; for any other the engine's choice stands)."""
    from fricctl.errors import NotBatchable

    try:
        if implicit_refusal(loop) is not None:
            return None
        rho = spectral_radius(loop)
    except (NotBatchable, ImportError, ArithmeticError):
        return None
    return "Radau" if rho > RHO_STIFF else None


__all__ = ["METHODS", "RHO_STIFF", "V_PROBE", "Stiffness", "choose", "implicit_refusal", "scipy_method", "spectral_radius"]
