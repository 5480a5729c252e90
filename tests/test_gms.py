"""The generalized Maxwell-slip model (fricctl/physics/models/gms.py): its Maxwell-slip presliding curve, its
non-local memory (wiping out), its steady sliding on the Stribeck curve, one stiff element as the Coulomb
spring-slip contact of the event engine, both engines on it, the shipped configs and the bad inputs.

Stated tolerances (each test says why): the virgin curve Σ k_i min(x, Δ_i) to 1e-9 N away from the break points
and RAMP·s(v) at them (the rounded corners); the force at a return point after an inner loop that re-saturates
the loaded elements to 1e-9 N, and within RAMP·s(v) after a small one; steady sliding to 1e-9 relative; one
element of stiffness k: the block's position within [0.5, 1.5]·F_c/k of the Coulomb one (its presliding
deflection), falling ×10 per decade of k.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import fricctl.physics.friction as fr
import fricctl.physics.models.registry as models
from fricctl.physics.models.gms import RAMP

V = 1e-3  # m/s: presliding speed, ≪ v_s (s(V) = F_s to 1e-4)


def _drive(p, knots, n_out=201):
    """Integrate the element states along x(t) piecewise linear through ``knots`` at speed V, from rest; the
    force F(x) on each leg and the states at each knot."""
    law = p.law
    z = np.zeros(law.n_states)
    X, F, Z = [], [], [z]
    for x0, x1 in zip(knots[:-1], knots[1:]):
        v = np.sign(x1 - x0) * V
        T = abs(x1 - x0) / V
        sol = solve_ivp(lambda t, y: law.rate(v, y, p), (0, T), z, method="DOP853", rtol=1e-11, atol=1e-15,
                        dense_output=True)
        assert sol.success
        tt = np.linspace(0, T, n_out)
        X.append(x0 + v * tt)
        F.append(law.force(v, sol.sol(tt).T, p))
        z = sol.y[:, -1]
        Z.append(z)
    return X, F, Z


def _gms(n=10, **kw):
    return fr.FrictionParams(model="gms", elements=n, F_v=0.0, **kw)


def test_the_model_object_has_one_state_per_element():
    for n in (1, 5, 20):
        law = _gms(n).law
        assert law.states == tuple(f"z_{i}" for i in range(1, n + 1)) and law.n_states == n
    p = fr.FrictionParams(model="gms", k=(10.0, 20.0, 30.0), alpha=(0.2, 0.3, 0.5), elements=3)
    assert p.law.elements_of(p) == ((10.0, 20.0, 30.0), (0.2, 0.3, 0.5))
    k, a = _gms(4).law.elements_of(_gms(4))
    assert k == (121.0 / 4,) * 4 and a == pytest.approx((0.1, 0.2, 0.3, 0.4)) and sum(a) == pytest.approx(1.0)


def test_the_virgin_curve_is_the_maxwell_slip_one():
    """Monotone loading from rest: F(x) = Σ k_i min(x, Δ_i), Δ_i = α_i s(v)/k_i (Lampaert et al. 2002); each
    corner rounded over 2·RAMP·Δ_i (the smooth transition), exact elsewhere."""
    p = _gms(5)
    k, a = map(np.asarray, p.law.elements_of(p))
    s = float(fr.stribeck_level(V, p))
    D = a * s / k
    X, F, _ = _drive(p, [0.0, 1.3 * D[-1]], n_out=601)
    x, F = X[0], F[0]
    want = (k * np.minimum(x[:, None], D)).sum(axis=1)
    near = np.any((x[:, None] > (1 - 2 * RAMP) * D) & (x[:, None] < (1 + RAMP) * D), axis=1)
    assert np.max(np.abs(F - want)[~near]) < 1e-9
    assert np.max(np.abs(F - want)) < RAMP * s
    assert F[-1] == pytest.approx(s, rel=1e-9)  # all elements slipping: Σ α_i s = s


def test_presliding_hysteresis_has_non_local_memory():
    """Major loop 0 → X → x_r → −X with an inner loop x_r → x_u → x_r: after the inner loop closes the force
    equals the force at the return point (wiping out), and the outer branch resumes as if there had been no
    inner loop. Exact (1e-9 N) when no element is inside its transition band (1 − RAMP < r < 1) at a reversal
    (checked: the smoothing is the one thing that could remember); within 1e-4 N (4e-6 N measured: an element
    re-saturating just before x_r still relaxing at C/s(v)) after a small inner loop."""
    p = _gms(10, C=100.0)
    k, a = map(np.asarray, p.law.elements_of(p))
    s = float(fr.stribeck_level(V, p))
    Xm, xr = 9.5e-3, 1.5e-3
    _, F_no, Z_no = _drive(p, [0.0, Xm, xr, -Xm])
    F_r = F_no[1][-1]
    _, F_big, Z_big = _drive(p, [0.0, Xm, xr, 9.2e-3, xr, -Xm])
    for z in Z_big[1:-1]:  # no element in its band at a reversal: saturated (r = 1) or clearly below
        r = k * np.abs(z) / (a * s)
        assert np.all((r > 1 - 1e-9) | (r < 1 - RAMP)), r
    assert F_big[3][-1] == pytest.approx(F_r, abs=1e-9)  # the return point remembered
    np.testing.assert_allclose(Z_big[4], Z_no[2], atol=1e-12)  # the state too: the inner loop is forgotten
    np.testing.assert_allclose(F_big[4], F_no[2], atol=1e-9)  # the outer branch resumes
    assert F_big[2][-1] - F_big[2][0] > 0.5  # the inner loop is a real one (a large force swing) ...
    assert abs(F_big[2][100] - F_big[3][100]) > 0.05  # ... with hysteresis (ascending ≠ descending at mid-x)
    _, F_small, Z_small = _drive(p, [0.0, Xm, xr, 4.5e-3, xr, -Xm])
    assert F_small[3][-1] == pytest.approx(F_r, abs=1e-4)
    np.testing.assert_allclose(Z_small[5], Z_no[3], atol=1e-12)  # the outer branch resumed by −X
    # the force at x = 4.5 mm depends on the path (0.27 N at the inner loop's top, 0.20 N on the major branch
    # coming down from X): a hysteresis, not a function of x
    x_dn = np.linspace(Xm, xr, 201)
    assert abs(np.interp(4.5e-3, x_dn[::-1], F_no[1][::-1]) - F_small[2][-1]) > 0.05


@pytest.mark.parametrize("v", [-0.3, -0.05, 0.02, 0.2])
def test_steady_sliding_is_on_the_stribeck_curve(v):
    """ż_i = 0 in sliding: every element at α_i s(v) sign(v), F = s(v) sign(v) + F_v v (the exponential map)."""
    p = fr.FrictionParams(model="gms", elements=6, F_v=3.0)
    law = p.law
    sol = solve_ivp(lambda t, y: law.rate(v, y, p), (0, 0.5 / abs(v) * 0.1 + 0.2), np.zeros(6), method="DOP853",
                    rtol=1e-11, atol=1e-15)
    expo = fr.FrictionParams(model="exponential", F_v=3.0)
    assert law.force(v, sol.y[:, -1], p) == pytest.approx(float(fr.friction_force(v, None, expo)), rel=1e-9)
    assert law.steady_model == "exponential"


def _block(fp):
    from fricctl.physics.plant import BlockParams
    from fricctl.sim.problem import Horizon, Plant, Problem
    from fricctl.sim.result import SolverOptions

    plant = Plant("block", BlockParams(mass=1.0, spring_k=2.0, spring_velocity=0.1), fp,
                  np.zeros(2 + fp.law.n_states))
    return Problem(plant=plant, controller=None, horizon=Horizon(6.0, 0.01),
                   solver=SolverOptions(method="DOP853", rtol=1e-9, atol=1e-12))


def test_one_stiff_element_is_the_coulomb_spring_slip_contact():
    """One element (α = 1), no Stribeck drop (F_s = F_c): a spring k that slips at F_c. A block pulled through a
    spring: the Coulomb contact of the event engine sticks until the spring reaches F_c, then slips; the GMS
    contact deflects by F_c/k first. The largest position difference is that deflection (×[0.5, 1.5])."""
    from fricctl.sim.scipy_engine import simulate

    ref = simulate(_block(fr.FrictionParams(model="coulomb", F_c=1.0, F_v=0.4)))
    assert ref.n_switches > 0
    errs = []
    for k in (1e3, 1e4):
        fp = fr.FrictionParams(model="gms", F_c=1.0, F_s=1.0, F_v=0.4, elements=1, k=(k,), alpha=(1.0,), C=1e3)
        sim = simulate(_block(fp))
        assert sim.status.value == "success" and sim.n_switches == 0 and sim.names == ("x", "v", "z_1")
        err = np.max(np.abs(sim.x[:, 0] - ref.x[:, 0]))
        assert 0.5 < err / (fp.F_c / k) < 1.5, (k, err)
        assert sim.x[-1, 2] == pytest.approx(fp.F_c / k, rel=1e-6)  # sliding: the element at its threshold
        errs.append(err)
    assert errs[0] / errs[1] > 5, errs


def test_the_batched_engine_runs_gms_on_the_cartpole_and_refuses_the_block_in_one_line():
    """Engines agree on the cart-pole (tests/test_batch.py, cases gms and gms-lists: 1e-6 in p and θ); the
    batched engine has no block plant for any model, so block sweeps run on scipy."""
    from fricctl.errors import NotBatchable
    from fricctl.sim.batch import check_batchable

    with pytest.raises(NotBatchable, match="block plant"):
        check_batchable(_block(_gms(3)))


def test_two_element_counts_do_not_share_a_batch():
    from fricctl.physics.plant import CartPoleParams
    from fricctl.sim.problem import Horizon, Plant, Problem, structure_key

    def prob(n):
        fp = _gms(n)
        return Problem(plant=Plant("cartpole", CartPoleParams(), fp, np.zeros(4 + n)), controller=None,
                       horizon=Horizon(1.0, 0.01))
    assert structure_key(prob(2)) != structure_key(prob(3))
    assert structure_key(prob(3)) == structure_key(prob(3))


def test_the_shipped_configs_run(tmp_path, cli):
    from fricctl.experiment.config import load_config

    cfg, _ = load_config("configs/gms.yaml")
    assert cfg.plant.friction.law.name == "gms" and cfg.plant.friction.law.n_states == 4
    r = cli("run", "configs/gms.yaml", "-o", tmp_path / "g.h5", "--set", "simulation.t_final=1")
    assert r.rc == 0, r.err
    r = cli("validate", "configs/sweeps/gms_elements.yaml")
    assert r.rc == 0, r.err


BLOCK = "plant:\n  kind: block\n  friction: {{model: gms, {}}}\ncontroller: {{kind: open_loop, signal: sine, amplitude: 0.3}}\n"


@pytest.mark.parametrize("field, expect", [
    ("elements: 0", "plant.friction.elements: 0 is outside the bound of the gms model: 1 ≤ elements ≤ 20"),
    ("elements: 1001", "plant.friction.elements: 1001 is outside the bound of the gms model: 1 ≤ elements ≤ 20"),
    ("elements: 2.5", "plant.friction.elements: 2.5 is not a whole number: 1 ≤ elements ≤ 20"),
    (f"k: [{', '.join(['1.0'] * 1001)}]", "plant.friction.k: 1001 entries: one per element, 1 ≤ elements ≤ 20"),
    ("k: [100, -5]", "plant.friction.k: entry 2 of 2: -5 N/m is outside the bound: k > 0 N/m"),
    ("alpha: [0.5, 0.6]", "plant.friction: the shares alpha sum to 1.1, not 1"),
    ("k: [1, 2, 3], alpha: [0.5, 0.5]", "plant.friction: k has 3 entries and alpha 2"),
    ("k: [1, 2, 3], elements: 2", "plant.friction: elements is 2 but the k/alpha lists have 3 entries"),
    ("C: 0", "plant.friction.C: 0 N/s is outside the bound: C > 0 N/s"),
])
def test_bad_gms_input_is_one_line_with_field_unit_and_bound(tmp_path, cli, field, expect):
    p = tmp_path / "c.yaml"
    p.write_text(BLOCK.format(field))
    r = cli("validate", p)
    assert r.rc == 2 and expect in r.err and r.err.count("\n") == 1 and "Traceback" not in r.err, r.err


def test_a_gms_field_on_another_model_is_named_as_gms_and_lists_set_the_count(tmp_path, cli):
    p = tmp_path / "c.yaml"
    p.write_text("plant:\n  friction: {model: lugre, k: [1, 2], C: 5}\n")
    r = cli("validate", p)
    assert "plant.friction.k: has no effect with friction model lugre (a field of gms)" in r.err, r.err
    assert "plant.friction.C: has no effect with friction model lugre (a field of gms)" in r.err, r.err
    from fricctl.experiment.config import validate

    cfg = validate({"plant": {"kind": "block", "friction": {"model": "gms", "k": [5.0, 6.0]}},
                    "controller": {"kind": "open_loop", "signal": "sine", "amplitude": 0.3}})
    assert cfg.plant.friction.elements == 2 and cfg.plant.friction.law.n_states == 2


def test_an_augmented_design_of_gms_is_refused_in_one_line(tmp_path, cli):
    p = tmp_path / "c.yaml"
    p.write_text("plant:\n  friction: {model: gms}\ncontroller:\n  kind: lqr\n  design: {model: augmented}\n")
    r = cli("validate", p)
    assert r.rc == 2 and "controller.design.model: an augmented design of the gms model is not available" in r.err
    assert r.err.count("\n") == 1, r.err


def test_the_registry_lists_gms_with_its_declarations():
    m = models.get("gms")
    assert models.get("maxwell_slip") is m and "gms" in models.with_state()
    assert {"elements", "k", "alpha", "C", "sigma0", "F_c", "F_s", "v_s", "F_v"} == set(m.field_names)


def _presliding_path():
    """A decaying sine displacement (loops of several amplitudes, the largest 4 mm), slow: |v| ≤ 2.5e-3 m/s."""
    t = np.linspace(0, 40, 8001)
    return t, 4e-3 * np.exp(-t / 25) * np.sin(2 * np.pi * t / 10)


def test_identification_fits_the_element_stiffnesses_of_a_presliding_record():
    """Play-operator columns at fixed break points, non-negative least squares: data made by the sharp
    Maxwell-slip elements give back the true k_i to 1e-8 relative; data made by the GMS model itself (the ODE,
    C = 1000 N/s, its 2 % transition band) within 3 %, and the shares α_i = k_i Δ_i / F_s to 0.01."""
    from fricctl.identify.maxwell import break_points, fit_stiffnesses, play, shares

    t, x = _presliding_path()
    D = break_points(x, 5)
    half = 0.5 * (x.max() - x.min())
    assert np.isinf(D[-1]) and 0.9 * half / 1.5 < D[-2] <= 0.9 * half  # a round spacing inside the largest stroke
    np.testing.assert_allclose(np.diff(D[:-1]), D[0])  # evenly spaced
    k_true = np.array([40.0, 25.0, 15.0, 20.0, 21.0])
    k, rms = fit_stiffnesses(x, play(x, D) @ k_true, D)
    np.testing.assert_allclose(k, k_true, rtol=1e-8)
    assert rms < 1e-12
    # the GMS model driven along x(t): thresholds α_i F_s = k_i Δ_i, the last element (Δ = ∞) the rest of F_s
    F_s = 0.844
    a_true = shares(k_true, D, F_s)
    p = fr.FrictionParams(model="gms", elements=5, k=tuple(k_true), alpha=tuple(a_true), F_s=F_s, F_c=0.431,
                          F_v=0.0, C=1000.0)
    law = p.law
    v = np.gradient(x, t)
    sol = solve_ivp(lambda tt, z: law.rate(np.interp(tt, t, v), z, p), (0, t[-1]), np.zeros(5), t_eval=t,
                    method="DOP853", rtol=1e-10, atol=1e-14, max_step=0.01)
    assert sol.success
    F = law.force(v, sol.y.T, p)
    k_fit, _ = fit_stiffnesses(x, F, D)
    np.testing.assert_allclose(k_fit, k_true, rtol=0.03)
    np.testing.assert_allclose(shares(k_fit, D, F_s), a_true, atol=0.01)


def test_identify_gms_on_a_presliding_record_alone_asks_for_the_staircase_in_one_line(tmp_path, cli):
    """fricctl identify --model gms fits the elements (tests/test_gms_identify.py); without the staircase it says
    what is missing."""
    r = cli("run", "configs/identify/presliding_sine.yaml", "--set", "plant.friction.model=gms", "-o", tmp_path / "r.h5")
    assert r.rc == 0, r.err
    r = cli("identify", tmp_path / "r.h5", "--model", "gms", "-o", tmp_path / "f.yaml")
    assert r.rc == 2 and "--model gms: no steady sliding plateaus" in r.err and r.err.count("\n") == 1, r.err
