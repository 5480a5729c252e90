"""Adaptive anti-disturbance compensator (fricctl.control.aad, docs/physics.md § AAD compensator, issue 4).

Physics/maths checked here:

* spectral identification: Hann FFT + parabolic interpolation + nonlinear least squares finds
  off-bin frequencies far beyond the bin spacing 1/T_w; automatic selection by relative power;
* normalised gradient law θ̇ = Γ ε ψ, ε = (y − θᵀψ)/m²: the Lyapunov identity
  d/dt ½ θ̃ᵀΓ⁻¹θ̃ = −ε² m² and the averaged convergence rate Γ/(2 m²) per parameter;
* the generalised-momentum observer: ṙ = λ (d − r) exactly (step and sinusoid responses),
  without reading the friction force;
* closed loop with an injected two-frequency disturbance: frequencies within 1 %, A_j and φ_j
  within 5 %, parameter error decreasing, and Γ = 0 changes nothing;
* LuGre plant (configs/lugre_aad.yaml): before/after limit-cycle amplitudes (observer, oracle).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fricctl.control.aad import (
    AADBlock,
    hann_spectrum,
    identify,
    parabolic_peak,
    pick_peaks,
)
from fricctl.experiment.aad import make_block, run_with_aad
from fricctl.experiment.config import load_config, validate
from fricctl.experiment.run import DesignError, build_controller, build_problem, simulate_loop
from fricctl.sim.scipy_engine import simulate
from fricctl.physics.plant import CartPoleParams

ROOT = Path(__file__).resolve().parents[1]

# injected disturbance: d(t) = Σ A_j sin(ω_j t + φ_j), off the FFT bins of a 10 s window
F_HZ = np.array([0.73, 1.87])
AMP = np.array([0.5, 0.3])
PHI = np.array([0.8, -1.2])


def d_ext(t):
    return float(np.sum(AMP * np.sin(2 * np.pi * F_HZ * t + PHI)))


def frictionless_cfg(**comp):
    c = {"kind": "aad", "source": "observer", "harmonics": 2, "gamma": 10.0, **comp}
    return validate({
        "name": "aad_injected",
        "plant": {"kind": "cartpole", "friction": {"model": "none"}, "initial": {"theta": 0.1}},
        "controller": {"kind": "lqr", "design": {"model": "nominal"}},
        "compensator": c,
        "simulation": {"t_final": 20.0, "dt_save": 0.005, "method": "DOP853", "rtol": 1e-9, "atol": 1e-11},
    })


# --------------------------------------------------------------------------- identification


def test_parabolic_and_nls_refine_beyond_bin_spacing():
    rng = np.random.default_rng(0)
    dt, T = 0.01, 10.0
    t = np.arange(0, T, dt)
    f_true = np.array([1.246, 3.665])  # bins are 0.1 Hz: both fall between bins
    y = 1.0 * np.sin(2 * np.pi * f_true[0] * t + 0.3) + 0.4 * np.sin(2 * np.pi * f_true[1] * t - 1.0)
    y += 0.2 + 0.01 * rng.standard_normal(t.size)
    ident = identify(t, y, (0.0, t[-1]), harmonics=2)
    binw = ident.bin_hz
    assert binw == pytest.approx(1 / T, rel=1e-3)
    order = np.argsort(ident.frequencies_hz)
    err_fine = np.abs(ident.frequencies_hz[order] - f_true)
    err_coarse = np.abs(ident.coarse_hz[order] - f_true)
    # raw FFT bin: error up to half a bin; parabolic: a fraction of a bin; NLS: ≪ bin
    raw = np.abs(np.round(f_true / binw) * binw - f_true)
    assert np.all(raw > 0.2 * binw)
    assert np.all(err_coarse < 0.15 * binw)
    assert np.all(err_fine < 2e-3 * binw)
    assert np.all(err_fine < err_coarse)
    assert ident.nls_ok
    # the least-squares fit also recovers amplitude and phase at t = 0
    assert ident.amplitudes[order] == pytest.approx([1.0, 0.4], rel=1e-2)
    assert ident.phases[order] == pytest.approx([0.3, -1.0], abs=1e-2)
    # amplitude normalisation of the spectrum: a sinusoid of amplitude A peaks near A
    k = int(np.argmax(ident.spectrum_magnitude))
    assert 0.8 < ident.spectrum_magnitude[k] <= 1.05


def test_automatic_selection_by_relative_power():
    t = np.arange(0, 20, 0.01)
    amps = [1.0, 0.3, 0.05]  # powers 1, 0.09, 0.0025 relative to the strongest
    fs = [0.55, 1.65, 2.75]
    y = sum(a * np.sin(2 * np.pi * f * t) for a, f in zip(amps, fs))
    freqs, mag = hann_spectrum(t, y)
    auto = pick_peaks(mag, 0, power_threshold=0.05)
    assert len(auto) == 2
    assert np.sort(freqs[auto]) == pytest.approx([0.55, 1.65], abs=freqs[1])
    assert len(pick_peaks(mag, 0, power_threshold=0.001)) == 3
    # a fixed number takes the strongest first, never a Hann side lobe of a stronger peak
    three = pick_peaks(mag, 3)
    assert freqs[three[0]] == pytest.approx(0.55, abs=freqs[1])
    assert np.min(np.abs(np.subtract.outer(three, three))[~np.eye(3, dtype=bool)]) >= 3


def test_parabolic_peak_of_a_gaussian_is_exact():
    # log of a Gaussian is a parabola: the vertex is recovered exactly
    k = np.arange(50)
    mag = np.exp(-((k - 20.3) ** 2) / 8.0)
    assert parabolic_peak(mag, 20) == pytest.approx(20.3, abs=1e-12)


# --------------------------------------------------------------------------- adaptation law


def _oracle_block(omegas, gamma):
    return AADBlock(omegas=np.asarray(omegas), gamma=np.asarray(gamma), source="oracle", bandwidth=50.0,
                    params=CartPoleParams(), f_design=lambda v: 0.0)


def test_gradient_law_lyapunov_identity():
    """d/dt ½ θ̃ᵀΓ⁻¹θ̃ = θ̃ᵀ ε ψ = −ε² m² for y = θ*ᵀψ (static parametric model)."""
    rng = np.random.default_rng(1)
    gam = np.array([3.0, 1.0, 7.0, 0.5])
    blk = _oracle_block([2.0, 5.3], gam)
    theta_star = np.array([0.4, -0.2, 0.1, 0.3])
    xp = np.zeros(4)
    for _ in range(20):
        t = rng.uniform(0, 10)
        th = rng.normal(size=4)
        psi = blk.regressor(t)
        y = theta_star @ psi
        dxs = blk.derivative(t, xp, np.append(th, 0.0), 0.0, y)
        m2 = 1 + psi @ psi
        eps = (y - th @ psi) / m2
        assert dxs[:4] == pytest.approx(gam * eps * psi, rel=1e-12, abs=1e-14)
        tt = th - theta_star
        assert tt @ (dxs[:4] / gam) == pytest.approx(-(eps**2) * m2, rel=1e-10, abs=1e-14)
    assert blk.output(1.3, xp, np.append(theta_star, 0.0)) == pytest.approx(theta_star @ blk.regressor(1.3))


def test_gradient_law_converges_at_the_averaged_rate():
    """Static regression y = θ*ᵀψ: θ → θ*, ‖θ̃‖_{Γ⁻¹} non-increasing, rate Γ_i/(2 m²), m² = 1 + N."""
    omegas = np.array([20.0, 47.0])  # ω ≫ Γ: averaging applies
    gam = np.array([1.0, 1.0, 2.0, 2.0])
    blk = _oracle_block(omegas, gam)
    theta_star = np.array([0.5, -0.3, 0.2, 0.7])
    xp = np.zeros(4)

    def f(t, th):
        y = theta_star @ blk.regressor(t)
        return blk.derivative(t, xp, np.append(th, 0.0), 0.0, y)[:4]

    t = np.linspace(0, 15, 3001)
    sol = solve_ivp(f, (0, 15), np.zeros(4), t_eval=t, rtol=1e-10, atol=1e-12, method="DOP853")
    err = sol.y.T - theta_star
    V = 0.5 * np.sum(err**2 / gam, axis=1)
    assert np.all(np.diff(V) <= 1e-12)
    m2 = 1 + omegas.size  # ψᵀψ = N
    for j in range(2):
        e = np.linalg.norm(err[:, 2 * j:2 * j + 2], axis=1)
        rate = -np.polyfit(t[500:], np.log(e[500:]), 1)[0]
        assert rate == pytest.approx(gam[2 * j] / (2 * m2), rel=0.05)


# --------------------------------------------------------------------------- observer


def _observer_run(d, lam, T=3.0, theta0=0.1):
    cfg = frictionless_cfg(observer_bandwidth=lam)
    cfg = validate({**cfg.model_dump(mode="json"), "plant": {**cfg.plant.model_dump(mode="json"),
                                                             "initial": {"theta": theta0, "v": 0.2, "omega": -0.3}}})
    ctrl, info = build_controller(cfg)

    blk = make_block(cfg, info, [], [])
    sim = simulate(build_problem(cfg, ctrl, (blk,), t_final=T, disturbance=d))
    r = np.array([blk.observer_output(x[:4], x[4:]) for x in sim.x])
    return sim.t, r, sim


def test_observer_step_response_is_first_order_lag():
    lam, t0, D = 20.0, 0.5, 0.7
    t, r, sim = _observer_run(lambda tt: D if tt >= t0 else 0.0, lam)
    assert sim.success
    # the plant really moves (the observer is not tested on a resting cart)
    assert np.ptp(sim.x[:, 2]) > 0.1
    ref = np.where(t >= t0, D * (1 - np.exp(-lam * (t - t0))), 0.0)
    away = np.abs(t - t0) > 0.02  # the step is not resolved on the save grid
    assert np.max(np.abs(r - ref)[away]) < 1e-5
    assert r[0] == pytest.approx(0.0, abs=1e-12)


def test_observer_sinusoid_gain_and_phase():
    lam, w = 5.0, 5.0  # corner frequency: gain 1/√2, lag 45°
    t, r, _ = _observer_run(lambda tt: np.sin(w * tt), lam, T=6.0)
    tail = t > 3.0
    A = np.column_stack([np.sin(w * t[tail]), np.cos(w * t[tail])])
    (a, b), *_ = np.linalg.lstsq(A, r[tail], rcond=None)
    assert np.hypot(a, b) == pytest.approx(1 / np.sqrt(2), rel=1e-4)
    assert np.arctan2(b, a) == pytest.approx(-np.pi / 4, abs=1e-4)
    # the block's filtered regressor is exactly this steady-state response
    blk = AADBlock(np.array([w]), np.array([1.0]), "observer", lam, CartPoleParams(), lambda v: 0.0)
    assert blk.filtered_regressor(1.0)[0] == pytest.approx(np.sin(w - np.pi / 4) / np.sqrt(2), rel=1e-12)


def test_observer_never_reads_the_friction_force():
    blk = AADBlock(np.array([1.0]), np.array([5.0]), "observer", 30.0, CartPoleParams(), lambda v: 3.0 * v)
    xp = np.array([0.1, 0.05, -0.2, 0.3])
    xs = np.array([0.2, -0.1, 0.4])
    a = blk.derivative(0.7, xp, xs, 1.5, 0.0)
    b = blk.derivative(0.7, xp, xs, 1.5, 123.0)
    assert np.array_equal(a, b)
    oracle = AADBlock(np.array([1.0]), np.array([5.0]), "oracle", 30.0, CartPoleParams(), lambda v: 3.0 * v)
    assert not np.array_equal(oracle.derivative(0.7, xp, xs, 1.5, 0.0), oracle.derivative(0.7, xp, xs, 1.5, 1.0))


# --------------------------------------------------------------------------- closed loop, injected disturbance


@pytest.fixture(scope="module")
def injected():
    cfg = frictionless_cfg()
    ctrl, info = build_controller(cfg)
    return cfg, run_with_aad(cfg, ctrl, info, disturbance=d_ext)


def test_injected_identification_finds_frequencies(injected):
    cfg, (loop, sim, U, extra) = injected
    f = np.sort(extra["aad"]["datasets"]["frequencies_hz"])
    assert f.size == 2
    assert f == pytest.approx(F_HZ, rel=0.01)
    # in fact far better than the 0.1 Hz bin spacing of the 10 s window
    assert np.max(np.abs(f - F_HZ)) < 1e-3
    assert extra["aad"]["attrs"]["bin_hz"] == pytest.approx(0.1, rel=1e-2)
    # the offline fit of the observer's r, corrected for its low-pass λ/(s+λ), gives d's amplitude and
    # phase (uncorrected, the 1.87 Hz phase would be off by atan(2π·1.87/50) = 0.23 rad)
    ds = extra["aad"]["datasets"]
    order = np.argsort(ds["frequencies_hz"])
    assert ds["id_amplitudes"][order] == pytest.approx(AMP, rel=0.01)
    assert ds["id_phases"][order] == pytest.approx(PHI, abs=0.02)


def test_injected_adaptation_converges_to_true_amplitude_and_phase(injected):
    cfg, (loop, sim, U, extra) = injected
    ds = extra["aad"]["datasets"]
    order = np.argsort(ds["frequencies_hz"])
    A = ds["amplitude"][-1, order]
    phi = ds["phase"][-1, order]
    assert sim.success
    assert A == pytest.approx(AMP, rel=0.05)
    assert phi == pytest.approx(PHI, rel=0.05)
    # parameter error θ − θ*: windowed mean decreasing, and small at the end
    th_star = np.empty(4)
    th_star[0::2] = (AMP * np.cos(PHI))
    th_star[1::2] = (AMP * np.sin(PHI))
    perm = np.ravel([[2 * j, 2 * j + 1] for j in order])
    err = np.linalg.norm(ds["theta"][:, perm] - th_star, axis=1)
    means = [w.mean() for w in np.array_split(err, 8)]
    assert np.all(np.diff(means) < 0)
    assert means[-1] < 0.02 * means[0]
    # the disturbance is cancelled: late-time cart motion much smaller than without AAD
    met = extra["aad"]["metrics"]
    assert met["after_lc_amplitude"] < 0.05 * met["before_lc_amplitude"]


def test_gamma_zero_changes_nothing():
    cfg = frictionless_cfg(gamma=0.0, frequencies_hz=F_HZ.tolist())
    ctrl, info = build_controller(cfg)
    loop, sim, U, extra = run_with_aad(cfg, ctrl, info, disturbance=d_ext)
    sim0, U0 = simulate_loop(cfg, build_problem(cfg, ctrl, disturbance=d_ext))
    assert np.all(extra["aad"]["datasets"]["theta"] == 0.0)
    assert np.all(U[:, 2] == 0.0)
    assert np.max(np.abs(sim.x[:, :4] - sim0.x)) < 1e-6
    assert np.max(np.abs(U[:, 0] - U0[:, 0])) < 1e-5
    # and the disturbance really moves the plant, so "nothing changed" is not vacuous
    assert np.ptp(sim0.x[-1000:, 0]) > 1e-3


def test_augmented_lugre_design_is_refused():
    cfg = validate({
        "plant": {"kind": "cartpole", "friction": {"model": "lugre"}},
        "controller": {"kind": "lqr", "design": {"model": "augmented", "smoothing": {"abs": "sqrt"}}},
        "compensator": {"kind": "aad"},
    })
    ctrl, info = build_controller(cfg)
    with pytest.raises(DesignError, match="augmented LuGre"):
        run_with_aad(cfg, ctrl, info)


# --------------------------------------------------------------------------- LuGre plant (headline config)


def _run_cli(tmp_path, capsys, *sets):
    import h5py

    from fricctl.cli import main

    out = tmp_path / "aad.h5"
    args = ["run", str(ROOT / "configs" / "lugre_aad.yaml"), "-o", str(out)]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    text = capsys.readouterr().out
    with h5py.File(out, "r") as f:
        g = f["aad"]
        ds = {k: g[k][()] for k in g if isinstance(g[k], h5py.Dataset)}
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in g.attrs.items()}
        met = dict(g["metrics"].attrs)
        run_met = dict(f["metrics"].attrs)
    return text, ds, attrs, met, run_met


def _check_lugre_improvement(ds, met):
    # without AAD: a genuine limit cycle (the physics this compensator is for)
    assert met["before_lc_amplitude"] > 0.1
    assert met["before_lc_amplitude_theta"] > 0.03
    # the frequency identified from d agrees with the oscillation frequency of p (independent estimates)
    assert ds["frequencies_hz"][0] == pytest.approx(met["before_lc_frequency_hz"], rel=0.02)
    # with AAD: the pendulum oscillation is gone, the cart's late-time motion is ≥ 10× smaller
    # (measured: θ 0.057 → 3e-6 rad, p 0.177 → 0.004 m of slow creep into a stuck offset)
    assert met["after_lc_amplitude_theta"] < 1e-3 * met["before_lc_amplitude_theta"]
    assert met["after_lc_amplitude"] < 0.1 * met["before_lc_amplitude"]
    assert met["after_lc_amplitude_detrended"] < 0.05 * met["before_lc_amplitude"]
    assert met["after_ise_angle"] < met["before_ise_angle"]
    assert met["after_status"] == "success"


def test_lugre_aad_observer_headline(tmp_path, capsys):
    text, ds, attrs, met, run_met = _run_cli(tmp_path, capsys)
    assert "AAD before/after" in text and "before (no AAD)" in text
    assert attrs["source"] == "observer"
    assert attrs["harmonics"] == 1
    for k in ("d_hat", "d_observer", "d_true", "theta", "amplitude", "phase", "frequencies_hz", "spectrum_freqs",
              "spectrum_magnitude", "id_p", "id_theta"):
        assert k in ds
    assert ds["theta"].shape == (ds["time"].size, 2)
    # before/after metrics are merged into the run's metrics
    assert run_met["after_lc_amplitude"] == pytest.approx(run_met["lc_amplitude"])
    # the observer's r (measured signals only) is exactly the λ-low-pass of the true residual friction
    # d = F − F_v v of the identification run: filter d (bilinear discretisation of λ/(s+λ)) and compare.
    # (r − d itself is ≈ 40 % of rms d: the sharp stick-slip spikes of d are smoothed by the low-pass.)
    from scipy.signal import lfilter

    t, r, d = ds["id_time"], ds["id_disturbance"], ds["id_d_true"]
    a = attrs["bandwidth"] * (t[1] - t[0]) / 2
    r_ref = lfilter([a / (1 + a), a / (1 + a)], [1.0, (a - 1) / (1 + a)], d)
    late = t > 5.0
    rms_d = np.sqrt(np.mean(d[late] ** 2))
    assert np.sqrt(np.mean((r - r_ref)[late] ** 2)) < 0.01 * rms_d
    assert np.sqrt(np.mean((r - d)[late] ** 2)) > 0.1 * rms_d  # the comparison above is not vacuous
    _check_lugre_improvement(ds, met)


@pytest.mark.slow
def test_lugre_aad_oracle(tmp_path, capsys):
    text, ds, attrs, met, _ = _run_cli(tmp_path, capsys, "compensator.source=oracle")
    assert attrs["source"].startswith("oracle (idealised")
    assert "oracle (idealised" in text
    _check_lugre_improvement(ds, met)


def test_bias_regressor_absorbs_a_constant():
    """y = c + θ*ᵀψ: without a bias term θ cannot fit c (it winds up); with it θ → θ*, b → c."""
    omegas = np.array([3.0])
    theta_star, c = np.array([0.4, -0.3]), 0.8
    xp = np.zeros(4)
    out = {}
    for bias in ("none", "estimate", "cancel"):
        blk = AADBlock(omegas, np.array([4.0]), "oracle", 50.0, CartPoleParams(), lambda v: 0.0, bias=bias)
        n = blk.n_theta + blk.n_bias

        def f(t, th, blk=blk, n=n):
            return blk.derivative(t, xp, np.append(th, 0.0), 0.0, c + theta_star @ blk.regressor(t))[:n]

        sol = solve_ivp(f, (0, 40), np.zeros(n), rtol=1e-10, atol=1e-12, method="DOP853")
        out[bias] = (blk, sol.y[:, -1])
    blk, th = out["estimate"]
    assert th[:2] == pytest.approx(theta_star, abs=1e-4)
    assert th[2] == pytest.approx(c, abs=1e-4)
    xs = np.append(th, 0.0)
    assert blk.output(1.0, xp, xs) == pytest.approx(th[:2] @ blk.regressor(1.0))  # estimated, not fed to u
    blk_c, th_c = out["cancel"]
    assert blk_c.output(1.0, xp, np.append(th_c, 0.0)) == pytest.approx(th_c[:2] @ blk_c.regressor(1.0) + th_c[2])
    # sinusoids only: the constant is not representable, θ keeps an error of the order of c
    assert np.linalg.norm(out["none"][1] - theta_star) > 0.1 * c


def test_no_oscillation_means_no_compensation():
    cfg = frictionless_cfg()
    ctrl, info = build_controller(cfg)
    loop, sim, U, extra = run_with_aad(cfg, ctrl, info)  # no disturbance: the loop settles, d ≡ 0
    a = extra["aad"]
    assert a["attrs"]["harmonics"] == 0
    assert "no compensation" in a["attrs"]["identification"]
    assert np.all(U[:, 2] == 0.0)
    assert sim.success


def test_config_mistakes_are_one_line_design_errors():
    from fricctl.experiment.config import ConfigError

    with pytest.raises(ConfigError, match="id_window"):  # beyond the 20 s run: refused by validation
        frictionless_cfg(id_window=[15.0, 25.0])
    cfg = frictionless_cfg(id_window=[5.0, 15.0])
    ctrl, info = build_controller(cfg)
    cfg = frictionless_cfg(gamma=[1.0, 2.0, 3.0], frequencies_hz=F_HZ.tolist())  # 2 frequencies need 4
    with pytest.raises(DesignError, match="gamma"):
        run_with_aad(cfg, ctrl, info, disturbance=d_ext)
