"""The Dahl model (fricctl/physics/models/dahl.py): its closed-form presliding curve, its convergence to the
Coulomb model as σ0 → ∞ (the slope of the error), LuGre's special case, and the engines' handling."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import fricctl.physics.friction as fr
import fricctl.physics.models.registry as models

DAHL = models.get("dahl")


def _along(x_amp: float, omega: float, p, t_end: float):
    """Integrate ż of the model object along the prescribed motion x = A sin(ωt), with the quadrature
    E' = |F_Dahl − F_Coulomb| |v| (the error integrated over the sliding distance), split at the reversals."""
    coulomb = fr.FrictionParams(model="coulomb", F_c=p.F_c, F_v=p.F_v)

    def rhs(t, y):
        v = x_amp * omega * np.cos(omega * t)
        dF = DAHL.force(v, y[0], p) - float(fr.friction_force(v, None, coulomb))
        return [DAHL.rate(v, y[0], p), abs(dF) * abs(v)]

    cuts = [t for t in (np.pi / 2 / omega, 3 * np.pi / 2 / omega) if t < t_end] + [t_end]
    y, t0 = np.zeros(2), 0.0
    for t1 in cuts:
        sol = solve_ivp(rhs, (t0, t1), y, method="Radau", rtol=1e-10, atol=[1e-16, 1e-14])
        assert sol.success
        y, t0 = sol.y[:, -1], t1
    return y


def test_monotone_loading_from_rest_follows_the_closed_form():
    """α = 1 from rest: F_D(x) = F_c (1 − e^{−σ0 x / F_c}) (DESIGN §13), here at x = 2 F_c/σ0 and 5 F_c/σ0."""
    p = fr.FrictionParams(model="dahl", F_c=0.431, sigma0=121.0, F_v=0.0)
    v = 0.02
    for k in (2.0, 5.0):
        x = k * p.F_c / p.sigma0
        sol = solve_ivp(lambda t, z: [DAHL.rate(v, z[0], p)], (0, x / v), [0.0], rtol=1e-12, atol=1e-16)
        F = DAHL.force(v, sol.y[0, -1], p)
        assert F == pytest.approx(p.F_c * (1 - np.exp(-k)), rel=1e-8)


def test_the_force_tends_to_coulombs_as_the_stiffness_grows_with_slope_minus_one():
    """Over one cycle x = A sin(ωt) from rest, ∫|F_Dahl − F_Coulomb| |dx| = F_c²/σ0 (first loading) + 2·2F_c²/σ0
    (two reversals from −F_c to F_c) = 5 F_c²/σ0 when A ≫ F_c/σ0: error ∝ σ0^-1, a log-log slope of −1."""
    sig = np.array([1e2, 1e3, 1e4, 1e5])
    errs = []
    for s0 in sig:
        p = fr.FrictionParams(model="dahl", F_c=0.431, sigma0=float(s0), F_v=3.0)
        errs.append(_along(0.05, 2 * np.pi, p, 1.0)[1])
    errs = np.array(errs)
    slope = np.polyfit(np.log(sig), np.log(errs), 1)[0]
    assert slope == pytest.approx(-1.0, abs=0.01), (slope, errs)
    np.testing.assert_allclose(errs * sig / (5 * 0.431**2), 1.0, rtol=1e-3)


def test_dahl_is_lugre_without_stribeck_drop_and_bristle_damping():
    """LuGre with F_s = F_c (g = F_c/σ0) and σ1 = 0 is Dahl with α = 1 (DESIGN §13): same force and ż."""
    lugre = fr.FrictionParams(model="lugre", F_c=0.5, F_s=0.5, sigma0=300.0, sigma1=0.0, F_v=1.0)
    dahl = fr.FrictionParams(model="dahl", F_c=0.5, sigma0=300.0, F_v=1.0)
    V, Z = np.meshgrid(np.linspace(-0.3, 0.3, 13), np.linspace(-2e-3, 2e-3, 7))
    np.testing.assert_allclose(fr.friction_rate(V, Z, dahl), fr.friction_rate(V, Z, lugre), rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(fr.friction_force(V, Z, dahl), fr.friction_force(V, Z, lugre), rtol=1e-13, atol=1e-15)


def _block(model: str, sigma0: float = 121.0):
    from fricctl.physics.plant import BlockParams
    from fricctl.sim.problem import Horizon, Plant, Problem
    from fricctl.sim.result import SolverOptions

    fp = fr.FrictionParams(model=model, F_c=1.0, F_v=0.4, sigma0=sigma0)
    plant = Plant("block", BlockParams(mass=1.0, spring_k=2.0, spring_velocity=0.1), fp,
                  np.zeros(2 + fp.law.n_states))
    return Problem(plant=plant, controller=None, horizon=Horizon(6.0, 0.01),
                   solver=SolverOptions(method="LSODA" if fp.law.stiff else "DOP853", rtol=1e-9, atol=1e-12))


def test_on_the_scipy_engine_a_stiff_dahl_contact_moves_as_the_coulomb_stick_slip_one():
    """A block pulled through a spring: the Coulomb contact sticks until the spring reaches F_c, then slips
    (event engine); the Dahl contact creeps in presliding instead. As σ0 grows its motion approaches the
    Coulomb one: the largest position difference falls by more than 3× per decade of σ0 (about 5× here)."""
    from fricctl.sim.scipy_engine import simulate

    ref = simulate(_block("coulomb"))
    assert ref.n_switches > 0
    errs = []
    for s0 in (1e3, 1e4, 1e5):
        sim = simulate(_block("dahl", s0))
        assert sim.status.value == "success" and sim.n_switches == 0  # smooth: no stick/slip events
        assert sim.names[-1] == "z"
        errs.append(np.max(np.abs(sim.x[:, 0] - ref.x[:, 0])))
    assert errs[0] / errs[1] > 3 and errs[1] / errs[2] > 3, errs
    assert errs[-1] < 5e-4, errs


def test_a_model_declared_not_batchable_is_refused_in_one_line(monkeypatch):
    """``batchable = False`` (a model the batched engine is not checked against yet): check_batchable and
    batch_key refuse it in one line, and sweeps run its points on the scipy engine."""
    from fricctl.errors import NotBatchable
    from fricctl.experiment.batching import batch_key
    from fricctl.experiment.config import load_config
    from fricctl.sim.batch import check_batchable

    monkeypatch.setattr(type(DAHL), "batchable", False)

    from fricctl.physics.plant import CartPoleParams
    from fricctl.sim.problem import Horizon, Plant, Problem

    cartpole = Plant("cartpole", CartPoleParams(), fr.FrictionParams(model="dahl"), np.zeros(5))
    with pytest.raises(NotBatchable) as e:
        check_batchable(Problem(plant=cartpole, controller=None, horizon=Horizon(1.0, 0.01)))
    assert "friction model dahl" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(NotBatchable, match="friction model dahl"):
        batch_key(load_config("configs/dahl.yaml")[0])


def test_the_shipped_dahl_config_runs(tmp_path, cli):
    from fricctl.experiment.config import load_config

    cfg, _ = load_config("configs/dahl.yaml")
    assert cfg.plant.friction.law is DAHL
    r = cli("run", "configs/dahl.yaml", "-o", tmp_path / "d.h5", "--set", "simulation.t_final=2")
    assert r.rc == 0, r.err


@pytest.mark.parametrize("text, expect", [
    ("plant:\n  friction: {model: dahl, F_c: 0}\n", "plant.friction.F_c: 0 N is outside the bound of the dahl model"),
    ("plant:\n  friction: {model: dahl, sigma0: -1}\n", "plant.friction.sigma0: -1 N/m is outside the bound"),
])
def test_dahl_bounds(tmp_path, cli, text, expect):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    r = cli("validate", p)
    assert r.rc == 2 and expect in r.err and r.err.count("\n") == 1, r.err


def test_a_lugre_field_on_a_dahl_plant_is_named_as_lugres(tmp_path, cli):
    p = tmp_path / "c.yaml"
    p.write_text("plant:\n  friction: {model: dahl, sigma1: 3}\n")
    r = cli("validate", p)
    assert "plant.friction.sigma1: has no effect with friction model dahl (a field of lugre)" in r.err, r.err
