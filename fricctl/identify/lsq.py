"""One nonlinear least-squares fit (scipy ``least_squares``) and its residual bootstrap.

Every route of ``fricctl identify`` (static map, output error) is a residual function r(θ) handed
to :func:`fit_lsq`; the statistics come from :func:`fricctl.identify.uncertainty.summarize`.

Residual bootstrap (Efron & Tibshirani, *An Introduction to the Bootstrap*, 1993, § 9.5): with
fitted values ŷ and centred residuals e, each replicate refits y* = ŷ + e*, e* drawn with replacement
from e √(n/(n − p)); the 2.5 and 97.5 percentiles of the refitted θ* are the bootstrap 95 % interval.
The factor: residuals at the optimum have mean square (n − p)/n of the errors' variance (p
directions are fitted away), and unscaled they make the interval too short by that much — measured on
24-point maps, 82–88 % coverage without it (Davison & Hinkley, *Bootstrap Methods and their
Application*, 1997, § 6.2.3, the modified residuals).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import least_squares

from fricctl.identify.uncertainty import FitStats, percentile_intervals, summarize

#: Solver settings of every fit (stored in FIT.yaml).
LSQ_OPTIONS = {"method": "trf", "x_scale": "jac", "xtol": 1e-12, "ftol": 1e-12, "gtol": 1e-12, "max_nfev": 400}


@dataclass
class LsqResult:
    names: list
    x: np.ndarray
    stats: FitStats
    nfev: int
    message: str
    success: bool
    wall_time: float
    notes: list = field(default_factory=list)


def fit_lsq(residual: Callable[[np.ndarray], np.ndarray], x0, names, lower, upper, *,
            jac: Callable | str = "3-point", loss: str = "linear", f_scale: float = 1.0) -> LsqResult:
    """Minimise ‖r(θ)‖² (or Σ ℓ(r) with a robust ``loss``, scale ``f_scale``) within the bounds; statistics
    at the optimum from the Jacobian."""
    robust = {} if loss == "linear" else {"loss": loss, "f_scale": f_scale}
    t0 = time.perf_counter()
    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    x0 = np.clip(np.asarray(x0, float), lower + 1e-12 * (1 + np.abs(lower)), upper)
    res = least_squares(residual, x0, jac=jac, bounds=(lower, upper), **robust, **LSQ_OPTIONS)
    span = np.where(np.isfinite(upper - lower), upper - lower, np.abs(res.x) + 1)
    at_bound = [n for n, x, lo, hi, s in zip(names, res.x, lower, upper, span)
                if abs(x - lo) <= 1e-9 * s or abs(hi - x) <= 1e-9 * s]
    stats = summarize(res.fun, res.jac, names, res.x, at_bound=at_bound)
    return LsqResult(list(names), res.x, stats, int(res.nfev), str(res.message), bool(res.status > 0),
                     time.perf_counter() - t0)


def bootstrap(make_residual: Callable[[np.ndarray], Callable], y: np.ndarray, yhat: np.ndarray, fit: LsqResult,
              lower, upper, n_boot: int, seed: int = 0, jac="3-point", transform=None, loss: str = "linear",
              f_scale: float = 1.0) -> dict:
    """Residual bootstrap of ``fit``: ``make_residual(y_star)`` gives the residual function on data y*.

    ``transform`` maps the solver's parameters to the reported ones (default: the same); ``loss`` and
    ``f_scale`` those of the fit (each replicate is refitted with them).
    """
    robust = {} if loss == "linear" else {"loss": loss, "f_scale": f_scale}
    rng = np.random.default_rng(seed)
    e = (y - yhat) - np.mean(y - yhat)
    e = e * np.sqrt(e.size / max(e.size - len(fit.names), 1))
    samples = []
    for _ in range(n_boot):
        ystar = yhat + rng.choice(e, size=e.size, replace=True)
        res = least_squares(make_residual(ystar), fit.x, jac=jac, bounds=(lower, upper), **robust, **LSQ_OPTIONS)
        samples.append(res.x if transform is None else transform(res.x))
    out = percentile_intervals(np.asarray(samples), fit.names)
    out["n"] = int(n_boot)
    out["seed"] = int(seed)
    out["draws"] = np.asarray(samples, dtype=float)  # the replicates (rows), for fricctl tune's samples
    return out


__all__ = ["fit_lsq", "bootstrap", "LsqResult", "LSQ_OPTIONS"]
