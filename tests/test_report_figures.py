"""The report's figures as a reader sees them (issue 15 item 4): drawn against the right axes, labelled
from the registry (no raw dotted keys or file names), block-plant runs drawn, transients visible, a
compact AAD figure, and the style/size/format options.

Figures are captured as they are saved (``Figure.savefig`` wrapped), so their titles, labels,
legends and axis limits are checked directly.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from matplotlib.figure import Figure

import fricctl.report as rp
from fricctl.cli import main

#: Text a figure must not show: a dotted config key, a raw metric key, a file name.
RAW = re.compile(r"\b[a-z_]+\.[a-z_]+\.[a-z_]+\b|\b(?:ise_position|control_energy|lc_amplitude|kind=)|\.(?:h5|yaml)\b")


@pytest.fixture
def drawn(monkeypatch):
    """{figure file stem: Figure} of every figure saved while the test runs."""
    figs: dict = {}
    real = Figure.savefig

    def capture(self, fname, *a, **kw):
        stem = getattr(fname, "stem", None)
        if stem:
            figs[stem] = self
        return real(self, fname, *a, **kw)

    monkeypatch.setattr(Figure, "savefig", capture)
    return figs


def texts(fig) -> list:
    """Titles, axis labels and legend entries of a figure."""
    out = [t.get_text() for t in fig.texts] + ([fig._suptitle.get_text()] if fig._suptitle else [])
    for a in fig.axes:
        out += [a.get_title(), a.get_xlabel(), a.get_ylabel()]
        leg = a.get_legend()
        if leg is not None:
            out += [t.get_text() for t in leg.get_texts()]
    for leg in fig.legends:
        out += [t.get_text() for t in leg.get_texts()]
    return [t for t in out if t]


def assert_labels_clean(fig, forbidden=()):
    for t in texts(fig):
        assert not RAW.search(t), t
        for word in forbidden:
            assert word not in t, (word, t)


@pytest.fixture(scope="module")
def grid_sweep(tmp_path_factory):
    """A θ0 × controller grid (6 points, 1.5 s): a plain grid, no study."""
    d = tmp_path_factory.mktemp("grid")
    out = d / "theta_by_controller.h5"
    rc = main(["sweep", "configs/paper/fig1_lqr.yaml", "--axis", "plant.initial.theta=[0.1,0.2,0.3]",
               "--axis", "controller.kind=[lqr,noc]", "--set", "simulation.t_final=1.5", "-o", str(out), "-q"])
    assert rc == 0
    return out


def test_grid_sweep_is_drawn_against_its_axes(grid_sweep, tmp_path, drawn):
    col = rp.collect([grid_sweep])
    figs = rp.plot_sweep(col.sweeps[0], tmp_path)
    assert [f.name for f in figs] == ["fig1_lqr_grid"]
    fig = drawn["fig1_lqr_grid"]
    assert fig.axes[-1].get_xlabel() == "initial pole angle θ0 [rad]"  # the swept axis, not a metric
    assert not any("convergence" in t for t in texts(fig))
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend == ["controller LQR", "controller NOC"]
    assert_labels_clean(fig, forbidden=["fig1_lqr", "theta_by_controller"])
    # each line is the table's numbers against θ0
    line = fig.axes[0].get_lines()[0]
    np.testing.assert_allclose(line.get_xdata(), [0.1, 0.2, 0.3])


def write_run(path, name, t, x, names, u, friction, cfg, metrics=None):
    """A run file in the layout of fricctl.io.store (what the report reads)."""
    import h5py
    import yaml

    from fricctl import LAYOUT_VERSION, __version__

    with h5py.File(path, "w") as f:
        f.attrs.update({"fricctl_version": __version__, "layout_version": LAYOUT_VERSION, "kind": "run", "name": name})
        f.create_dataset("config", data=yaml.safe_dump({"name": name, **cfg}), dtype=h5py.string_dtype())
        ts = f.create_group("timeseries")
        ts["time"], ts["state"], ts["u"], ts["friction"] = t, x, u, friction
        ts["state"].attrs["names"] = np.array(names, dtype=h5py.string_dtype())
        f.create_group("controller").attrs.update({"kind": cfg.get("controller", {}).get("kind", "none")})
        m = f.create_group("metrics")
        for k, v in (metrics or {"status": "success", "stabilized": True}).items():
            m.attrs[k] = v
    return path


@pytest.fixture(scope="module")
def block_run(tmp_path_factory):
    """The stick-slip benchmark over 4 s: a real block-plant run."""
    out = tmp_path_factory.mktemp("block") / "stick_slip.h5"
    assert main(["run", "configs/benchmarks/stick_slip.yaml", "--set", "simulation.t_final=4", "-o", str(out), "-q"]) == 0
    return out


def test_block_plant_run_is_drawn(block_run, tmp_path, drawn):
    rep = rp.build_report([block_run], tmp_path / "rep")
    assert [f.name for f in rep.figures] == ["runs_block"]
    fig = drawn["runs_block"]
    labels = {a.get_ylabel() for a in fig.axes} | {a.get_xlabel() for a in fig.axes}
    assert {"block position x [m]", "block velocity v [m/s]", "friction force F [N]", "time t [s]"} <= labels
    loop = next(a for a in fig.axes if a.get_xlabel() == "block velocity v [m/s]")
    run = rp.collect([block_run]).runs[0]
    v, F = loop.get_lines()[0].get_data()
    np.testing.assert_allclose(v, run.state("v"))  # the hysteresis loop is F against v
    np.testing.assert_allclose(F, run.friction)
    assert F.max() > 0.5  # the spring has loaded the friction
    assert_labels_clean(fig, forbidden=["stick_slip"])


def _long_run_with_transient(path, name="fig7_long"):
    """60 s, a 90 N transient in the first 0.6 s, then a small limit cycle (like fig7)."""
    t = np.linspace(0.0, 60.0, 6001)
    decay = np.exp(-8 * t)
    u = 90 * decay * np.cos(30 * t) + 0.5 * np.sin(2 * t)
    th = 0.25 * decay * np.cos(30 * t) + 1e-4 * np.sin(2 * t)
    p = 0.2 * decay * np.sin(30 * t) + 0.01 * np.sin(2 * t)
    x = np.column_stack([p, th, np.gradient(p, t), np.gradient(th, t)])
    cfg = {"plant": {"kind": "cartpole", "friction": {"model": "lugre"}, "initial": {"theta": 0.25}},
           "controller": {"kind": "lqr", "design": {"model": "augmented", "smoothing": {"abs": "sqrt"}}}}
    return write_run(path, name, t, x, ["p", "theta", "v", "omega"], u, 0 * t, cfg)


def test_initial_transient_gets_a_zoom_panel_with_the_force(tmp_path, drawn):
    run = _long_run_with_transient(tmp_path / "fig7_long.h5")
    rp.build_report([run], tmp_path / "rep")
    fig = drawn["fig7_timeseries"]
    zoom = [a for a in fig.axes if a.get_xlim()[1] <= 2.0]
    assert zoom, [a.get_xlim() for a in fig.axes]
    assert any(a.get_ylabel() == "applied force u [N]" for a in fig.axes)
    # the zoom shows the 90 N peak that the 60 s axis squashes
    peaks = [np.abs(ln.get_ydata()).max() for a in zoom for ln in a.get_lines() if len(ln.get_ydata()) > 2]
    assert max(peaks) == pytest.approx(90, rel=1e-3)
    assert_labels_clean(fig, forbidden=["fig7_long"])


def test_short_runs_get_no_zoom(tmp_path):
    from fricctl.report.figures.timeseries import transient_window

    run = rp.collect([_long_run_with_transient(tmp_path / "a.h5")]).runs[0]
    assert 0.5 <= transient_window([run]) <= 2.0
    run.t = run.t / 10  # a 6 s horizon shows its transient well
    assert transient_window([run]) is None


def test_aad_figure_is_compact_and_in_newtons(tmp_path, drawn):
    from test_report import _aad_datasets, _m, synthetic_run

    run = synthetic_run(tmp_path / "lugre_aad.h5", "lugre_aad", friction="lugre", compensator="aad", theta0=0.35,
                        metrics=_m(0.3, 0.004, before_lc_amplitude=0.17, after_lc_amplitude=0.004),
                        aad=_aad_datasets())
    rep = rp.build_report([run], tmp_path / "rep")
    f = next(f for f in rep.figures if f.name == "lugre_aad_aad")
    from matplotlib.image import imread

    h, w = imread(f.png).shape[:2]
    assert w >= h and h <= 1000, (w, h)  # was six stacked panels, 935 × 1782 px
    fig = drawn["lugre_aad_aad"]
    shown = [a for a in fig.axes if a.get_visible()]
    assert 4 <= len(shown) <= 6
    assert not any("a.u." in t for t in texts(fig))
    assert "amplitude |Y| [N]" in texts(fig)
    assert_labels_clean(fig, forbidden=["lugre_aad"])


def _summary_table(md: str) -> list:
    """Header cells of the first table after '## Summary of runs' in report.md."""
    part = md.split("## Summary of runs", 1)[1]
    head = next(ln for ln in part.splitlines() if ln.startswith("|"))
    return [c.strip() for c in head.strip("|").split("|")]


def test_report_has_a_core_summary_table_and_the_csv_keeps_everything(tmp_path):
    from test_report import _m, synthetic_run

    runs = [synthetic_run(tmp_path / "fig3_noc.h5", "fig3_noc", metrics=_m(0.3, 0.001), friction="coulomb",
                          controller="noc", design="augmented", smoothing_label="sigmoid(a=100)"),
            synthetic_run(tmp_path / "fig2_lqr.h5", "fig2_lqr", metrics=_m(0.4, 0.05), friction="coulomb")]
    rep = rp.build_report(runs, tmp_path / "rep")
    heads = _summary_table(rep.files["md"].read_text())
    assert 7 <= len(heads) <= 9, heads
    assert heads[:2] == ["run", "controller"] and "∫u² dt [N² s]" in heads and "limit cycle p [m]" in heads
    assert not [h for h in heads if re.fullmatch(r"[a-z0-9]+(_[a-z0-9]+)+", h)]  # formatted headers, no raw keys
    md = rep.files["md"].read_text()
    assert "NOC5 (augmented: sigmoid(a=100))" in md
    with open(rep.files["csv"]) as fh:
        assert len(fh.readline().split(",")) >= len(rp.SUMMARY_COLUMNS)  # the full table


def test_claims_only_where_claim_runs_are_present(block_run, tmp_path):
    rep = rp.build_report([block_run], tmp_path / "a")
    assert rep.claims == [] and "Claims of the seed" not in rep.files["md"].read_text()
    assert not (tmp_path / "a" / "claims.csv").exists()
    rep = rp.build_report([block_run], tmp_path / "b", claims=True)  # as `fricctl reproduce` asks
    assert len(rep.claims) == 5 and "Claims of the seed" in rep.files["md"].read_text()


def test_claim_verdicts_carry_their_costs(tmp_path):
    from test_report import _m, synthetic_run

    fig7 = _long_run_with_transient(tmp_path / "fig7_lugre_sqrt.h5", "fig7_lugre_sqrt")
    with __import__("h5py").File(fig7, "a") as f:
        f["metrics"].attrs.update({"control_energy": 897.0, "lc_amplitude": 0.001})
    base = synthetic_run(tmp_path / "fig2_lqr_lugre.h5", "fig2_lqr_lugre", friction="lugre",
                         metrics=_m(0.4, 0.02, control_energy=81.0))
    rep = rp.build_report([fig7, base], tmp_path / "rep")
    e = next(c for c in rep.claims if c.key == "e")
    assert e.verdict == "supported"
    assert e.cost == "∫u² dt augmented (fig7) 897 vs viscous design (fig2) 81 N² s; peak |u| augmented (fig7) 90 " \
                     "vs viscous design (fig2) 0 N"
    md = rep.files["md"].read_text()
    assert "| cost |" in md and "897" in md.split("## Claims of the seed")[1].split("##")[0]


def test_no_raw_keys_or_file_names_in_any_figure(tmp_path, drawn):
    import pandas as pd

    from test_report import _aad_datasets, _m, _sweep, synthetic_run

    runs = [synthetic_run(tmp_path / "fig1_lqr.h5", "fig1_lqr", metrics=_m(0.66, 1e-8), design="nominal"),
            synthetic_run(tmp_path / "fig1_noc.h5", "fig1_noc", metrics=_m(0.5, 1e-8), controller="noc",
                          design="nominal"),
            synthetic_run(tmp_path / "lugre_aad.h5", "lugre_aad", friction="lugre", compensator="aad",
                          metrics=_m(0.3, 0.004, before_lc_amplitude=0.17, after_lc_amplitude=0.004),
                          aad=_aad_datasets())]
    rep = rp.build_report(runs, tmp_path / "rep")
    a = np.logspace(0, 3, 4)
    conv = pd.DataFrame({"controller.design.smoothing.a": np.r_[a, a], "lc_amplitude": np.r_[0.1 / a, 0.2 / a],
                         "ise_position": np.r_[1 + 1 / a, 2 + 1 / a], "stabilized": True,
                         "plant.friction.model": ["coulomb"] * 4 + ["exponential"] * 4})
    conv_sw = _sweep("sigmoid_a", "convergence", conv)
    conv_sw.attrs.update({"axis_names": ["plant.friction.model", "controller.design.smoothing.a"],
                          "parameter": "controller.design.smoothing.a"})
    th, om = np.meshgrid(np.linspace(-0.5, 0.5, 5), np.linspace(-1, 1, 3))
    doa = pd.DataFrame([{"controller.kind": k, "plant.initial.theta": t0, "plant.initial.omega": w0,
                         "stabilized": abs(t0) < lim} for k, lim in (("lqr", 0.3), ("noc", 0.4))
                        for t0, w0 in zip(th.ravel(), om.ravel())])
    doa_sw = _sweep("doa_lugre", "doa", doa)
    doa_sw.attrs["axis_names"] = ["controller.kind", "plant.initial.theta", "plant.initial.omega"]
    figs = rep.figures + rp.plot_sweep(conv_sw, tmp_path) + rp.plot_sweep(doa_sw, tmp_path)
    assert len(figs) >= 7
    names = ["fig1_lqr", "fig1_noc", "lugre_aad", "sigmoid_a", "doa_lugre"]
    for f in figs:
        assert_labels_clean(drawn[f.name], forbidden=names)
    legend = [t.get_text() for t in drawn["sigmoid_a_convergence"].axes[0].get_legend().get_texts()]
    assert "friction model Coulomb" in legend and "friction model exponential" in legend  # the models' declared labels
    titles = [ax.get_title() for ax in drawn["doa_lugre_doa"].axes]
    assert any(t.startswith("controller LQR:") for t in titles) and any(t.startswith("controller NOC:") for t in titles)


def test_style_figsize_and_format_options(tmp_path):
    from matplotlib.image import imread

    run = _long_run_with_transient(tmp_path / "fig7_long.h5")
    out = tmp_path / "paper"
    assert main(["report", str(run), "-o", str(out), "--style", "paper", "--figsize", "3.5", "--format", "pdf"]) == 0
    figs = out / "figures"
    assert sorted(p.suffix for p in figs.iterdir()) == [".pdf", ".pdf", ".png", ".png"]
    assert all(p.read_bytes()[:5] == b"%PDF-" for p in figs.glob("*.pdf"))
    h, w = imread(figs / "fig7_timeseries.png").shape[:2]
    assert w == pytest.approx(3.5 * 300, abs=3)  # 3.5 in at the paper style's 300 dpi
    assert "(vector: [figures/fig7_timeseries.pdf]" in (out / "report.md").read_text()
    assert main(["report", str(run), "-o", str(tmp_path / "png"), "--format", "png", "--figsize", "6x2"]) == 0
    assert {p.suffix for p in (tmp_path / "png" / "figures").iterdir()} == {".png"}
    h, w = imread(tmp_path / "png" / "figures" / "fig7_timeseries.png").shape[:2]
    assert h <= 2 * 110 + 2  # WxH: H is the largest height


@pytest.mark.parametrize("argv, problem", [(["--style", "poster"], "--style"), (["--format", "gif"], "--format"),
                                           (["--figsize", "big"], "--figsize"), (["--figsize", "0.1"], "--figsize")])
def test_bad_figure_options_are_one_line_errors(tmp_path, capsys, argv, problem):
    run = _long_run_with_transient(tmp_path / "r.h5")
    assert main(["report", str(run), "-o", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and problem in err[0]
    assert not (tmp_path / "o").exists()


def test_a_report_of_sweeps_alone_prints_no_empty_run_tables(grid_sweep, tmp_path, cli):
    r = cli("report", grid_sweep, "-o", tmp_path / "rep")
    assert r.rc == 0, r.err
    assert "Summary: runs" not in r.out and "no run files among the inputs (1 sweep file(s))" in r.out


def test_convergence_legend_lists_only_drawn_lines_and_doa_titles_fit(tmp_path, drawn):
    """Issue 24: the exact-plant (reference) series has dev_p = 0 and draws nothing in the deviation panel, so
    it has no legend entry there (the caption says why); long DOA panel titles are wrapped inside the figure."""
    import pandas as pd
    from matplotlib.lines import Line2D

    from test_report import _sweep

    a = np.logspace(0, 3, 4)
    rows = []
    for model in ("coulomb", "exponential"):
        for sign in ("exact", "sigmoid"):
            for v in a:
                rows.append({"plant.friction.model": model, "plant.friction.smooth_plant.sign": sign,
                             "controller.design.smoothing.a": v, "lc_amplitude": 0.1 / v, "ise_position": 1 + 1 / v,
                             "dev_p": 0.0 if sign == "exact" else 0.05 / v, "stabilized": True})
    conv = _sweep("sigmoid_a", "convergence", pd.DataFrame(rows))
    conv.attrs.update({"axis_names": ["plant.friction.model", "controller.design.smoothing.a",
                                      "plant.friction.smooth_plant.sign"],
                       "parameter": "controller.design.smoothing.a"})
    (fig_out,) = [f for f in rp.plot_sweep(conv, tmp_path) if f.name.endswith("_convergence")]
    fig = drawn[fig_out.name]
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None:
            continue
        drawn_labels = {ln.get_label() for ln in ax.get_lines() if isinstance(ln, Line2D) and len(ln.get_xdata())}
        drawn_labels |= {c.get_label() for c in ax.collections}
        for t in leg.get_texts():
            assert t.get_text() in drawn_labels, (t.get_text(), drawn_labels)
    dev_legend = [t.get_text() for t in fig.axes[-1].get_legend().get_texts()]
    assert dev_legend and not any("exact" in t for t in dev_legend), dev_legend
    assert "not drawn" in fig_out.caption

    th, om = np.meshgrid(np.linspace(-0.5, 0.5, 15), np.linspace(-1, 1, 15))
    doa = pd.DataFrame([{"controller.kind": k, "controller.design.smoothing.sign": sg,
                         "plant.friction.model": fm, "plant.initial.theta": t0, "plant.initial.omega": w0,
                         "stabilized": abs(t0) < 0.3} for k in ("lqr", "noc") for sg in ("sigmoid", "dirac")
                        for fm in ("exponential",) for t0, w0 in zip(th.ravel(), om.ravel())])
    sw = _sweep("doa_sigmoid_vs_dirac", "doa", doa)
    sw.attrs["axis_names"] = ["controller.kind", "controller.design.smoothing.sign", "plant.initial.theta",
                              "plant.initial.omega"]
    (f,) = [f for f in rp.plot_sweep(sw, tmp_path) if f.name.endswith("_doa")]
    fig = drawn[f.name]
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    page = fig.bbox
    for ax in fig.axes:
        t = ax.title
        if not t.get_text() or not ax.get_visible():
            continue
        box = t.get_window_extent(r)
        assert page.x0 - 1 <= box.x0 and box.x1 <= page.x1 + 1, (t.get_text(), box, page)
        assert box.width <= ax.get_window_extent(r).width * 1.25, t.get_text()  # not over the next panel
        assert "stabilised" in t.get_text().splitlines()[-1]


def test_aad_figure_says_why_amplitudes_dwarf_the_force_on_a_stuck_cart(tmp_path, drawn):
    """Issue 24: on a stuck cart (constant disturbance) θ turns with the regressor, |θ| grows to 9 N while
    θᵀψ stays ~0.16 N; the figure and its caption say so. A periodic case gets no such note."""
    from test_report import _aad_datasets, _m, synthetic_run

    t = np.linspace(0.0, 60.0, 3001)
    w = 0.89
    A = 9.4 * (1 - np.exp(-t / 15))
    theta = np.column_stack([A * np.cos(-w * t + 0.017), A * np.sin(-w * t + 0.017)])  # θᵀψ = A sin 0.017
    psi = np.column_stack([np.sin(w * t), np.cos(w * t)])
    stuck = {"time": t, "theta": theta, "d_hat": np.sum(theta * psi, axis=1), "d_true": np.full(t.size, 0.844),
             "amplitude": np.hypot(theta[:, :1], theta[:, 1:]), "phase": np.arctan2(theta[:, 1:], theta[:, :1]),
             "frequencies_hz": np.array([w / (2 * np.pi)])}
    assert np.abs(stuck["d_hat"][-750:]).max() < 0.5  # the force stays small: the scenario of the issue
    for name, aad, expect in (("lugre_aad", stuck, True), ("fig4_aad", _aad_datasets(), False)):
        run = synthetic_run(tmp_path / f"{name}.h5", name, friction="lugre", compensator="aad",
                            metrics=_m(0.3, 0.004, before_lc_amplitude=0.17, after_lc_amplitude=0.004), aad=aad)
        rep = rp.build_report([run], tmp_path / f"rep_{name}")
        f = next(x for x in rep.figures if x.name.endswith("_aad"))
        fig = drawn[f.name]
        notes = [t.get_text() for ax in fig.axes for t in ax.texts]
        assert any("not periodic" in n for n in notes) is expect, notes
        assert ("not periodic" in f.caption) is expect, f.caption
        if expect:
            assert "9.4 N" in f.caption.replace("9.40", "9.4") or "reach 9." in f.caption


def test_legends_name_friction_models_by_their_declared_labels():
    """No name table: a legend asks the model object (a model added later reads by its own label)."""
    from fricctl.analysis.registry import series_label, value_text
    from fricctl.physics.models import registry as models

    for name in models.names():
        m = models.get(name)
        want = "none" if m.frictionless else m.label
        assert series_label(["plant.friction.model"], [name]) == f"friction model {want}"
        assert value_text(name, "friction_model") == want
    assert series_label(["plant.friction.model", "controller.kind"], ["lugre", "lqr"]) == \
        "friction model LuGre, controller LQR"


def test_axis_labels_of_friction_parameters_come_from_their_declarations():
    from fricctl.analysis.registry import FIELDS, field_label
    from fricctl.physics.models.params import PARAMS

    for name, q in PARAMS.items():
        key = f"plant.friction.{name}"
        if key not in FIELDS:
            assert field_label(key) == (f"friction {q.sym} [{q.unit}]" if q.unit else f"friction {q.sym}")
    assert field_label("plant.friction.v_s") == "friction v_s [m/s]"
