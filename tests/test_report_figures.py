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
