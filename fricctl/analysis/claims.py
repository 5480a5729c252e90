"""The seed paper's claims, checked against a set of results.

Each claim gets a verdict — ``supported``, ``not supported``, ``partly supported`` or
``not evaluated (missing …)`` — and the numbers that decide it. Runs are found by their figure
group (``figN`` prefix of the file or run name, see :func:`fricctl.report.figure_group`) and by
what they are (controller kind, friction model, design model, compensator), so renamed files still
work as long as the prefix is kept.

Criteria (stated in the report next to each verdict):

(a) fig1: ``ise_position`` of NOC < that of LQR (frictionless plant, same θ0).
(b) fig2/fig3: for each static-friction model (Coulomb/Da Vinci, exponential, LuGre) that has both an
    LQR (fig2) and a NOC (fig3) run, NOC copes where LQR does not: NOC is stabilised, and LQR is not
    or its residual (limit-cycle amplitude + |steady-state error| of p; a stuck cart with an offset
    counts as well as a limit cycle) is at least twice NOC's.
(c) lugre_aad: AAD removes the limit cycle: ``after`` lc amplitude ≤ 0.1 × ``before``.
(d) sigmoid vs Dirac domain of attraction: from a domain-of-attraction sweep (stabilised fraction of
    the (θ0, ω0) grid per sign smoothing, or largest stabilised |θ0|), else from the fig6 runs (only
    decisive when exactly one of the two is stabilised from θ0 = 0.08).
(e) fig7 vs the fig2 LuGre LQR run: ``lc_amplitude`` ratio ≥ 5 ("about tenfold", within a factor 2).

Per rig: :func:`evaluate_claims_by_rig` splits the runs and sweeps by the rig preset of their stored
config (``ideal`` when the file has no rig section) and evaluates every claim on each rig alone, so an
IP02 run is never compared with an ideal one. A run named with a prefix before its figure
(``rig_fig3_noc_lugre``, ``ip02_fig1_lqr``) still counts for its figure (:func:`claim_group`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from fricctl.analysis.registry import fmt, is_numeric_column, number
from fricctl.sim.status import Status

STATIC_MODELS = ("coulomb", "exponential", "lugre")


@dataclass
class Claim:
    """One claim's outcome."""

    key: str
    statement: str
    verdict: str
    evidence: str
    criterion: str
    cost: str = ""  # what the deciding runs spend: ∫u² dt and peak |u| of each
    rig: str = "ideal"  # rig preset of the runs the claim was evaluated on


_FIG_AFTER_PREFIX = re.compile(r"(?:^|_)(fig\d+)", re.IGNORECASE)


def claim_group(r) -> str:
    """Figure group of a run for the claims: its ``group``, else a ``figN`` after a ``_``-separated prefix
    of its file stem or name (``rig_fig1_lqr`` → ``fig1``), else ``group`` as it is."""
    g = getattr(r, "group", "runs")
    if g and g != "runs":
        return g
    for n in (Path(str(getattr(r, "path", "") or "")).stem, str(getattr(r, "name", "") or "")):
        m = _FIG_AFTER_PREFIX.search(n)
        if m:
            return m.group(1).lower()
    return g


def rig_of(x) -> str:
    """Rig preset of a run or sweep (its ``rig`` label up to the first comma: ``quanser_ip02, 500 Hz`` →
    ``quanser_ip02``); ``ideal`` when it has none."""
    return str(getattr(x, "rig", None) or "ideal").split(",")[0].strip() or "ideal"


def rigs_of(runs, sweeps) -> list:
    """The rig presets present among runs and sweeps, ``ideal`` first (``["ideal"]`` when there are none)."""
    rigs = {rig_of(x) for x in list(runs) + list(sweeps)} or {"ideal"}
    return sorted(rigs, key=lambda k: (k != "ideal", k))


def peak_force(r) -> float | None:
    """Largest |u| over a run (N): the ``peak_force`` metric, else its stored force series."""
    v = number(r.metrics.get("peak_force"))
    if v is not None:
        return v
    u = getattr(r, "u", None)
    try:
        return float(max(abs(float(x)) for x in u)) if u is not None and len(u) else None
    except (TypeError, ValueError):
        return None


def costs(*named) -> str:
    """``∫u² dt NOC5 0.52 vs LQR 0.66 N² s; peak |u| 90 vs 12 N`` for (name, run) pairs ('' if nothing is known)."""
    parts = []
    for what, unit, get in (("∫u² dt", "N² s", lambda r: number(r.metrics.get("control_energy"))),
                            ("peak |u|", "N", peak_force)):
        vals = [(n, get(r)) for n, r in named]
        if all(v is None for _, v in vals):
            continue
        parts.append(f"{what} " + " vs ".join(f"{n} {_f(v)}" for n, v in vals) + f" {unit}")
    return "; ".join(parts)


def _f(v, spec="{:.3g}"):
    """A number in evidence text (bools and numeric strings as numbers too); anything else as str."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        return str(v)
    return fmt(x, spec)



def _pick(runs, group=None, **want):
    """Runs (in group if given, and it has any) whose properties match ``want``."""
    pool = [r for r in runs if group is None or claim_group(r) == group]
    out = []
    for r in pool:
        ok = True
        for k, v in want.items():
            val = getattr(r, k)
            if callable(v):
                ok = ok and bool(v(val))
            else:
                ok = ok and val == v
        if ok:
            out.append(r)
    return out


def _metric(key, *runs) -> tuple:
    """``key`` of each run's metrics as a finite float or None."""
    return tuple(number(r.metrics.get(key)) for r in runs)


def _stab(r) -> bool:
    return bool(r.metrics.get("stabilized", False))


def end_stop(r) -> str:
    """``hit the right end stop at 0.287 s`` when the run ended at a track limit, else ''."""
    solver = getattr(r, "solver", None) or {}
    st = str(r.metrics.get("status", "") or solver.get("status", ""))
    if st != Status.HIT_TRACK_LIMIT.value:
        return ""
    side = {1: "right ", -1: "left "}.get(int(number(solver.get("track_side")) or 0), "")
    t = number(solver.get("track_time", solver.get("t_end")))
    return f"hit the {side}end stop" + (f" at {_f(t)} s" if t is not None else "")


def _stops(*named) -> str:
    """``; NOC5 hit the right end stop at 0.287 s`` for (name, run) pairs that ended at a track limit."""
    return "".join(f"; {n} {end_stop(r)}" for n, r in named if end_stop(r))


def _not_aug(dm) -> bool:
    return dm != "augmented"


def _no_comp(c) -> bool:
    return c == "none"


def _missing(key, statement, criterion, needed) -> Claim | None:
    """A ``not evaluated`` claim naming the runs of ``needed`` ((name, runs) pairs) that are absent, else None."""
    missing = [n for n, rs in needed if not rs]
    if missing:
        return Claim(key, statement, f"not evaluated (missing {', '.join(missing)})", "–", criterion)
    return None


def claim_a(runs, sweeps) -> Claim:
    """(a) NOC beats LQR in error energy (fig1)."""
    st = "NOC beats LQR in error energy (Fig. 1: frictionless, θ0 = 0.5232)"
    crit = "ise_position(NOC) < ise_position(LQR)"
    lqr = _pick(runs, "fig1", controller_kind="lqr")
    noc = _pick(runs, "fig1", controller_kind="noc")
    absent = _missing("a", st, crit, (("fig1 LQR run", lqr), ("fig1 NOC run", noc)))
    if absent:
        return absent
    L, N = lqr[0], noc[0]
    el, en = _metric("ise_position", L, N)
    if el is None or en is None:
        return Claim("a", st, "not evaluated (missing ise_position)", "–", crit)
    ev = f"ise_position NOC{N.order} {_f(en)} vs LQR {_f(el)} m² s (ratio {_f(en / el if el else math.inf)})"
    cl, cn = _metric("cost", L, N)
    if cl is not None and cn is not None:
        ev += f"; for information, cost J NOC {_f(cn)} vs LQR {_f(cl)}"
    if not _stab(N) or not _stab(L):
        ev += f"; stabilised: NOC {_stab(N)}, LQR {_stab(L)}"
    ev += _stops((f"NOC{N.order}", N), ("LQR", L))
    # a run cut short at an end stop has a truncated ISE: it failed, whatever its number
    verdict = "supported" if en < el else "not supported"
    if end_stop(N):
        verdict = "not supported (" + ("both runs hit" if end_stop(L) else "NOC hit") + " the track limit)"
    elif end_stop(L):
        verdict = "supported (LQR hit the track limit)"
    return Claim("a", st, verdict, ev, crit, costs((f"NOC{N.order}", N), ("LQR", L)))


def residual(r):
    """Tail deviation of p from p_ref: limit-cycle amplitude + |steady-state error| (m)."""
    a, s = number(r.metrics.get("lc_amplitude")), number(r.metrics.get("steady_state_error"))
    if a is None and s is None:
        return None
    return (a or 0.0) + abs(s or 0.0)


def claim_b(runs, sweeps) -> Claim:
    """(b) NOC copes with static friction where LQR does not (fig2 vs fig3)."""
    st = "NOC copes with static friction where LQR does not (Figs. 2–3)"
    crit = ("per static model: NOC stabilised and (LQR not stabilised or residual(LQR) ≥ 2 × residual(NOC)), "
            "residual = lc_amplitude + |steady_state_error| of p; a residual set by round-off (≈, "
            "simulation.roundoff_check) leaves the model not decided")
    parts, verdicts, missing, spent, undecided = [], [], [], [], []
    for fm in STATIC_MODELS:
        lq = _pick(runs, "fig2", controller_kind="lqr", friction_model=fm, design_model=_not_aug,
                   compensator=_no_comp)
        nc = _pick(runs, "fig3", controller_kind="noc", friction_model=fm, design_model=_not_aug,
                   compensator=_no_comp)
        if not lq or not nc:
            missing.append(f"{fm}: " + " and ".join(x for x, y in (("fig2 LQR", lq), ("fig3 NOC", nc)) if not y))
            continue
        L, N = lq[0], nc[0]
        rl, rn = residual(L), residual(N)
        ok = _stab(N) and (not _stab(L) or (rl is not None and rn is not None and rl >= 2 * rn))
        verdicts.append(ok)
        c = costs((f"NOC{N.order}", N), ("LQR", L))
        if c:
            spent.append(f"{fm}: {c}")
        part = f"{fm}: LQR stab={_stab(L)} residual={_f(rl)} m, NOC{N.order} stab={_stab(N)} residual={_f(rn)} m"
        ro = [r.name for r in (L, N) if {"lc_amplitude", "steady_state_error"} & getattr(r, "roundoff_flagged", set())]
        if ro and _stab(L) and _stab(N):  # the residual decides, and round-off sets it: no verdict on this model
            verdicts.pop()
            undecided.append(fm)
            part += f" (≈ set by round-off in {', '.join(ro)})"
        parts.append(part + _stops(("LQR", L), (f"NOC{N.order}", N)).replace(";", ","))
    if undecided and not verdicts:
        return Claim("b", st, f"not decided (round-off: {', '.join(undecided)})", "; ".join(parts), crit,
                     "; ".join(spent))
    if not verdicts:
        return Claim("b", st, f"not evaluated (missing {'; '.join(missing)})", "–", crit)
    if all(verdicts):
        v = "supported"
    elif any(verdicts):
        v = f"partly supported ({sum(verdicts)} of {len(verdicts)} models)"
    else:
        v = "not supported"
    if undecided:
        v += f"; not decided (round-off): {', '.join(undecided)}"
    ev = "; ".join(parts) + (f" (missing {'; '.join(missing)})" if missing else "")
    th = sorted({_f(r.theta0) for r in runs if claim_group(r) in ("fig2", "fig3") and getattr(r, "theta0", None) is not None})
    if th:
        ev += f" [θ0 used: {', '.join(th)} rad]"
    return Claim("b", st, v, ev, crit, "; ".join(spent))


def _before_after(metrics):
    """(before, after, key_before, key_after) lc amplitude of p; exact keys preferred."""
    def find(word):
        exact = f"{word}_lc_amplitude"
        if number(metrics.get(exact)) is not None:
            return number(metrics[exact]), exact
        for k in sorted(metrics):
            lk = k.lower()
            if "lc_amplitude" in lk and "theta" not in lk and word in lk and number(metrics[k]) is not None:
                return number(metrics[k]), k
        return None, None

    before, kb = find("before")
    after, ka = find("after")
    if before is not None and after is None and number(metrics.get("lc_amplitude")) is not None:
        after, ka = number(metrics["lc_amplitude"]), "lc_amplitude"
    return before, after, kb, ka


def claim_c(runs, sweeps) -> Claim:
    """(c) AAD removes the LuGre limit cycle (before/after metrics of the AAD run)."""
    st = "AAD removes the LuGre limit cycle (Figs. 4–5)"
    crit = "after_lc_amplitude ≤ 0.1 × before_lc_amplitude (p, over the tail)"
    cands = _pick(runs, None, compensator=lambda c: c.startswith("aad"), friction_model="lugre")
    if not cands:
        return Claim("c", st, "not evaluated (missing a LuGre run with the AAD compensator, e.g. lugre_aad)", "–", crit)
    for r in cands:
        before, after, kb, ka = _before_after(r.metrics)
        if before is not None and after is not None:
            ratio = after / before if before > 0 else math.inf
            ev = f"{r.name}: {ka} {_f(after)} m vs {kb} {_f(before)} m (after/before {_f(ratio)}), stabilised {_stab(r)}"
            if rig_of(r) != "ideal":
                ev += f" (rig {r.rig})"
            ev += _stops(("the run", r))
            sb, sa = number(r.metrics.get("before_steady_state_error")), number(r.metrics.get("after_steady_state_error"))
            if sb is not None and sa is not None:
                ev += f"; for information, steady-state error before {_f(sb)} m, after {_f(sa)} m"
            ok = before > 0 and after <= 0.1 * before
            verdict = "supported" if ok else "not supported"
            if ok and sa is not None and abs(sa) > max(0.05, 2 * abs(sb or 0.0)):
                verdict += f" (but the cart ends {_f(abs(sa))} m off the reference)"
            return Claim("c", st, verdict, ev, crit, costs(("with AAD", r)))
    return Claim("c", st, f"not evaluated (missing before/after lc_amplitude metrics in {cands[0].name})", "–", crit)


def _sign_of(v) -> str | None:
    s = str(v).lower()
    return "sigmoid" if "sigmoid" in s else "dirac" if "dirac" in s else None


def _doa_from_sweep(sw):
    """{controller: {sign: (stabilised fraction, largest stabilised |θ0| at ω0≈0, n)}} or None.

    The sign smoothing is read from any column whose values name ``sigmoid``/``dirac`` (e.g. the
    axis ``controller.design.smoothing.sign`` or a ``label`` column); points are compared within the
    same controller kind.
    """
    df = sw.table
    cols = {str(c).lower(): c for c in df.columns}
    th = next((cols[c] for c in ("theta0", "theta_0", "initial_theta", "plant.initial.theta") if c in cols), None)
    om = next((cols[c] for c in ("omega0", "omega_0", "initial_omega", "plant.initial.omega") if c in cols), None)
    st = next((cols[c] for c in ("stabilized", "stable") if c in cols), None)
    if th is None or st is None:
        return None
    if "status" in cols:
        df = df[df[cols["status"]].astype(str) != Status.PENDING.value]
    sign_col = None
    for c in df.columns:
        if not is_numeric_column(df[c]) and {_sign_of(v) for v in df[c].unique()} >= {"sigmoid", "dirac"}:
            sign_col = c
            break
    if sign_col is None:
        return None
    ctrl = cols.get("controller")
    out: dict = {}
    keys = [ctrl, sign_col] if ctrl is not None and ctrl != sign_col else [sign_col]
    for gk, sub in df.groupby(keys):
        gk = gk if isinstance(gk, tuple) else (gk,)
        ck, sk = (gk[0], gk[-1]) if len(gk) == 2 else ("all", gk[0])
        name = _sign_of(sk)
        if name is None:
            continue
        ok = sub[st].astype(bool)
        zero = sub if om is None else sub[sub[om].astype(float).abs() <= sub[om].astype(float).abs().min() + 1e-12]
        zs = zero[zero[st].astype(bool)]
        big = float(zs[th].astype(float).abs().max()) if len(zs) else 0.0
        key = str(ck)
        out.setdefault(key, {})[name] = (float(ok.mean()) if len(sub) else 0.0, big, len(sub))
    out = {k: v for k, v in out.items() if {"sigmoid", "dirac"} <= set(v)}
    return out or None


def claim_d(runs, sweeps) -> Claim:
    """(d) Sigmoid smoothing gives a larger domain of attraction than Dirac."""
    st = "Sigmoid smoothing gives a larger domain of attraction than Dirac (Fig. 6)"
    crit = ("DOA sweep: stabilised fraction of the (θ0, ω0) grid, sigmoid > Dirac (per controller); fig6 runs "
            "decide only if exactly one is stabilised")
    for sw in sweeps:
        if "doa" not in sw.sweep_kind.lower() and "attraction" not in sw.sweep_kind.lower():
            continue
        d = _doa_from_sweep(sw)
        if d:
            parts, wins, ties = [], [], 0
            for ck, v in sorted(d.items()):
                (fs, bs, ns), (fd, bd, nd) = v["sigmoid"], v["dirac"]
                if fs == fd:
                    ties += 1
                    parts.append(f"{ck}: equal stabilised fractions {_f(fs)} ({ns}/{nd} pts)")
                    continue
                wins.append(fs > fd)
                parts.append(f"{ck}: stabilised fraction sigmoid {_f(fs)} vs Dirac {_f(fd)} ({ns}/{nd} pts), "
                             f"largest stabilised |θ0| at ω0≈0: {_f(bs)} vs {_f(bd)} rad")
            if not wins:
                v = "inconclusive (the grid does not separate sigmoid and Dirac: equal stabilised fractions)"
            else:
                v = "supported" if all(wins) else "not supported" if not any(wins) else \
                    f"partly supported ({sum(wins)} of {len(wins)} controllers)"
                if ties:
                    v += f"; {ties} controller(s) tied"
            return Claim("d", st, v, f"{sw.name}: " + "; ".join(parts), crit)
    sig = _pick(runs, "fig6", design_model="augmented", sign_smoothing="sigmoid")
    dir_ = _pick(runs, "fig6", design_model="augmented", sign_smoothing="dirac")
    if not sig or not dir_:
        miss = [n for n, rs in (("sigmoid", sig), ("Dirac", dir_)) if not rs]
        return Claim("d", st, f"not evaluated (missing a sigmoid-vs-Dirac DOA sweep and fig6 {' and '.join(miss)} "
                              "runs)", "–", crit)
    pairs = []
    decisive = []
    for s in sig:
        d = next((x for x in dir_ if x.controller_kind == s.controller_kind), None)
        if d is None:
            continue
        pairs.append(f"{s.controller_kind.upper()}: sigmoid stab={_stab(s)} lc={_f(s.metrics.get('lc_amplitude'))} m, "
                     f"Dirac stab={_stab(d)} lc={_f(d.metrics.get('lc_amplitude'))} m"
                     + _stops(("sigmoid", s), ("Dirac", d)).replace(";", ","))
        if _stab(s) != _stab(d):
            decisive.append(_stab(s))
    ev = "; ".join(pairs) or "no sigmoid/Dirac pair with the same controller"
    if decisive:
        v = "supported" if all(decisive) else "not supported" if not any(decisive) else "partly supported"
        spent = "; ".join(costs(("sigmoid", s), ("Dirac", d)) for s in sig for d in dir_
                          if d.controller_kind == s.controller_kind)
        return Claim("d", st, v, ev + " (single initial state, not a full DOA)", crit, spent)
    return Claim("d", st, "not evaluated (missing a sigmoid-vs-Dirac DOA sweep; the fig6 runs from one initial "
                          "state do not separate the two)", ev, crit)


def claim_e(runs, sweeps) -> Claim:
    """(e) The sqrt(v²+ε) augmented design cuts the oscillation amplitude about tenfold."""
    st = "The sqrt(v²+ε) augmented LuGre design cuts the oscillation amplitude about tenfold (Fig. 7 vs Fig. 2)"
    crit = "lc_amplitude(fig2 LuGre LQR) / lc_amplitude(fig7) ≥ 5"
    aug = _pick(runs, "fig7", friction_model="lugre", design_model="augmented")
    base = _pick(runs, "fig2", friction_model="lugre", controller_kind="lqr", design_model=_not_aug,
                 compensator=_no_comp)
    absent = _missing("e", st, crit, (("fig7 augmented LuGre run", aug), ("fig2 LuGre LQR run", base)))
    if absent:
        return absent
    A, B = aug[0], base[0]
    aa, ab = _metric("lc_amplitude", A, B)
    if aa is None or ab is None:
        return Claim("e", st, "not evaluated (missing lc_amplitude)", "–", crit)
    ratio = ab / aa if aa > 0 else math.inf
    ev = (f"lc_amplitude {B.name} {_f(ab)} m vs {A.name} {_f(aa)} m: ratio {_f(ratio)}× "
          f"(θ0 {_f(B.theta0)} vs {_f(A.theta0)} rad; stabilised {_stab(B)} / {_stab(A)})")
    sb, sa = _metric("steady_state_error", B, A)
    if sb is not None and sa is not None:
        ev += f"; for information, steady-state error {_f(sb)} vs {_f(sa)} m"
    ev += _stops(("fig2", B), ("fig7", A))
    spent = costs(("augmented (fig7)", A), ("viscous design (fig2)", B))
    if not _stab(A):
        return Claim("e", st, "not supported", ev + "; augmented run not stabilised", crit, spent)
    return Claim("e", st, "supported" if ratio >= 5 else "not supported", ev, crit, spent)


CLAIMS = (claim_a, claim_b, claim_c, claim_d, claim_e)


def comparison_runs(runs) -> list:
    """[(key, title, [runs])] that claims (b) and (e) compare across figure groups (for overlay plots), per rig
    (keys and titles of a rig other than ``ideal`` end with the rig's name)."""
    out = []
    for rig in rigs_of(runs, []):
        mine = [r for r in runs if rig_of(r) == rig]
        sfx, tsfx = ("", "") if rig == "ideal" else (f"_{rig}", f" (rig {rig})")
        for fm in STATIC_MODELS:
            lq = _pick(mine, "fig2", controller_kind="lqr", friction_model=fm, design_model=_not_aug,
                       compensator=_no_comp)
            nc = _pick(mine, "fig3", controller_kind="noc", friction_model=fm, design_model=_not_aug,
                       compensator=_no_comp)
            if lq and nc:
                out.append((f"b_{fm}{sfx}", f"claim (b), {fm}: LQR (fig2) vs NOC (fig3){tsfx}", [lq[0], nc[0]]))
        aug = _pick(mine, "fig7", friction_model="lugre", design_model="augmented")
        base = _pick(mine, "fig2", friction_model="lugre", controller_kind="lqr", design_model=_not_aug,
                     compensator=_no_comp)
        if aug and base:
            out.append((f"e{sfx}", "claim (e): LuGre, viscous-design LQR (fig2) vs sqrt(v²+ε) augmented design "
                                   f"(fig7){tsfx}", [base[0], aug[0]]))
    return out


#: figure groups each claim reads (to name failed configs when inputs are missing)
CLAIM_GROUPS = {"a": ("fig1",), "b": ("fig2", "fig3"), "c": ("lugre_aad", "aad"), "d": ("fig6", "doa"),
                "e": ("fig7", "fig2")}


def evaluate_claims(runs, sweeps, failed: list | None = None) -> list:
    """Evaluate every claim.

    Parameters
    ----------
    runs, sweeps : list
        :class:`fricctl.report.RunData` and :class:`fricctl.report.SweepData`.
    failed : list of str, optional
        Paths of configs that failed to run; named in 'not evaluated' verdicts they may explain.

    Returns
    -------
    list of Claim
        In the order (a)–(e).
    """
    out = []
    for fn in CLAIMS:
        key = fn.__name__.split("_")[-1]
        try:
            c = fn(runs, sweeps)
        except Exception as exc:  # noqa: BLE001 - one odd input must not hide the other claims
            c = Claim(key, fn.__name__, f"not evaluated (error: {type(exc).__name__}: {exc})", "–", "")
        if failed and c.verdict.startswith(("not evaluated", "partly")):
            hit = [Path(n).name for n in failed if any(g in str(n).lower() for g in CLAIM_GROUPS[key])]
            if hit:
                c.verdict += f"; failed config(s): {', '.join(hit)}"
        out.append(c)
    return out


def evaluate_claims_by_rig(runs, sweeps, failed: list | None = None) -> list:
    """Every claim evaluated separately on each rig present (:func:`rigs_of`).

    A failed config counts for the rigs other than ``ideal`` when it sits in a ``rig`` folder
    (``configs/rig/…``), else for ``ideal``.

    Returns
    -------
    list of Claim
        Ordered by claim, then rig (``ideal`` first); :attr:`Claim.rig` says which.
    """
    per = []
    for rig in rigs_of(runs, sweeps):
        fl = [n for n in (failed or []) if ("rig" in Path(str(n)).parts) == (rig != "ideal")]
        cl = evaluate_claims([r for r in runs if rig_of(r) == rig], [s for s in sweeps if rig_of(s) == rig], fl)
        for c in cl:
            c.rig = rig
        per.append(cl)
    return [c for group in zip(*per) for c in group]
