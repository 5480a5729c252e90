"""Batched engine (fricctl.sim.batch) against the single-run scipy engine (fricctl.sim.scipy_engine).

Stated tolerance: on the save grid of a 4 s run from θ0 = 0.1 and 0.2325 rad, for every friction model,
max |Δp| and max |Δθ| ≤ 1e-6 (m, rad) for the compiled engine (DP5 at rtol 1e-9; hard friction with
located stick/slip events), the same number of stick/slip switches, and metrics that agree (stabilized
flag; ISE and limit-cycle amplitude within 5e-3 relative + 1e-6 absolute).
"""

from __future__ import annotations

import numpy as np
import pytest

from fricctl.errors import UserError
from fricctl.experiment.batching import batch_key, design_for, run_batch_metrics
from fricctl.experiment.build import build_problem, controller_block
from fricctl.experiment.config import set_dotted, validate
from fricctl.experiment.run import run_experiment
from fricctl.sim.batch import BatchLoop, run_batch

BASE = {
    "plant": {"kind": "cartpole", "friction": {"model": "lugre"}, "initial": {"theta": 0.2325}},
    "controller": {"kind": "lqr", "design": {"model": "viscous"}},
    "simulation": {"t_final": 4.0, "dt_save": 0.002},
}

AUG_SIG = {"model": "augmented", "smoothing": {"sign": "sigmoid", "a": 100.0}}
AUG_LUGRE = {"model": "augmented", "smoothing": {"abs": "sqrt", "eps": 1e-4}, "z_source": "oracle"}
AUG_DAHL = {**AUG_LUGRE}  # |v| → sqrt(v² + ε) in ż; z a design state

CASES = {
    "none": ("none", None, {}),
    "viscous": ("viscous", None, {}),
    "lugre": ("lugre", None, {}),
    "lugre-augmented-oracle": ("lugre", AUG_LUGRE, {}),
    "lugre-augmented-observer": ("lugre", {**AUG_LUGRE, "z_source": "observer", "observer_gain": 1.0}, {}),
    "coulomb": ("coulomb", None, {}),
    "coulomb-augmented": ("coulomb", AUG_SIG, {}),
    "exponential": ("exponential", None, {}),
    "exponential-augmented": ("exponential", {**AUG_SIG, "smoothing": {"sign": "dirac", "a": 0.01}}, {}),
    "coulomb-smoothed-plant": ("coulomb", None, {"plant.friction.smooth_plant": {"sign": "sigmoid", "a": 300.0}}),
    "dahl": ("dahl", None, {}),
    "dahl-stiff": ("dahl", None, {"plant.friction.sigma0": 1e4}),
    "dahl-augmented-oracle": ("dahl", AUG_DAHL, {}),
    "dahl-augmented-observer": ("dahl", {**AUG_DAHL, "z_source": "observer", "observer_gain": 1.0}, {}),
    "gms": ("gms", None, {}),  # N = 4 generated elements: 4 friction states, the per-row k_i, α_i, C after P's 16
    "gms-lists": ("gms", None, {"plant.friction.k": [60.0, 40.0, 21.0], "plant.friction.alpha": [0.2, 0.3, 0.5]}),
}


def _cfg(model, design=None, extra=None, theta=0.2325):
    d = set_dotted(BASE, "plant.friction.model", model)
    if design is not None:
        d = set_dotted(d, "controller.design", design)
    for k, v in (extra or {}).items():
        d = set_dotted(d, k, v)
    return validate(set_dotted(d, "plant.initial.theta", theta))


def _problem(cfg):
    info = design_for(cfg) if cfg.controller.kind in ("lqr", "noc") else None
    return build_problem(cfg, controller_block(cfg, info) if info is not None else None)


def _compare(ref, run, tol=1e-4):
    n = min(ref.sim.t.size, run.sim.t.size)
    assert n == ref.sim.t.size == run.sim.t.size
    np.testing.assert_allclose(run.sim.t, ref.sim.t, atol=1e-12)
    dp = np.max(np.abs(ref.sim.x[:, 0] - run.sim.x[:, 0]))
    dth = np.max(np.abs(ref.sim.x[:, 1] - run.sim.x[:, 1]))
    assert dp <= tol and dth <= tol, (dp, dth)
    assert run.sim.status == ref.sim.status
    assert run.metrics["stabilized"] == ref.metrics["stabilized"]
    for k in ("ise_position", "ise_angle", "lc_amplitude", "cost"):
        assert run.metrics[k] == pytest.approx(ref.metrics[k], rel=5e-3, abs=1e-6), k


@pytest.mark.parametrize("case", list(CASES))
def test_batch_agrees_with_scipy_path(case):
    model, design, extra = CASES[case]
    hard = _cfg(model, design, extra).plant.friction.to_params().is_set_valued
    cfgs = [_cfg(model, design, extra, th) for th in (0.1, 0.2325)]
    refs = [run_experiment(c) for c in cfgs]
    runs, _ = run_batch_metrics(cfgs, rtol=1e-9, atol=1e-11)
    for ref, run in zip(refs, runs):
        _compare(ref, run, tol=1e-6)
        if hard:
            assert run.sim.n_switches == ref.sim.n_switches


def test_numba_tolerance_controls_error():
    """DP5 error shrinks with rtol: the tight run matches scipy better than the loose one."""
    cfg = _cfg("lugre", extra={"simulation.dt_save": 0.02, "simulation.method": "DOP853",
                               "simulation.rtol": 1e-11, "simulation.atol": 1e-13})
    ref = run_experiment(cfg).sim.x[:, 0]
    errs = []
    for rtol in (1e-4, 1e-8):
        r = run_batch([_problem(cfg)], rtol=rtol, atol=rtol * 1e-2)
        errs.append(np.max(np.abs(r.x[0, :, 0] - ref)))
    assert errs[1] < errs[0]
    assert errs[1] < 1e-6 < errs[0]


def test_hard_friction_stick_holds_below_breakaway():
    """A Coulomb cart pushed by less than F_c never moves (set-valued friction, no creep)."""
    cfg = validate({
        "plant": {"kind": "cartpole", "friction": {"model": "coulomb", "F_c": 2.0}, "initial": {"theta": 0.0}},
        "controller": {"kind": "none"}, "simulation": {"t_final": 1.0},
    })
    # upright pole at rest, no input: the holding force is 0 < F_c: stuck throughout, p ≡ 0 exactly
    r = run_batch([_problem(cfg)])
    assert r.status == ["success"]
    assert np.all(r.stuck[0])
    assert np.all(r.x[0, :, 0] == 0.0) and np.all(r.x[0, :, 2] == 0.0)


def test_divergence_is_a_status_not_an_error():
    cfg = validate(set_dotted(set_dotted(BASE, "controller", {"kind": "none"}), "plant.friction.model", "viscous"))
    runs, _ = run_batch_metrics([cfg, cfg])
    ref = run_experiment(cfg)
    for run in runs:
        assert run.sim.status == ref.sim.status == "diverged"
        assert run.metrics["stabilized"] is False
        assert abs(run.sim.t_end - ref.sim.t_end) < 0.01


def test_rows_may_differ_in_parameters():
    """One batch, different masses and K per row: each row equals its own single-run result."""
    cfgs = [_cfg("viscous", extra={"plant.M": M, "controller.design.nominal": {"M": 0.57}}) for M in (0.4, 0.57, 0.8)]
    runs, _ = run_batch_metrics(cfgs)
    for c, run in zip(cfgs, runs):
        _compare(run_experiment(c), run)
    loop = BatchLoop([_problem(c) for c in cfgs])
    np.testing.assert_allclose(loop.rows.cp.M, [0.4, 0.57, 0.8])
    # the design used the nominal mass: the same gain on every row
    assert np.allclose(loop.rows.K[:, 0], loop.rows.K[:, 2])


def test_batch_key_groups_structure():
    a, b = _cfg("lugre", theta=0.1), _cfg("lugre", theta=0.3)
    assert batch_key(a) == batch_key(b)
    assert batch_key(a) != batch_key(_cfg("coulomb"))
    # compensators batch in a continuous loop (the AAD as two batched passes), keyed on their kinds
    aad = validate(set_dotted(BASE, "compensator", {"kind": "aad"}))
    assert batch_key(aad) != batch_key(validate(BASE)) != batch_key(validate(set_dotted(BASE, "compensator",
                                                                                     {"kind": "integral"})))
    # in a sampled loop too (two batched sampled passes, tests/test_sampled_aad_batch.py), keyed on the rig's structure
    sampled = validate(set_dotted(set_dotted(BASE, "compensator", {"kind": "aad"}), "rig.sampling.rate_hz", 500.0))
    assert batch_key(sampled) != batch_key(aad)


@pytest.mark.parametrize("model", ["lugre", "coulomb"])
def test_noc_policy_in_batch(model):
    """A vectorised NOC policy (order 3) drives the batch exactly like the single-run path."""
    cfgs = [_cfg(model, extra={"controller.kind": "noc", "controller.order": 3}, theta=th) for th in (0.1, 0.3)]
    refs = [run_experiment(c) for c in cfgs]
    runs, res = run_batch_metrics(cfgs, rtol=1e-9, atol=1e-11)
    for ref, run in zip(refs, runs):
        _compare(ref, run, tol=1e-6)


def test_numpy_engine_is_refused_with_one_line():
    cfg = _cfg("viscous")
    with pytest.raises(UserError, match="numpy.*removed"):
        run_batch([_problem(cfg)], engine="numpy")


def test_batch_provenance_is_the_method_actually_used():
    """The stored options name the adaptive Dormand–Prince engine and its real tolerances and step bound."""
    smooth = run_batch([_problem(_cfg("lugre"))], rtol=1e-8, atol=1e-10)
    hard = run_batch([_problem(_cfg("coulomb", extra={"simulation.max_step": 0.01}))], rtol=1e-7, atol=1e-9)
    o = smooth.sim_result(0).options
    rho = o.pop("stiffness_rho")  # batch.method auto's estimate (docs/solvers.md): the paper's LuGre is not stiff
    assert 0 < rho < 2000
    assert o == {"method": "dopri5(4)-numba", "rtol": 1e-8, "atol": 1e-10, "max_step": 0.1, "max_events": 20000,
                 "method_choice": f"auto: not stiff (rho = {rho:.3g} 1/s <= 2000)"}
    o = hard.sim_result(0).options
    assert o["method"] == "dopri5(4)-numba+stick/slip" and (o["rtol"], o["atol"], o["max_step"]) == (1e-7, 1e-9, 0.01)
    assert 0 < hard.sim_result(0).n_steps < 4.0 / 1e-4  # adaptive steps counted per row, not t/h of a fixed step
