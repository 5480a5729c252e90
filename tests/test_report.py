"""Tests of ``fricctl report`` / ``fricctl reproduce`` (fricctl.report, fricctl.analysis.claims, fricctl.cli.report).

Inputs are one short real run (written with ``fricctl.io.store.write_run``) and synthetic run files
that follow the layout of ``fricctl.io.store`` (so NOC and AAD runs need not be simulated here).
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest
import yaml

import fricctl.report as rp
from fricctl import LAYOUT_VERSION, __version__
from fricctl.analysis.claims import evaluate_claims
from fricctl.analysis.registry import label
from fricctl.cli import main
from fricctl.experiment.config import validate
from fricctl.experiment.run import run_experiment
from fricctl.io.store import ResultFileError, write_run
from fricctl.report.figures.timeseries import cum_trapz

# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def _config(name, friction="lugre", controller="lqr", design="viscous", smoothing=None, compensator="none",
            theta0=0.2325, order=5, t_final=2.0):
    c = {"kind": controller, "design": {"model": design}}
    if smoothing:
        c["design"]["smoothing"] = smoothing
    if controller == "noc":
        c["order"] = order
    cfg = {"name": name, "plant": {"kind": "cartpole", "friction": {"model": friction}, "initial": {"theta": theta0}},
           "controller": c, "simulation": {"t_final": t_final}}
    if compensator != "none":
        cfg["compensator"] = {"kind": compensator, "source": "observer"}
    return cfg


def synthetic_run(path, name, *, metrics, friction="none", controller="lqr", design="viscous", smoothing=None,
                  compensator="none", theta0=0.2, amp=0.1, order=5, aad=None, smoothing_label="exact"):
    """A run file in the layout of fricctl.io.store with a damped oscillation as trajectory."""
    t = np.linspace(0.0, 4.0, 401)
    p = amp * np.exp(-t) * np.sin(3 * t) + 0.01
    th = theta0 * np.exp(-2 * t) * np.cos(4 * t)
    x = np.column_stack([p, th, np.gradient(p, t), np.gradient(th, t)])
    cfg = _config(name, friction, controller, design, smoothing, compensator, theta0, order)
    with h5py.File(path, "w") as f:
        f.attrs.update({"fricctl_version": __version__, "layout_version": LAYOUT_VERSION, "kind": "run", "name": name})
        f.create_dataset("config", data=yaml.safe_dump(cfg), dtype=h5py.string_dtype())
        ts = f.create_group("timeseries")
        ts["time"] = t
        ts["state"] = x
        ts["state"].attrs["names"] = np.array(["p", "theta", "v", "omega"], dtype=h5py.string_dtype())
        for k in ("u", "u_controller", "u_compensator", "friction"):
            ts[k] = np.zeros_like(t)
        c = f.create_group("controller")
        c.attrs.update({"kind": controller, "order": order if controller == "noc" else 1, "design_model": design,
                        "smoothing": smoothing_label})
        m = f.create_group("metrics")
        for k, v in metrics.items():
            m.attrs[k] = v
        if aad is not None:
            g = f.create_group("aad")
            g.attrs["source"] = "observer"
            for k, v in aad.items():
                g[k] = v
    return path


def _aad_datasets():
    t = np.linspace(0.0, 4.0, 401)
    om = 2 * np.pi * np.array([0.5, 1.5])
    theta = np.column_stack([1 - np.exp(-t), 0.5 * (1 - np.exp(-t)), 0.2 * (1 - np.exp(-t)), 0.1 + 0 * t])
    psi = np.column_stack([np.sin(om[0] * t), np.cos(om[0] * t), np.sin(om[1] * t), np.cos(om[1] * t)])
    f = np.linspace(0, 10, 200)
    return {
        "time": t, "d_true": np.sin(om[0] * t) + 0.2 * np.sin(om[1] * t), "d_hat": np.sum(theta * psi, axis=1),
        "d_observer": 0.9 * np.sin(om[0] * t), "theta": theta,
        "amplitude": np.column_stack([np.hypot(theta[:, 0], theta[:, 1]), np.hypot(theta[:, 2], theta[:, 3])]),
        "phase": np.column_stack([np.arctan2(theta[:, 1], theta[:, 0]), np.arctan2(theta[:, 3], theta[:, 2])]),
        "frequencies_hz": om / (2 * np.pi), "spectrum_freqs": f,
        "spectrum_magnitude": np.exp(-((f - 0.5) / 0.1) ** 2) + 0.2 * np.exp(-((f - 1.5) / 0.1) ** 2) + 1e-3,
        "id_time": t, "id_p": 0.2 * np.sin(2 * t),
    }


def _m(ise, lc, stab=True, **kw):
    base = {"status": "success", "stabilized": stab, "converged": False, "ise_position": ise, "ise_angle": 0.01,
            "cost": 10.0, "control_energy": 5.0, "steady_state_error": 0.001, "lc_amplitude": lc,
            "lc_amplitude_theta": lc / 5, "lc_frequency_hz": 0.3}
    base.update(kw)
    return base


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """A folder of run files covering every figure group and every claim."""
    d = tmp_path_factory.mktemp("runs")
    cfg = validate(_config("fig2_lqr_lugre", t_final=2.0))
    real = run_experiment(cfg)
    write_run(d / "fig2_lqr_lugre.h5", real)
    synthetic_run(d / "fig1_lqr.h5", "fig1_lqr", metrics=_m(0.66, 1e-8), theta0=0.5232, design="nominal")
    synthetic_run(d / "fig1_noc.h5", "fig1_noc", metrics=_m(0.50, 1e-8), theta0=0.5232, controller="noc",
                  design="nominal", amp=0.08)
    for fm, lc_l, lc_n in (("coulomb", 0.05, 0.001), ("exponential", 0.06, 0.002)):
        synthetic_run(d / f"fig2_lqr_{fm}.h5", f"fig2_lqr_{fm}", metrics=_m(0.4, lc_l), friction=fm)
        synthetic_run(d / f"fig3_noc_{fm}.h5", f"fig3_noc_{fm}", metrics=_m(0.3, lc_n), friction=fm,
                      controller="noc", theta0=0.4235)
    synthetic_run(d / "fig3_noc_lugre.h5", "fig3_noc_lugre", metrics=_m(0.3, 0.001), friction="lugre",
                  controller="noc", theta0=0.4235)
    synthetic_run(d / "lugre_aad.h5", "lugre_aad", friction="lugre", compensator="aad", theta0=0.3488,
                  metrics=_m(0.3, 0.004, before_lc_amplitude=0.17, after_lc_amplitude=0.004), aad=_aad_datasets())
    synthetic_run(d / "fig7_lugre_sqrt.h5", "fig7_lugre_sqrt", friction="lugre", design="augmented",
                  smoothing={"abs": "sqrt", "eps": 1e-4}, smoothing_label="sqrt(eps=0.0001)", theta0=0.27,
                  metrics=_m(0.2, real.metrics["lc_amplitude"] / 10.0))
    for sign, stab in (("sigmoid", True), ("dirac", False)):
        synthetic_run(d / f"fig6_{sign}_lqr.h5", f"fig6_{sign}_lqr", friction="exponential", design="augmented",
                      smoothing={"sign": sign, "a": 100 if sign == "sigmoid" else 0.01},
                      smoothing_label=f"{sign}(a=1)", theta0=0.08, metrics=_m(0.01, 0.001, stab=stab))
    return d, real


@pytest.fixture(scope="module")
def report(results, tmp_path_factory):
    """The full report (tables, figures, md, html) from a subset that has every kind of figure."""
    d, _ = results
    out = tmp_path_factory.mktemp("report")
    return rp.build_report([d / f"{n}.h5" for n in REPORT_SUBSET], out)


REPORT_SUBSET = ("fig1_lqr", "fig1_noc", "fig2_lqr_lugre", "fig7_lugre_sqrt", "lugre_aad")


@pytest.fixture(scope="module")
def collection(results):
    """All run files, loaded (no figures): the claims are checked on these."""
    return rp.collect([results[0]])


# --------------------------------------------------------------------------------------------
# report contents
# --------------------------------------------------------------------------------------------


def test_summary_table_has_every_column_and_run(report, results):
    d, _ = results
    with open(report.files["csv"], newline="") as fh:
        rows = list(csv.DictReader(fh))
    header = list(rows[0].keys())
    for key in rp.SUMMARY_COLUMNS:
        assert key in header
    # compensator metrics become extra columns
    assert "before_lc_amplitude" in header and "after_lc_amplitude" in header
    assert {r["run"] for r in rows} == set(REPORT_SUBSET)
    md = report.files["summary_md"].read_text()
    for _, h in rp.DESCRIPTION_COLUMNS:
        assert h in md
    for k, _ in rp.METRIC_COLUMNS:
        assert label(k) in md  # the full table: summary.md (and summary.csv)
    fig7 = next(r for r in rows if r["run"] == "fig7_lugre_sqrt")
    assert (fig7["design_model"], fig7["smoothing"], fig7["friction"]) == ("augmented", "sqrt(eps=0.0001)", "lugre")
    aad = next(r for r in rows if r["run"] == "lugre_aad")
    assert aad["compensator"] == "aad (observer)"
    assert next(r for r in rows if r["run"] == "fig1_noc")["order"] == "5"


def test_csv_numbers_are_the_stored_metrics(report, results):
    _, real = results
    with open(report.files["csv"], newline="") as fh:
        row = next(r for r in csv.DictReader(fh) if r["run"] == "fig2_lqr_lugre")
    for k in ("ise_position", "cost", "control_energy", "lc_amplitude", "steady_state_error"):
        assert float(row[k]) == pytest.approx(real.metrics[k], rel=1e-12)
    assert row["stabilized"] == str(bool(real.metrics["stabilized"]))
    assert float(row["theta0"]) == pytest.approx(0.2325)


def test_every_figure_written_and_embedded(report):
    names = {f.name for f in report.figures}
    expected = {f"{g}_{kind}" for g in ("fig1", "fig2", "fig7", "runs") for kind in ("timeseries", "error_energy")}
    # claim (e) compares fig7 with the fig2 LuGre LQR run: they are overlaid in their own figure
    assert names == expected | {"lugre_aad_aad", "claim_e_timeseries"}
    md = report.files["md"].read_text()
    html = report.files["html"].read_text()
    for f in report.figures:
        assert f.png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f.png.stat().st_size > 5000
        assert f.svg.read_text().lstrip().startswith(("<?xml", "<svg"))
        assert f"figures/{f.png.name}" in md
        assert f.caption and html.count(f.caption[:40].replace("&", "&amp;")) >= 1
    assert html.count('src="data:image/png;base64,') == len(report.figures)


def test_html_has_no_external_resources(report):
    html = report.files["html"].read_text()
    assert not re.search(r"https?://", html)
    assert "<script" not in html.lower() and "<link" not in html.lower()
    for src in re.findall(r'src="([^"]*)"', html):
        assert src.startswith("data:image/png;base64,")
    assert "<table>" in html and "Claims of the seed" in html


def test_aad_figure_has_all_panels(report):
    f = next(f for f in report.figures if f.name == "lugre_aad_aad")
    for part in ("true, observed and estimated disturbance", "spectrum", "θ(t)", "amplitude", "phase", "without"):
        assert part in f.caption


def test_error_energy_ends_at_ise_position(results):
    _, real = results
    p = real.sim.x[:, 0]
    e = cum_trapz((0.0 - p) ** 2, real.sim.t)
    assert e[0] == 0.0 and np.all(np.diff(e) >= 0)
    assert e[-1] == pytest.approx(real.metrics["ise_position"], rel=1e-9)


def test_claims_verdicts_and_numbers(report, collection):
    c = {x.key: x for x in evaluate_claims(collection.runs, [])}
    assert c["a"].verdict == "supported" and "0.5" in c["a"].evidence and "0.66" in c["a"].evidence
    # (b): coulomb and exponential decided by the 2x amplitude rule; lugre uses the real fig2 run
    assert "coulomb" in c["b"].evidence and "exponential" in c["b"].evidence and "lugre" in c["b"].evidence
    assert c["c"].verdict == "supported" and "0.0235" in c["c"].evidence  # 0.004 / 0.17
    assert c["d"].verdict == "supported"  # sigmoid stabilised, Dirac not
    assert c["e"].verdict == "supported" and "ratio 10×" in c["e"].evidence
    md = report.files["md"].read_text()
    assert md.index("Claims of the seed") < md.index("Summary of runs")


def test_claims_that_fail_or_lack_inputs(collection):
    runs = collection.runs
    by = {r.name: r for r in runs}
    # flip claim (a): NOC worse than LQR
    noc = by["fig1_noc"]
    noc.metrics["ise_position"] = 0.9
    try:
        assert evaluate_claims(runs, [])[0].verdict == "not supported"
    finally:
        noc.metrics["ise_position"] = 0.50
    # (e) only 2x reduction -> not supported
    f7 = by["fig7_lugre_sqrt"]
    old = f7.metrics["lc_amplitude"]
    f7.metrics["lc_amplitude"] = by["fig2_lqr_lugre"].metrics["lc_amplitude"] / 2
    try:
        assert evaluate_claims(runs, [])[4].verdict == "not supported"
    finally:
        f7.metrics["lc_amplitude"] = old
    # (c) AAD not removing the limit cycle
    a = by["lugre_aad"]
    a.metrics["after_lc_amplitude"] = 0.15
    try:
        assert evaluate_claims(runs, [])[2].verdict == "not supported"
    finally:
        a.metrics["after_lc_amplitude"] = 0.004
    # (c) limit cycle gone but the cart parked far off the reference: said so in the verdict
    a.metrics.update(before_steady_state_error=0.001, after_steady_state_error=0.31)
    try:
        assert evaluate_claims(runs, [])[2].verdict == "supported (but the cart ends 0.31 m off the reference)"
    finally:
        del a.metrics["before_steady_state_error"], a.metrics["after_steady_state_error"]
    # nothing given -> not evaluated, naming what is missing
    for cl in evaluate_claims([], []):
        assert cl.verdict.startswith("not evaluated (missing")


def test_claim_b_needs_noc_to_cope():
    class R:  # minimal stand-in with the attributes the claims read
        def __init__(self, group, kind, fm, stab, lc):
            self.group, self.controller_kind, self.friction_model = group, kind, fm
            self.design_model, self.compensator, self.name, self.order = "viscous", "none", f"{group}_{fm}", 5
            self.metrics = {"stabilized": stab, "lc_amplitude": lc}

    runs = [R("fig2", "lqr", "coulomb", True, 0.01), R("fig3", "noc", "coulomb", True, 0.009)]
    assert evaluate_claims(runs, [])[1].verdict == "not supported"  # not 2x better
    runs = [R("fig2", "lqr", "coulomb", False, 0.5), R("fig3", "noc", "coulomb", True, 0.009),
            R("fig2", "lqr", "lugre", True, 0.1), R("fig3", "noc", "lugre", False, 0.0)]
    assert evaluate_claims(runs, [])[1].verdict == "partly supported (1 of 2 models)"


# --------------------------------------------------------------------------------------------
# sweeps
# --------------------------------------------------------------------------------------------


def _sweep(name, kind, df):
    return rp.SweepData(path=Path(f"{name}.h5"), name=name, attrs={}, table=df, sweep_kind=kind)


def test_sweep_figures_and_doa_claim(tmp_path):
    a = np.logspace(0, 3, 6)
    conv = pd.DataFrame({"a": np.r_[a, np.inf], "lc_amplitude": np.r_[0.1 / a, 0.0], "ise_position": np.r_[1 + 1 / a, 1.0]})
    M, m = np.meshgrid([0.8, 1.0, 1.2], [0.5, 1.0, 1.5])
    rob = pd.DataFrame({"M_scale": M.ravel(), "m_scale": m.ravel(), "lc_amplitude": (M * m).ravel(),
                        "stabilized": (M * m).ravel() < 1.7})
    th, om = np.meshgrid(np.linspace(0.05, 0.5, 5), np.linspace(-1, 1, 3))
    rows = []
    for sign, lim in (("sigmoid", 0.4), ("dirac", 0.2)):
        for t0, w0 in zip(th.ravel(), om.ravel()):
            rows.append({"sign": sign, "theta0": t0, "omega0": w0, "stabilized": abs(t0) + 0.1 * abs(w0) < lim})
    doa = pd.DataFrame(rows)
    sweeps = [_sweep("conv_sigmoid", "convergence", conv), _sweep("robust", "robustness", rob), _sweep("doa", "doa", doa)]
    figs = []
    for sw in sweeps:
        figs += rp.plot_sweep(sw, tmp_path)
    assert {f.name for f in figs} == {"conv_sigmoid_convergence", "robust_robustness", "doa_doa"}
    assert all(f.png.exists() and f.svg.exists() for f in figs)
    d = evaluate_claims([], sweeps)[3]
    assert d.verdict == "supported" and "0.388 vs 0.163" in d.evidence  # largest stabilised |θ0| for sigmoid at ω0 = 0
    doa["sign"] = doa["sign"].map({"sigmoid": "dirac", "dirac": "sigmoid"})
    assert evaluate_claims([], sweeps)[3].verdict == "not supported"
    doa["stabilized"] = True  # a grid inside both domains cannot decide
    assert evaluate_claims([], sweeps)[3].verdict.startswith("inconclusive")


# --------------------------------------------------------------------------------------------
# bad input: one line, exit 2
# --------------------------------------------------------------------------------------------


def _bad_files(tmp_path, results):
    d, _ = results
    trunc = tmp_path / "truncated.h5"
    data = (d / "fig2_lqr_lugre.h5").read_bytes()
    trunc.write_bytes(data[: len(data) // 3])
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = np.arange(3)
    newer = tmp_path / "newer.h5"
    synthetic_run(newer, "newer", metrics=_m(1, 1))
    with h5py.File(newer, "a") as f:
        f.attrs["layout_version"] = "99.0"
    text = tmp_path / "notes.h5"
    text.write_text("not hdf5")
    return {"missing": tmp_path / "nope.h5", "truncated": trunc, "foreign": foreign, "incompatible": newer,
            "text": text}


@pytest.mark.parametrize("which", ["missing", "truncated", "foreign", "incompatible", "text"])
def test_bad_result_file_exits_2_with_one_line(which, tmp_path, results, capsys):
    bad = _bad_files(tmp_path, results)[which]
    code = main(["report", str(bad), "-o", str(tmp_path / "rep")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and str(bad) in err and "Traceback" not in err
    assert {"missing": "not found", "truncated": "truncated", "foreign": "not a fricctl result",
            "incompatible": "incompatible", "text": "not a readable HDF5"}[which] in err
    assert not (tmp_path / "rep" / "report.html").exists()


def test_folder_with_a_bad_file_reports_it_as_skipped(tmp_path, results):
    d, _ = results
    sub = tmp_path / "mixed"
    sub.mkdir()
    (sub / "a.h5").write_bytes((d / "fig1_lqr.h5").read_bytes())
    (sub / "junk.h5").write_text("junk")
    rep = rp.build_report([sub], tmp_path / "out")
    assert [r.name for r in rep.collection.runs] == ["fig1_lqr"]
    assert "junk.h5" in rep.files["md"].read_text() and "Files skipped" in rep.files["md"].read_text()


def test_empty_folder_is_an_error(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["report", str(tmp_path / "empty"), "-o", str(tmp_path / "o")]) == 2
    assert "no readable fricctl results" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()  # nothing is written for nothing (it used to write an empty report)


# --------------------------------------------------------------------------------------------
# reproduce
# --------------------------------------------------------------------------------------------


def test_reproduce_runs_configs_records_failures_and_reports(tmp_path, capsys):
    paper = tmp_path / "configs" / "paper"
    (paper / "fig1_noc_vs_lqr").mkdir(parents=True)
    cfg = _config("fig1_lqr", friction="none", design="nominal", theta0=0.5232, t_final=1.0)
    (paper / "fig1_noc_vs_lqr" / "lqr.yaml").write_text(yaml.safe_dump(cfg))
    (paper / "fig2_lqr_coulomb.yaml").write_text(yaml.safe_dump(_config("fig2_lqr_coulomb", "coulomb", t_final=1.0)))
    (paper / "fig3_broken.yaml").write_text("plant: {kind: cartpole, mass_typo: 1}\n")
    out = tmp_path / "out"
    code = main(["reproduce", "--configs", str(tmp_path / "configs"), "-o", str(out), "--quick"])
    text = capsys.readouterr().out
    assert code == 0
    assert "expected time" in text and "[1/2]" in text and "[2/2]" in text
    assert (out / "runs" / "fig1_noc_vs_lqr_lqr.h5").exists() and (out / "runs" / "fig2_lqr_coulomb.h5").exists()
    md = (out / "report.md").read_text()
    assert "Configs that failed" in md and "fig3_broken.yaml" in md and "mass_typo" in md
    assert "fig1_timeseries" in md and "fig2_timeseries" in md
    assert "not evaluated (missing fig1 NOC run)" in md


def test_reproduce_runs_sweeps_coarsened_in_quick_mode(tmp_path, capsys):
    pytest.importorskip("fricctl.sweep")
    paper = tmp_path / "configs" / "paper"
    paper.mkdir(parents=True)
    (paper / "fig2_lqr_coulomb.yaml").write_text(yaml.safe_dump(_config("fig2_lqr_coulomb", "coulomb", t_final=1.0)))
    sweeps = tmp_path / "configs" / "sweeps"
    sweeps.mkdir()
    (sweeps / "doa_tiny.yaml").write_text(yaml.safe_dump({
        "name": "doa_tiny", "base": "../paper/fig2_lqr_coulomb.yaml",
        "axes": {"plant.initial.theta": {"linspace": [-0.6, 0.6, 40]}, "plant.initial.omega": [0.0, 2.0]},
        "study": {"kind": "doa", "theta": "plant.initial.theta", "omega": "plant.initial.omega"}}))
    out = tmp_path / "out"
    assert main(["reproduce", "--configs", str(tmp_path / "configs"), "-o", str(out), "--quick"]) == 0
    assert "[sweep 1/1] doa_tiny" in capsys.readouterr().out
    # --quick cuts the 40-value θ0 axis of a DOA grid to QUICK_DOA_POINTS values, endpoints kept
    from fricctl.cli.report import QUICK_DOA_POINTS
    from fricctl.sweep import load_table

    df = load_table(out / "sweeps" / "doa_tiny.h5")
    assert len(df) == 2 * QUICK_DOA_POINTS and df["theta0"].min() == -0.6 and df["theta0"].max() == 0.6
    assert (out / "figures" / "doa_tiny_doa.png").exists() and "doa_tiny" in (out / "report.md").read_text()
    assert (out / "runs" / "fig2_lqr_coulomb.h5").exists()
    col = rp.collect([out / "sweeps"])
    assert [s.sweep_kind for s in col.sweeps] == ["doa"] and len(col.sweeps[0].table) == 2 * QUICK_DOA_POINTS
    assert "doa_tiny_doa.png" in (out / "report.md").read_text()


def test_discover_configs_groups_by_figure(tmp_path):
    from fricctl.cli.report import discover_configs

    (tmp_path / "paper" / "fig1_x").mkdir(parents=True)
    for p in ("paper/fig7_b.yaml", "paper/fig1_x/noc.yaml", "paper/fig3_a.yaml", "lugre_aad.yaml", "other.yaml"):
        (tmp_path / p).write_text("name: x\n")
    stems = [s for _, s in discover_configs(tmp_path)]
    assert stems == ["fig1_x_noc", "fig3_a", "lugre_aad", "fig7_b"]
    assert [rp.figure_group(s) for s in stems] == ["fig1", "fig3", "runs", "fig7"]


def test_result_file_error_for_output_that_is_a_file(tmp_path, results):
    d, _ = results
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ResultFileError, match="not a folder"):
        rp.build_report([d / "fig1_lqr.h5"], f)


def test_claim_b_counts_a_stuck_offset_as_failure_and_names_failed_configs():
    class R:
        def __init__(self, group, kind, fm, stab, lc, sse):
            self.group, self.controller_kind, self.friction_model = group, kind, fm
            self.design_model, self.compensator, self.name, self.order = "viscous", "none", f"{group}_{fm}", 5
            self.metrics = {"stabilized": stab, "lc_amplitude": lc, "steady_state_error": sse}

    # LQR sticks 0.14 m off the reference without oscillating; NOC ends near the origin
    runs = [R("fig2", "lqr", "coulomb", True, 1e-8, -0.14), R("fig3", "noc", "coulomb", True, 1e-4, 0.002)]
    assert evaluate_claims(runs, [])[1].verdict == "supported"
    v = evaluate_claims(runs[:1], [], failed=["configs/paper/fig3_noc_coulomb.yaml"])[1].verdict
    assert v.startswith("not evaluated (missing") and "fig3_noc_coulomb.yaml" in v


def test_reproduce_interrupted_exits_130_with_one_line(tmp_path, capsys, monkeypatch):
    import fricctl.experiment.run as ex

    paper = tmp_path / "configs" / "paper"
    paper.mkdir(parents=True)
    (paper / "fig2_lqr_coulomb.yaml").write_text(yaml.safe_dump(_config("fig2_lqr_coulomb", "coulomb", t_final=1.0)))

    def boom(cfg):
        raise KeyboardInterrupt

    monkeypatch.setattr(ex, "run_experiment", boom)
    out = tmp_path / "out"
    assert main(["reproduce", "--configs", str(tmp_path / "configs"), "-o", str(out)]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "reproduce interrupted during run fig2_lqr_coulomb" in err[0]
    assert not (out / "report.md").exists()
