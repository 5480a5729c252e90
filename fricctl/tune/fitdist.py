"""The identified distribution of a FIT.yaml (``fricctl identify``) and the samples ``fricctl tune`` draws from it.

Two routes, in this order:

1. **Bootstrap draws** (a step's ``bootstrap.draws: {names: [...], values: [[...], ...]}``, written by
   ``fricctl identify --bootstrap N``): the N replicates of every fitted parameter, jointly; ``fricctl
   tune`` takes them as they are (without replacement when it asks for no more than there are, else
   with replacement), so their correlation and any skew are kept.
2. **Multivariate normal** from each step's ``value``, ``stderr`` and ``correlation``, truncated to the
   declared bounds by rejection: a draw outside a parameter's ``physical_range`` (or, without one, the
   model's :class:`fricctl.physics.models.base.Param` bounds), or breaking an ``at_least`` pair
   (F_s ≥ F_c), is drawn again; the number of rejections is reported. Steps are independent blocks (FIT.yaml
   stores no covariance between the static map and the output-error step).

A parameter flagged ``at_bound`` has no meaningful linearised standard error (docs/identify.md § Parameters
at a bound): its normal is centred on the estimate (the bound) with the standard deviation
(hi − bound)/1.96 of its one-sided 95 % interval ``ci95`` (the profile interval), so that the truncated
draws — a half-normal — put 95 % of their mass inside that interval; its correlations are kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fricctl.errors import ConfigError

#: A FIT's parameter → the run config's field.
FIELD = "plant.friction.{}"
#: Largest share of rejected draws before the truncated normal is refused (the bounds cut nearly all of it).
MAX_REJECTED_SHARE = 0.99


@dataclass
class FitDistribution:
    """The fitted parameters of one FIT.yaml and how to draw them."""

    path: str
    model: str
    names: list
    nominal: np.ndarray  # the estimates (plant.friction of FIT.yaml)
    cov: np.ndarray | None = None  # the block-diagonal covariance (None: bootstrap draws only)
    lower: np.ndarray = None
    upper: np.ndarray = None
    strict: list = field(default_factory=list)  # per parameter: the lower bound is exclusive
    at_least: list = field(default_factory=list)  # (i, j): parameter i ≥ parameter j
    draws: np.ndarray | None = None  # bootstrap replicates (rows) over ``names``
    notes: list = field(default_factory=list)  # what was done (at-bound parameters, steps as blocks)
    friction: dict = field(default_factory=dict)  # plant.friction of the FIT (model and every field)

    @property
    def source(self) -> str:
        return "bootstrap draws" if self.draws is not None else "truncated multivariate normal"

    def inside(self, X: np.ndarray) -> np.ndarray:
        """Rows of ``X`` inside the bounds and the ``at_least`` pairs."""
        ok = np.all(X <= self.upper, axis=1)
        for i, s in enumerate(self.strict):
            ok &= X[:, i] > self.lower[i] if s else X[:, i] >= self.lower[i]
        for i, j in self.at_least:
            ok &= X[:, i] >= X[:, j]
        return ok & np.all(np.isfinite(X), axis=1)

    def sample(self, n: int, seed: int = 0) -> tuple[np.ndarray, dict]:
        """``n`` parameter sets (rows over :attr:`names`) and what was done (the output's sampling record)."""
        rng = np.random.default_rng(seed)
        info = {"distribution": self.source, "seed": int(seed), "n": int(n), "names": list(self.names),
                "nominal": [float(v) for v in self.nominal], "fit": self.path, "notes": list(self.notes)}
        if n == 0:
            return np.zeros((0, len(self.names))), {**info, "rejected": 0}
        if self.draws is not None:
            m = self.draws.shape[0]
            replace = n > m
            idx = rng.choice(m, size=n, replace=replace)
            info.update(rejected=0, n_draws=int(m), with_replacement=bool(replace))
            return self.draws[idx].copy(), info
        sd = np.sqrt(np.clip(np.diag(self.cov), 0, None))
        if not np.any(sd > 0):  # a zero-width distribution: every sample the estimate itself
            info.update(rejected=0)
            return np.tile(self.nominal, (n, 1)), info
        # the covariance's square root by eigen-decomposition (a correlation of ±1, or a zero variance, is fine)
        w, V = np.linalg.eigh(self.cov)
        L = V * np.sqrt(np.clip(w, 0, None))
        out, rejected, drawn, have = [], 0, 0, 0
        while have < n:
            k = max(64, 2 * (n - have))
            X = self.nominal + rng.standard_normal((k, len(self.names))) @ L.T
            ok = self.inside(X)
            need = n - have
            acc = np.flatnonzero(ok)
            if acc.size >= need:  # the draws up to the n-th accepted one: the rest were not needed
                last = int(acc[need - 1]) + 1
                ok, X = ok[:last], X[:last]
            out.append(X[ok])
            have += int(np.count_nonzero(ok))
            rejected += int(np.count_nonzero(~ok))
            drawn += ok.size
            if drawn >= 1000 and rejected > MAX_REJECTED_SHARE * drawn:
                raise ConfigError(f"{self.path}: the truncated normal of the fit rejects {rejected / drawn:.1%} of its "
                                  "draws (the bounds cut almost all of it); check the parameters' stderr and "
                                  "physical_range, or use bootstrap draws (fricctl identify --bootstrap N)")
        X = np.concatenate(out)
        info.update(rejected=int(rejected), drawn=int(drawn))  # drawn = n + rejected
        return X, info


def _num(v, where: str) -> float:
    if v is None:
        return math.nan
    try:
        return float(v)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: {v!r} is not a number") from None


def load_fit(path: str | Path) -> FitDistribution:
    """Read FIT.yaml into a :class:`FitDistribution` (ConfigError: one line naming the file and field)."""
    import fricctl.physics.models.registry as models
    from fricctl.experiment.config.loading import read_yaml

    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: no such file")
    data, _ = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: not a FIT.yaml (a mapping with plant.friction and fit)")
    fr = (data.get("plant") or {}).get("friction") if isinstance(data.get("plant"), dict) else None
    if not isinstance(fr, dict) or "model" not in fr:
        raise ConfigError(f"{path}: plant.friction: missing (a FIT.yaml of fricctl identify holds the fitted "
                          "plant.friction with its model)")
    model = str(fr["model"])
    law = models.get(model)
    lists = [q.name for q in law.params if q.shape == "per_element" and isinstance(fr.get(q.name), list)]
    if lists:  # GMS: k_i and α_i are tied through the break points (α_i = k_i Δ_i / F_s): no independent draws
        raise ConfigError(f"{path}: plant.friction.{lists[0]}: fricctl tune cannot sample the list-valued {model} "
                          f"parameters ({', '.join(lists)}: the element stiffnesses and shares, tied through the "
                          "break points) yet; tune on a model with scalar parameters (e.g. fricctl identify "
                          "--model lugre), or run the GMS fit itself with fricctl run CFG --set-file")
    fit = data.get("fit")
    steps = fit.get("steps") if isinstance(fit, dict) else None
    hint = f"run `fricctl identify DATA... --bootstrap N -o {path.name}` to fit with standard errors and draws"
    if not isinstance(steps, list) or not steps:
        raise ConfigError(f"{path}: fit.steps: no covariance (stderr, correlation) and no bootstrap draws to sample "
                          f"from; {hint}")
    declared = {q.name: q for q in law.params}
    names, nominal, blocks, notes, draws_blocks = [], [], [], [], []
    lower, upper, strict = [], [], []
    for si, st in enumerate(steps):
        where = f"{path}: fit.steps[{si}]"
        sn, vals = _step_values(st, where, declared, model, names)
        rng_lo, rng_hi, st_strict, sd = _ranges_and_sd(st["parameters"], sn, vals, declared, where, notes)
        strict += st_strict
        draws_blocks.append(_step_draws(st, sn, where))
        C = _step_cov(st, sn, sd, where, draws_blocks[-1] is not None, hint)
        blocks.append((sn, vals, C))
        names += sn
        nominal += list(vals)
        lower += rng_lo
        upper += rng_hi
    k = len(names)
    have_all_draws = all(d is not None for d in draws_blocks)
    draws = None
    if have_all_draws:
        m = min(d.shape[0] for d in draws_blocks)
        if len(draws_blocks) > 1:
            notes.append(f"bootstrap draws of {len(draws_blocks)} steps paired row by row (first {m} rows of each)")
        draws = np.concatenate([d[:m] for d in draws_blocks], axis=1)
    cov = None
    if any(C is not None for _, _, C in blocks):
        cov = np.zeros((k, k))
        o = 0
        for sn, _, C in blocks:
            if C is not None:
                cov[o:o + len(sn), o:o + len(sn)] = C
            o += len(sn)
        if len(blocks) > 1:
            notes.append(f"the {len(blocks)} steps' parameters drawn as independent blocks (FIT.yaml stores no "
                         "covariance between steps)")
    if draws is None and (cov is None or any(C is None for _, _, C in blocks)):
        raise ConfigError(f"{path}: fit.steps: no covariance or bootstrap draws for every step; {hint}")
    pairs = [(names.index(q.name), names.index(q.at_least)) for q in law.params
             if q.name in names and q.at_least in names]
    friction = {k_: v for k_, v in fr.items()}
    # the FIT's plant.friction is the nominal (the estimate): check it agrees with the steps' values
    for n, v in zip(names, nominal):
        if n in friction and not math.isclose(float(friction[n]), v, rel_tol=1e-9, abs_tol=1e-15):
            raise ConfigError(f"{path}: plant.friction.{n} = {friction[n]} differs from fit.steps' value {v}")
        friction[n] = float(v)
    return FitDistribution(str(path), model, names, np.asarray(nominal, float), cov, np.asarray(lower, float),
                           np.asarray(upper, float), strict, pairs, draws, notes, friction)


def _step_values(st, where: str, declared: dict, model: str, names: list) -> tuple[list, np.ndarray]:
    """A step's parameter names (declared by the model, not fitted in an earlier step) and finite values."""
    pars = st.get("parameters") if isinstance(st, dict) else None
    if not isinstance(pars, dict) or not pars:
        raise ConfigError(f"{where}.parameters: missing")
    sn = list(pars)
    for n in sn:
        if n not in declared:
            raise ConfigError(f"{where}.parameters.{n}: not a parameter of the {model} model "
                              f"({', '.join(declared)})")
        if n in names:
            raise ConfigError(f"{where}.parameters.{n}: fitted in two steps")
    vals = np.array([_num(pars[n].get("value"), f"{where}.parameters.{n}.value") for n in sn])
    if not np.all(np.isfinite(vals)):
        bad = sn[int(np.flatnonzero(~np.isfinite(vals))[0])]
        raise ConfigError(f"{where}.parameters.{bad}.value: missing or not finite")
    return sn, vals


def _ranges_and_sd(pars: dict, sn: list, vals, declared: dict, where: str, notes: list):
    """Per parameter: the sampling range (its physical_range within the model's declared bounds), whether the
    lower end is strict, and the standard deviation (a parameter at a bound: from its one-sided interval)."""
    rng_lo, rng_hi, strict, sd = [], [], [], []
    for n, v in zip(sn, vals):
        p = pars[n]
        q = declared[n]
        pr = p.get("physical_range")
        lo = _num(pr[0], f"{where}.parameters.{n}.physical_range") if isinstance(pr, list) and len(pr) == 2 else math.nan
        hi = _num(pr[1], f"{where}.parameters.{n}.physical_range") if isinstance(pr, list) and len(pr) == 2 else math.nan
        lo = q.lower if math.isnan(lo) else max(lo, q.lower)
        hi = q.upper if math.isnan(hi) else min(hi, q.upper)
        rng_lo.append(lo)
        rng_hi.append(hi)
        strict.append(bool(q.strict) and lo <= q.lower)
        s = _num(p.get("stderr"), f"{where}.parameters.{n}.stderr")
        ab = p.get("at_bound")
        if ab in ("lower", "upper"):
            ci = p.get("ci95")
            end = _num(ci[1] if ab == "lower" else ci[0], f"{where}.parameters.{n}.ci95") \
                if isinstance(ci, list) and len(ci) == 2 else math.nan
            if math.isfinite(end):
                s_new = abs(end - v) / 1.96
                notes.append(f"{n} is at its {ab} bound ({v:.4g}): drawn as a half-normal from the bound with "
                             f"sd {s_new:.3g} (its one-sided 95 % interval ends at {end:.4g}), not its "
                             f"linearised stderr {s:.3g}")
                s = s_new
            else:
                notes.append(f"{n} is at its {ab} bound ({v:.4g}) without a finite one-sided interval: its "
                             f"linearised stderr {s:.3g} is used, truncated at the bound")
        sd.append(s)
    return rng_lo, rng_hi, strict, np.asarray(sd, float)


def _step_draws(st, sn: list, where: str):
    """The step's bootstrap replicates (rows over ``sn``), None if it has none."""
    bs = st.get("bootstrap") if isinstance(st.get("bootstrap"), dict) else {}
    dr = bs.get("draws")
    if not (isinstance(dr, dict) and dr.get("values")):
        return None
    dn = list(dr.get("names") or sn)
    D = np.asarray(dr["values"], dtype=float)
    if D.ndim != 2 or D.shape[1] != len(dn) or set(dn) != set(sn):
        raise ConfigError(f"{where}.bootstrap.draws: expected rows over the step's parameters {', '.join(sn)}")
    return D[:, [dn.index(n) for n in sn]]


def _step_cov(st, sn: list, sd, where: str, has_draws: bool, hint: str):
    """The step's covariance from its correlation and standard deviations (None where it has none but has
    draws; ConfigError where it has neither)."""
    corr = st.get("correlation")
    C = None
    if isinstance(corr, dict) and corr.get("matrix") is not None:
        cn = list(corr.get("names") or sn)
        R = np.array([[_num(c, f"{where}.correlation.matrix") for c in row] for row in corr["matrix"]], float)
        if R.shape != (len(cn), len(cn)) or set(cn) != set(sn):
            raise ConfigError(f"{where}.correlation: expected a {len(sn)}×{len(sn)} matrix over {', '.join(sn)}")
        R = R[np.ix_([cn.index(n) for n in sn], [cn.index(n) for n in sn])]
        R = np.where(np.isfinite(R), R, 0.0)
        np.fill_diagonal(R, 1.0)
        C = R * np.outer(sd, sd)
    elif len(sn) == 1 and np.isfinite(sd).all():
        C = np.diag(sd ** 2)
    if C is not None and not np.all(np.isfinite(C)):
        bad = [n for n, s in zip(sn, sd) if not math.isfinite(s)]
        if not has_draws:
            raise ConfigError(f"{where}.parameters.{(bad or sn)[0]}.stderr: not finite (the data do not determine "
                              f"it): no covariance to sample from; {hint}")
        C = None
    if C is None and not has_draws:
        raise ConfigError(f"{where}: no covariance (stderr, correlation) and no bootstrap draws to sample from; "
                          f"{hint}")
    return C


__all__ = ["FitDistribution", "load_fit", "FIELD"]
