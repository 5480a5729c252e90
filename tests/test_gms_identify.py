"""`fricctl identify --model gms`: the exponential map from the velocity staircase, then the element stiffnesses
of a presliding record by non-negative least squares on play operators (fricctl/identify/gms.py).

Data: configs/identify/staircase.yaml and configs/identify/gms_presliding.yaml run by the scipy engine on the
block with a known 4-element GMS (break points 1, 2, 3 mm inside the ≈ 4 mm strokes, 6.03 mm beyond them), a
rig's force noise (0.01 N) and encoder quantisation (22.7 µm) added (benchmarks/identify_roundtrip.py).

Stated tolerances:

* k_i within 2 % of the true ones. Two sources: the GMS element is not the sharp play operator of the fit: its
  stick → slip corner is blended over RAMP = 2 % of its threshold and a slipping element relaxes at C = 100 N/s
  (noise-free, these bias the fitted k_i by up to 0.63 %, measured: +0.02, +0.12, −0.63, +0.34 %); the rig's
  noise: the force noise and â of the 22.7 µm quantised p (Savitzky–Golay, 50 ms) leave a residual of
  ≈ 0.016 N RMS, which moves the k_i by up to ±0.5 % more (measured over 5 noise seeds: largest error 0.69 %;
  the reported 95 % intervals, ±0.5 … 1 %, covered the truth in 19 of the 20 cases). 2 % is 3 × the largest seen.
* The fitted GMS run again on the presliding experiment: its friction force within 0.002 N RMS of the true
  GMS's (the force swings over 1.4 N; measured 9e-5 N RMS, 2.3e-4 N at most): the k_i errors above (of either
  sign, they partly cancel in F) and F_s, F_v of the staircase; 0.002 N is 20 × the measured value.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.conftest import invoke
from tests.test_identify_roundtrip import RT  # benchmarks/identify_roundtrip.py, loaded once

ROOT = Path(__file__).resolve().parent.parent
PRESLIDING = ROOT / "configs/identify/gms_presliding.yaml"
STAIRCASE = ROOT / "configs/identify/staircase.yaml"
TRUE = yaml.safe_load(PRESLIDING.read_text())["plant"]["friction"]
K_TRUE = np.array(TRUE["k"])
D_TRUE = np.array(TRUE["alpha"]) * 0.844 / K_TRUE  # 1, 2, 3, 6.03 mm
GMS_SETS = ["plant.friction.model=gms", "plant.friction.elements=4", f"plant.friction.k={TRUE['k']}",
            f"plant.friction.alpha={TRUE['alpha']}"]


def _run(cfg, out, *sets):
    r = invoke("run", cfg, "-o", out, "-q", *sum((["--set", s] for s in sets), []))
    assert r.rc == 0, r.err
    return out


def _measured(run: Path, csv: Path, seed: int) -> Path:
    from fricctl.io.runfile import read_run

    rf = read_run(run)
    d = {"t": rf.time, "u": rf.signals["u"], "p": rf.state[:, list(rf.state_names).index("x")]}
    return RT.write_csv(csv, RT.measure(d, seed))


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    """Run files (noise-free) and CSV files (with the rig's noise) of the two experiments on the true GMS."""
    tmp = tmp_path_factory.mktemp("gms_id")
    out = {"stair_run": _run(STAIRCASE, tmp / "stair.h5", *GMS_SETS), "pre_run": _run(PRESLIDING, tmp / "pre.h5")}
    out["stair"] = _measured(out["stair_run"], tmp / "stair.csv", 21)
    out["pre"] = _measured(out["pre_run"], tmp / "pre.csv", 22)
    out["tmp"] = tmp
    return out


@pytest.fixture(scope="module")
def fitted(records):
    fit = records["tmp"] / "FIT.yaml"
    r = invoke("identify", records["stair"], records["pre"], "--model", "gms", "--mass", "1", "-o", fit)
    assert r.rc == 0, r.err
    return fit, yaml.safe_load(fit.read_text()), r.out


def test_the_true_break_points_lie_inside_the_strokes_on_the_fits_grid(records):
    """The test's premise: the record's strokes reach the three finite break points and not the fourth; the
    fit's round grid is the true one (else k_i of different break points would be compared)."""
    from fricctl.identify.maxwell import break_points, largest_stroke
    from fricctl.io.runfile import read_run

    x = read_run(records["pre_run"]).state[:, 0]
    assert D_TRUE[2] < 0.9 * largest_stroke(x) and largest_stroke(x) < D_TRUE[3]
    np.testing.assert_allclose(break_points(x, 4)[:3], D_TRUE[:3], rtol=1e-9)


def test_the_fit_gives_back_the_element_stiffnesses(fitted):
    _, doc, out = fitted
    steps = doc["fit"]["steps"]
    assert [s["name"] for s in steps] == ["static map", "presliding"]
    pre = steps[1]
    k = np.array([pre["parameters"][f"k_{i}"]["value"] for i in range(1, 5)])
    np.testing.assert_allclose(k, K_TRUE, rtol=0.02)
    for i in range(1, 5):
        p = pre["parameters"][f"k_{i}"]
        assert p["unit"] == "N/m" and p["at_bound"] is None and p["stderr"] > 0
        lo, hi = p["ci95"]
        assert lo < p["value"] < hi and (hi - lo) / p["value"] < 0.1, p  # a real interval, a few % wide
    assert pre["method"].startswith("play operators at fixed break points, NNLS")
    assert pre["break_points_m"][:3] == pytest.approx([1e-3, 2e-3, 3e-3], rel=1e-9) and pre["break_points_m"][3] is None
    assert 0 < pre["residual_rms"] < 0.03 and pre["residual_unit"] == "N"
    assert sum(pre["shares"]) == pytest.approx(1.0, abs=1e-12)
    fb = doc["plant"]["friction"]
    assert fb["model"] == "gms" and fb["elements"] == 4 and len(fb["k"]) == len(fb["alpha"]) == 4
    assert abs(sum(fb["alpha"]) - 1.0) < 1e-12  # a config checks Σ α = 1 to 1e-9
    assert fb["F_s"] == pytest.approx(0.844, rel=0.02) and fb["F_v"] == pytest.approx(3.0, rel=0.02)
    # α_i = k_i Δ_i / F_s: the true shares, to the k_i's and F_s's errors
    np.testing.assert_allclose(fb["alpha"][:3], TRUE["alpha"][:3], rtol=0.06)
    assert "C" in pre and "not determined" in pre["C"] and fb["C"] == 100.0
    assert "break points Δ_i: 1 mm, 2 mm, 3 mm, ∞" in out


def test_the_fitted_gms_runs_and_reproduces_the_records_force(fitted, records, tmp_path):
    """FIT.yaml → a config (plant.friction replaced): `fricctl validate` accepts it; `fricctl run --set-file` of
    the presliding experiment reproduces the true GMS's friction force (0.002 N RMS, module docstring)."""
    from fricctl.io.runfile import read_run

    fit, doc, _ = fitted
    cfg = yaml.safe_load(PRESLIDING.read_text())
    cfg["plant"]["friction"] = doc["plant"]["friction"]
    c = tmp_path / "from_fit.yaml"
    c.write_text(yaml.safe_dump(cfg, sort_keys=False))
    r = invoke("validate", c, "--strict")
    assert r.rc == 0, r.err
    r = invoke("run", PRESLIDING, "--set-file", fit, "-o", tmp_path / "fit.h5", "-q", "--strict")
    assert r.rc == 0, r.err
    truth, again = read_run(records["pre_run"]), read_run(tmp_path / "fit.h5")
    assert again.config["plant"]["friction"]["k"] == doc["plant"]["friction"]["k"]
    F0, F1 = truth.signals["friction"], again.signals["friction"]
    rms = float(np.sqrt(np.mean((F1 - F0) ** 2)))
    assert np.ptp(F0) > 1.2 and rms < 0.002, rms


def test_elements_between_the_true_break_points_are_at_the_bound_and_left_out(records, tmp_path):
    """--elements 7 on the noise-free run files: the grid 0.5, 1, …, 3 mm holds the true 1, 2, 3 mm; the elements
    at 0.5, 1.5, 2.5 mm come out at k = 0, are flagged AT LOWER BOUND and left out of plant.friction."""
    fit = tmp_path / "f7.yaml"
    r = invoke("identify", records["stair_run"], records["pre_run"], "--model", "gms", "--elements", "7", "-o", fit)
    assert r.rc == 0, r.err
    doc = yaml.safe_load(fit.read_text())
    pre = doc["fit"]["steps"][1]
    assert pre["break_points_m"][:6] == pytest.approx([5e-4 * i for i in range(1, 7)], rel=1e-9)
    pars = pre["parameters"]
    k = np.array([pars[f"k_{i}"]["value"] for i in range(1, 8)])
    assert np.all(k[[0, 2, 4]] < 0.02 * K_TRUE.min()), k  # ≈ 0: no stiffness between the true break points
    np.testing.assert_allclose(k[[1, 3, 5, 6]], K_TRUE, rtol=0.02)
    bound = [n for n, p in pars.items() if p["at_bound"] == "lower"]
    assert bound and set(bound) <= {"k_1", "k_3", "k_5"}, bound
    fb = doc["plant"]["friction"]
    assert fb["elements"] == 7 - len(bound) == len(fb["k"]) and all(x > 0 for x in fb["k"])
    assert "AT LOWER BOUND" in r.out
    r = invoke("run", PRESLIDING, "--set-file", fit, "-o", tmp_path / "r7.h5", "-q", "--strict",
               "--set", "simulation.t_final=2")
    assert r.rc == 0, r.err


def test_bootstrap_gives_every_element_an_interval(records, tmp_path):
    fit = tmp_path / "fb.yaml"
    r = invoke("identify", records["stair"], records["pre"], "--model", "gms", "--mass", "1", "--bootstrap", "200",
               "-o", fit)
    assert r.rc == 0, r.err
    pre = yaml.safe_load(fit.read_text())["fit"]["steps"][1]
    assert "moving-block" in pre["bootstrap"]["method"]
    for i in range(1, 5):
        p = pre["parameters"][f"k_{i}"]
        lo, hi = p["bootstrap95"]
        assert lo < p["value"] < hi, p
        jw, bw = p["ci95"][1] - p["ci95"][0], hi - lo
        assert 0.3 < bw / jw < 3, (i, bw, jw)  # the block bootstrap and the Newey–West interval agree roughly


def _one_line(r, *words):
    assert r.rc == 2 and len(r.err.strip().splitlines()) == 1 and "Traceback" not in r.err, r.err
    for w in words:
        assert w in r.err, (w, r.err)


@pytest.mark.parametrize("n, words", [("0", ["--elements 0", "1 ≤ elements ≤ 20"]),
                                      ("21", ["--elements 21", "1 ≤ elements ≤ 20"])])
def test_elements_out_of_bounds_is_one_line(records, tmp_path, n, words):
    r = invoke("identify", records["stair"], records["pre"], "--model", "gms", "--mass", "1", "--elements", n,
               "-o", tmp_path / "f.yaml")
    _one_line(r, *words)
    assert not (tmp_path / "f.yaml").exists()


def test_elements_with_another_model_is_one_line(records, tmp_path):
    r = invoke("identify", records["stair"], "--model", "exponential", "--mass", "1", "--elements", "3",
               "-o", tmp_path / "f.yaml")
    _one_line(r, "--elements 3", "--model gms only")


def test_a_record_without_presliding_motion_is_one_line(records, tmp_path):
    t = np.arange(0, 5, 0.002)
    still = RT.write_csv(tmp_path / "still.csv", {"t": t, "u": np.zeros_like(t), "p": np.zeros_like(t)})
    r = invoke("identify", records["stair"], still, "--model", "gms", "--mass", "1", "-o", tmp_path / "f.yaml")
    _one_line(r, "does not move measurably", "no presliding motion", "--model gms")


def test_a_staircase_alone_says_the_presliding_record_is_missing(records, tmp_path):
    r = invoke("identify", records["stair"], "--model", "gms", "--mass", "1", "-o", tmp_path / "f.yaml")
    _one_line(r, "slide only", "presliding record", "gms_presliding.yaml")


def test_a_presliding_record_alone_says_the_staircase_is_missing(records, tmp_path):
    r = invoke("identify", records["pre"], "--model", "gms", "--mass", "1", "-o", tmp_path / "f.yaml")
    _one_line(r, "no steady sliding plateaus", "F_s", "staircase")


def test_a_friction_map_alone_is_one_line(tmp_path):
    v = np.concatenate([np.geomspace(0.005, 0.5, 8), -np.geomspace(0.005, 0.5, 8)])
    m = RT.write_csv(tmp_path / "map.csv", {"v": v, "F": np.sign(v) * 0.5 + 3 * v})
    r = invoke("identify", m, "--model", "gms", "-o", tmp_path / "f.yaml")
    _one_line(r, "--model gms", "friction map determines only the exponential part", "presliding record")


def test_tune_refuses_a_gms_fit_in_one_line(fitted, tmp_path):
    fit, _, _ = fitted
    r = invoke("tune", fit, "-n", "2", "-o", tmp_path / "t.h5")
    _one_line(r, "fricctl tune cannot sample the list-valued gms parameters")


def test_gms_is_fitted_by_name_only():
    import fricctl.physics.models.registry as models

    assert models.get("gms").identifiable and not models.get("gms").auto_candidate


def test_the_figure_and_the_report_draw_the_presliding_fit(fitted, records, tmp_path):
    """--figure and fricctl report of a GMS FIT: the map and the presliding F(x) panel; the caption lists k, α."""
    fit, _, _ = fitted
    fig = tmp_path / "g.png"
    r = invoke("identify", records["stair"], records["pre"], "--model", "gms", "--mass", "1", "-o", tmp_path / "g.yaml",
               "-q", "--figure", fig)
    assert r.rc == 0 and fig.stat().st_size > 10_000, r.err
    r = invoke("report", fit, "-o", tmp_path / "rep")
    assert r.rc == 0, r.err
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "k_4 [N/m]" in md and "presliding" in md and "k = [" in md
