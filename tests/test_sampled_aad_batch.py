"""The sampled AAD in the batched engine (issue 23 item 3), and the sampled blocks stacked over rows.

A sampled-data AAD point (rig with sampling) runs as two batched sampled passes
(:func:`fricctl.experiment.batching.run_batch_metrics`): the identification runs (monitoring block), each
row's frequency identification, the adaptive runs (grouped by their number of frequencies), with the
two-run protocol's own steps (:mod:`fricctl.experiment.aad`: ``start``, ``adapt``, ``finish``).

Stated agreement with the per-row path (:func:`fricctl.experiment.run.run_experiment`: the scipy sampled
loop, LSODA at the config's rtol 1e-8 between samples) against the batched one (Dormand–Prince at the
batch default rtol 1e-7):

* IP02 rig (500 Hz, motor with its 10 V limit, end stops) with exact sensors, 4 s: the same identified
  frequencies within 1e-4 relative (measured ≤ 4.2e-5 over 4 s runs), p and θ within 1e-5 (measured
  ≤ 5e-7), the before/after metrics within 1e-3 relative (the steady-state error of a row that creeps to
  rest within 3e-3);
* the full IP02 preset (quantised, noisy encoders, low-pass velocity): the identification runs agree to
  1e-6 m over the first second only. An encoder count that flips in one engine and not the other (at
  ~1.5–2 s) makes the stick-slip loop take another path: the scipy loop itself picks other frequencies when
  its own rtol goes from 1e-8 to 1e-10 (5.049, 2.298, 3.713 Hz → 5.028, 2.278, 3.705 Hz at θ0 = 0.2325).
  Within the batched engine every row is its own single-row batch bit for bit.

The stacked evaluation of the blocks (:class:`fricctl.sim.sampled.compensation.DiscreteCompensators`, from
``STACK_ROWS`` rows) gives the per-row loop's numbers bit for bit.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import yaml

import fricctl.sim.sampled.compensation as compensation
from fricctl.experiment.batching import batch_key, design_for, run_batch_metrics
from fricctl.experiment.build import build_problem, controller_block
from fricctl.experiment.compensate import build_blocks
from fricctl.experiment.config import set_dotted, validate
from fricctl.experiment.run import run_experiment
from fricctl.sim.sampled.compensation import DiscreteCompensators
from fricctl.sim.sampled.driver import run_sampled
from fricctl.sim.status import Status

EXACT_IP02 = {"preset": "quanser_ip02", "sensors": {"resolution_p": None, "resolution_theta": None, "noise_p": 0.0,
                                                    "noise_theta": 0.0, "velocity": "exact"}}
BASE = {"plant": {"kind": "cartpole", "friction": {"model": "lugre"}, "initial": {"theta": 0.2325}},
        "controller": {"kind": "lqr", "design": {"model": "viscous"}},
        "simulation": {"t_final": 2.0, "dt_save": 0.002}, "rig": {"preset": "quanser_ip02"}}
ROBUST = {"kind": "aad", "sigma": 0.1, "bias": "cancel", "sign_regressor": True}


def _cfg(theta=0.2325, comp=None, rig=None, **sim):
    d = set_dotted(set_dotted(BASE, "plant.initial.theta", theta), "compensator", comp or {"kind": "aad"})
    if rig is not None:
        d = set_dotted(d, "rig", rig)
    for k, v in sim.items():
        d = set_dotted(d, f"simulation.{k}", v)
    return validate(d)


def _freqs(run) -> np.ndarray:
    return np.asarray(run.extra["aad"]["attrs"]["identified_frequencies_hz"])


def _same_run(a, b):
    """Two BatchRuns are the same bit for bit: trajectory, controls, metrics, identified frequencies."""
    assert a.sim.status == b.sim.status
    assert np.array_equal(a.sim.x, b.sim.x, equal_nan=True) and np.array_equal(a.sim.u, b.sim.u, equal_nan=True)
    assert np.array_equal(_freqs(a), _freqs(b))
    assert a.metrics.keys() == b.metrics.keys()
    for k, v in a.metrics.items():
        assert v == b.metrics[k] or (isinstance(v, float) and np.isnan(v) and np.isnan(b.metrics[k])), k


def test_batch_key_takes_the_sampled_aad_and_keys_rows_of_other_numbers_together():
    rows = [_cfg(0.2), _cfg(0.3, {"kind": "aad", "gamma": 5.0}), _cfg(0.1, {"kind": "aad", "source": "oracle"}),
            _cfg(0.2, ROBUST, rig={"preset": "quanser_ip02", "sensors": {"seed": 4}})]
    assert len({batch_key(c) for c in rows}) == 1  # the kinds key the batch; the AAD's numbers do not
    assert batch_key(rows[0]) != batch_key(_cfg(0.2, {"kind": "lugre_observer"}))


@pytest.mark.parametrize("theta, comp", [pytest.param(0.15, ROBUST, id="robust"),
                                         pytest.param(0.2325, {"kind": "aad"}, id="seed", marks=pytest.mark.slow)])
def test_batched_sampled_aad_agrees_with_the_per_row_scipy_path(theta, comp):
    """IP02 with exact sensors, 4 s (2 s windows resolve only 1 Hz: a peak at the window's lowest bin refines to
    an ill-defined ~0 Hz): the stated tolerance of the module docstring. ~50 s per row (the scipy loop)."""
    cfgs = [_cfg(theta, comp, rig=EXACT_IP02, t_final=4.0)]
    runs, res = run_batch_metrics(cfgs)
    assert res.engine == "numba-sampled"
    for cfg, run in zip(cfgs, runs):
        ref = run_experiment(cfg)
        assert ref.sim.options["sampled"] and ref.sim.options["engine"] == "scipy"
        assert run.sim.options["sampled"] and run.sim.options["engine"] == "batch"
        assert run.sim.status == ref.sim.status
        fa, fb = _freqs(ref), _freqs(run)
        assert fa.size == fb.size > 0
        np.testing.assert_allclose(fb, fa, rtol=1e-4)
        dx = np.abs(run.sim.x - ref.sim.x).max(axis=0)
        assert dx[0] <= 1e-5 and dx[1] <= 1e-5, dx
        for k in ("before_lc_amplitude", "after_lc_amplitude", "aad_tail_rms_d_true", "before_ise_position",
                  "after_ise_position", "control_energy"):
            assert run.metrics[k] == pytest.approx(ref.metrics[k], rel=1e-3, abs=1e-6), k
        assert run.metrics["steady_state_error"] == pytest.approx(ref.metrics["steady_state_error"], rel=3e-3, abs=1e-6)
        assert run.extra["aad"]["attrs"]["identification"] == ref.extra["aad"]["attrs"]["identification"]


def test_rows_with_their_own_numbers_in_one_batch_each_match_their_single_run(monkeypatch):
    """The full IP02 preset (quantised noisy encoders, each row its own seed): rows differing in θ0, Γ, σ,
    source and seed run as one batch, the blocks stacked (STACK_ROWS lowered to 2), and each row is its
    single-row batch (blocks row by row) bit for bit; against the scipy loop the identification run agrees
    over the first second (the module docstring)."""
    monkeypatch.setattr(compensation, "STACK_ROWS", 2)
    rig = lambda seed: {"preset": "quanser_ip02", "sensors": {"seed": seed}}  # noqa: E731
    kw = {"t_final": 1.2}
    cfgs = [_cfg(0.2325, rig=rig(0), **kw), _cfg(0.15, {"kind": "aad", "gamma": 5.0}, rig=rig(1), **kw),
            _cfg(0.2, ROBUST, rig=rig(2), **kw), _cfg(0.1, {"kind": "aad", "source": "oracle", "dead_zone": 0.05}, rig=rig(3), **kw)]
    runs, _ = run_batch_metrics(cfgs)
    assert len({tuple(r.sim.names) for r in runs}) > 1  # rows of other block layouts in one batch
    for cfg, run in zip(cfgs, runs):
        (one,), _ = run_batch_metrics([cfg])
        _same_run(run, one)
    ref = run_experiment(cfgs[0])
    a, b = ref.extra["aad"]["datasets"], runs[0].extra["aad"]["datasets"]
    early = a["id_time"] <= 1.0
    assert np.array_equal(a["id_time"][early], b["id_time"][early])
    assert np.abs(a["id_p"][early] - b["id_p"][early]).max() < 1e-6


def test_a_row_at_the_end_stop_keeps_its_status_and_the_other_rows_run(monkeypatch):
    """θ0 = 0.3488 on IP02 hits the end stop in the identification run (no compensation: "ended early") and
    again in the adaptive run; a row far out of the LQR's reach (θ0 = 1.2 rad) too; the other rows (blocks
    stacked) are their single runs (row by row) bit for bit."""
    monkeypatch.setattr(compensation, "STACK_ROWS", 2)
    cfgs = [_cfg(th, c, t_final=1.5) for th, c in ((0.2, None), (0.3488, None), (1.2, ROBUST), (0.15, ROBUST))]
    runs, _ = run_batch_metrics(cfgs)
    st = [r.sim.status for r in runs]
    assert st[0] is Status.SUCCESS and st[3] is Status.SUCCESS
    assert st[1] is Status.HIT_TRACK_LIMIT and st[2] in (Status.HIT_TRACK_LIMIT, Status.DIVERGED)
    assert "ended early" in runs[1].extra["aad"]["attrs"]["identification"] and _freqs(runs[1]).size == 0
    assert runs[1].sim.t[-1] < 1.5 and "stabilized" in runs[1].metrics
    for i in (0, 1, 3):
        (one,), _ = run_batch_metrics([cfgs[i]])
        _same_run(runs[i], one)
    ref = run_experiment(cfgs[1])
    assert ref.sim.status is Status.HIT_TRACK_LIMIT and "ended early" in ref.extra["aad"]["attrs"]["identification"]
    assert runs[1].sim.t_end == pytest.approx(ref.sim.t_end, abs=2e-3)


def test_a_sweep_with_the_ip02_rig_and_the_aad_takes_the_batched_route(tmp_path):
    from fricctl.sweep import SweepOptions, load_sweep, load_table, run_sweep

    base = set_dotted(set_dotted(set_dotted(BASE, "rig", EXACT_IP02), "compensator", {"kind": "aad"}),
                      "simulation.t_final", 1.0)
    thetas = [0.15, 0.2325]
    p = tmp_path / "sw.yaml"
    p.write_text(yaml.safe_dump({"name": "ip02_aad", "base_config": base, "axes": {"plant.initial.theta": thetas}}))
    out = tmp_path / "sw.h5"
    run_sweep(load_sweep(p), out, SweepOptions(progress=False))
    df = load_table(out)
    assert len(df) == 2
    assert list(df["engine"]) == ["batch-numba-sampled"] * 2, list(df["engine"])
    for th in thetas:
        row = df[np.isclose(df["plant.initial.theta"], th)].iloc[0]
        ref = run_experiment(validate(set_dotted(base, "plant.initial.theta", th)))
        assert row["status"] == str(ref.sim.status)
        for k in ("lc_amplitude", "ise_position", "control_energy", "before_lc_amplitude", "after_lc_amplitude"):
            assert row[k] == pytest.approx(ref.metrics[k], rel=1e-3, abs=1e-6), k


# -- the stacked blocks against the per-row loop

def _problem(comp, theta, model="lugre", t_final=0.4, freqs=None, seed=0):
    """A sampled problem on the full IP02 preset; an AAD with ``freqs`` is the adaptive run's block on them
    (else the identification run's monitoring block)."""
    import fricctl.experiment.aad as aad

    cfg = validate(set_dotted(set_dotted(set_dotted(set_dotted(BASE, "plant.friction.model", model), "compensator", comp),
                                         "plant.initial.theta", theta), "rig.sensors.seed", seed))
    cfg = validate(set_dotted(cfg.model_dump(mode="json"), "simulation.t_final", t_final))
    info = design_for(cfg)
    ctrl = controller_block(cfg, info)
    stack = build_blocks(cfg, ctrl, info)
    if not any(c.kind == "aad" for c in cfg.compensators):
        return build_problem(cfg, ctrl, stack)
    run, p = aad.start(cfg, ctrl, info, comp=aad.aad_config(cfg), stack=stack)
    if freqs is None:
        return p
    c = aad.aad_config(cfg)
    blk = aad.make_block(cfg, info, 2 * np.pi * np.asarray(freqs), np.asarray(c.gamma, float).reshape(-1), bias=c.bias,
                         comp=c)
    return replace(aad._problem(run, blk, t_final), horizon=p.horizon)


STACKABLE = {
    "lugre_observer": lambda th, i: _problem({"kind": "lugre_observer", "gain": 10.0 * i}, th, seed=i),
    "lugre_observer (exponential)": lambda th, i: _problem({"kind": "lugre_observer", "estimate": {"scale": 0.7 + 0.3 * i}},
                                                          th, "exponential", seed=i),
    "integral": lambda th, i: _problem({"kind": "integral", "q_i": 10.0 + 90 * i}, th, seed=i),
    "dither": lambda th, i: _problem({"kind": "dither", "amplitude": 0.5 + i, "frequency_hz": 10.0}, th, seed=i),
    "model_feedforward (no assist)": lambda th, i: _problem({"kind": "model_feedforward", "breakaway_assist": False}, th,
                                                            seed=i),
    "aad (identification)": lambda th, i: _problem({"kind": "aad"}, th, seed=i),
    "aad": lambda th, i: _problem({"kind": "aad", "gamma": 5.0 + 10 * i}, th, freqs=[2.3, 5.0 + i, 3.7], seed=i),
    "aad robust": lambda th, i: _problem(ROBUST, th, freqs=[2.3, 5.0], seed=i),
    "aad oracle, dead zone": lambda th, i: _problem({"kind": "aad", "source": "oracle", "dead_zone": 0.05}, th,
                                                    freqs=[2.3, 4.1], seed=i),
    "aad bias (Coulomb: static F_design)": lambda th, i: _problem({"kind": "aad", "bias": "estimate"}, th, "coulomb",
                                                                  freqs=[2.3], seed=i),
    "integral + aad": lambda th, i: _problem([{"kind": "integral"}, {"kind": "aad", "sigma": 0.1}], th, freqs=[2.3, 4.1],
                                             seed=i),
}


def _both(ps):
    T = ps[0].sampled.period
    return [run_sampled(ps, engine="batch", discrete=lambda c, k, s, st=st: (c, DiscreteCompensators(ps, T, stacked=st), s))
            for st in (True, False)]


@pytest.mark.parametrize("name", list(STACKABLE))
def test_stacked_blocks_are_the_per_row_loop_bit_for_bit(name):
    ps = [STACKABLE[name](th, i) for i, th in enumerate((0.2, 0.25, 0.1))]
    assert DiscreteCompensators(ps, ps[0].sampled.period, stacked=True).stacks is not None
    a, b = _both(ps)
    for x, y in zip(a, b):
        assert x.status == y.status
        assert np.array_equal(x.x, y.x, equal_nan=True) and np.array_equal(x.u, y.u, equal_nan=True)
        assert np.array_equal(x.sampled["u_comp"], y.sampled["u_comp"])
    assert max(np.abs(s.sampled["u_comp"]).max() for s in a) > 1e-3 or name == "aad (identification)"


def test_blocks_the_stacked_path_does_not_take_run_row_by_row():
    ps = [_problem({"kind": "adaptive_coulomb"}, th, seed=i) for i, th in enumerate((0.2, 0.25))]
    assert DiscreteCompensators(ps, ps[0].sampled.period, stacked=True).stacks is None
    ps = [_problem({"kind": "model_feedforward"}, th, seed=i) for i, th in enumerate((0.2, 0.25))]  # break-away assist
    assert DiscreteCompensators(ps, ps[0].sampled.period, stacked=True).stacks is None
    a, b = _both(ps)
    assert all(np.array_equal(x.x, y.x, equal_nan=True) for x, y in zip(a, b))


def test_the_stacked_path_is_taken_from_stack_rows_rows():
    p = _problem({"kind": "lugre_observer"}, 0.2)
    T = p.sampled.period
    assert DiscreteCompensators([p] * (compensation.STACK_ROWS - 1), T).stacks is None
    assert DiscreteCompensators([p] * compensation.STACK_ROWS, T).stacks is not None


def test_rows_ops_is_the_numpy_scalar_arithmetic():
    """The ROWS namespace over arrays gives what the same law gives on numpy scalars, bit for bit (x ** 2
    included: numpy's array power with a scalar exponent squares, the scalar pow may differ in the last bit)."""
    from fricctl.control.compensators.ops import ROWS, Rows

    x = np.random.default_rng(0).normal(size=20000) * 3
    X = Rows(x)
    for f, g in ((lambda v: v ** 2, lambda v: v ** 2), (lambda v: 2.0 ** v, lambda v: 2.0 ** v),
                 (lambda v: np.exp(-(v / 0.1) ** 2), lambda v: ROWS.exp(-(v / 0.1) ** 2)),
                 (lambda v: np.tanh(v / 0.01) * abs(v) - 1 / (1 + v * v), lambda v: ROWS.tanh(v / 0.01) * abs(v) - 1 / (1 + v * v)),
                 (lambda v: np.sin(3 * v + 0.2) * np.cos(v), lambda v: ROWS.sin(3 * v + 0.2) * ROWS.cos(v))):
        want = np.array([f(v) for v in x])
        assert np.array_equal(g(X).a, want)
    with pytest.raises(TypeError, match="branched"):
        bool(X > 0)
