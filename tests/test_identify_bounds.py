"""Identification honest at the edges (issue 23, item 4): parameters at or near a bound are flagged and get
profile-likelihood intervals inside their physical range; robust losses; CSV column mapping.

The ≥ 50-trial coverage study is benchmarks/identify_coverage.py; here a short one (20 trials)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import fricctl.physics.friction as fr
from fricctl.identify.static import fit_map

SPEEDS = np.concatenate([np.geomspace(0.005, 0.5, 12), -np.geomspace(0.005, 0.5, 12)])
T1 = dict(F_c=0.431, F_s=0.844, v_s=0.105, F_v=3.0)


def noisy(model, true, sd=0.005, seed=0, v=SPEEDS):
    rng = np.random.default_rng(seed)
    return v, fr.static_friction(v, fr.FrictionParams(model=model, **true)) + rng.normal(0, sd, v.size)


def test_profile_equals_linearised_for_a_linear_model_away_from_bounds():
    """The Coulomb map is linear in (F_c, F_v): λ is exactly quadratic, and the F(1, n−p) cut gives the t interval."""
    st = fit_map(*noisy("coulomb", {"F_c": 0.431, "F_v": 3.0}, seed=3), "coulomb", intervals="profile").stats
    assert st.interval_method == ["profile", "profile"] and st.at_bound == [None, None]
    np.testing.assert_allclose(st.ci_low, st.lin_low, rtol=2e-5)
    np.testing.assert_allclose(st.ci_high, st.lin_high, rtol=2e-5)


def test_profile_close_to_linearised_for_a_well_determined_nonlinear_fit():
    st = fit_map(*noisy("exponential", T1, seed=1), "exponential", intervals="profile").stats
    for i, n in enumerate(st.names):
        lin = st.lin_high[i] - st.lin_low[i]
        assert abs((st.ci_high[i] - st.ci_low[i]) / lin - 1) < 0.03, n  # widths within 3 %
        assert abs((st.ci_low[i] + st.ci_high[i]) / 2 - st.values[i]) < 0.05 * lin, n  # nearly symmetric
    auto = fit_map(*noisy("exponential", T1, seed=1), "exponential").stats  # default: the linearised numbers
    assert auto.interval_method == ["linearised"] * 4 and not auto.profile
    np.testing.assert_array_equal(auto.ci_low, auto.lin_low)


def test_a_parameter_at_its_bound_is_flagged_and_its_interval_stays_in_range():
    st = fit_map(*noisy("exponential", dict(T1, F_c=0.0), seed=1005), "exponential").stats
    i = st.names.index("F_c")
    assert st.values[i] < 1e-9 and st.at_bound[i] == "lower"
    assert st.lin_low[i] < 0  # the symmetric interval the issue saw
    assert st.interval_method[i] == "profile" and st.ci_low[i] == 0.0 and st.ci_high[i] > st.stderr[i]
    assert st.ci_high[i] < st.lin_high[i] + 1e-12  # the bound takes the place of the nuisance freedom
    assert any("F_c: at its lower bound" in w and "one-sided" in w for w in st.warnings), st.warnings
    assert not any(w.startswith("F_c: poorly determined") for w in st.warnings)


def test_no_stribeck_drop_gives_v_s_the_whole_range():
    """Coulomb data fitted as exponential: the drop is noise, v_s is not determined — its profile interval
    runs from the bound 0 to ∞ (where the linearised one crossed 0), and no interval leaves its range."""
    st = fit_map(*noisy("coulomb", {"F_c": 0.431, "F_v": 3.0}, seed=1), "exponential").stats
    j = st.names.index("v_s")
    assert st.lin_low[j] < 0 and st.interval_method[j] == "profile"
    assert st.ci_low[j] == 0.0 and st.ci_high[j] == np.inf
    for lo, hi in zip(st.ci_low, st.ci_high):
        assert 0 <= lo <= hi


def test_coverage_near_a_bound_profile_against_linearised():
    """20 maps with F_c one standard error above 0: the reported interval covers, never leaves F_c ≥ 0;
    the linearised one leaves the range in many trials."""
    true = dict(T1, F_c=0.006)
    cov_rep = cov_lin = out_rep = out_lin = 0
    n = 20
    for k in range(n):
        st = fit_map(*noisy("exponential", true, seed=1000 + k), "exponential").stats
        i = st.names.index("F_c")
        cov_rep += st.ci_low[i] <= 0.006 <= st.ci_high[i]
        cov_lin += st.lin_low[i] <= 0.006 <= st.lin_high[i]
        out_rep += st.ci_low[i] < 0
        out_lin += st.lin_low[i] < 0
    assert out_rep == 0 and out_lin >= n // 3, (out_rep, out_lin)
    assert cov_rep / n >= 0.9 and cov_rep >= cov_lin - 1, (cov_rep, cov_lin)


def test_robust_loss_resists_outliers():
    v, F = noisy("exponential", T1, seed=7)
    F = F.copy()
    F[[2, 15]] += [0.4, -0.3]  # two bad plateaus
    ls = fit_map(v, F, "exponential").stats
    for loss in ("soft_l1", "huber"):
        st = fit_map(v, F, "exponential", loss=loss).stats
        assert st.loss["loss"] == loss and 0.005 < st.loss["f_scale"] < 0.02  # c ≈ 1.345 σ_F
        for i, name in enumerate(st.names):
            err, err_ls = abs(st.values[i] / T1[name] - 1), abs(ls.values[i] / T1[name] - 1)
            assert err < 0.03 and err <= err_ls + 1e-3, (loss, name, err, err_ls)
            assert st.ci_low[i] <= T1[name] <= st.ci_high[i], (loss, name)


def test_default_loss_is_least_squares_unchanged():
    v, F = noisy("exponential", T1, seed=4)
    a, b = fit_map(v, F, "exponential").stats, fit_map(v, F, "exponential", loss="linear").stats
    np.testing.assert_array_equal(a.values, b.values)
    assert a.loss is None


def _csv(path, v, F, header="speed_mm_s,load_kgf,temp"):
    path.write_text(header + "\n" + "".join(f"{float(a) * 1e3!r},{float(b) / 9.80665!r},21\n" for a, b in zip(v, F)))
    return path


def test_fit_file_flags_and_column_mapping(tmp_path, cli):
    v, F = noisy("exponential", dict(T1, F_c=0.0), seed=1005)
    data = _csv(tmp_path / "rig.csv", v, F)
    fit = tmp_path / "rig.fit.yaml"
    r = cli("identify", data, "--model", "exponential", "--columns", "v=speed_mm_s:mm/s, F=load_kgf*9.80665", "-o", fit)
    assert r.rc == 0, r.err
    assert "AT LOWER BOUND, profile" in r.out and "[0 (bound)," in r.out
    doc = yaml.safe_load(fit.read_text())
    pars = doc["fit"]["steps"][0]["parameters"]
    assert pars["F_c"]["at_bound"] == "lower" and pars["F_c"]["interval_method"] == "profile"
    assert pars["F_c"]["ci95"][0] == 0.0 and pars["F_c"]["physical_range"] == [0.0, None]
    assert pars["F_s"]["at_bound"] is None and pars["F_s"]["interval_method"] == "profile"  # all, once one is at a bound
    assert "profile" in doc["fit"]["steps"][0] and set(doc["plant"]["friction"]) == {"model", "F_c", "F_s", "v_s", "F_v"}
    ref = fit_map(v, F, "exponential").stats  # the mapped, scaled columns fit as the SI data do
    for i, n in enumerate(ref.names):
        assert pars[n]["value"] == pytest.approx(ref.values[i], rel=1e-6, abs=1e-12)
    from fricctl.identify.fitfile import fragment_overrides

    assert all(o.startswith("plant.friction.") for o in fragment_overrides(fit))  # older readers: unchanged
    fit2 = tmp_path / "all.fit.yaml"
    r = cli("identify", data, "--columns", "v=speed_mm_s:mm/s,F=load_kgf:kgf", "--intervals", "profile",
            "--loss", "huber", "-o", fit2)
    assert r.rc == 0, r.err
    st = yaml.safe_load(fit2.read_text())["fit"]
    assert {p["interval_method"] for p in st["steps"][0]["parameters"].values()} == {"profile"}
    assert st["steps"][0]["loss"]["loss"] == "huber" and "robust" in st["selection"]["criterion"]


@pytest.mark.parametrize("spec, words", [
    ("v=speed,F=load_kgf", ["--columns v=speed", "no column 'speed'", "did you mean 'speed_mm_s'"]),
    ("v=speed_mm_s*abc,F=load_kgf", ["--columns 'v=speed_mm_s*abc'", "scale factor 'abc'", "not a number"]),
    ("v=speed_mm_s*0,F=load_kgf", ["scale factor '0'", "non-zero"]),
    ("V=speed_mm_s,F=load_kgf", ["'V' is not a quantity", "did you mean 'v'"]),
    ("v=speed_mm_s:mm/h,F=load_kgf", ["unit 'mm/h'", "did you mean 'mm/s'"]),
    ("v speed", ["expected NAME=COLUMN"]),
])
def test_bad_column_mapping_is_one_line(tmp_path, cli, spec, words):
    data = _csv(tmp_path / "rig.csv", *noisy("exponential", T1))
    out = tmp_path / "f.yaml"
    r = cli("identify", data, "--columns", spec, "-o", out)
    lines = r.err.strip().splitlines()
    assert r.rc == 2 and len(lines) == 1 and "Traceback" not in r.err and str(data) in lines[0], r.err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert not out.exists()


def test_options_and_models_refused_with_the_reason(tmp_path, cli):
    data = _csv(tmp_path / "rig.csv", *noisy("exponential", T1))
    cols = ["--columns", "v=speed_mm_s:mm/s,F=load_kgf:kgf"]
    for extra, word in ((["--loss", "cauchy"], "--loss cauchy"), (["--intervals", "wald"], "--intervals wald"),
                        (["--model", "dahl"], "determines only the coulomb part (F_c, F_v), not σ0")):
        r = cli("identify", data, *cols, *extra, "-o", tmp_path / "f.yaml")
        assert r.rc == 2 and word in r.err and len(r.err.strip().splitlines()) == 1, r.err
