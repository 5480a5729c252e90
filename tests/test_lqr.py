"""LQR: Riccati solution against an independent computation (Hamiltonian invariant subspace)."""

import numpy as np
import pytest
import scipy.linalg

import fricctl.physics.friction as fr
from fricctl.design.lqr import lqr
from fricctl.design.models import cartpole_design_model, example_lugre_augmented
from fricctl.errors import DesignError
from fricctl.physics.plant import CartPoleParams


def hamiltonian_care(A, B, Q, R):
    """P from the stable invariant subspace of H = [[A, −BR⁻¹Bᵀ], [−Q, −Aᵀ]] (MacFarlane–Potter)."""
    n = A.shape[0]
    G = B @ np.linalg.solve(R, B.T)
    H = np.block([[A, -G], [-Q, -A.T]])
    w, V = np.linalg.eig(H)
    Vs = V[:, w.real < 0]
    assert Vs.shape[1] == n
    X1, X2 = Vs[:n], Vs[n:]
    P = np.real(X2 @ np.linalg.inv(X1))
    return (P + P.T) / 2


@pytest.mark.parametrize("kind,friction,sm", [
    ("nominal", "none", fr.Smoothing()),
    ("viscous", "lugre", fr.Smoothing()),
    ("augmented", "coulomb", fr.Smoothing(sign="sigmoid", a=20.0)),
])
def test_lqr_equals_hamiltonian_method(kind, friction, sm):
    dm = cartpole_design_model(CartPoleParams(), fr.FrictionParams(model=friction), kind, sm)
    A, B = dm.linearize()
    Q, R = np.diag([10.0, 100.0, 1.0, 1.0]), np.array([[1.0]])
    K, P, E = lqr(A, B, Q, R)
    P2 = hamiltonian_care(A, B, Q, R)
    np.testing.assert_allclose(P, P2, rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(K, -np.linalg.solve(R, B.T @ P2), rtol=1e-7)
    # Riccati residual and closed-loop stability
    res = A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T) @ P + Q
    assert np.abs(res).max() < 1e-8 * np.abs(P).max()
    assert np.all(np.linalg.eigvals(A + B @ K).real < 0)
    np.testing.assert_allclose(np.sort_complex(E), np.sort_complex(np.linalg.eigvals(A + B @ K)))


def test_lqr_scalar_closed_form():
    """ẋ = ax + bu, cost qx² + ru²: P = r(a + sqrt(a² + b²q/r))/b², K = −bP/r."""
    a, b, q, r = 1.3, 0.7, 2.0, 0.5
    K, P, E = lqr([[a]], [[b]], [[q]], [[r]])
    Pe = r * (a + np.sqrt(a**2 + b**2 * q / r)) / b**2
    assert P[0, 0] == pytest.approx(Pe, rel=1e-12)
    assert K[0, 0] == pytest.approx(-b * Pe / r, rel=1e-12)


def test_lugre_augmented_lqr_exists_and_stabilises():
    dm = example_lugre_augmented(eps=1e-4)
    A, B = dm.linearize()
    K, P, E = lqr(A, B, np.diag([10.0, 100.0, 1.0, 1.0, 0.0]), [[1.0]])
    assert np.all(E.real < 0)


def test_lqr_rejects_bad_weights():
    A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])
    with pytest.raises(DesignError, match="positive semidefinite"):
        lqr(A, B, np.diag([1.0, -1.0]), [[1.0]])
    with pytest.raises(DesignError, match="positive definite"):
        lqr(A, B, np.eye(2), [[0.0]])
    with pytest.raises(DesignError):  # uncontrollable unstable mode
        lqr(np.diag([1.0, 2.0]), np.array([[1.0], [0.0]]), np.eye(2), [[1.0]])
