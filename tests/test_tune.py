"""``fricctl tune`` (issue 23, item 1): sampling of a fit, objective and constraints, the CLI end to end on tiny
settings (2 candidates × 3 samples × 1.5 s on the IP02 preset), resume, bad inputs, and the physics check that a
zero-width distribution gives every sample the nominal run's numbers."""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest
import yaml

from fricctl.errors import ConfigError, UserError
from fricctl.tune.fitdist import load_fit
from fricctl.tune.objective import parse_constraint, parse_objective, rank, statistic

NAMES = ["F_c", "F_s", "v_s", "F_v"]
VALUE = [0.431, 0.844, 0.105, 4.3]
CORR = [[1.0, 0.274, -0.725, -0.949], [0.274, 1.0, -0.477, -0.258], [-0.725, -0.477, 1.0, 0.628],
        [-0.949, -0.258, 0.628, 1.0]]


def fit_doc(stderr=(0.0216, 0.0422, 0.0105, 0.3), values=VALUE, corr=CORR, **extra) -> dict:
    pars = {n: {"value": v, "unit": "", "stderr": s, "at_bound": None, "physical_range": [0.0, None]}
            for n, v, s in zip(NAMES, values, stderr)}
    step = {"name": "static map", "parameters": pars, "correlation": {"names": NAMES, "matrix": corr}, **extra}
    return {"plant": {"friction": {"model": "exponential", **dict(zip(NAMES, values))}},
            "fit": {"model": "exponential", "steps": [step]}}


def write(path, doc) -> str:
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return str(path)


# ------------------------------------------------------------------ sampling (no simulation)

def test_normal_reproduces_the_covariance_and_honours_the_bounds(tmp_path):
    sd = np.array([0.0216, 0.0422, 0.0105, 0.3])
    dist = load_fit(write(tmp_path / "f.yaml", fit_doc()))
    X, info = dist.sample(40000, seed=1)
    assert info["distribution"] == "truncated multivariate normal" and info["seed"] == 1
    assert X.shape == (40000, 4) and dist.inside(X).all()
    # 20 standard errors from every bound: the truncation removes nothing, the moments are the normal's
    C = np.asarray(CORR) * np.outer(sd, sd)
    assert (np.abs(X.mean(axis=0) - VALUE) < 5 * sd / math.sqrt(40000)).all()
    np.testing.assert_allclose(np.cov(X.T), C, atol=0.03 * np.outer(sd, sd).max(), rtol=0.03)
    np.testing.assert_allclose(np.corrcoef(X.T), CORR, atol=0.02)
    X2, _ = dist.sample(40000, seed=1)
    np.testing.assert_array_equal(X, X2)  # seeded


def test_truncation_near_a_bound_rejects_and_keeps_F_s_above_F_c(tmp_path):
    # F_c one standard error above 0, F_s 0.5 se above F_c: the bounds F_c >= 0 and F_s >= F_c cut
    doc = fit_doc(stderr=(0.02, 0.02, 0.01, 0.3), values=[0.02, 0.03, 0.105, 4.3], corr=np.eye(4).tolist())
    dist = load_fit(write(tmp_path / "f.yaml", doc))
    X, info = dist.sample(5000, seed=2)
    assert (X[:, 0] >= 0).all() and (X[:, 1] >= X[:, 0]).all() and (X[:, 2] > 0).all()
    assert info["rejected"] > 1000  # P(F_c < 0 or F_s < F_c) ≈ 0.43 for these numbers
    assert 0.3 < info["rejected"] / info["drawn"] < 0.6
    assert info["drawn"] == 5000 + info["rejected"]


def test_a_parameter_at_its_bound_is_a_half_normal_from_its_one_sided_interval(tmp_path):
    doc = fit_doc(values=[0.0, 0.844, 0.105, 4.3], corr=np.eye(4).tolist())
    p = doc["fit"]["steps"][0]["parameters"]["F_c"]
    p.update(at_bound="lower", stderr=1.85, ci95=[0.0, 0.0196], interval_method="profile")
    dist = load_fit(write(tmp_path / "f.yaml", doc))
    assert any("F_c is at its lower bound" in n for n in dist.notes)
    X, info = dist.sample(20000, seed=3)
    assert (X[:, 0] >= 0).all()
    assert abs(np.quantile(X[:, 0], 0.95) - 0.0196) < 0.001  # 95 % of the draws inside the profile interval
    assert 0.4 < info["rejected"] / info["drawn"] < 0.6  # half the normal lies below the bound


def test_bootstrap_draws_are_used_when_present(tmp_path):
    rng = np.random.default_rng(0)
    D = np.asarray(VALUE) * (1 + 0.01 * rng.standard_normal((50, 4)))
    D[:, 1] = np.maximum(D[:, 1], D[:, 0])
    doc = fit_doc(bootstrap={"n": 50, "seed": 0, "draws": {"names": NAMES, "values": D.tolist()}})
    dist = load_fit(write(tmp_path / "f.yaml", doc))
    assert dist.source == "bootstrap draws"
    X, info = dist.sample(30, seed=0)
    assert info["distribution"] == "bootstrap draws" and info["n_draws"] == 50 and not info["with_replacement"]
    rows = {tuple(r) for r in D}
    assert all(tuple(r) in rows for r in X) and len({tuple(r) for r in X}) == 30  # distinct rows of the draws
    X, info = dist.sample(80, seed=0)
    assert info["with_replacement"] and all(tuple(r) in rows for r in X)


def test_identify_bootstrap_writes_the_draws_tune_samples(tmp_path, cli):
    out = tmp_path / "map.fit.yaml"
    r = cli("identify", "examples/data/friction_map.csv", "-o", out, "--bootstrap", "20", "-q")
    assert r.rc == 0, r.err
    doc = yaml.safe_load(out.read_text())
    st = doc["fit"]["steps"][0]
    dist = load_fit(out)
    assert dist.source == "bootstrap draws" and dist.draws.shape == (20, 4)
    for j, n in enumerate(dist.names):  # the stored interval is the draws' percentile interval
        lo, hi = np.percentile(dist.draws[:, j], [2.5, 97.5])
        assert st["parameters"][n]["bootstrap95"] == pytest.approx([lo, hi], rel=1e-8, abs=1e-12)


def test_fit_without_covariance_or_draws_is_refused(tmp_path):
    doc = {"plant": {"friction": {"model": "exponential", **dict(zip(NAMES, VALUE))}}}
    with pytest.raises(ConfigError, match=r"no covariance.*--bootstrap N"):
        load_fit(write(tmp_path / "f.yaml", doc))
    doc = fit_doc()
    del doc["fit"]["steps"][0]["correlation"]
    with pytest.raises(ConfigError, match=r"fit.steps\[0\]: no covariance.*--bootstrap N"):
        load_fit(write(tmp_path / "g.yaml", doc))
    doc = fit_doc()
    doc["fit"]["steps"][0]["parameters"]["v_s"]["stderr"] = None  # not identifiable from the data
    with pytest.raises(ConfigError, match=r"parameters.v_s.stderr: not finite.*--bootstrap N"):
        load_fit(write(tmp_path / "h.yaml", doc))


# ------------------------------------------------------------------ objective, constraints, ranking

def test_objective_and_constraint_parsing():
    assert parse_objective("lc_amplitude:p90").column == "lc_amplitude:p90"
    assert parse_objective("steady_state_error:median").column == "sse:median"  # the registry key is an alias
    c = parse_constraint("V_peak<=10")
    assert (c.metric, c.stat, c.op, c.value) == ("V_peak", "worst", "<=", 10.0)  # default statistic: worst
    assert parse_constraint("lc_amplitude:p90 <= 5e-3").column == "lc_amplitude:p90"
    assert parse_constraint("fail_fraction<=0").column == "fail_fraction"
    with pytest.raises(UserError, match="did you mean 'lc_amplitude'"):
        parse_objective("lc_amplitud:p90")
    with pytest.raises(UserError, match="did you mean 'p90'"):
        parse_objective("lc_amplitude:p99")
    with pytest.raises(UserError, match="expected METRIC"):
        parse_constraint("V_peak")
    with pytest.raises(UserError, match="not a number"):
        parse_constraint("V_peak<=ten")


def test_statistics_count_failures_as_infinite_and_rank_feasible_first():
    v = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0])
    assert statistic(v, "p90") == pytest.approx(np.percentile(v, 90))
    assert statistic(v, "median") == 5.5 and statistic(v, "worst") == 10 and statistic(v, "mean") == 5.5
    w = v.copy()
    w[-1] = math.inf  # one failure in ten: the p90 (position 0.9 × 9 = 8.1) interpolates into the failed one
    assert statistic(w, "p90") == math.inf
    w = np.append(v, math.inf)  # one in eleven: the p90 is the 10th value exactly
    assert statistic(w, "p90") == 10.0
    rows = [{"lc_amplitude:p90": 0.001, "V_peak:worst": 12.0}, {"lc_amplitude:p90": 0.01, "V_peak:worst": 8.0},
            {"lc_amplitude:p90": math.nan, "V_peak:worst": 8.0}, {"lc_amplitude:p90": 0.005, "V_peak:worst": 9.0}]
    order = rank(rows, parse_objective("lc_amplitude:p90"), [parse_constraint("V_peak<=10")])
    assert order == [3, 1, 2, 0]


# ------------------------------------------------------------------ the CLI, end to end

CANDS = [{"name": "lqr", "controller": {"kind": "lqr"}, "compensator": {"kind": "none"}},
         {"name": "lqr+ff", "controller": {"kind": "lqr"}, "compensator": {"kind": "model_feedforward"}},
         {"name": "lqr+aad", "controller": {"kind": "lqr"}, "compensator": {"kind": "aad"}},
         {"name": "noc+integral", "controller": {"kind": "noc", "order": 3}, "compensator": {"kind": "integral"}}]
TINY = ["-n", "3", "--t-final", "1.5", "-j", "1", "-q"]


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    from tests.conftest import invoke

    d = tmp_path_factory.mktemp("tune")
    fit = write(d / "ip02.fit.yaml", fit_doc())
    cands = d / "cands.yaml"
    cands.write_text(yaml.safe_dump(CANDS, sort_keys=False))
    out = d / "t.h5"
    r = invoke("tune", fit, "-o", out, "--candidates", cands, *TINY, "--constraint", "V_peak<=10", "--export", "json")
    return d, fit, cands, out, r


def test_cli_writes_the_result_the_table_and_a_runnable_chosen_config(tuned, cli):
    d, fit, cands, out, r = tuned
    assert r.rc == 0, r.err
    text = " ".join(r.out.split())  # the terminal wraps long lines (the folder's name sets where)
    assert "truncated multivariate normal, seed 0" in text
    assert "designed on the nominal identified friction" in text
    assert "skipped: lqr+aad" not in text  # the sampled AAD runs batched (two batched passes)
    assert "skipped: noc+integral: cannot run on this rig:" in text  # a config the rig's loop refuses
    assert "chosen: " in text
    with h5py.File(out, "r") as f:
        assert f.attrs["complete"] and f["table/status"].shape == (9,)
        g = f["tune"]
        assert g.attrs["objective"] == "lc_amplitude:p90" and "V_peak:worst<=10" in g.attrs["constraints"]
        names = [x.decode() for x in g["summary/name"][()]]
        assert sorted(names) == ["lqr", "lqr+aad", "lqr+ff"]
        assert g["samples/values"].shape == (3, 4)
        assert "lc_amplitude__p90" in g["summary"] and "fail_fraction" in g["summary"]
        chosen = g.attrs["chosen"]
    assert chosen in names
    cfg = yaml.safe_load((d / "t.chosen.yaml").read_text())
    assert cfg["rig"] == {"preset": "quanser_ip02"} and cfg["plant"]["friction"]["F_c"] == VALUE[0]
    assert cfg["controller"]["design"]["friction"]["F_v"] == VALUE[3]
    assert (d / "t.pareto.png").stat().st_size > 1000
    exported = yaml.safe_load((d / "t.chosen.json").read_text())  # JSON is YAML
    assert exported["controller"]["kind"] == "lqr" and f"exported {d / 't.chosen.json'}" in text
    rr = cli("run", d / "t.chosen.yaml", "-o", d / "chosen_run.h5", "--set", "simulation.t_final=0.2")
    assert rr.rc == 0, rr.err


def test_cli_resume_does_no_new_work(tuned, cli, monkeypatch):
    d, fit, cands, out, _ = tuned
    import fricctl.sweep.worker as worker

    calls = []
    real = worker.run_chunk
    monkeypatch.setattr(worker, "run_chunk", lambda task: calls.append(task) or real(task))
    before = out.stat().st_mtime_ns
    r = cli("tune", fit, "-o", out, "--candidates", cands, *TINY, "--constraint", "V_peak<=10")
    assert r.rc == 0, r.err
    assert calls == []  # every point kept
    with h5py.File(out, "r") as f:
        assert f["table/status"].shape == (9,) and "tune" in f
    assert out.stat().st_mtime_ns >= before


def test_constraints_nothing_meets_exit_0_with_the_statement(tuned, cli):
    d, fit, cands, out, _ = tuned
    r = cli("tune", fit, "-o", out, "--candidates", cands, *TINY, "--constraint", "lc_amplitude:median<=1e-9")
    assert r.rc == 0, r.err
    text = " ".join(r.out.split())
    assert "no candidate meets the constraints" in text and "breaks lc_amplitude:median<=1e-09" in text, r.out
    with h5py.File(out, "r") as f:
        assert bool(f["tune"].attrs["nothing_met_constraints"]) and f["tune"].attrs["chosen"] == ""


@pytest.mark.parametrize("args, message", [
    (["--objective", "lc_amplitud:p90"], "did you mean 'lc_amplitude'"),
    (["--constraint", "V_peak<=x"], "not a number"),
    (["--failed", "zero"], "expected inf or exclude"),
    (["-n", "0"], "at least 1"),
    (["--rig", "quanser_ip03"], "did you mean 'quanser_ip02'"),
    (["--set", "simulation.t_finl=3"], "did you mean 't_final'"),
])
def test_bad_options_are_one_line_exit_2(tuned, cli, args, message):
    d, fit, cands, out, _ = tuned
    r = cli("tune", fit, "-o", d / "bad.h5", "--candidates", cands, *TINY, *args)
    assert r.rc == 2 and message in r.err and len(r.err.strip().splitlines()) == 1 and "Traceback" not in r.err
    assert not (d / "bad.h5").exists()


def test_bad_files_are_one_line_exit_2(tmp_path, cli):
    doc = {"plant": {"friction": {"model": "exponential", **dict(zip(NAMES, VALUE))}}}
    bare = write(tmp_path / "bare.yaml", doc)
    r = cli("tune", bare, "-o", tmp_path / "o.h5", *TINY)
    assert r.rc == 2 and "fricctl identify" in r.err and "--bootstrap N" in r.err
    assert len(r.err.strip().splitlines()) == 1
    r = cli("tune", tmp_path / "missing.yaml", *TINY)
    assert r.rc == 2 and "missing.yaml: no such file" in r.err
    fit = write(tmp_path / "f.yaml", fit_doc())
    bad = tmp_path / "c.yaml"
    bad.write_text("- {controler: {kind: lqr}}\n")
    r = cli("tune", fit, "--candidates", bad, *TINY)
    assert r.rc == 2 and "c.yaml:1" in r.err and "did you mean 'controller'" in r.err
    bad.write_text("- {controller: {kind: lqq}}\n")
    r = cli("tune", fit, "--candidates", bad, "-o", tmp_path / "o.h5", *TINY)
    assert r.rc == 2 and "no candidate can run" in r.err and len(r.err.strip().splitlines()) == 1


# ------------------------------------------------------------------ physics: a zero-width distribution

def test_zero_width_distribution_gives_every_sample_the_nominal_run(tmp_path):
    """All samples = the estimate: each candidate's rows equal its single nominal run (batched, bit for bit,
    the rows of a batch being independent) and agree with the scipy engine's run of chosen.yaml."""
    import fricctl
    from fricctl.experiment.batching import run_batch_metrics
    from fricctl.tune.run import TuneSettings, run_tune

    fit = write(tmp_path / "z.yaml", fit_doc(stderr=(0.0, 0.0, 0.0, 0.0)))
    cands = tmp_path / "c.yaml"
    cands.write_text(yaml.safe_dump(CANDS[:2], sort_keys=False))
    res = run_tune(TuneSettings(fit=fit, output=tmp_path / "z.h5", candidates=cands, samples=3, t_final=1.5,
                                workers=1, progress=False), echo=lambda s: None)
    from fricctl.sweep import load_table

    df = load_table(res.output)
    assert (np.asarray(df["plant.friction.F_c"]) == VALUE[0]).all()
    for k, c in enumerate([c for c in res.candidates if not c.skipped]):
        sub = df.iloc[3 * k:3 * k + 3]
        nominal = run_batch_metrics([c.meta["config"]])[0][0].metrics
        for m in ("lc_amplitude", "steady_state_error", "control_energy", "peak_voltage"):
            assert (np.asarray(sub[m], float) == nominal[m]).all(), (c.name, m)
        r = res.rows[k]
        assert r["lc_amplitude:worst"] == r["lc_amplitude:median"] == nominal["lc_amplitude"]
    # the chosen design's config, run on the scipy engine (fricctl run): the same outcome to the engines' agreement
    run = fricctl.run(str(res.chosen_config))
    best = res.rows[res.chosen]
    assert run.metrics["status"] == "success"
    assert run.metrics["peak_voltage"] == pytest.approx(best["V_peak:worst"], rel=0.02)
    assert run.metrics["control_energy"] == pytest.approx(best["effort:worst"], rel=0.02)


def test_design_friction_fixes_the_design_while_the_plant_varies():
    """controller.design.friction: the design (gains, the cache key a batch shares) is the nominal one whatever the
    plant's friction; without it, the design follows the plant (as before)."""
    from fricctl.experiment.batching import _design_key, design_for
    from fricctl.experiment.config import validate

    nominal = dict(zip(NAMES, VALUE))

    def cfg(F_v, pin, kind="noc"):
        ctrl = {"kind": kind, "order": 3, "design": {"model": "viscous"}} if kind == "noc" else \
            {"kind": kind, "design": {"model": "viscous"}}
        if pin:
            ctrl["design"]["friction"] = nominal
        return validate({"plant": {"kind": "cartpole", "friction": {"model": "exponential", **{**nominal, "F_v": F_v}}},
                         "controller": ctrl, "rig": "quanser_ip02"}, "t")

    assert _design_key(cfg(4.3, True)) == _design_key(cfg(5.0, True))  # one NOC design (and batch) for every sample
    assert _design_key(cfg(5.0, False)) != _design_key(cfg(4.3, False))
    K_pin = design_for(cfg(5.0, True, "lqr")).arrays["K"]
    np.testing.assert_array_equal(K_pin, design_for(cfg(4.3, False, "lqr")).arrays["K"])
    assert not np.allclose(K_pin, design_for(cfg(5.0, False, "lqr")).arrays["K"])  # the viscous design reads F_v
    assert "friction" not in cfg(4.3, False).model_dump(mode="json")["controller"]["design"]  # old keys unchanged


def test_default_candidates_on_the_ip02_preset(tmp_path):
    """Every default design (14, the two AADs included) runs batched on the IP02 preset."""
    from fricctl.tune.candidates import default_candidates
    from fricctl.tune.run import TuneSettings, _base, _nominal_friction, check_candidates

    dist = load_fit(write(tmp_path / "f.yaml", fit_doc()))
    base, _, _ = _base(TuneSettings(fit=tmp_path / "f.yaml"), dist)
    cands = default_candidates(dist.model)
    check_candidates(cands, base, _nominal_friction(dist), "skip")
    run = [c.name for c in cands if not c.skipped]
    assert len(run) == 14 and all(c.engine == "batched" for c in cands)
    assert {"noc3 + none", "noc5 + none", "lqr (augmented) + none", "noc3 (augmented) + none", "lqr + aad",
            "lqr + aad (sigma=0.1, bias=cancel, sign_regressor)"} <= set(run)
