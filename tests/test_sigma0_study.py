"""The σ0 → ∞ study (issue 22, item 3): derived sweep fields, the stick/slip metrics, the study files, and
LuGre's convergence to the exact event-driven Stribeck plant on a short horizon."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from fricctl.analysis.metrics import STICK_SPEED, slow_time, stick_metrics, stick_phases
from fricctl.errors import SweepError
from fricctl.sweep import SweepOptions, load_sweep, resolve, run_sweep
from fricctl.sweep.derive import Expression

ROOT = Path(__file__).resolve().parent.parent
SWEEPS = ROOT / "configs" / "sweeps"


# ---------------------------------------------------------------- derive: the expression language
def test_expression_arithmetic_functions_and_fields():
    ex = Expression("2 * 0.5 * sqrt(plant.friction.sigma0 * plant.mass) + -1 ** 2 + max(1, pi) / exp(0)", "t")
    assert ex.fields == ["plant.friction.sigma0", "plant.mass"]
    vals = {"plant.friction.sigma0": 1e5, "plant.mass": 2.0}
    assert ex.evaluate(vals.__getitem__) == pytest.approx(math.sqrt(2e5) - 1 + math.pi, rel=1e-15)


@pytest.mark.parametrize("text", ["__import__('os').system('true')", "plant.mass.__class__()", "'a' * 3",
                                  "(lambda: 1)()", "plant['mass']", "sqrt(x=1)", "open('f')", "1 if 1 else 2",
                                  "2 // 1", "True + 1", "[1][0]"])
def test_expression_refuses_anything_but_arithmetic(text):
    with pytest.raises(SweepError):
        Expression(text, "t")


def test_expression_bad_value_is_one_sweep_error():
    with pytest.raises(SweepError, match="not a number"):
        Expression("sqrt(plant.kind)", "t").evaluate(lambda n: "cartpole")
    with pytest.raises(SweepError, match="math domain"):
        Expression("sqrt(-plant.M)", "t").evaluate(lambda n: 1.0)


def _sweep_file(tmp_path, derive, axes=None):
    p = tmp_path / "d.yaml"
    p.write_text(yaml.safe_dump({"name": "d", "base": str(ROOT / "configs" / "benchmarks" / "stick_slip.yaml"),
                                 "axes": axes or {"plant.friction.sigma0": [1e2, 1e4]}, "derive": derive}))
    return p


def test_derive_errors_name_the_key(tmp_path):
    with pytest.raises(SweepError, match="derive.plant.friction.sigma0: is an axis"):
        load_sweep(_sweep_file(tmp_path, {"plant.friction.sigma0": "1.0"}))
    with pytest.raises(SweepError, match="plant.nomass is not an axis"):
        load_sweep(_sweep_file(tmp_path, {"plant.friction.sigma1": "sqrt(plant.nomass)"}))
    with pytest.raises(SweepError, match="not an allowed function"):
        load_sweep(_sweep_file(tmp_path, {"plant.friction.sigma1": "eval('1')"}))


def test_derived_sigma1_is_a_damping_ratio_per_point(tmp_path):
    # σ1 = 2 ζ sqrt(σ0 m), ζ = 0.5, m = 1 kg: the Canudas de Wit benchmark's σ1 = sqrt(1e5) at σ0 = 1e5
    sw = load_sweep(SWEEPS / "lugre_sigma0_stick_slip.yaml")
    g = resolve(sw)
    assert sw.derive and "derive" in sw.to_mapping()
    for cfg in g.configs:
        f = cfg.plant.friction
        assert f.sigma1 == pytest.approx(2 * 0.5 * math.sqrt(f.sigma0 * cfg.plant.mass), rel=1e-15)
    i = next(i for i, c in enumerate(g.configs) if c.plant.friction.model == "lugre" and c.plant.friction.sigma0 == 1e5)
    assert g.configs[i].plant.friction.sigma1 == pytest.approx(math.sqrt(1e5), rel=1e-14)
    # the cart-pole: m_eff = M + m J / (J + m l²), the cart's apparent mass above the pendulum's frequencies
    sw = load_sweep(SWEEPS / "lugre_sigma0.yaml")
    for cfg in resolve(sw).configs:
        p = cfg.plant
        assert p.J == pytest.approx(p.J_used, rel=1e-15)  # the default rod's inertia, written out
        m_eff = p.M + p.m * p.J_used / (p.J_used + p.m * p.l ** 2)
        assert m_eff == pytest.approx(0.62501, abs=1e-5)
        assert p.friction.sigma1 == pytest.approx(2 * 0.5 * math.sqrt(p.friction.sigma0 * m_eff), rel=1e-14)
    # a sweep without derive keeps its definition mapping (and hence its keys) as before
    assert "derive" not in load_sweep(SWEEPS / "sigmoid_a.yaml").to_mapping()


# ---------------------------------------------------------------- the study files
@pytest.mark.parametrize("name,kind", [("lugre_sigma0", "cartpole"), ("lugre_sigma0_stick_slip", "block")])
def test_study_files_resolve_to_the_stated_points(name, kind):
    from fricctl.physics.models.lugre import lugre_force, lugre_steady_state_z
    from fricctl.physics.models.registry import MODELS

    sw = load_sweep(SWEEPS / f"{name}.yaml")
    assert sw.shape == (2, 11)
    st = sw.study
    assert st["kind"] == "convergence" and st["axis"] == "plant.friction.sigma0"
    assert st["reference"] == {"plant.friction.model": "exponential"} and st["fit"] == {"min": 1e4 if kind == "cartpole" else 1e5}
    assert {"slow_fraction", "first_breakaway_time", "lc_amplitude", "steady_state_error"} <= set(st["metrics"])
    assert sw.batch["engine"] == "scipy"
    g = resolve(sw)
    s0 = sorted({c.plant.friction.sigma0 for c in g.configs})
    np.testing.assert_allclose(s0, np.logspace(2, 7, 11), rtol=1e-15)
    by = {}
    for c in g.configs:
        assert c.plant.kind == kind
        by.setdefault(c.plant.friction.model, []).append(c)
    assert sorted(by) == ["exponential", "lugre"] and all(len(v) == 11 for v in by.values())
    # the same F_c, F_s, v_s, F_v for both plants; LuGre's steady sliding force is the exact plant's
    ex, lu = by["exponential"][0].plant.friction, by["lugre"][-1].plant.friction
    for k in ("F_c", "F_s", "v_s", "F_v"):
        assert getattr(ex, k) == getattr(lu, k)
    pe, pl = ex.to_params(), lu.to_params()
    v = np.array([-3, -0.5, -1e-3, 1e-4, 2e-3, 0.1, 1.0]) * lu.v_s * 10
    np.testing.assert_allclose(lugre_force(v, lugre_steady_state_z(v, pl), pl), MODELS["exponential"].force(v, 0, pe),
                               rtol=1e-12)


def test_block_study_uses_the_benchmark_parameters():
    ref = yaml.safe_load((ROOT / "configs" / "benchmarks" / "stick_slip_exponential.yaml").read_text())["plant"]
    cfg = next(c for c in resolve(load_sweep(SWEEPS / "lugre_sigma0_stick_slip.yaml")).configs
               if c.plant.friction.model == "exponential")
    for k, v in ref["friction"].items():
        assert getattr(cfg.plant.friction, k) == v
    assert (cfg.plant.mass, cfg.plant.spring_k, cfg.plant.spring_velocity) == (1.0, 2.0, 0.1)


# ---------------------------------------------------------------- stick/slip metrics on analytic signals
def test_slow_time_of_a_linear_crossing_and_of_a_sine():
    t = np.linspace(0.0, 1.0, 11)
    assert slow_time(t, t - 0.55) == pytest.approx(2 * STICK_SPEED, rel=1e-9)  # v = t − 0.55: |v| < s for 2 s
    assert slow_time(t, np.zeros_like(t)) == 1.0
    assert slow_time(t, np.full_like(t, 2 * STICK_SPEED)) == 0.0
    # v = A sin(2π t): near each of the 2 zeros a period, |v| < s for 2 s / (2π A): share 2 s / (π A)
    t = np.linspace(0.0, 10.0, 100001)
    A = 0.01
    m = stick_metrics(t, A * np.sin(2 * np.pi * t))
    assert m["slow_fraction"] == pytest.approx(2 * STICK_SPEED / (np.pi * A), rel=1e-3)
    assert m["n_breakaways"] == 0 and math.isnan(m["first_breakaway_time"])  # passing through 0 is not sticking


def test_breakaway_times_and_period_of_a_stick_slip_signal():
    # stuck for 1 s, then a 1 s slip v = x (1 − x), x the time since the slip began; period 2 s
    t = np.linspace(0.0, 8.0, 8001)
    tau = t % 2.0
    v = np.where(tau < 1.0, 0.0, (tau - 1.0) * (2.0 - tau))
    m = stick_metrics(t, v)
    assert m["n_breakaways"] == 4  # phases starting at 0, 2, 4, 6 (each broken), the last slip ends at t = 8
    tb = np.array(m["breakaway_times"])
    # v = x (1 − x) = s at x = (1 − sqrt(1 − 4 s)) / 2; the linear interpolation is exact to O(Δt² v'')
    x = (1 - math.sqrt(1 - 4 * STICK_SPEED)) / 2
    np.testing.assert_allclose(tb, 1.0 + x + np.arange(4) * 2.0, atol=1e-6)
    assert m["first_breakaway_time"] == tb[0] and m["stick_slip_period"] == pytest.approx(2.0, abs=1e-9)
    # a stick phase still going at the end has no breakaway; one shorter than 0.01 s is not a phase
    assert stick_metrics(t[:900], v[:900])["n_breakaways"] == 0
    v = np.ones_like(t)
    v[2995:3004] = 0.0  # 9 samples: 0.008 s from first to last
    assert stick_phases(t, v) == []
    v[2994:3005] = 0.0  # 11 samples: 0.010 s
    assert stick_phases(t, v) == [(2994, 3005)]


def test_runs_record_the_stick_metrics_for_both_plants(tmp_path):
    from fricctl.experiment.config import load_config
    from fricctl.experiment.run import run_experiment

    cfg, _ = load_config(ROOT / "configs" / "benchmarks" / "stick_slip_exponential.yaml",
                         ["simulation.t_final=9", "simulation.dt_save=0.01"])
    met = run_experiment(cfg).metrics
    assert met["n_breakaways"] == 1
    # exact plant: stuck from rest until the spring force k·0.1 m/s·t reaches F_s = 1.5 N (t = 7.5 s); then the
    # net force grows from 0, so |v| reaches 1e-4 m/s a little later
    assert 7.5 < met["first_breakaway_time"] < 7.6
    assert met["slow_fraction"] == pytest.approx(met["stuck_fraction"], abs=0.01)


# ---------------------------------------------------------------- physics: the deviation shrinks with σ0
def test_lugre_approaches_the_exact_plant_as_sigma0_grows(tmp_path):
    sw = load_sweep(SWEEPS / "lugre_sigma0_stick_slip.yaml", axes_cli=["plant.friction.sigma0=[1e4, 1e5, 1e6]"],
                    set_cli=["simulation.t_final=9", "simulation.dt_save=0.01"])
    o = run_sweep(sw, tmp_path / "s.h5", SweepOptions(progress=False, workers=1))
    g = o.study["groups"]["all"]
    assert g["values"] == [1e4, 1e5, 1e6] and all(s == "success" for s in g["status"])
    dev = np.array(g["dev_p"])
    brk = np.array(g["metrics"]["first_breakaway_time"]["abs_dev"])
    slow = np.array(g["metrics"]["slow_fraction"]["abs_dev"])
    for d in (dev, brk, slow):
        assert np.all(np.diff(d) < 0), d  # strictly closer to the exact plant at every step of σ0
    assert brk[-1] < 0.05 and dev[-1] < 0.05  # within 50 ms of the exact breakaway (7.5 s) at σ0 = 1e6
    assert g["metrics"]["first_breakaway_time"]["slope"] < -0.5
    assert g["metrics"]["first_breakaway_time"]["reference"][0] == pytest.approx(7.5, abs=0.05)
