"""Round-off check (simulation.roundoff_check, fricctl.experiment.roundoff): tail metrics that move between
two integrator tolerances are flagged in the result, the run summary, the report and claim (b)."""

from __future__ import annotations

import math

import h5py
import pytest

from fricctl.analysis.registry import label
from fricctl.cli import main
from fricctl.cli.run import SUMMARY_FORMATS
from fricctl.experiment import roundoff
from fricctl.experiment.config import load_config
from fricctl.experiment.run import run_experiment

COULOMB = "configs/paper/fig2_lqr_coulomb.yaml"
LUGRE = "configs/paper/fig2_lqr_lugre.yaml"
#: At 40 s the rtol-1e-8 run of fig2 Coulomb has broken away from its stick point (the cart crosses to
#: +F_c/K_p and hunts) while the rtol-1e-11 run is still stuck at −F_c/K_p: the tail flips.
T_FLIP = 40.0


@pytest.fixture(scope="module")
def coulomb(tmp_path_factory):
    """fig2 Coulomb over T_FLIP through `fricctl run`, once for the module (the run and its round-off check are
    two 40 s runs): the result file, the printed summary, its /roundoff and /metrics attributes as stored."""
    from types import SimpleNamespace

    from fricctl.io.store import read_attrs
    from tests.conftest import invoke

    path = tmp_path_factory.mktemp("roundoff") / "fig2_lqr_coulomb.h5"
    r = invoke("run", COULOMB, "-o", path, "--set", f"simulation.t_final={T_FLIP}")
    assert r.rc == 0, r.err
    with h5py.File(path) as f:
        ro, met = read_attrs(f["roundoff"]), read_attrs(f["metrics"])
    ro["compared"] = [str(k) for k in ro["compared"]]
    return SimpleNamespace(path=path, out=r.out, ro=ro, metrics=met)


def test_coulomb_tail_is_flagged(coulomb):
    ro = coulomb.ro
    assert ro["checked"] and ro["reason"].startswith("auto: on")
    flagged = roundoff.flagged_keys(ro)
    # which tail metrics move with the tolerance is decided by round-off (it changed with the libm/scipy
    # release: lc_amplitude was flagged with the versions this test was first written on, not with scipy 1.17); what is invariant is that the
    # flip below (the two runs end at different stick points) is flagged, through the final position
    assert flagged and "final_position" in flagged
    assert coulomb.metrics["tail_roundoff_sensitive"] is True
    # the stuck-cart picture: the two runs end at different stick points, far more than the 1 mm floor apart
    # (0.02 m with scipy 1.17; more than 0.1 m with the versions this test was first written on)
    assert abs(ro["final_position.run"] - ro["final_position.check"]) > 10 * roundoff.TAIL_METRICS["final_position"]
    assert ro["rtol_check"] == pytest.approx(ro["rtol_run"] / 1000) and ro["atol_check"] == pytest.approx(
        ro["atol_run"] / 1000)
    assert ro["method"] == ro["method_check"] and ro["status_check"] == "success"


def test_stored_values_are_two_independent_runs(coulomb):
    """The ``.run`` values are the run's metrics; the ``.check`` values equal a separate run at the tight tolerance."""
    ro = coulomb.ro
    cfg, _ = load_config(COULOMB, [f"simulation.t_final={T_FLIP}", "simulation.roundoff_check=off",
                                   f"simulation.rtol={ro['rtol_check']!r}", f"simulation.atol={ro['atol_check']!r}"])
    other = run_experiment(cfg)
    assert "checked" in other.extra["roundoff"]["attrs"] and not other.extra["roundoff"]["attrs"]["checked"]
    for k in ro["compared"]:
        assert ro[f"{k}.run"] == coulomb.metrics[k]
        assert ro[f"{k}.check"] == pytest.approx(other.metrics[k], rel=1e-12, abs=1e-15), k
    # and the flag is the bound applied to them, recomputed here
    bad = [k for k in ro["compared"] if abs(other.metrics[k] - coulomb.metrics[k])
           > max(roundoff.TAIL_METRICS[k], 0.1 * max(abs(other.metrics[k]), abs(coulomb.metrics[k])))]
    if coulomb.metrics["lc_amplitude"] <= 1e-3 and other.metrics["lc_amplitude"] <= 1e-3:
        bad = [k for k in bad if k != "lc_frequency_hz"]
    assert sorted(bad) == sorted(roundoff.flagged_keys(ro))


def test_smooth_friction_is_not_checked_by_default_and_not_flagged_when_asked():
    cfg, _ = load_config(LUGRE, ["simulation.t_final=20"])
    assert roundoff.wanted(cfg) == (False, roundoff.wanted(cfg)[1])
    assert "smooth friction" in roundoff.wanted(cfg)[1]
    cfg, _ = load_config(LUGRE, ["simulation.t_final=20", "simulation.roundoff_check=on"])
    res = run_experiment(cfg)
    ro = res.extra["roundoff"]["attrs"]
    assert ro["checked"] and roundoff.flagged_keys(ro) == set()
    assert res.metrics["tail_roundoff_sensitive"] is False
    # LuGre's smooth dynamics: the two tolerances agree far inside the bound (the LuGre limit cycle is physics)
    assert ro["lc_amplitude.run"] > 0.05
    assert ro["lc_amplitude.run"] == pytest.approx(ro["lc_amplitude.check"], rel=1e-4)


def test_auto_is_off_in_sweeps_and_sampled_loops():
    cfg, _ = load_config(COULOMB)
    assert roundoff.wanted(cfg)[0] and not roundoff.wanted(cfg, in_sweep=True)[0]
    cfg, _ = load_config("configs/rig/fig2_lqr_coulomb.yaml")
    on, why = roundoff.wanted(cfg)
    assert not on and "sampled" in why


def test_bound():
    w = roundoff.within
    assert w(0.0, 0.0009, 1e-3) and not w(0.0, 0.0011, 1e-3)  # the absolute floor
    assert w(1.0, 1.09, 1e-3) and not w(1.0, 1.12, 1e-3)  # 10 % of the larger
    assert w(math.nan, math.nan, 1e-3) and not w(math.nan, 0.0, 1e-3)
    # the frequency is compared only when a limit cycle exists
    still = {"lc_amplitude": 0.0, "lc_frequency_hz": 0.0}
    assert roundoff.compare(still, {"lc_amplitude": 0.0005, "lc_frequency_hz": 3.0}) == []
    moving = {"lc_amplitude": 0.01, "lc_frequency_hz": 3.0}
    assert roundoff.compare(still, moving) == ["lc_amplitude", "lc_frequency_hz"]


def test_yaml_on_off_are_modes(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("simulation: {roundoff_check: off}\n")
    assert load_config(p)[0].simulation.roundoff_check == "off"
    p.write_text("simulation: {roundoff_check: on}\n")
    assert load_config(p)[0].simulation.roundoff_check == "on"


def test_summary_report_and_claim_mark_the_flag(coulomb, tmp_path, capsys):
    a, b = coulomb.path, tmp_path / "fig3_noc_davinci.h5"  # the module's `fricctl run` of fig2 Coulomb at T_FLIP
    out = coulomb.out
    with h5py.File(a) as f:
        assert bool(f["metrics"].attrs["tail_roundoff_sensitive"])
        flagged = roundoff.flagged_keys(dict(f["roundoff"].attrs))
    assert flagged  # which ones is round-off's business (test_coulomb_tail_is_flagged); each is marked
    shown = {label(k): k for k, _ in SUMMARY_FORMATS}
    marks = {}
    for s in out.splitlines():
        for lab, k in shown.items():
            if s.strip().startswith(lab + " "):  # the summary's line (the check's table follows it)
                marks.setdefault(k, s.rstrip().endswith("≈"))
    assert marks and marks == {k: k in flagged for k in marks}, (marks, flagged)
    assert "set by round-off" in out and "1e-08 and 1e-11" in out
    # the second run is a row beside the flagged one: 5 s is cheap (40 s cost more than the first run), and its
    # cells are checked below against its own flags (none at 5 s with these versions: every cell unmarked)
    assert main(["run", "configs/paper/fig3_noc_davinci.yaml", "-o", str(b), "--set",
                 "simulation.t_final=5", "-q"]) == 0
    capsys.readouterr()
    with h5py.File(b) as f:
        flagged_b = roundoff.flagged_keys(dict(f["roundoff"].attrs))
    rep = tmp_path / "rep"
    assert main(["report", str(a), str(b), "-o", str(rep)]) == 0
    md = (rep / "report.md").read_text()
    assert "≈" in md and "set by round-off, not a finding" in md
    row = [s for s in md.splitlines() if s.startswith("| fig2_lqr_coulomb")][0]
    # the run's flagged metrics that are columns of the summary are marked, no other cell, no other run
    lines = md.splitlines()
    header = [c.strip() for c in lines[lines.index(row) - 2].strip(" |").split("|")]
    cells = [c.strip() for c in row.strip(" |").split("|")]
    assert [c.endswith("≈") for c in cells] == [h in {label(k) for k in flagged} for h in header], (header, cells)
    row_b = lines[lines.index(row) + 1]  # the same table's next row
    assert row_b.startswith("| fig3_noc_davinci"), row_b
    cells_b = [c.strip() for c in row_b.strip(" |").split("|")]
    assert [c.endswith("≈") for c in cells_b] == [h in {label(k) for k in flagged_b} for h in header], (header, cells_b)
    claims = (rep / "claims.csv").read_text()
    assert "not decided (round-off" in claims and "coulomb" in claims


def test_sweep_points_skip_auto_and_honour_on():
    from fricctl.experiment.batching import batch_key
    from fricctl.sim.batch import NotBatchable
    from fricctl.sweep.worker import simulate_one

    cfg, _ = load_config(COULOMB, ["simulation.t_final=3"])
    res = simulate_one(cfg)  # a sweep point: auto means off, and the result says why
    assert not res.extra["roundoff"]["attrs"]["checked"] and "sweeps" in res.extra["roundoff"]["attrs"]["reason"]
    assert "tail_roundoff_sensitive" not in res.metrics
    batch_key(cfg)  # batchable as before
    cfg, _ = load_config(COULOMB, ["simulation.t_final=3", "simulation.roundoff_check=on"])
    with pytest.raises(NotBatchable, match="roundoff_check"):
        batch_key(cfg)  # asked for: the point goes through the single-run path, which runs the check
    assert simulate_one(cfg).extra["roundoff"]["attrs"]["checked"]


def test_sweep_point_keys():
    """The default (auto) leaves a point's key as before the field existed; on makes it another point."""
    import hashlib
    import json

    from fricctl.sweep.grid import point_key

    cfg, _ = load_config(COULOMB)
    d = cfg.model_dump(mode="json")
    for k in ("name", "description", "rig"):
        d.pop(k)
    del d["simulation"]["roundoff_check"]
    for k in ("elements", "k", "alpha", "C"):  # the GMS fields, at their defaults, stay out of the key too
        d["plant"]["friction"].pop(k)
    text = json.dumps(d, sort_keys=True, separators=(",", ":"))
    assert point_key(cfg) == hashlib.sha256(text.encode()).hexdigest()[:32]
    assert point_key(load_config(COULOMB, ["simulation.roundoff_check=on"])[0]) != point_key(cfg)
