"""`fricctl identify --model dahl`: the coulomb map from the velocity staircase, then σ0 by output error on a
pre-sliding record through the LuGre block with Dahl's fixed parameters (F_s = F_c, σ1 = 0: the model's declared
``lugre_fixed``). Data simulated with the Dahl model, a rig's force noise and encoder quantisation added
(benchmarks/identify_roundtrip.py)."""

from __future__ import annotations


import numpy as np
import pytest
import yaml

import fricctl.physics.friction as fr
import fricctl.physics.models.registry as models
from tests.conftest import invoke
from tests.test_identify_roundtrip import RT  # benchmarks/identify_roundtrip.py, loaded once

TRUE = dict(F_c=0.431, F_v=3.0, sigma0=121.0)  # Table 1's Dahl parameters




@pytest.fixture(scope="module")
def dahl_records(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("dahl")
    out = {}
    for i, kind in enumerate(("staircase", "presliding_sine")):
        d = RT.simulate(kind, "dahl", TRUE, RT.experiment_overrides(kind, "table1"), seed=11 + i)
        out[kind] = RT.write_csv(tmp / f"dahl_{kind}.csv", d)
    return out


def _lugre_of_dahl(p):
    """The LuGre record of Dahl record ``p`` by the model's own declaration (its ``lugre_fixed``)."""
    fixed = models.get("dahl").lugre_fixed
    vals = {n: getattr(p, n) for n in ("F_c", "F_v", "sigma0")}
    vals.update({n: vals[v] if isinstance(v, str) else v for n, v in fixed.items()})
    return fr.FrictionParams(model="lugre", **vals)


def test_the_declared_lugre_case_is_the_dahl_model():
    """The LuGre parameters Dahl declares fixed make LuGre's force and ż Dahl's (one definition)."""
    dahl = fr.FrictionParams(model="dahl", F_c=0.431, sigma0=121.0, F_v=3.0)
    lugre = _lugre_of_dahl(dahl)
    V, Z = np.meshgrid(np.linspace(-0.3, 0.3, 13), np.linspace(-4e-3, 4e-3, 9))
    np.testing.assert_allclose(fr.friction_rate(V, Z, lugre), fr.friction_rate(V, Z, dahl), rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(fr.friction_force(V, Z, lugre), fr.friction_force(V, Z, dahl), rtol=1e-13, atol=1e-15)


def test_the_output_error_block_is_the_dahl_block_of_the_scipy_engine():
    """simulate_lugre with Dahl's ties follows the scipy engine's Dahl run of the pre-sliding sine (no noise)."""
    from fricctl.identify.blocksim import simulate_lugre
    from fricctl.identify.dynamic import lugre_static, lugre_ties

    d = RT.simulate("presliding_sine", "dahl", TRUE, RT.experiment_overrides("presliding_sine", "table1"),
                    force_sd=0.0, quantum=0.0)
    ties, fixed = lugre_ties("dahl")
    assert fixed == {"sigma1": 0.0}
    static = lugre_static(ties, {"F_c": TRUE["F_c"], "F_v": TRUE["F_v"]})
    P = simulate_lugre(d["t"], d["u"], 1.0, static, [TRUE["sigma0"]], [fixed["sigma1"]], x0=d["p"][0])
    scale = np.ptp(d["p"])
    assert scale > 1e-3  # it deflects (creeps) by millimetres
    assert np.max(np.abs(P[:, 0] - d["p"])) < 2e-3 * scale


def test_dahl_two_step_round_trip_through_the_cli(dahl_records, tmp_path):
    fit = tmp_path / "FIT.yaml"
    r = invoke("identify", dahl_records["staircase"], dahl_records["presliding_sine"], "--model", "dahl",
               "--mass", "1", "-o", fit)
    assert r.rc == 0, r.err
    doc = yaml.safe_load(fit.read_text())
    fb = doc["plant"]["friction"]
    assert set(fb) == {"model", "F_c", "sigma0", "F_v"} and fb["model"] == "dahl"
    assert [s["name"] for s in doc["fit"]["steps"]] == ["static map", "output error"]
    oe = doc["fit"]["steps"][1]
    assert list(oe["parameters"]) == ["sigma0"]  # σ1 is not Dahl's: held at 0, not fitted
    lo, hi = oe["parameters"]["sigma0"]["ci95"]
    assert lo < TRUE["sigma0"] < hi, (fb["sigma0"], lo, hi)
    assert lo < fb["sigma0"] < hi and (hi - lo) / fb["sigma0"] < 0.25, (lo, hi)  # a few % wide, not degenerate
    for n in ("F_c", "F_v"):
        assert abs(fb[n] / TRUE[n] - 1) < 0.02, (n, fb[n])
    out = tmp_path / "run.h5"
    r = invoke("run", "configs/identify/presliding_sine.yaml", "--set-file", fit, "-o", out,
               "--set", "simulation.t_final=0.5", "--strict")
    assert r.rc == 0, r.err
    from fricctl.io.runfile import read_run

    used = read_run(out).config["plant"]["friction"]
    assert used["model"] == "dahl" and used["sigma0"] == fb["sigma0"]
    assert "Stribeck drop" not in r.out + r.err  # a Dahl contact: no misfit note


def _plateaus(F_s, seed=0):
    """Sliding plateaus (v̄, F̄) of an exponential map with F_c = 0.431, v_s = 0.105, F_v = 3 and 3 mN noise."""
    v = np.concatenate([-np.geomspace(0.3, 0.005, 12), np.geomspace(0.005, 0.3, 12)])
    F = np.sign(v) * (0.431 + (F_s - 0.431) * np.exp(-(v / 0.105) ** 2)) + 3.0 * v
    return v, F + np.random.default_rng(seed).normal(0, 0.003, v.size)


@pytest.mark.parametrize("F_s, said", [(0.844, True), (0.431, False)])
def test_the_dahl_map_misfit_note_follows_the_stribeck_drop(F_s, said):
    """Dahl's coulomb map (F_s = F_c) on plateaus with a Stribeck drop: its residual is many times the exponential
    map's, and a note says so; on plateaus without a drop, none."""
    from fricctl.identify import dynamic
    from fricctl.identify.result import map_step

    v, F = _plateaus(F_s)
    st = map_step(v, F, "dahl", 0, 0, "test", "plateaus", ("test",), sigma=None, intervals=False)
    notes = dynamic._map_mismatch(v, F, "dahl", st, "test", "plateaus", ("test",), None)
    assert bool(notes) == said, notes
    if said:
        assert "Stribeck drop" in notes[0] and "try --model lugre" in notes[0]
        assert dynamic._map_mismatch(v, F, "lugre", st, "test", "plateaus", ("test",), None) == []  # LuGre's own map


@pytest.mark.slow
def test_dahl_on_a_stribeck_contact_says_the_map_misfits(tmp_path):
    """A LuGre contact (F_s = 0.844 > F_c = 0.431) fitted as Dahl: the coulomb map's residual is many times the
    exponential map's, and the output says so (the review's σ0 = 4062 N/m for a true 121 came silently)."""
    lugre = dict(F_c=0.431, F_s=0.844, v_s=0.105, F_v=3.0, sigma0=121.0, sigma1=70.0)
    d = RT.simulate("staircase", "lugre", lugre, RT.experiment_overrides("staircase", "table1"), seed=5)
    stair = RT.write_csv(tmp_path / "stair.csv", d)
    d = RT.simulate("presliding_sine", "lugre", lugre, RT.experiment_overrides("presliding_sine", "table1"), seed=6)
    sine = RT.write_csv(tmp_path / "sine.csv", d)
    r = invoke("identify", stair, sine, "--model", "dahl", "--mass", "1", "-o", tmp_path / "f.yaml")
    assert r.rc == 0, r.err
    text = " ".join((r.out + r.err).split())
    assert "Stribeck drop" in text and "try --model lugre" in text, text[-800:]


def test_dahl_without_a_presliding_record_says_why_in_one_line(dahl_records, tmp_path):
    r = invoke("identify", dahl_records["staircase"], "--model", "dahl", "--mass", "1", "-o", tmp_path / "f.yaml")
    assert r.rc == 2 and len(r.err.strip().splitlines()) == 1, r.err
    assert "σ0" in r.err and "pre-sliding" in r.err and "--model coulomb" in r.err
    assert not (tmp_path / "f.yaml").exists()


def test_dahl_is_not_an_auto_candidate():
    """auto keeps its candidates (coulomb, exponential, lugre): Dahl is fitted when asked for by name."""
    assert models.get("dahl").identifiable and not models.get("dahl").auto_candidate
