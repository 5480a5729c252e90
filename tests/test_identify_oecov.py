"""The covariance of the output-error estimate (fricctl.identify.oecov): the encoder's resolution read from the
data, the FFT Newey–West against its direct sum, and (slow) the quantisation share against the scatter of refits."""

from __future__ import annotations

import numpy as np
import pytest

from fricctl.identify.oecov import quantisation_errors, resolution
from fricctl.identify.uncertainty import newey_west



def test_resolution_is_the_encoder_step_of_quantised_data_and_zero_otherwise():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 6, 3001)
    p = 2.5e-3 * np.sin(2 * np.pi * 2 * t) + 1e-4 * t
    q = 2 * np.pi * 0.01483 / 4096
    delta = rng.uniform(0, q)
    y = q * np.round((p + delta) / q) - delta
    assert resolution(y) == pytest.approx(q, rel=1e-9)
    assert resolution(np.round(y, 10)) == pytest.approx(q, rel=1e-6)  # a CSV's printed digits
    assert resolution(p) == 0.0
    assert resolution(p + rng.normal(0, 1e-6, p.size)) == 0.0
    assert resolution(np.zeros(10)) == 0.0


def test_quantisation_draws_are_uniform_errors_of_half_a_step():
    q = 1e-5
    e = quantisation_errors(np.linspace(0, 1e-3, 2000), q, np.random.default_rng(0), 50)
    assert np.max(np.abs(e)) <= q / 2 + 1e-18
    assert np.std(e) == pytest.approx(q / np.sqrt(12), rel=0.02)


def test_fft_newey_west_equals_the_direct_sum():
    rng = np.random.default_rng(0)
    n, L = 400, 17
    r = np.convolve(rng.normal(size=n), np.ones(6), "same")
    Jp = rng.normal(size=(2, n))
    W = Jp * r
    C = W @ W.T
    for lag in range(1, L + 1):
        G = W[:, lag:] @ W[:, :-lag].T
        C += (1 - lag / (L + 1)) * (G + G.T)
    assert np.allclose(newey_west(r, Jp, L), C, rtol=1e-12, atol=1e-12 * np.abs(C).max())
    many = newey_west(np.column_stack([r, -2 * r]), Jp, L)
    assert np.allclose(many[1], 4 * C, rtol=1e-12)


@pytest.mark.slow
def test_quantisation_share_matches_the_scatter_of_refits_and_the_hac_misses_it(tmp_path):
    """Pre-sliding sine, quantisation only (no force noise), 16 encoder offsets: the drawn share of σ0, σ1 is the
    scatter of the refits (within the sampling error of 16), the residuals' HAC is well below it (why the share
    is drawn)."""
    from test_identify_roundtrip import RT

    from fricctl.identify.pipeline import identify

    clean = {k: RT.simulate(k, "lugre", RT.TABLE1, RT.experiment_overrides(k, "table1"), force_sd=0, quantum=0)
             for k in ("staircase", "presliding_sine")}
    est, shares = [], []
    for rep in range(16):
        paths = [RT.write_csv(tmp_path / f"{k}.csv", RT.measure(clean[k], 77 + rep, force_sd=0)) for k in clean]
        step = identify(paths, "lugre", mass=1.0).fits["lugre"].steps[1]
        est.append(step.fit.stats.values)
        shares.append([step.uncertainty["quantisation"], step.uncertainty["residuals (HAC)"]])
    sd = np.std(est, axis=0, ddof=1)
    quant, hac = np.mean(shares, axis=0)
    assert np.all((0.6 < quant / sd) & (quant / sd < 1.6)), (quant, sd)
    assert np.all(hac < 0.6 * sd), (hac, sd)
