"""The batched metrics equal the one-row metrics and the numpy implementation they replace, bit for bit.

The compiled pass (:mod:`fricctl.analysis.compiled`) must give numpy's numbers: its sums are compared
with ``ndarray.sum``/``mean`` on every length up to 3000 and on signed zeros, NaN and ±inf; every metric
of :func:`compute_metrics_batch` with the numpy implementation of the metrics as it was before the
compiled pass (``_ref_batch`` below, kept here as the reference) on real batched trajectories: LuGre and
Coulomb (stick/slip) plants, a compensator, rows that diverged, a block plant, a full Q, several tails.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fricctl.analysis.compiled import np_mean, np_sum
from fricctl.analysis.metrics import compute_metrics, compute_metrics_batch
from fricctl.analysis.spectrum import hann_spectrum, parabolic_peak


def _bits(x) -> int:
    return int(np.float64(x).view(np.int64))


def _same(a: dict, b: dict) -> bool:
    """Same keys in the same order, same types, same numbers bit for bit (NaN = NaN)."""
    if list(a) != list(b):
        return False
    for k in a:
        if type(a[k]) is not type(b[k]):
            return False
        if isinstance(a[k], float):
            if not (_bits(a[k]) == _bits(b[k]) or (math.isnan(a[k]) and math.isnan(b[k]))):
                return False
        elif a[k] != b[k]:
            return False
    return True


# --- the numpy implementation the compiled pass replaces (reference; slow, one numpy call per row) ---

def _ref_trapz_rows(y, t):
    z = np.diff(t) * (y[:, 1:] + y[:, :-1]) / 2.0
    return np.array([r.sum() for r in z])


def _ref_quadratic_form(xs, Q):
    acc = np.zeros(np.shape(xs[0]))
    finite = all(np.isfinite(x).all() for x in xs)
    for i in range(Q.shape[0]):
        for j in range(Q.shape[1]):
            if Q[i, j] != 0.0 or not finite:
                acc += xs[i] * Q[i, j] * xs[j]
    return acc


def _ref_frequencies(t, Y, amp) -> list:
    if t.size < 8:
        return [0.0] * Y.shape[0]
    f, mag = hann_spectrum(t, Y, dt=float(np.median(np.diff(t))))
    if mag.shape[-1] < 3:
        return [0.0] * Y.shape[0]
    k = np.argmax(mag[:, 1:], axis=-1) + 1
    df = f[1] - f[0]
    return [float(parabolic_peak(mag[b], int(k[b]), local_max=False) * df) if amp[b] > 1e-6 else 0.0
            for b in range(Y.shape[0])]


def _ref_batch(t, X, u, *, Q=None, R=None, p_ref=0.0, tail_fraction=0.25, ball_theta=0.2, ball_p=1.0,
               converged_tol=0.01, reached_end=None, kind="cartpole") -> list[dict]:
    t = np.asarray(t, dtype=float)
    X = np.asarray(X, dtype=float)
    u = np.asarray(u, dtype=float)
    B = X.shape[0]
    reached_end = np.ones(B, bool) if reached_end is None else np.asarray(reached_end, bool)
    p = np.ascontiguousarray(X[:, :, 0])
    e = p_ref - p
    cols: dict = {}
    cols["ise_position"] = _ref_trapz_rows(e**2, t)
    cols["control_energy"] = _ref_trapz_rows(np.nan_to_num(u) ** 2, t)
    horizon = t[-1] - t[0]
    tail = t >= t[-1] - tail_fraction * horizon
    tt = t[tail]
    pt = p[:, tail]
    cols["steady_state_error"] = np.array([r.mean() for r in p_ref - pt])
    lc = 0.5 * (pt.max(axis=-1) - pt.min(axis=-1))
    cols["lc_amplitude"] = lc
    cols["lc_frequency_hz"] = _ref_frequencies(tt, pt, lc)
    cols["final_position"] = p[:, -1]
    cols["max_abs_position"] = np.max(np.abs(p), axis=-1)
    cols["peak_force"] = np.max(np.abs(np.nan_to_num(u)), axis=-1) if u.shape[-1] else np.zeros(B)
    far = np.abs(e) > 0.01
    last = far.shape[-1] - 1 - np.argmax(far[:, ::-1], axis=-1)
    settle = np.where(last + 1 < t.size, t[np.minimum(last + 1, t.size - 1)], np.inf)
    cols["settle_time_1cm"] = np.where(far.any(axis=-1), settle, t[0])
    cols["residual"] = lc + np.abs(cols["steady_state_error"])
    if kind == "cartpole":
        th = np.ascontiguousarray(X[:, :, 1])
        cols["ise_angle"] = _ref_trapz_rows(th**2, t)
        tht = th[:, tail]
        lct = 0.5 * (tht.max(axis=-1) - tht.min(axis=-1))
        cols["lc_amplitude_theta"] = lct
        cols["lc_frequency_theta_hz"] = _ref_frequencies(tt, tht, lct)
        cols["max_abs_theta"] = np.max(np.abs(th), axis=-1)
        xs = [p - p_ref, th, X[:, :, 2], X[:, :, 3]]
        Qm = np.eye(4) if Q is None else np.asarray(Q)[:4, :4]
        Rm = 1.0 if R is None else float(np.asarray(R).reshape(-1)[0])
        cols["cost"] = _ref_trapz_rows(_ref_quadratic_form(xs, Qm) + Rm * u**2, t)
        idx = np.flatnonzero(tail)
        h = idx.size // 2
        a1 = np.ptp(th[:, idx[:h]], axis=-1) if h > 1 else np.zeros(B)
        a2 = np.ptp(th[:, idx[h:]], axis=-1) if idx.size - h > 1 else np.zeros(B)
        growing = (a2 > 1.5 * a1 + 1e-3) & (a2 > ball_theta)
        th_tail = np.max(np.abs(tht), axis=-1)
        p_tail = np.max(np.abs(pt - p_ref), axis=-1)
        stab = reached_end & (th_tail <= ball_theta) & (p_tail <= ball_p) & ~growing
        cols["stabilized"] = stab
        cols["converged"] = stab & (th_tail <= converged_tol) & (p_tail <= converged_tol)
    else:
        cols["stabilized"] = reached_end.copy()
        cols["converged"] = reached_end & (np.max(np.abs(pt - p_ref), axis=-1) <= converged_tol) \
            & (np.max(np.abs(X[:, tail, 1]), axis=-1) <= converged_tol)
    flags = ("stabilized", "converged")
    conv = [(n, bool if n in flags else float, cols[n]) for n in cols]
    return [{n: typ(v[b]) for n, typ, v in conv} for b in range(B)]


def _ref_single(t, X, u, reached_end=True, **kw) -> dict:
    """The reference of :func:`compute_metrics`: non-finite p, θ samples dropped, then one row."""
    t, X, u = np.asarray(t, float), np.asarray(X, float), np.asarray(u, float)
    ok = np.all(np.isfinite(X[:, :2]), axis=1)
    t, X, u = t[ok], X[ok], u[ok]
    if t.size < 2:
        return {"stabilized": False, "converged": False, "n_samples": int(t.size)}
    return _ref_batch(t, X[None], u[None], reached_end=np.array([reached_end]), **kw)[0]


# --- the compiled sums are numpy's ---

def _cases(n, rng):
    yield rng.standard_normal(n) * 10.0 ** rng.uniform(-300, 300, n)  # magnitudes 1e-300 … 1e300
    yield rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 3, n)
    yield rng.choice(np.array([0.0, -0.0]), n)  # signed zeros only
    yield rng.choice(np.array([0.0, -0.0, 1.0, -1.0, 1e308, -1e308, 5e-324, np.inf, -np.inf, np.nan]), n)


def _sum_mismatches(lengths, rng) -> list:
    bad = []
    with np.errstate(all="ignore"):
        for n in lengths:
            for c, a in enumerate(_cases(n, rng)):
                pairs = [(a.sum(), np_sum(a, n))] + ([(a.mean(), np_mean(a, n))] if n else [])
                for ref, got in pairs:
                    if not (_bits(ref) == _bits(got) or (math.isnan(ref) and math.isnan(got))):
                        bad.append((n, c, ref, got))
    return bad


def test_compiled_sum_is_numpys_on_every_length():
    """np_sum/np_mean = ndarray.sum/mean bit for bit (the sign of a zero sum included) for n = 0 … 3000."""
    rng = np.random.default_rng(11)
    assert _sum_mismatches(range(3001), rng) == []
    # a sequential sum would differ: the comparison can fail (pairwise and sequential orders round differently)
    a = rng.standard_normal(3000) * 10.0 ** rng.uniform(-3, 3, 3000)
    seq = 0.0
    for v in a:
        seq += v
    assert _bits(seq) != _bits(a.sum())
    # numpy's reduction starts from +0: a sum of −0 alone is +0
    assert _bits(np_sum(np.array([-0.0, -0.0]), 2)) == _bits(0.0) == _bits(np.array([-0.0, -0.0]).sum())


def test_compiled_sum_is_numpys_on_long_arrays():
    rng = np.random.default_rng(12)
    assert _sum_mismatches([4097, 8191, 8192, 8193, 65536, 100_003, 300_000], rng) == []


# --- synthetic rows: every branch ---

def _rows(B=40, T=2001, seed=0):
    """Damped, limit-cycling and growing oscillations with noise: every metric branch is taken."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 20.0, T)
    X = np.zeros((B, T, 5))
    for b in range(B):
        amp, f, d = rng.uniform(0.001, 0.5), rng.uniform(0.1, 3.0), rng.uniform(-0.05, 0.4)
        X[b, :, 0] = 0.02 * b / B + amp * np.exp(-d * t) * np.sin(2 * np.pi * f * t) + 1e-4 * rng.standard_normal(T)
        X[b, :, 1] = 0.3 * amp * np.exp(-d * t) * np.cos(2 * np.pi * f * t + 0.3)
        X[b, :, 2] = np.gradient(X[b, :, 0], t)
        X[b, :, 3] = np.gradient(X[b, :, 1], t)
        X[b, :, 4] = 1e-3 * np.tanh(X[b, :, 2])
    u = rng.standard_normal((B, T))
    return t, X, u


@pytest.mark.parametrize("kind", ["cartpole", "block"])
def test_batch_rows_equal_single_rows_and_the_reference_exactly(kind):
    t, X, u = _rows()
    Q = np.diag([10.0, 50.0, 1.0, 2.0])
    reached = np.arange(X.shape[0]) % 7 != 3
    kw = dict(Q=Q, R=0.5, p_ref=0.01, tail_fraction=0.3, ball_theta=0.05, ball_p=0.2, converged_tol=0.01, kind=kind)
    batch = compute_metrics_batch(t, X, u, reached_end=reached, **kw)
    ref = _ref_batch(t, X, u, reached_end=reached, **kw)
    for b in range(X.shape[0]):
        one = compute_metrics(t, X[b], u[b], reached_end=bool(reached[b]), **kw)
        assert _same(batch[b], one) and _same(batch[b], ref[b]), b
    # the rows differ from one another (the comparison is not between copies of one number)
    assert len({m["lc_frequency_hz"] for m in batch}) > X.shape[0] // 2
    assert {m["stabilized"] for m in batch} == {True, False}


def test_special_values_give_the_references_numbers():
    """Zero tails (a zero limit cycle), non-finite velocities and forces, a full Q, short and whole tails."""
    t, X, u = _rows(B=12, T=401, seed=4)
    X[0] = 0.0  # at rest at the origin
    X[1, :, :2] = np.where(np.arange(401)[:, None] % 3 == 0, -0.0, 0.0)  # signed zeros only
    X[2, 100, 2] = np.inf  # a non-finite velocity: NaN cost (inf · 0) through the full and the zero weights
    X[3, 200:, 3] = np.nan
    u[4, 7] = np.nan
    u[5, 9] = -np.inf
    u[6, 300:] = np.inf
    X[7, :, 0] *= 1e200  # huge positions: inf energies
    rng = np.random.default_rng(5)
    A = rng.standard_normal((5, 5))
    Qfull = A @ A.T
    Qfull[1, 3] = Qfull[3, 1] = 0.0
    for tf in (0.25, 1.0, 0.01, 0.004, 1e-9):
        for Q in (None, Qfull, np.diag([0.0, 1.0, 0.0, 2.0])):
            kw = dict(Q=Q, R=np.array([[0.3]]), p_ref=0.0, tail_fraction=tf)
            with np.errstate(all="ignore"):
                got = compute_metrics_batch(t, X, u, **kw)
                ref = _ref_batch(t, X, u, **kw)
            for b in range(X.shape[0]):
                assert _same(got[b], ref[b]), (tf, b, got[b], ref[b])
    assert math.isnan(got[2]["cost"]) and got[0]["lc_amplitude"] == 0.0


def test_single_row_with_a_stopped_run_drops_its_nan_samples():
    t, X, u = _rows(B=1)
    X[0, 1500:] = np.nan  # the row stopped: no samples after
    m = compute_metrics(t, X[0], u[0], reached_end=False)
    ref = compute_metrics_batch(t[:1500], X[:, :1500], u[:, :1500], reached_end=np.array([False]))[0]
    assert _same(m, ref) and m["stabilized"] is False
    assert _same(m, _ref_single(t, X[0], u[0], reached_end=False))


def test_reference_quadratic_form_rounds_as_einsum():
    """The reference's quadratic form is einsum's (so the compiled cost, equal to it, is too)."""
    rng = np.random.default_rng(3)
    for full in (False, True):
        xd = rng.standard_normal((3001, 4)) * 10.0 ** rng.uniform(-4, 2, 4)
        Q = rng.standard_normal((4, 4))
        Q = Q @ Q.T if full else np.diag(rng.uniform(0.0, 100.0, 4))
        assert np.array_equal(_ref_quadratic_form(xd.T.copy(), Q), np.einsum("ti,ij,tj->t", xd, Q, xd))
    xd = rng.standard_normal((3001, 4))
    xd[::7, 1] = 0.0
    xd[::5, 2] = -0.0
    Q = np.array([[4.0, 0.0, -2.0, 0.0], [0.0, 0.0, 0.0, 0.0], [-2.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 3.0]])
    assert np.array_equal(_ref_quadratic_form(xd.T.copy(), Q), np.einsum("ti,ij,tj->t", xd, Q, xd))
    xd[10, 1] = np.inf
    assert np.array_equal(_ref_quadratic_form(xd.T.copy(), Q), np.einsum("ti,ij,tj->t", xd, Q, xd), equal_nan=True)


# --- real batched trajectories: every key of every row against the reference ---

def _ref_run_metrics(cfg, sim, u, info, met: dict) -> dict:
    """The reference of :func:`fricctl.experiment.measure._run_metrics`: status and stuck fraction by
    numpy's means, as before; the predicted cost (code the compiled pass did not change) as it computes it."""
    from fricctl.experiment.measure import _run_metrics

    met["status"] = str(sim.status)
    met["stuck_fraction"] = float(np.mean(sim.stuck)) if sim.stuck.size else 0.0
    if cfg.plant.friction.model == "lugre" and sim.x.size:
        vi = 2 if cfg.plant.kind == "cartpole" else 1
        met["stuck_fraction"] = float(np.mean(np.abs(sim.x[:, vi]) < 1e-4))
    if sim.x.size:  # the stick/slip metrics of every plant (tests/test_sigma0_study.py checks their values)
        from fricctl.analysis.metrics import stick_metrics

        sm = stick_metrics(sim.t, sim.x[:, 2 if cfg.plant.kind == "cartpole" else 1])
        del sm["breakaway_times"]
        met.update(sm)
    pred = _run_metrics(cfg, sim, u, info, {}).get("predicted_cost")
    if pred is not None:
        met["predicted_cost"] = pred
    return met


def _ref_metrics_for(cfg, sim, u, info) -> dict:
    from fricctl.experiment.measure import _weights

    m = cfg.metrics
    Q, R = _weights(cfg, info)
    met = _ref_single(sim.t, sim.x, u, Q=Q, R=R, p_ref=m.p_ref, tail_fraction=m.tail_fraction,
                      ball_theta=m.ball_theta, ball_p=m.ball_p, converged_tol=m.converged_tol,
                      reached_end=sim.success, kind=cfg.plant.kind)
    return _ref_run_metrics(cfg, sim, u, info, met)


REAL = {  # friction model, compensator, extra settings
    "lugre": ("lugre", None, {}),
    "coulomb-stick-slip": ("coulomb", None, {}),
    "lugre-feedforward": ("lugre", {"kind": "model_feedforward"}, {"metrics.p_ref": 0.01}),
    "coulomb-integral": ("coulomb", {"kind": "integral"}, {"metrics.tail_fraction": 0.5}),
    "lugre-short-tail": ("lugre", None, {"metrics.tail_fraction": 0.02, "metrics.ball_theta": 0.05}),
    "lugre-whole-horizon": ("lugre", None, {"metrics.tail_fraction": 1.0}),
}


def _real_batch(model, comp, extra):
    """21 rows of one batched run (θ0 from −1.2 to 1.2 rad, ω0 ∈ {−3, 0, 3} rad/s; the large ones diverge)."""
    from fricctl.experiment.batching import design_for
    from fricctl.experiment.build import build_problem, controller_block
    from fricctl.experiment.compensate import build_blocks
    from fricctl.experiment.config import set_dotted, validate
    from fricctl.sim.batch import run_batch

    base = {"plant": {"kind": "cartpole", "friction": {"model": model}},
            "controller": {"kind": "lqr", "design": {"model": "viscous"}},
            "simulation": {"t_final": 3.0, "dt_save": 0.01}}
    if comp:
        base["compensator"] = comp
    for k, v in extra.items():
        base = set_dotted(base, k, v)
    cfgs = [validate(set_dotted(set_dotted(base, "plant.initial.theta", float(th)), "plant.initial.omega", om))
            for th in np.linspace(-1.2, 1.2, 7) for om in (-3.0, 0.0, 3.0)]
    infos = [design_for(c) for c in cfgs]
    problems = []
    for c, i in zip(cfgs, infos):
        ctrl = controller_block(c, i)
        problems.append(build_problem(c, ctrl, build_blocks(c, ctrl, i) if c.compensators else []))
    res = run_batch(problems, rtol=1e-5, atol=1e-8)
    sims = [res.sim_result(b) for b in range(len(cfgs))]
    return cfgs, sims, [np.nan_to_num(s.u) for s in sims], infos


@pytest.mark.parametrize("case", list(REAL))
def test_real_batches_equal_the_reference_in_every_key(case):
    from fricctl.analysis.metrics import compute_metrics_rows
    from fricctl.experiment.measure import metrics_for, metrics_for_rows

    model, comp, extra = REAL[case]
    cfgs, sims, us, infos = _real_batch(model, comp, extra)
    ended = [b for b, s in enumerate(sims) if not s.success]
    assert 0 < len(ended) < len(sims)  # rows that diverged, on grids of their own (the end state appended)
    assert any(sims[b].t[-1] not in sims[0].t for b in ended)
    if model == "coulomb":
        assert sum(s.n_switches for s in sims) > 0  # stick/slip
    # the sweep's path, one by one and the reference
    rows = metrics_for_rows(cfgs, sims, us, infos)
    for b in range(len(sims)):
        ref = _ref_metrics_for(cfgs[b], sims[b], us[b], infos[b])
        assert _same(rows[b], ref), (case, b, rows[b], ref)
        assert _same(metrics_for(cfgs[b], sims[b], us[b], infos[b]), ref)
    # the rows that reached t_final as one batch, with a full Q; all rows on their own grids
    ok = [b for b, s in enumerate(sims) if s.success]
    rng = np.random.default_rng(7)
    A = rng.standard_normal((4, 4))
    for Q in (None, A @ A.T + np.diag([10.0, 100.0, 1.0, 1.0])):
        kw = dict(Q=Q, R=0.1, p_ref=0.005, tail_fraction=cfgs[0].metrics.tail_fraction, kind="cartpole")
        X, U = np.stack([sims[b].x for b in ok]), np.stack([us[b] for b in ok])
        got, ref = compute_metrics_batch(sims[ok[0]].t, X, U, **kw), _ref_batch(sims[ok[0]].t, X, U, **kw)
        assert all(_same(g, r) for g, r in zip(got, ref))
        got = compute_metrics_rows([s.t for s in sims], [s.x for s in sims], us, reached_end=[s.success for s in sims], **kw)
        for b, s in enumerate(sims):
            assert _same(got[b], _ref_single(s.t, s.x, us[b], reached_end=s.success, **kw)), b
    assert len({m["cost"] for m in rows}) > len(rows) // 2  # the rows differ (not copies of one number)


def test_block_plant_runs_equal_the_reference():
    """A block under the velocity-PI staircase (scipy engine), LuGre and Coulomb: the block's metrics."""
    from fricctl.analysis.metrics import compute_metrics_rows
    from fricctl.experiment.config import validate
    from fricctl.experiment.measure import metrics_for
    from fricctl.experiment.run import run_experiment

    runs = []
    for model in ("lugre", "coulomb"):
        for kp in (20.0, 50.0):
            cfg = validate({"plant": {"kind": "block", "mass": 1.0, "friction": {"model": model}},
                            "controller": {"kind": "velocity_pi", "kp": kp, "ki": 500.0, "v_min": 0.005,
                                           "v_max": 0.5, "steps": 2, "dwell": 0.5, "travel": 0.05},
                            "simulation": {"t_final": 2.0, "dt_save": 0.005}})
            runs.append(run_experiment(cfg))
    for r in runs:
        u = r.u[:, 0] if r.u.ndim == 2 else r.u
        ref = _ref_metrics_for(r.config, r.sim, u, r.controller)
        assert _same(metrics_for(r.config, r.sim, u, r.controller), ref)
        assert "ise_angle" not in ref and ref["stuck_fraction"] >= 0.0
    kw = dict(p_ref=0.01, tail_fraction=0.3, converged_tol=0.02, kind="block")
    got = compute_metrics_rows([r.sim.t for r in runs], [r.sim.x for r in runs], [r.sim.u for r in runs], **kw)
    for g, r in zip(got, runs):
        assert _same(g, _ref_single(r.sim.t, r.sim.x, r.sim.u, **kw))


def test_a_batch_row_with_non_finite_samples_is_measured_without_them():
    """As compute_metrics does (and the reference of one row): the finite samples alone; fewer than 2: not stabilized."""
    t, X, u = _rows(B=4, T=801, seed=9)
    X[1, 500:, 0] = np.nan  # a row that stopped
    X[2, 10, 1] = np.inf
    X[3, 1:, 1] = np.nan  # one finite sample
    got = compute_metrics_batch(t, X, u, reached_end=np.array([True, False, True, False]))
    for b, r in enumerate((True, False, True, False)):
        assert _same(got[b], _ref_single(t, X[b], u[b], reached_end=r)), b
    assert got[3] == {"stabilized": False, "converged": False, "n_samples": 1}
