"""The compensator benchmark's report: ranking table (median, worst over the other axes) and Pareto figure."""

import json
from pathlib import Path

import numpy as np
import pandas as pd

from fricctl.report.collect import SweepData
from fricctl.report.compensators import compensator_label, compensator_ranking, setting_label
from fricctl.report.figures.compensators import plot_compensator_grid
from fricctl.report.figures.pareto import plot_pareto


def _table():
    rows = []
    comps = [{"kind": "none"}, {"kind": "lugre_observer", "estimate": {"scale": 0.7}}, {"kind": "lugre_observer"},
             [{"kind": "integral"}, {"kind": "dither", "amplitude": 1.0}], {"kind": "aad", "sigma": 0.1}]
    res = {0: 0.2, 1: 0.05, 2: 0.001, 3: 0.01, 4: 0.1}
    for fric in ("coulomb", "lugre"):
        for th in (0.2325, 0.3488):
            for i, c in enumerate(comps):
                lc = res[i] * (2 if th > 0.3 else 1)
                rows.append({"plant.friction.model": fric, "plant.initial.theta": th, "compensator": json.dumps(c),
                             "residual": lc + 0.001, "lc_amplitude": lc, "steady_state_error": -0.001,
                             "control_energy": 10.0 + i, "stabilized": True, "ise_position": 0.1,
                             "peak_force": 5.0, "settle_time_1cm": np.nan if i == 0 else 3.0,
                             "max_abs_position": 0.3})
    return pd.DataFrame(rows)


def test_labels_name_the_kinds_and_the_mismatch():
    assert compensator_label('{"kind": "lugre_observer", "estimate": {"scale": 1.3}}') == ("lugre_observer", 1.3)
    assert compensator_label([{"kind": "integral"}, {"kind": "dither"}]) == ("integral + dither", 1.0)
    assert compensator_label({"kind": "aad", "sigma": 0.1})[0] == "aad (sigma=0.1)"
    assert compensator_label({"kind": "aad"})[0] == "aad"
    assert setting_label({"kind": "lugre_observer", "estimate": {"scale": 0.7}}) == "lugre_observer ×0.7"


def test_two_settings_of_one_kind_get_two_labels_and_two_ranking_rows():
    # dither at two amplitudes must not be merged into one row (the label keeps every field but the mismatch)
    a = {"kind": "dither", "amplitude": 1.0, "frequency_hz": 10.0}
    b = {"kind": "dither", "amplitude": 2.0, "frequency_hz": 10.0}
    assert compensator_label(a)[0] != compensator_label(b)[0]
    assert compensator_label([{"kind": "integral"}, {"kind": "lugre_observer", "estimate": {"scale": 1.3},
                                                     "gain": 2.0}]) == ("integral + lugre_observer (gain=2)", 1.3)
    df = pd.DataFrame([{"compensator": json.dumps(c), "residual": r, "lc_amplitude": r, "steady_state_error": 0.0,
                        "control_energy": 1.0, "stabilized": True, "status": "success"}
                       for c, r in ((a, 0.1), (b, 0.2))])
    (_, _, _, rows), = compensator_ranking(df)
    assert [r[1] for r in rows] == [compensator_label(a)[0], compensator_label(b)[0]]


def test_ranking_orders_by_median_residual_and_reports_the_worst_case():
    tables = compensator_ranking(_table())
    assert [t[:2] for t in tables] == [("ideal", "coulomb"), ("ideal", "lugre")]
    rig, fric, headers, rows = tables[0]
    order = [r[1] for r in rows]
    # lugre_observer: exact (0.001, 0.002) and 0.7 (0.05, 0.1): median of the four residuals 0.0265
    assert order == ["integral + dither (amplitude=1)", "lugre_observer", "aad (sigma=0.1)", "none"]
    lo = rows[1]
    i = headers.index("residual lc + |sse| [m] median")
    assert float(lo[i]) == np.median([0.002, 0.003, 0.051, 0.101]) and float(lo[i + 1]) == 0.101
    assert lo[2] == "4/4" and lo[3] == "0"
    j = headers.index("time to stay within 1 cm [s] median")
    assert rows[-1][j] == "inf"  # never settles: counts as the worst


def test_pareto_figure_is_written_for_a_compensator_sweep_only(tmp_path):
    sw = SweepData(path=Path("x.h5"), name="bench", attrs={}, table=_table(), sweep_kind="grid")
    f = plot_pareto(sw, tmp_path)
    assert f is not None and f.png.exists() and "residual" in f.caption
    other = SweepData(path=Path("y.h5"), name="g", attrs={}, table=pd.DataFrame({"a": [1.0]}), sweep_kind="grid")
    assert plot_pareto(other, tmp_path) is None and compensator_ranking(other.table) == []


def _early_table():
    """Two compensators on one friction model: 'good' always runs to the end; 'early' has two points that
    ended early (end stop, event budget) with tail metrics that would win the ranking if they counted."""
    rows = []
    for comp, th, status, res, stab in [("good", 0.2, "success", 0.05, True), ("good", 0.3, "success", 0.07, True),
                                        ("early", 0.2, "success", 0.06, True),
                                        ("early", 0.3, "hit_track_limit", 1e-4, False),
                                        ("early", 0.4, "event_budget", 1e-4, False),
                                        ("good", 0.4, "success", 0.09, True)]:
        rows.append({"plant.friction.model": "lugre", "plant.initial.theta": th,
                     "compensator": json.dumps({"kind": "integral"} if comp == "good" else {"kind": "dither"}),
                     "status": status, "stabilized": stab, "residual": res, "lc_amplitude": res,
                     "steady_state_error": 0.0, "control_energy": 10.0, "peak_force": 5.0})
    return pd.DataFrame(rows)


def test_points_that_ended_early_are_counted_not_ranked():
    (_, _, headers, rows), = compensator_ranking(_early_table())
    by = {r[1]: r for r in rows}
    i = headers.index("residual lc + |sse| [m] median")
    # the early-ended points' tiny residuals (1e-4) would make 'dither' first and its median 1e-4
    assert float(by["dither"][i]) == 0.06 and float(by["dither"][i + 1]) == 0.06
    assert by["dither"][2] == "1/3" and by["dither"][3] == "2 (hit_track_limit 1, event_budget 1)"
    assert by["integral"][2] == "3/3" and by["integral"][3] == "0"
    # ranked by the fraction not stabilised first: integral (0/3) above dither (2/3), although 0.07 > 0.06
    assert [r[1] for r in rows] == ["integral", "dither"]
    # a setting whose every point ended early: no median (–), last
    df = _early_table()
    df.loc[df["compensator"].str.contains("dither"), "status"] = "diverged"
    (_, _, _, rows), = compensator_ranking(df)
    assert rows[-1][1] == "dither" and rows[-1][2] == "0/3" and rows[-1][i] == "–"


def test_ranking_per_rig_from_the_rig_axis():
    a, b = _table().assign(rig="ideal"), _table().assign(rig="quanser_ip02")
    b["residual"] *= 10
    tables = compensator_ranking(pd.concat([a, b], ignore_index=True))
    assert [t[:2] for t in tables] == [("ideal", "coulomb"), ("ideal", "lugre"), ("quanser_ip02", "coulomb"),
                                       ("quanser_ip02", "lugre")]
    # rig by rig even when the rig axis varies fastest in the table
    mixed = pd.concat([a, b]).sort_index(kind="stable").reset_index(drop=True)
    assert [t[:2] for t in compensator_ranking(mixed)] == [t[:2] for t in tables]
    i = tables[0][2].index("residual lc + |sse| [m] median")
    assert float(tables[2][3][0][i]) == 10 * float(tables[0][3][0][i])
    # a rig given as a mapping names its preset and the fields beside it
    c = _table().assign(rig=json.dumps({"preset": "quanser_ip02", "sampling": {"rate_hz": 1000}}))
    assert compensator_ranking(c)[0][0] == "quanser_ip02 (sampling.rate_hz=1000)"


def _outside(fig) -> tuple:
    """How far (pixels) the drawn artists reach beyond the figure's edges: (left, bottom, right, top);
    all ≤ 0 when no text is cut off."""
    bb = fig.get_tightbbox(fig.canvas.get_renderer()).transformed(fig.dpi_scale_trans)
    return (-bb.x0, -bb.y0, bb.x1 - fig.bbox.width, bb.y1 - fig.bbox.height)


def test_long_stack_labels_stay_inside_the_figures(tmp_path, monkeypatch):
    import fricctl.report.figures.compensators as cg
    import fricctl.report.figures.pareto as pa

    kept = []
    for mod in (cg, pa):
        real = mod.save
        monkeypatch.setattr(mod, "save", lambda fig, *a, _real=real, **k: kept.append(fig) or _real(fig, *a, **k))
    long = [{"kind": "integral", "q_i": 20.0}, {"kind": "lugre_observer", "gain": 3.0, "estimate": {"scale": 0.7}},
            {"kind": "dither", "amplitude": 0.5, "frequency_hz": 25.0, "phase": 0.1}]
    df = _table()
    df.loc[df.index[:4], "compensator"] = json.dumps(long)
    df = df.assign(status="success")
    sw = SweepData(path=Path("x.h5"), name="bench", attrs={}, table=df, sweep_kind="grid")
    label = compensator_label(long)[0]
    assert label == ("integral (q_i=20) + lugre_observer (gain=3) + dither (amplitude=0.5, frequency_hz=25, "
                     "phase=0.1)")
    for fn in (plot_pareto, plot_compensator_grid):
        assert fn(sw, tmp_path) is not None
        fig = kept[-1]
        fig.canvas.draw()
        texts = " ".join(t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text") and a.get_text()))
        assert "phase=0.1" in texts and "frequency_hz=25" in texts  # the whole label is drawn
        assert max(_outside(fig)) <= 1.0, (fn.__name__, _outside(fig))
