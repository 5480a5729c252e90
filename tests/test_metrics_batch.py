"""The batched metrics equal the one-row metrics number for number (sweeps use the batched ones)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fricctl.analysis.metrics import compute_metrics, compute_metrics_batch


def _same(a: dict, b: dict) -> bool:
    if list(a) != list(b):
        return False
    return all(type(a[k]) is type(b[k]) and (a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k])
                                                              and math.isnan(b[k]))) for k in a)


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
def test_batch_rows_equal_single_rows_exactly(kind):
    t, X, u = _rows()
    Q = np.diag([10.0, 50.0, 1.0, 2.0])
    reached = np.arange(X.shape[0]) % 7 != 3
    kw = dict(Q=Q, R=0.5, p_ref=0.01, tail_fraction=0.3, ball_theta=0.05, ball_p=0.2, converged_tol=0.01, kind=kind)
    batch = compute_metrics_batch(t, X, u, reached_end=reached, **kw)
    for b in range(X.shape[0]):
        one = compute_metrics(t, X[b], u[b], reached_end=bool(reached[b]), **kw)
        assert _same(batch[b], one), b
    # the rows differ from one another (the comparison is not between copies of one number)
    assert len({m["lc_frequency_hz"] for m in batch}) > X.shape[0] // 2
    assert {m["stabilized"] for m in batch} == {True, False}


def test_single_row_with_a_stopped_run_drops_its_nan_samples():
    t, X, u = _rows(B=1)
    X[0, 1500:] = np.nan  # the row stopped: no samples after
    m = compute_metrics(t, X[0], u[0], reached_end=False)
    ref = compute_metrics_batch(t[:1500], X[:, :1500], u[:, :1500], reached_end=np.array([False]))[0]
    assert _same(m, ref) and m["stabilized"] is False


def test_quadratic_form_rounds_as_einsum():
    from fricctl.analysis.metrics import quadratic_form

    rng = np.random.default_rng(3)
    for full in (False, True):
        xd = rng.standard_normal((3001, 4)) * 10.0 ** rng.uniform(-4, 2, 4)
        Q = rng.standard_normal((4, 4))
        Q = Q @ Q.T if full else np.diag(rng.uniform(0.0, 100.0, 4))
        assert np.array_equal(quadratic_form(xd.T.copy(), Q), np.einsum("ti,ij,tj->t", xd, Q, xd))
    # zero weights are skipped for finite states; signed zeros and exact cancellations change nothing,
    # and a non-finite state still gives einsum's NaN (inf · 0)
    xd = rng.standard_normal((3001, 4))
    xd[::7, 1] = 0.0
    xd[::5, 2] = -0.0
    Q = np.array([[4.0, 0.0, -2.0, 0.0], [0.0, 0.0, 0.0, 0.0], [-2.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 3.0]])
    assert np.array_equal(quadratic_form(xd.T.copy(), Q), np.einsum("ti,ij,tj->t", xd, Q, xd))
    assert np.array_equal(quadratic_form(list(xd.T), Q), np.einsum("ti,ij,tj->t", xd, Q, xd))
    xd[10, 1] = np.inf
    assert np.array_equal(quadratic_form(xd.T.copy(), Q), np.einsum("ti,ij,tj->t", xd, Q, xd), equal_nan=True)
