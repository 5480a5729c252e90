"""Model choice by information criteria (Akaike 1974; Schwarz 1978).

For least squares with Gaussian errors of unknown variance, over data blocks b (a friction map, a
measured position record …) each with its own variance, n_b data and residual sum RSS_b, and k
fitted parameters in all::

    AIC = Σ_b n_b ln(RSS_b / n_b) + 2 k
    BIC = Σ_b n_b ln(RSS_b / n_b) + k ln(Σ_b n_b)

The candidate with the smallest BIC is chosen (BIC is consistent: with enough data it picks the
true model among nested candidates, where AIC keeps a chance of over-fitting); AIC is reported too.
"""

from __future__ import annotations

import math

#: Floor of RSS_b / n_b (a perfect fit would make ln(0) = −∞).
_FLOOR = 1e-300


def criteria(blocks: list[tuple[int, float]], k: int) -> dict:
    """{"aic", "bic", "n", "k"} of a fit whose data blocks are ``[(n_b, RSS_b), ...]``."""
    n = sum(nb for nb, _ in blocks)
    ll = sum(nb * math.log(max(rss / nb, _FLOOR)) for nb, rss in blocks if nb)
    return {"aic": ll + 2 * k, "bic": ll + k * math.log(max(n, 1)), "n": int(n), "k": int(k)}


def robust_criteria(objective: float, scale2: float, n: int, k: int) -> dict:
    """{"aic", "bic", "n", "k"} of a robust fit (Machado, *Robust model selection and M-estimation*,
    Econometric Theory 9, 1993): with the loss's sum L = Σ ℓ(r_i) and a scale σ̂² common to the candidates,

        AIC = L/σ̂² + 2k,    BIC = L/σ̂² + k ln n

    (for ℓ(r) = r² and a known σ², BIC up to a constant).
    """
    d = objective / max(scale2, _FLOOR)
    return {"aic": d + 2 * k, "bic": d + k * math.log(max(n, 1)), "n": int(n), "k": int(k)}


def choose(table: dict[str, dict], by: str = "bic") -> str:
    """The model with the smallest criterion ``by``; ties go to the first (fewest parameters) listed."""
    return min(table, key=lambda m: (table[m][by], list(table).index(m)))


__all__ = ["criteria", "robust_criteria", "choose"]
