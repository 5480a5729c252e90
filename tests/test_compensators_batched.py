"""Compensators in the batched (compiled) engine against the scipy engine (fricctl.sim.batch.compgen).

Stated tolerance: on the save grid of a 4 s cart-pole run (LQR on the viscous design, θ0 = 0.2325),
rtol 1e-8 / atol 1e-10 in both engines, for every compensator and a stack on the LuGre (smooth), Coulomb
and exponential (hard: stick/slip) plants: the same status and number of stick/slip switches, and
max |Δp|, |Δθ| ≤ 1e-5 (m, rad), max |Δx_s| ≤ 1e-4 over the compensator states. The dither on hard friction
runs with steps ≤ 2 ms (a fiftieth of its period) in both engines: with free steps each engine misses a
different grazing break-away of the 10 Hz force (5 vs 6 switches), with short steps they agree to 1e-11.

The AAD runs as two batched passes (:func:`fricctl.experiment.batching.run_batch_metrics`) against
:func:`fricctl.experiment.run.run_experiment`: identified frequencies within 1e-4 relative, trajectories
within 1e-5. The seed's law (no σ-modification, θ winding up) runs on given frequencies at rtol 1e-10 in
both engines: at rtol 1e-8 the scipy run itself moves by 1.9e-5 when its tolerance is tightened.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from fricctl.experiment.batching import batch_key, design_for, run_batch_metrics
from fricctl.experiment.build import build_problem, controller_block
from fricctl.experiment.compensate import build_blocks
from fricctl.experiment.config import set_dotted, validate
from fricctl.experiment.run import run_experiment
from fricctl.sim.batch import compgen, run_batch
from fricctl.sim.scipy_engine import simulate

BASE = {"plant": {"kind": "cartpole", "friction": {"model": "lugre"}, "initial": {"theta": 0.2325}},
        "controller": {"kind": "lqr", "design": {"model": "viscous"}},
        "simulation": {"t_final": 4.0, "dt_save": 0.002, "rtol": 1e-8, "atol": 1e-10}}

COMPENSATORS = {
    "model_feedforward": {"kind": "model_feedforward"},
    "model_feedforward-mismatch": {"kind": "model_feedforward", "estimate": {"scale": 1.3}, "breakaway_assist": False},
    "lugre_observer": {"kind": "lugre_observer", "estimate": {"scale": 0.7}},
    "adaptive_coulomb": {"kind": "adaptive_coulomb"},
    "integral": {"kind": "integral"},
    "dither": {"kind": "dither", "amplitude": 1.0, "frequency_hz": 10.0},
    "integral+lugre_observer": [{"kind": "integral"}, {"kind": "lugre_observer"}],
}
MODELS = ("lugre", "coulomb", "exponential")


def _cfg(model, comp, **sim):
    d = set_dotted(set_dotted(BASE, "plant.friction.model", model), "compensator", comp)
    for k, v in sim.items():
        d = set_dotted(d, f"simulation.{k}", v)
    return validate(d)


def _problem(cfg):
    info = design_for(cfg)
    ctrl = controller_block(cfg, info)
    return build_problem(cfg, ctrl, build_blocks(cfg, ctrl, info))


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("name", list(COMPENSATORS))
def test_batched_engine_agrees_with_scipy_for_every_compensator(model, name):
    extra = {"max_step": 0.002} if name == "dither" and model != "lugre" else {}
    pb = _problem(_cfg(model, COMPENSATORS[name], **extra))
    ref = simulate(pb)
    res = run_batch([pb], rtol=1e-8, atol=1e-10)
    got = res.sim_result(0)
    assert got.status == ref.status and got.t.size == ref.t.size
    assert got.n_switches == ref.n_switches
    dx = np.abs(got.x - ref.x).max(axis=0)
    assert dx[0] <= 1e-5 and dx[1] <= 1e-5, dx
    n_plant = len(pb.plant.state_names)
    if dx.size > n_plant:
        assert dx[n_plant:].max() <= 1e-4, dx
    # the applied force is the compensated one: it differs from the controller's alone
    assert np.abs(got.u - ref.u_controller).max() > 1e-3


def test_every_compensator_contributes_to_the_compiled_force():
    """The generated force is each block's own output: with the blocks' states and the controller's demand
    given, comp(x, u_c, …, s = −1) equals Σ block.output at random states."""
    import fricctl.sim.batch.compiled.codegen as codegen

    cfg = _cfg("lugre", [{"kind": "integral"}, {"kind": "lugre_observer"}, {"kind": "dither", "amplitude": 0.3,
                                                                            "frequency_hz": 2.0}])
    pb = _problem(cfg)
    from fricctl.sim.batch import BatchLoop

    loop = BatchLoop([pb])
    cl = loop.comp
    assert cl.time  # the dither reads t: the time is the last state
    fn = compgen.compiled(cl, loop.model, loop.smoothing, False, loop.n_plant, loop.n_ctrl, loop.block_sizes)
    R = loop.rows
    base = [R.cp.M, R.cp.m, R.cp.l, R.cp.J, R.cp.g, R.cp.b_p, R.fp.F_c, R.fp.F_s, R.fp.v_s, R.fp.F_v, R.fp.sigma0,
            R.fp.sigma1, 0.0, 0.0, R.p_ref, R.k_obs]
    P = np.concatenate([np.array([np.asarray(c, float).reshape(-1)[0] for c in base]), cl.values[0]])
    assert P.size == len(codegen.PARAM_NAMES) + 1 + len(cl.names)
    rng = np.random.default_rng(3)
    K = np.zeros((1, 1))
    for _ in range(5):
        x = np.concatenate([rng.normal(0, 0.2, 5), rng.normal(0, 0.01, 2), [rng.uniform(0, 3)]])
        uc = rng.normal()
        t, xp = x[-1], x[:5]
        want = sum(b.output(t, xp, x[5 + i:6 + i]) for i, b in enumerate(pb.compensators))
        assert fn(x, uc, 0.0, 0.0, P, K, -1) == pytest.approx(want, rel=1e-12, abs=1e-14)


AAD = {
    "robust": {"kind": "aad", "sigma": 0.1, "bias": "cancel", "sign_regressor": True},
    "oracle-dead-zone": {"kind": "aad", "source": "oracle", "dead_zone": 0.05},
    "integral+aad": [{"kind": "integral"}, {"kind": "aad", "sigma": 0.1}],
}


@pytest.mark.parametrize("model", ["lugre", "coulomb"])
def test_aad_runs_as_two_batched_passes_that_agree_with_the_scipy_protocol(model):
    cfgs = [_cfg(model, c, t_final=10.0) for c in AAD.values()]
    runs, _ = run_batch_metrics(cfgs, rtol=1e-8, atol=1e-10)
    for name, cfg, run in zip(AAD, cfgs, runs):
        ref = run_experiment(cfg)
        fa = np.asarray(ref.extra["aad"]["attrs"]["identified_frequencies_hz"])
        fb = np.asarray(run.extra["aad"]["attrs"]["identified_frequencies_hz"])
        assert fa.size == fb.size, name
        np.testing.assert_allclose(fb, fa, rtol=1e-4)
        assert run.sim.status == ref.sim.status
        dx = np.abs(run.sim.x - ref.sim.x).max(axis=0)
        assert dx[0] <= 1e-5 and dx[1] <= 1e-5, (name, dx)
        for k in ("before_lc_amplitude", "after_lc_amplitude", "aad_tail_rms_d_true"):
            assert run.metrics[k] == pytest.approx(ref.metrics[k], rel=1e-3, abs=1e-6), (name, k)


def test_seed_aad_on_given_frequencies_agrees_at_tight_tolerance():
    cfg = _cfg("lugre", {"kind": "aad", "frequencies_hz": [0.0909479, 2.894, 4.4277]}, t_final=10.0, rtol=1e-10,
               atol=1e-12)
    runs, _ = run_batch_metrics([cfg], rtol=1e-10, atol=1e-12)
    ref = run_experiment(cfg)
    dx = np.abs(runs[0].sim.x - ref.sim.x).max(axis=0)
    assert dx[0] <= 1e-5 and dx[1] <= 1e-5, dx
    # the adapted parameters agree too (they reach about 0.5 N by t = 10 s: the law adapts)
    th = ref.extra["aad"]["datasets"]["theta"]
    assert np.abs(th[-1]).max() > 0.1
    np.testing.assert_allclose(runs[0].extra["aad"]["datasets"]["theta"], th, atol=1e-3 * np.abs(th).max())


def test_a_sweep_over_compensators_runs_on_the_batched_engine(tmp_path):
    from fricctl.sweep import SweepOptions, load_sweep, load_table, run_sweep

    comps = [{"kind": "none"}, {"kind": "model_feedforward"}, {"kind": "lugre_observer"}, {"kind": "integral"},
             {"kind": "adaptive_coulomb"}, {"kind": "dither", "amplitude": 0.5, "frequency_hz": 5.0},
             {"kind": "aad", "sigma": 0.1}, [{"kind": "integral"}, {"kind": "lugre_observer"}]]
    base = set_dotted(BASE, "simulation.t_final", 3.0)
    p = tmp_path / "sw.yaml"
    p.write_text(yaml.safe_dump({"name": "comp", "base_config": base,
                                 "axes": {"plant.friction.model": ["lugre", "coulomb"], "compensator": comps}}))
    for c in comps:
        batch_key(validate(set_dotted(base, "compensator", c)))  # no NotBatchable
    out = tmp_path / "sw.h5"
    run_sweep(load_sweep(p), out, SweepOptions(progress=False))
    df = load_table(out)
    assert len(df) == 16
    assert all(str(e).startswith("batch-") for e in df["engine"]), list(df["engine"])
    assert set(df["status"]) <= {"success"}


def test_require_oscillation_refuses_only_its_own_row_of_a_batch():
    """A Stribeck rig does not oscillate: with require_oscillation the single run raises DesignError; in a
    batch that row is recorded as design_error and the other rows run."""
    from fricctl.errors import DesignError
    from fricctl.sim.status import Status

    base = {"plant": {"friction": {"model": "exponential"}}, "controller": {"kind": "lqr"},
            "simulation": {"t_final": 15.0}}  # the tail oscillation of p: 1.4e-4 m at 15 s (2.8e-6 at 20 s, 8.7e-4 at
    # 12 s) against min_oscillation 1e-3; at 10 s the transient still counts as an oscillation
    refuse = validate(set_dotted(base, "compensator", {"kind": "aad", "require_oscillation": True}))
    keep = validate(set_dotted(base, "compensator", {"kind": "aad"}))
    with pytest.raises(DesignError, match="require_oscillation"):
        run_experiment(refuse)
    runs, _ = run_batch_metrics([refuse, keep])
    assert runs[0].sim.status is Status.DESIGN_ERROR and "require_oscillation" in runs[0].sim.message
    assert runs[0].metrics == {"stabilized": False}
    assert runs[1].sim.status is Status.SUCCESS and "warning" in runs[1].extra["aad"]["attrs"]
