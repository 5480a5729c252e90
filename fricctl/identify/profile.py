r"""Profile-likelihood intervals of a bounded least-squares fit, and the parameters at their bounds.

For parameter θ_k, fix it at c, re-minimise the objective over the others within their bounds, and
call the minimum L̃(c). With Gaussian errors of variance σ², estimated by the fit's residual variance
s² = L_min/(n − p) and held fixed (the convention here),

.. math::

    λ(c) = 2\,(\mathrm{NLL}(c) − \mathrm{NLL}_{min}) = (L̃(c) − L_{min}) / s^2

and the 95 % interval is {c : λ(c) ≤ q} with q = F_{1, n−p}(0.95) = t²_{0.975, n−p}: the profile-t
interval of Bates & Watts (*Nonlinear Regression Analysis and its Applications*, 1988, § 6.1). q tends
to χ²₁(0.95) = 3.84 as n − p grows; at finite n it is the value that makes the interval of a linear
model, whose λ is exactly quadratic, the linearised t interval θ̂_k ± t se_k (the same quantile the
linearised intervals use, so the two agree away from the bounds and differ only where the model is
not linear or a bound cuts the profile).

The interval is searched only inside the parameter's physical range (its declaration,
:mod:`fricctl.physics.models.params`): when λ stays below q down to the bound, the interval ends at
the bound ("at bound": a one-sided interval), never beyond it; when λ stays below q up to 2²⁰ × the
first step (the standard error), the interval is unbounded on that side (the data do not limit the
parameter). Each refit starts from the previous grid point's optimum (continuation).

With a robust loss ℓ (``soft_l1``, ``huber``; :mod:`fricctl.identify.static`) L is Σ ℓ(r_i) and
λ = ΔL · (Σψ'_i/n) / (Σψ_i²/(n − p)), ψ = ℓ'/2: the drop-in-dispersion statistic of an M-estimator
(Ronchetti, *Robust testing in linear models*, 1982; Heritier et al., *Robust Methods in
Biostatistics*, 2009, § 3.4), which for ℓ(r) = r² is the one above.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.stats

#: Solver settings of the profile refits (looser than the fit's: λ needs L̃ to ~1e-3 of s², and
#: ftol = 1e-8 of L̃ ≈ (n − p) s² is far below that).
PROFILE_OPTIONS = {"method": "trf", "x_scale": "jac", "xtol": 1e-8, "ftol": 1e-8, "gtol": 1e-8, "max_nfev": 200}
#: Doublings of the first step before an end is called unbounded (2²⁰ ≈ 10⁶ first steps away).
MAX_DOUBLINGS = 20
#: An end is located to this fraction of the first step (the standard error): 1e-3 se.
END_TOL = 1e-3


def threshold(dof: int, level: float = 0.95) -> float:
    """q = F_{1,dof}(level) = t²_{(1+level)/2, dof}: the profile-t cut (χ²₁(level) as dof → ∞)."""
    return float(scipy.stats.f.ppf(level, 1, max(dof, 1)))


@dataclass
class Problem:
    """A fitted least-squares problem in solver coordinates φ, reported as θ = A φ.

    Parameters
    ----------
    residual : callable
        r(φ) → residual vector (weighted, as minimised).
    phi : ndarray
        The optimum φ̂.
    lower, upper : ndarray
        Bounds of φ the fit used.
    offsets : dict
        {i: j}: θ_i = φ_j + φ_i (an ``at_least`` parameter, F_s = F_c + ΔF); other θ_i = φ_i.
    loss : str
        scipy's loss (``linear``, ``soft_l1``, ``huber``) and ``f_scale`` its scale.
    """

    residual: object
    phi: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    offsets: dict
    loss: str = "linear"
    f_scale: float = 1.0
    #: further φ start points (the fit's own): each end found is checked by refits from all of them
    starts: tuple = ()

    def objective(self, r: np.ndarray) -> float:
        """L = Σ ℓ(r_i): Σ r² for the linear loss, Σ c² ρ((r/c)²) for a robust one (c = f_scale)."""
        return float(np.sum(self.ell(r)))

    def ell(self, r):
        z = (np.asarray(r) / self.f_scale) ** 2
        c2 = self.f_scale ** 2
        if self.loss == "soft_l1":  # ρ(z) = 2(√(1+z) − 1)
            return c2 * 2 * (np.sqrt(1 + z) - 1)
        if self.loss == "huber":  # ρ(z) = z (z ≤ 1), 2√z − 1 (z > 1)
            return c2 * np.where(z <= 1, z, 2 * np.sqrt(z) - 1)
        return np.asarray(r) ** 2

    def psi(self, r):
        """(ψ, ψ') with ψ = ℓ'/2, ψ' = ℓ''/2 (ψ = r, ψ' = 1 for the linear loss)."""
        r = np.asarray(r, float)
        z = (r / self.f_scale) ** 2
        if self.loss == "soft_l1":
            return r / np.sqrt(1 + z), (1 + z) ** -1.5
        if self.loss == "huber":
            inside = z <= 1
            return np.where(inside, r, self.f_scale * np.sign(r)), inside.astype(float)
        return r, np.ones_like(r)

    @property
    def theta(self) -> np.ndarray:
        return np.array([self.phi[j] + self.phi[i] if i in self.offsets else self.phi[i]
                         for i, j in ((i, self.offsets.get(i)) for i in range(self.phi.size))])

    def theta_range(self, k: int) -> tuple[float, float]:
        """The range of θ_k the φ bounds allow (an offset parameter: its base's bounds plus its own)."""
        if k in self.offsets:
            j = self.offsets[k]
            return self.lower[j] + self.lower[k], self.upper[j] + self.upper[k]
        return self.lower[k], self.upper[k]

    def _solve(self, res, x0, lo, hi):
        x0 = np.clip(x0, lo, hi)
        x0 = np.where(x0 <= lo, lo + 1e-12 * (1 + np.abs(lo)), x0)
        x0 = np.minimum(x0, hi)
        return scipy.optimize.least_squares(res, x0, bounds=(lo, hi), loss=self.loss, f_scale=self.f_scale,
                                            **PROFILE_OPTIONS)

    def refit(self, k: int, c: float, starts) -> tuple[float, np.ndarray]:
        """min L over φ with θ_k = c; returns (L̃(c), φ at the minimum). ``starts``: φ start points."""
        p = self.phi.size
        free = [i for i in range(p) if i != k]
        lo, hi = self.lower[free].copy(), self.upper[free].copy()
        base = self.offsets.get(k)
        if base is not None:  # θ_k = φ_base + φ_k = c: φ_k = c − φ_base ≥ lower_k, so φ_base ≤ c − lower_k
            b = free.index(base)
            hi[b] = min(hi[b], c - self.lower[k])
            lo[b] = min(lo[b], hi[b])

        pinned = hi - lo <= 0  # a coordinate the constraint leaves no room (F_s = c at F_c's bound): fixed there
        move = ~pinned

        def full(x):
            y = lo.copy()
            y[move] = x
            phi = np.empty(p)
            phi[free] = y
            phi[k] = c - y[free.index(base)] if base is not None else c
            return phi

        best = (np.inf, None)
        for s in starts:
            s = np.asarray(s, float)
            if not move.any():
                return self.objective(self.residual(full(np.zeros(0)))), full(np.zeros(0))
            res = self._solve(lambda x: self.residual(full(x)), s[free][move], lo[move], hi[move])
            L = self.objective(res.fun)
            if L < best[0]:
                best = (L, full(res.x))
        return best


def interval(prob: Problem, k: int, step: float, q: float, scale: float) -> tuple[float, float, list]:
    """Profile interval of θ_k: (low, high, notes); an end at the bound of θ_k's range is that bound.

    ``step`` is the first step away from θ̂_k (its standard error when finite), ``q`` the cut and
    ``scale`` the factor λ = ΔL / scale (s², or its robust counterpart).
    """
    th = prob.theta
    L0 = prob.objective(prob.residual(prob.phi))
    lo_k, hi_k = prob.theta_range(k)
    notes = []

    def lam(c, starts):
        L, phi = prob.refit(k, c, starts)
        if L < L0 - 1e-9 * max(L0, 1e-300):
            notes.append(f"the profile of θ_{k} found a smaller residual sum at {c:.6g} than the fit")
        return (L - L0) / scale, phi

    ends = []
    for sign, bound in ((-1, lo_k), (+1, hi_k)):
        c0, phi_in = th[k], prob.phi
        for _ in range(MAX_RESTARTS):
            end, c_in, phi_in = _side(lam, c0, phi_in, sign, bound, step, q)
            if not prob.starts or not np.isfinite(end) or end == c0:
                break
            # continuation follows one valley: refits from the fit's own start points may find a lower
            # L̃(end) in another (v_s traded against F_s − F_c); then λ(end) < q and the search goes on
            val, phi = lam(end, [phi_in, prob.phi, *prob.starts])
            if val >= q * (1 - 1e-3) or end == bound:
                break
            c0, phi_in = end, phi
        ends.append(end)
    return float(ends[0]), float(ends[1]), sorted(set(notes))


#: Times an end may be pushed on after a multi-start check found the profile lower there.
MAX_RESTARTS = 5


def _side(lam, c0, phi0, sign, bound, step, q):
    """One side's end from c0 (warm start phi0): doubling steps until λ > q, then brentq (or the bound, or ±∞)."""
    c_in, phi_in = c0, phi0
    h = step
    for _ in range(MAX_DOUBLINGS):
        c = c0 + sign * h
        at_edge = (c <= bound) if sign < 0 else (c >= bound)
        if at_edge:
            c = bound
        if c == c_in:  # at the bound already: nothing beyond it
            return bound, c_in, phi_in
        val, phi = lam(c, [phi_in])
        if val > q:
            f = lambda x: lam(x, [phi_in])[0] - q  # noqa: E731
            end = scipy.optimize.brentq(f, min(c_in, c), max(c_in, c), xtol=END_TOL * step + 1e-15, rtol=1e-6)
            return end, c_in, phi_in
        c_in, phi_in = c, phi
        if at_edge:
            return bound, c_in, phi_in
        h *= 2
    return sign * np.inf, c_in, phi_in


def scale_of(prob: Problem, dof: int) -> float:
    """The λ denominator: s² = L_min/(n − p) for the linear loss; (Σψ²/(n − p)) / (Σψ'/n) for a robust one."""
    r = prob.residual(prob.phi)
    if prob.loss == "linear":
        return float(r @ r) / max(dof, 1)
    psi, dpsi = prob.psi(r)
    return float(np.sum(psi ** 2) / max(dof, 1) / max(np.mean(dpsi), 1e-12))


__all__ = ["Problem", "interval", "threshold", "scale_of", "PROFILE_OPTIONS"]
