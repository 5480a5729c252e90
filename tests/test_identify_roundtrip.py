"""Round trips of `fricctl identify`: the configs/identify experiments simulated with known friction, a rig's
force noise and encoder quantisation added, identified, compared with the truth (the issue's bounds:
F_c, F_s, F_v within 2 %, v_s within 10 %, σ0, σ1 within 25 %); model choice; interval coverage; the
velocity PI and the output-error simulator checked against the physics and the scipy engine."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import yaml

import fricctl.physics.friction as fr

ROOT = Path(__file__).resolve().parent.parent


def _bench():
    spec = importlib.util.spec_from_file_location("identify_roundtrip", ROOT / "benchmarks" / "identify_roundtrip.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


RT = _bench()
STATIC = ("F_c", "F_s", "v_s", "F_v")


def _check(ident, true):
    for step in ident.fits[ident.chosen].steps:
        st = step.fit.stats
        for i, n in enumerate(st.names):
            assert abs(st.values[i] / true[n] - 1) <= RT.BOUNDS[n], (n, st.values[i], true[n])


@pytest.fixture(scope="module")
def lugre_table1(tmp_path_factory):
    """CSV files of the LuGre staircase and pre-sliding sine (Table 1), with rig noise."""
    tmp = tmp_path_factory.mktemp("lugre")
    out = {}
    for i, kind in enumerate(("staircase", "presliding_sine")):
        d = RT.simulate(kind, "lugre", RT.TABLE1, RT.experiment_overrides(kind, "table1"), seed=7 + i)
        out[kind] = RT.write_csv(tmp / f"{kind}.csv", d)
    return out


def test_velocity_pi_holds_each_set_point_and_its_force_is_the_friction(tmp_path):
    """Steady sliding: v → v_ref and u → F(v_ref) (m v̇ = u − F with v̇ = 0), on the hard Stribeck model."""
    from fricctl.control.velocity_pi import VelocityPI
    from fricctl.experiment.config import load_config
    from fricctl.experiment.run import run_experiment

    cfg, _ = load_config(ROOT / "configs/identify/staircase.yaml",
                         ["plant.friction.model=exponential", "controller.steps=4", "simulation.t_final=40"])
    res = run_experiment(cfg)
    c = cfg.controller
    pi = VelocityPI(c.kp, c.ki, c.v_min, c.v_max, c.steps, c.dwell, c.alternate, c.travel)
    edges, vals = pi.schedule()
    t, v, u = res.sim.t, res.sim.x[:, 1], res.u
    P = cfg.plant.friction.to_params()
    for k, vr in enumerate(vals):
        sel = (t > edges[k + 1] - 0.5) & (t < edges[k + 1] - 0.01)  # the last half second of each step
        assert np.mean(v[sel]) == pytest.approx(vr, rel=2e-3)
        assert np.mean(u[sel]) == pytest.approx(float(fr.static_friction(vr, P)), abs=3e-3)


def test_output_error_simulator_agrees_with_the_scipy_engine():
    """The numpy RK4 over candidates (identify) and the LSODA event engine (fricctl run): two integrators, one model."""
    from fricctl.identify.dynamic import simulate_lugre

    d = RT.simulate("presliding_sine", "lugre", RT.SECOND, RT.experiment_overrides("presliding_sine", "second"),
                    force_sd=0, quantum=0)
    static = {k: RT.SECOND[k] for k in STATIC}
    P = simulate_lugre(d["t"], d["u"], 1.0, static, [RT.SECOND["sigma0"], 1.3 * RT.SECOND["sigma0"]],
                       [RT.SECOND["sigma1"], RT.SECOND["sigma1"]])
    amp = np.ptp(d["p"])
    assert np.max(np.abs(P[:, 0] - d["p"])) < 2e-3 * amp
    assert np.max(np.abs(P[:, 1] - d["p"])) > 0.1 * amp  # and the candidates differ: σ0 is visible in p


def test_lugre_two_step_round_trip_table1(lugre_table1):
    from fricctl.identify.pipeline import identify

    ident = identify([lugre_table1["staircase"], lugre_table1["presliding_sine"]], "lugre", mass=1.0)
    assert [s.name for s in ident.fits["lugre"].steps] == ["static map", "output error"]
    _check(ident, RT.TABLE1)


@pytest.mark.parametrize("model", ["coulomb", "exponential"])
def test_static_models_round_trip_second_set_from_the_run_file(model, tmp_path, cli):
    """A `fricctl run` result is valid DATA (its plant gives the mass); the FIT recovers the second set."""
    true = {k: RT.SECOND[k] for k in RT._fields(model)}
    out = tmp_path / "stair.h5"
    sets = [f"plant.friction.model={model}"] + [f"plant.friction.{k}={v}" for k, v in true.items()]
    r = cli("run", "configs/identify/staircase.yaml", "-o", out, "-q", *sum((["--set", s] for s in sets), []))
    assert r.rc == 0, r.err
    fit = tmp_path / "fit.yaml"
    r = cli("identify", out, "--model", model, "-o", fit)
    assert r.rc == 0, r.err
    doc = yaml.safe_load(fit.read_text())
    assert doc["fit"]["data"][0]["mass_kg"] == 1.0
    for k, v in true.items():
        assert abs(doc["plant"]["friction"][k] / v - 1) <= RT.BOUNDS[k], (k, doc["plant"]["friction"][k], v)


def test_auto_selects_lugre_for_lugre_data(lugre_table1):
    from fricctl.identify.pipeline import identify

    ident = identify([lugre_table1["staircase"], lugre_table1["presliding_sine"]], "auto", mass=1.0)
    assert set(ident.selection["candidates"]) == {"coulomb", "exponential", "lugre"}
    assert ident.chosen == "lugre"


@pytest.mark.parametrize("truth", ["coulomb", "exponential"])
def test_auto_selects_the_static_model_the_map_came_from(truth):
    from fricctl.identify.result import finish, map_step

    rng = np.random.default_rng(11)
    v = np.concatenate([np.geomspace(0.005, 0.5, 12), -np.geomspace(0.005, 0.5, 12)])
    F = fr.static_friction(v, fr.FrictionParams(model=truth, **{k: RT.TABLE1[k] for k in STATIC}))
    F = F + rng.normal(0, 0.005, v.size)
    from fricctl.identify.result import ModelFit

    fits = {}
    for m in ("coulomb", "exponential"):
        st = map_step(v, F, m, 0, 0, "map", "test", ["map"])
        fits[m] = ModelFit(m, st.fit.stats.as_dict(), [st])
    assert finish([], fits, "auto", None).chosen == truth


def test_auto_on_exponential_time_series_with_a_presliding_record(tmp_path):
    """Below F_s a Stribeck contact does not move at all: the record cannot support LuGre, and the map says Stribeck."""
    from fricctl.identify.pipeline import identify

    true = {k: RT.TABLE1[k] for k in STATIC}
    paths = []
    for i, kind in enumerate(("staircase", "presliding_sine")):
        d = RT.simulate(kind, "exponential", true, RT.experiment_overrides(kind, "table1"), seed=3 + i)
        paths.append(RT.write_csv(tmp_path / f"{kind}.csv", d))
    ident = identify(paths, "auto", mass=1.0)
    assert ident.chosen == "exponential", ident.selection
    assert any("does not move" in n or "fewer than 20 steps" in n for n in ident.notes), ident.notes
    _check(ident, RT.TABLE1)


def test_coverage_of_the_map_intervals_over_50_noisy_replicates():
    cov = RT.coverage(50)
    assert all(c >= 0.90 for c in cov.values()), cov


def test_bootstrap_intervals_agree_with_the_jacobian_intervals(tmp_path, cli):
    rng = np.random.default_rng(4)
    v = np.concatenate([np.geomspace(0.005, 0.5, 15), -np.geomspace(0.005, 0.5, 15)])
    F = fr.static_friction(v, fr.FrictionParams(model="exponential", **{k: RT.TABLE1[k] for k in STATIC}))
    data = tmp_path / "m.csv"
    np.savetxt(data, np.column_stack([v, F + rng.normal(0, 0.005, v.size)]), delimiter=",", header="v,F", comments="")
    fit = tmp_path / "f.yaml"
    r = cli("identify", data, "--model", "exponential", "--bootstrap", "200", "-o", fit)
    assert r.rc == 0 and "bootstrap [" in r.out
    pars = yaml.safe_load(fit.read_text())["fit"]["steps"][0]["parameters"]
    for n, p in pars.items():
        jw = p["ci95"][1] - p["ci95"][0]
        bw = p["bootstrap95"][1] - p["bootstrap95"][0]
        assert p["bootstrap95"][0] < p["value"] < p["bootstrap95"][1]
        assert 0.5 < bw / jw < 1.5, (n, bw, jw)  # residual bootstrap ≈ the linearised interval for small noise


def test_lugre_without_a_presliding_record_says_why(lugre_table1, cli, tmp_path):
    r = cli("identify", lugre_table1["staircase"], "--model", "lugre", "--mass", "1", "-o", tmp_path / "f.yaml")
    assert r.rc == 2 and "σ0 and σ1 need a pre-sliding or break-away record" in r.err
    assert not (tmp_path / "f.yaml").exists()


@pytest.mark.slow
@pytest.mark.parametrize("set_name", ["table1", "second"])
@pytest.mark.parametrize("record", ["presliding_sine", "breakaway_ramp"])
def test_lugre_round_trips_every_experiment(set_name, record):
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        ident, true, _ = RT.roundtrip("lugre", set_name, (record,), Path(tmp))
    _check(ident, true)


@pytest.fixture(scope="module")
def lugre_coverage(tmp_path_factory):
    """Coverage of the LuGre route (staircase + pre-sliding sine, Table 1) over 50 measurement-noise draws."""
    return RT.coverage_series(50, "lugre", "table1", ("presliding_sine",), tmp_path_factory.mktemp("cov"))


@pytest.mark.slow
def test_lugre_intervals_cover_the_static_parameters_and_sigma0(lugre_coverage):
    for n in STATIC + ("sigma0",):
        assert lugre_coverage[n]["covered"] >= 0.90, (n, lugre_coverage[n])


@pytest.mark.slow
def test_lugre_intervals_cover_sigma1(lugre_coverage):
    """At the margin: 90 % here, its standard error 16 % below the scatter (docs/identify.md § Uncertainty)."""
    d = lugre_coverage["sigma1"]
    assert abs(d["mean_err"]) < d["sd"] / 2  # the estimate is not biased: the shortfall is in the variance
    assert d["covered"] >= 0.90, d
