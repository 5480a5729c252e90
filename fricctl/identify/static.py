"""Static friction maps F(v) fitted by nonlinear least squares.

The model is the one definition of :func:`fricctl.physics.friction.static_friction` (nothing is
re-typed here)::

    coulomb:      F(v) = F_c sign(v) + F_v v
    exponential:  F(v) = (F_c + (F_s − F_c) e^{−(v/v_s)²}) sign(v) + F_v v   (= LuGre in steady sliding)

The exponential fit runs in φ = (F_c, ΔF = F_s − F_c ≥ 0, v_s, F_v), so that F_s ≥ F_c as a
config requires; its statistics are reported for θ = (F_c, F_s, v_s, F_v) with the Jacobian
J_θ = J_φ A⁻¹ of the linear map θ = A φ. Rows with v = 0 carry no sliding force (the models are
set-valued there) and are dropped with a note.

With per-point standard deviations σ_j (``sigma``: map points from plateaus of different length,
:func:`fricctl.identify.dynamic.plateaus`) the fit is weighted, r_j = (F(v_j) − F_j)/√(σ_j² + τ²),
with τ² the between-point variance the σ_j do not contain (:func:`_tau2`, re-estimated over three
refits); the level s² still comes from the weighted residuals.
"""

from __future__ import annotations

import numpy as np

import fricctl.physics.friction as fr
import fricctl.physics.models.registry as models
from fricctl.errors import UserError
from fricctl.identify.lsq import LsqResult, bootstrap, fit_lsq
import fricctl.identify.edges as edges
from fricctl.identify.profile import Problem
from fricctl.identify.uncertainty import summarize
from fricctl.physics.models.params import PARAMS

#: Parameters of each static map: the declared parameters of each identifiable memoryless model
#: (a model with a state is fitted through its steady map: LuGre's is the exponential map).
MAP_PARAMS = {n: m.field_names for n, m in models.MODELS.items() if m.identifiable and not m.n_states}
#: unit of each parameter (its declaration, fricctl/physics/models/params.py)
UNITS = {n: q.unit for n, q in PARAMS.items()}


def unit(name: str) -> str:
    """The unit of a fitted parameter: its declaration's, or that of its list (GMS: k_3 → k, N/m)."""
    if name in UNITS:
        return UNITS[name]
    base, _, idx = name.rpartition("_")
    return UNITS.get(base, "") if idx.isdigit() else ""


def steady_map(model: str) -> str:
    """The static map a model is fitted through: its own, or its steady-sliding one (LuGre: exponential)."""
    return models.get(model).steady_model


def state_params(model: str) -> tuple:
    """The declared parameters of ``model`` its steady map does not determine (LuGre: σ0, σ1)."""
    return tuple(q for q in models.get(model).params if q.name not in MAP_PARAMS[steady_map(model)])


def map_force(v, model: str, theta: dict):
    """F(v) of the static ``model`` with parameters ``theta`` (arrays broadcast: many candidates at once)."""
    return fr.static_friction(v, fr.FrictionParams(model=steady_map(model), **theta))


def _offsets(model: str) -> dict:
    """{i: j}: map parameter i is declared at least parameter j (F_s ≥ F_c), so it is fitted as θ_i = φ_j + φ_i
    with φ_i ≥ 0 (indices in :data:`MAP_PARAMS` order)."""
    names = MAP_PARAMS[model]
    return {i: names.index(q.at_least) for i, q in enumerate(models.get(model).params) if q.at_least in names}


def _theta(model: str, phi) -> dict:
    """θ of φ: each parameter its φ, an ``at_least`` one its base's φ plus its own (F_s = F_c + φ_Fs)."""
    off = _offsets(model)
    return {n: phi[off[i]] + phi[i] if i in off else phi[i] for i, n in enumerate(MAP_PARAMS[model])}


def _A(model: str) -> np.ndarray:
    """θ = A φ."""
    A = np.eye(len(MAP_PARAMS[model]))
    for i, j in _offsets(model).items():
        A[i, j] = 1.0
    return A


def _starts(model: str, v, F) -> list:
    """Start points: F_c, F_v from a line through |F| at the faster half; v_s over the data's speed range."""
    s = np.abs(v)
    fast = s >= np.median(s)
    if np.ptp(s[fast]) > 0 and fast.sum() >= 2:
        F_v, F_c = np.polyfit(s[fast], np.abs(F[fast]), 1)
    else:
        F_v, F_c = 0.0, float(np.mean(np.abs(F)))
    F_v, F_c = max(F_v, 0.0), max(F_c, 1e-6)
    names = MAP_PARAMS[model]
    if not {"F_s", "v_s"} & set(names):  # no Stribeck drop in the map: one start
        return [[{"F_c": F_c, "F_v": F_v}[n] for n in names]]
    slow = s <= np.quantile(s, 0.25)
    dF = max(float(np.max(np.abs(F[slow]) - F_v * s[slow])) - F_c, 1e-3 * F_c)  # the drop F_s − F_c
    vs = np.geomspace(max(s.min(), 1e-6), max(s.max(), 1e-5), 5)
    return [[{"F_c": F_c, "F_s": dF, "v_s": x, "F_v": F_v}[n] for n in names] for x in vs]


def fit_map(v: np.ndarray, F: np.ndarray, model: str, *, n_boot: int = 0, seed: int = 0, source: str = "data",
            sigma: np.ndarray | None = None, intervals: str = "auto", loss: str = "linear",
            f_scale: float | None = None):
    """Fit ``model`` (coulomb | exponential | lugre → its steady-state exponential map) to (v, F) points.

    Parameters
    ----------
    v, F : ndarray
        Map points (m/s, N); rows with v = 0 are dropped.
    model : str
        The model (its steady map is fitted).
    n_boot, seed : int
        Residual-bootstrap replicates (0: none) and their seed.
    sigma : ndarray, optional
        Per-point standard deviations (a weighted fit, see the module docstring).
    intervals : str
        ``auto``: linearised intervals, profile-likelihood ones for the parameters at or near a bound
        (:mod:`fricctl.identify.edges`); ``profile``: profile-likelihood intervals for every parameter.
    loss : str
        ``linear`` (least squares), ``soft_l1`` or ``huber`` (robust to outliers: :func:`robust_scale`).
    f_scale : float, optional
        The robust loss's scale c (N); default from the least-squares residuals (:func:`robust_scale`).

    Returns
    -------
    LsqResult
        With names and stats of θ (``stats.at_bound``, ``stats.interval_method`` per parameter).
    """
    v = np.asarray(v, float)
    F = np.asarray(F, float)
    keep = v != 0
    notes = []
    if not keep.all():
        notes.append(f"{int((~keep).sum())} row(s) with v = 0 dropped (the friction force is set-valued there)")
    v, F = v[keep], F[keep]
    w = np.ones_like(F) if sigma is None else 1.0 / np.asarray(sigma, float)[keep]
    m = steady_map(model)
    names = MAP_PARAMS[m]
    if v.size <= len(names):
        raise UserError(f"{source}: {v.size} usable row(s) for {len(names)} parameters of the {m} map "
                        f"({', '.join(names)}): need more rows than parameters")
    lower = np.zeros(len(names))
    upper = np.full(len(names), np.inf)
    for i, q in enumerate(models.get(m).params):
        if q.strict:  # a declared bound q > 0 (v_s)
            lower[i] = 1e-9

    def make_residual(y):  # y: the weighted data w F
        return lambda phi: w * map_force(v, m, _theta(m, phi)) - y

    sd = None if sigma is None else np.asarray(sigma, float)[keep]
    for _ in range(1 if sd is None else 3):  # Paule–Mandel: refit with the between-point variance τ²
        best = None
        for x0 in _starts(m, v, F):
            r = fit_lsq(make_residual(w * F), x0, names, lower, upper)
            if best is None or r.stats.rss < best.stats.rss:
                best = r
        if sd is not None:
            w = 1.0 / np.sqrt(sd ** 2 + _tau2(make_residual(w * F)(best.x) / w, sd, v.size - len(names)))
    robust = {}
    if loss != "linear":
        if sigma is not None:
            raise UserError(f"{source}: --loss {loss}: a robust loss applies to friction-map files (v, F), not to "
                            "the plateau means of time series (each is already an average)")
        res_fn = make_residual(w * F)
        given = f_scale is not None
        for _ in range(1 if given else ROBUST_PASSES):  # c from the residuals of the previous pass
            c = float(f_scale) if given else robust_scale(res_fn(best.x), len(names))
            robust = {"loss": loss, "f_scale": c}
            cost = Problem(res_fn, best.x, lower, upper, {}, **robust).objective  # Σ ℓ(r): compares the starts
            best = min((fit_lsq(res_fn, x0, names, lower, upper, **robust) for x0 in [best.x] + _starts(m, v, F)),
                       key=lambda r: cost(res_fn(r.x)))
        how = ("set by the caller; with --model auto the richest candidate's, for every candidate" if given
               else f"1.345 × the MAD of the residuals, {ROBUST_PASSES} passes")
        notes.append(f"robust loss {loss} with scale c = {c:.4g} N ({how}): residuals beyond c count "
                     "linearly, not squared")
    A = _A(m)
    phi = best.x
    th = A @ phi
    resid = make_residual(w * F)(phi)
    Jphi = _jacobian(make_residual(w * F), phi, lower)
    off = _offsets(m)
    at_bound = [names[i] for i, j in off.items() if phi[i] <= 1e-9 * max(phi[j], 1e-12)]  # F_s = F_c
    prob = Problem(make_residual(w * F), phi, lower, upper, off, **robust,
                   starts=tuple(np.clip(np.asarray(x, float), lower, upper) for x in _starts(m, v, F)))
    if robust:  # Huber's covariance: C = [Σψ²/(n−p)] / [Σψ'/n]² (JᵀJ)⁻¹ (ψ = ℓ'/2 of the loss ℓ)
        psi, dpsi = prob.psi(resid)
        stats = summarize(psi / max(np.mean(dpsi), 1e-12), Jphi @ np.linalg.inv(A), names, th)
        stats.rss = float(resid @ resid)
        stats.rms = float(np.sqrt(stats.rss / resid.size))
    else:
        stats = summarize(resid, Jphi @ np.linalg.inv(A), names, th)
    if sigma is not None:  # report the residuals in N (the weights only shape the fit)
        stats.rss = float(np.sum((resid / w) ** 2))
        stats.rms = float(np.sqrt(stats.rss / resid.size))
    for i, j in off.items():
        if names[i] in at_bound:
            q = models.get(m).params[i]
            stats.warnings.append(f"{q.name} = {q.at_least}: {q.at_least_note}")
    params = models.get(m).params
    edges.apply(stats, prob, edges.physical_ranges(params, lower), params, intervals)
    if robust:
        stats.loss = dict(robust, objective=prob.objective(resid), scale2=edges.scale_of(prob, stats.dof))
    if n_boot:
        stats.bootstrap = bootstrap(make_residual, w * F, w * F - resid, best, lower, upper, n_boot, seed,
                                    transform=lambda x: A @ x, **robust)
        edges.snap_bootstrap(stats)
    out = LsqResult(list(names), th, stats, best.nfev, best.message, best.success, best.wall_time, notes)
    return out


#: the values of ``--loss`` (scipy's names): least squares, and two losses robust to outliers
LOSSES = ("linear", "soft_l1", "huber")


def map_scale(v, F, models_: tuple, loss: str = "huber") -> float:
    """The robust loss's scale c for a map: that of the robust fit of the candidate with the most parameters
    (the one whose residuals hold the least model error), for every candidate."""
    m = max(models_, key=lambda x: len(MAP_PARAMS[steady_map(x)]))
    return fit_map(v, F, m, loss=loss).stats.loss["f_scale"]


#: passes of a robust fit that re-estimate c from the residuals of the previous pass (the first: least squares)
ROBUST_PASSES = 3
#: Huber's tuning constant: c = 1.345 σ̂ gives 95 % efficiency at Gaussian errors (Huber 1981, § 7.7)
HUBER_K = 1.345


def robust_scale(resid: np.ndarray, p: int) -> float:
    """c = 1.345 σ̂, σ̂ = 1.4826 · MAD(r) · √(n/(n − p)) of the least-squares residuals r (a scale the
    outliers do not inflate; the factor corrects for the p fitted directions)."""
    r = np.asarray(resid, float)
    mad = 1.4826 * float(np.median(np.abs(r - np.median(r))))
    if mad <= 0:
        mad = float(np.sqrt(np.mean(r ** 2))) or 1e-12
    return HUBER_K * mad * float(np.sqrt(r.size / max(r.size - p, 1)))


def _tau2(e: np.ndarray, sd: np.ndarray, dof: int) -> float:
    """Between-point variance τ² ≥ 0 with Σ e_j²/(sd_j² + τ²) = dof (Paule & Mandel, J. Res. NBS 87, 1982).

    A plateau's mean differs from the steady map by more than its samples' noise when it is not
    quite steady (v oscillating under a curved F(v)): that share is the same for every point.
    """
    import scipy.optimize

    def g(t2):
        return float(np.sum(e ** 2 / (sd ** 2 + t2))) - max(dof, 1)

    if g(0.0) <= 0:
        return 0.0
    return float(scipy.optimize.brentq(g, 0.0, float(np.sum(e ** 2))))


def _jacobian(residual, x, lower, rel=1e-6) -> np.ndarray:
    """Central differences of r at x (one-sided forward at a lower bound)."""
    r0 = residual(x)
    J = np.empty((r0.size, x.size))
    for i in range(x.size):
        h = rel * max(abs(x[i]), 1e-8)
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        if x[i] - h < lower[i]:
            J[:, i] = (residual(xp) - r0) / h
        else:
            xm[i] -= h
            J[:, i] = (residual(xp) - residual(xm)) / (2 * h)
    return J


def map_band(v_grid: np.ndarray, model: str, values: dict, cov: np.ndarray, dof: int) -> tuple[np.ndarray, np.ndarray]:
    """F̂(v) on ``v_grid`` and its 95 % half-width t·sqrt(g C gᵀ), g = ∂F/∂θ (delta method).

    ``values`` and ``cov`` are the map parameters (:data:`MAP_PARAMS` order) and their covariance;
    a parameter with an infinite standard error makes the band infinite where it matters.
    """
    import scipy.stats

    m = steady_map(model)
    names = MAP_PARAMS[m]
    th = np.asarray([values[n] for n in names], float)

    def f(x):
        return map_force(v_grid, m, dict(zip(names, x)))

    G = _jacobian(f, th, np.full(th.size, -np.inf))
    tq = scipy.stats.t.ppf(0.975, max(dof, 1))
    with np.errstate(invalid="ignore"):
        var = np.einsum("ij,jk,ik->i", G, np.nan_to_num(cov, nan=0.0), G)
    return f(th), tq * np.sqrt(np.clip(var, 0, None))


__all__ = ["fit_map", "map_scale", "robust_scale", "LOSSES", "map_force", "map_band", "MAP_PARAMS", "UNITS"]
