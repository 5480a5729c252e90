r"""Al'brekht's degree-by-degree solution of the HJB equation (the recursion of the package docstring).

:func:`design` checks its inputs, expands f, solves the Riccati equation for degree 2 and then,
for k = 2..N, the degree-(k+1) part of HJB for :math:`V^{(k+1)}` and the degree-k part of
stationarity for :math:`u^{(k)}`.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import sympy as sp

from fricctl.design.noc.basis import Basis
from fricctl.design.noc.policy import DesignTiming, HomogeneousTerm, NOCPolicy
from fricctl.design.noc.series import SeriesEvaluator
from fricctl.design.noc.solvers import AUTO_SPLU_MAX, SchurSolver, check_solver, solve_degree
from fricctl.errors import DesignError

__all__ = ["design"]


def _as_matrix(W, k: int, name: str) -> np.ndarray:
    W = np.atleast_2d(np.asarray(W, dtype=float))
    if W.shape == (1, 1) and k > 1:
        raise DesignError(f"{name} must be {k}x{k}, got a scalar")
    if W.shape != (k, k):
        raise DesignError(f"{name} must be {k}x{k}, got shape {W.shape}")
    if not np.all(np.isfinite(W)):
        raise DesignError(f"{name} has non-finite entries")
    if not np.allclose(W, W.T, rtol=1e-12, atol=1e-12 * (1 + np.abs(W).max())):
        raise DesignError(f"{name} must be symmetric")
    return 0.5 * (W + W.T)


def _check_stabilisable(A, B):
    n = A.shape[0]
    tol = 1e-9 * max(1.0, np.abs(A).max(), np.abs(B).max())
    for lam in np.linalg.eigvals(A):
        if lam.real >= -tol:
            M = np.hstack([A - lam * np.eye(n), B])
            if np.linalg.matrix_rank(M, tol=1e-8 * max(1.0, np.abs(M).max())) < n:
                raise DesignError(f"(A, B) is not stabilisable: mode {lam:.4g} is uncontrollable")


def design(
    f,
    states,
    inputs,
    Q,
    R,
    order: int,
    *,
    solver: str = "auto",
) -> NOCPolicy:
    r"""Al'brekht power-series nonlinear optimal controller.

    Solves the HJB equation of :math:`\dot x = f(x,u)`,
    :math:`J = \int_0^\infty x^TQx + u^TRu\,dt` degree by degree (see the module docstring):

    .. math::

        V^{(k+1)}_x (A+BK)x = -\big[V^{[k]}_x f(x, u^{[k-1]}) + x^TQx + u^{[k-1]T}Ru^{[k-1]}\big]_{k+1},

        u^{(k)} = -\tfrac12 R^{-1}\big[f_u(x, u^{[k-1]})^T V^{[k+1]T}_x\big]_k,

    for k = 2..N, starting from the LQR :math:`V^{(2)} = x^TPx`, :math:`u^{(1)} = Kx`,
    :math:`K = -R^{-1}B^TP`.

    Parameters
    ----------
    f : sequence of sympy expressions
        :math:`\dot x = f(x, u)`, analytic at the origin, with :math:`f(0, 0) = 0`.
    states, inputs : sequence of sympy symbols
        x (length n) and u (length m).
    Q : array_like (n, n)
        State weight, symmetric positive semi-definite.
    R : array_like (m, m)
        Input weight, symmetric positive definite.
    order : int
        N >= 1: u up to degree N, V up to degree N + 1. ``order=1`` is the LQR.
    solver : {"auto", "splu", "schur", "dense"}
        Solver of each degree's operator :math:`\mathcal L_d` on the monomial basis:
        ``"splu"`` sparse LU of the operator matrix; ``"schur"`` complex Schur form of
        :math:`A+BK`, in whose coordinates the operator is triangular (substitution, no
        fill-in); ``"auto"`` (default) uses splu for small degrees and schur above
        800 monomials per degree; ``"dense"`` a dense solve, kept for cross-checks.

    Returns
    -------
    NOCPolicy

    Raises
    ------
    DesignError
        f(0,0) != 0, (A,B) not stabilisable, Q not PSD, R not PD, order < 1, non-analytic f,
        or the Riccati equation has no stabilising solution.
    """
    t0 = time.perf_counter()
    f, states, inputs, Q, R, N = _checked(f, states, inputs, Q, R, order, solver)
    n, m = len(states), len(inputs)
    jb, F, A, B = _expansion(f, states, inputs, N)
    t_exp = time.perf_counter() - t0
    P, K, Acl, eig = _lqr(A, B, Q, R)
    xb = Basis(n, N + 1)
    fx_parts = _input_parts(F, jb, xb, n, m)

    # ---- recursion ---------------------------------------------------------------------------
    V = _quadratic_form(xb, P)  # V^(2) = x^T P x
    U = xb.zeros(m)
    U[:, xb.block(1)] = K  # u^(1) = K x
    Rinv = np.linalg.inv(R)
    xQx = _quadratic_form(xb, Q)
    schur = None
    solve_info: dict = {}
    for k in range(2, N + 1):
        upow = _UPowers(xb, U, m)  # u-powers of the current truncation u^[k-1]
        H = _hjb_residual(xb, V, U, R, xQx, fx_parts, upow, k, n, m)
        slk = xb.block(k + 1)
        if solver in ("schur", "auto") and schur is None and (
            solver == "schur" or slk.stop - slk.start > AUTO_SPLU_MAX
        ):
            schur = SchurSolver(xb, Acl)
        V[slk] = solve_degree(xb, Acl, k + 1, -H[slk], solver, schur, solve_info)
        slu = xb.block(k)
        U[:, slu] = -0.5 * Rinv @ _stationarity(xb, V, fx_parts, upow, k, n, m)[:, slu]
    t_total = time.perf_counter() - t0

    u_terms = {
        d: HomogeneousTerm(d, xb.exps[xb.block(d)].copy(), U[:, xb.block(d)].T.copy())
        for d in range(1, N + 1)
    }
    V_terms = {
        d: HomogeneousTerm(d, xb.exps[xb.block(d)].copy(), V[xb.block(d)].copy())
        for d in range(2, N + 2)
    }
    return NOCPolicy(
        order=N, A=A, B=B, Q=Q, R=R, P=P, K=K,
        u_terms=u_terms, V_terms=V_terms,
        design_time=DesignTiming(t_exp, t_total - t_exp, t_total),
        closed_loop_eigenvalues=eig,
        solve_info=solve_info,
        states=states, inputs=inputs, f=f,
    )


def _checked(f, states, inputs, Q, R, order, solver):
    """The inputs of :func:`design` as tuples and symmetric matrices; DesignError on any that is wrong."""
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise DesignError(f"order must be an integer >= 1, got {order!r}")
    N = int(order)
    check_solver(solver)
    states = tuple(np.atleast_1d(np.asarray(states, dtype=object)).ravel())
    inputs = tuple(np.atleast_1d(np.asarray(inputs, dtype=object)).ravel())
    if isinstance(f, sp.MatrixBase):
        f = list(f)
    elif isinstance(f, sp.Basic):
        f = [f]
    f = tuple(sp.sympify(e) for e in f)
    n, m = len(states), len(inputs)
    if n == 0 or m == 0:
        raise DesignError("need at least one state and one input")
    if len(f) != n:
        raise DesignError(f"f has {len(f)} components but there are {n} states")
    if len(set(states + inputs)) != n + m or not all(isinstance(s, sp.Symbol) for s in states + inputs):
        raise DesignError("states and inputs must be distinct sympy symbols")
    Q = _as_matrix(Q, n, "Q")
    R = _as_matrix(R, m, "R")
    if np.linalg.eigvalsh(Q).min() < -1e-12 * max(1.0, np.abs(Q).max()):
        raise DesignError("Q must be positive semi-definite")
    if np.linalg.eigvalsh(R).min() <= 1e-14 * max(1.0, np.abs(R).max()):
        raise DesignError("R must be positive definite")
    return f, states, inputs, Q, R, N


def _expansion(f, states, inputs, N):
    """Taylor expansion of f in (x, u) up to degree N: the joint basis, the coefficients F (n, M_j) and the
    linearisation A, B; DesignError unless f(0, 0) = 0."""
    n = len(states)
    jb = Basis(n + len(inputs), N)
    ev = SeriesEvaluator(jb, states + inputs)
    F = np.array([ev(e) for e in f])  # (n, Mj)
    scale = max(1.0, np.abs(F[:, jb.block(1)]).max())
    if np.abs(F[:, 0]).max() > 1e-10 * scale:
        i = int(np.abs(F[:, 0]).argmax())
        raise DesignError(
            f"f(0, 0) must be 0 (the origin an equilibrium), but f[{i}](0, 0) = {F[i, 0]:.6g}"
        )
    lin = F[:, jb.block(1)]
    return jb, F, lin[:, :n].copy(), lin[:, n:].copy()


def _lqr(A, B, Q, R):
    """Degree 2: P of the Riccati equation, K = −R⁻¹BᵀP, A + BK and its eigenvalues (DesignError unless Hurwitz)."""
    _check_stabilisable(A, B)
    try:
        P = sla.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"Riccati equation has no stabilising solution: {exc}") from None
    P = 0.5 * (P + P.T)
    K = -np.linalg.solve(R, B.T @ P)
    Acl = A + B @ K
    eig = np.linalg.eigvals(Acl)
    if eig.real.max() >= 0:
        raise DesignError(
            "LQR closed loop is not Hurwitz (is (A, Q^1/2) detectable?): "
            f"max Re(eig) = {eig.real.max():.3g}"
        )
    return P, K, Acl, eig


def _input_parts(F, jb, xb, n, m) -> dict:
    """The expansion split by input multi-index: f_i = Σ_β c_{i,β}(x) u^β, as {β: c (n, M_x)}."""
    je = jb.exps
    xidx = xb.index_of_keys(je[:, :n] @ xb.weights)
    fx_parts: dict[tuple, np.ndarray] = {}
    for beta in {tuple(r) for r in je[:, n:]}:
        sel = np.flatnonzero(np.all(je[:, n:] == beta, axis=1))
        c = np.zeros((n, xb.M))
        c[:, xidx[sel]] = F[:, sel]
        if np.any(c != 0):
            fx_parts[beta] = c
    fx_parts.setdefault((0,) * m, np.zeros((n, xb.M)))
    return fx_parts


def _quadratic_form(xb, W) -> np.ndarray:
    """xᵀWx in monomials: the coefficient of x_i x_j is W_ii (i = j) or 2 W_ij."""
    out = xb.zeros()
    sl2 = xb.block(2)
    for r, e in enumerate(xb.exps[sl2]):
        nz = np.flatnonzero(e)
        out[sl2.start + r] = W[nz[0], nz[0]] if len(nz) == 1 else 2 * W[nz[0], nz[1]]
    return out


class _UPowers:
    """u^β of the current truncation u^[k−1], products built once and kept (u^0 = 1)."""

    def __init__(self, xb, U, m):
        self.xb, self.U = xb, U
        self.cache = {(0,) * m: xb.const(1.0)}

    def __call__(self, beta, hi):
        if beta not in self.cache:
            j = next(i for i, bj in enumerate(beta) if bj > 0)
            prev = tuple(bj - (i == j) for i, bj in enumerate(beta))
            self.cache[beta] = self.xb.mul(self(prev, hi), self.U[j], 0, hi)
        return self.cache[beta]


def _hjb_residual(xb, V, U, R, xQx, fx_parts, upow, k, n, m):
    """H = V^[k]_x f(x, u^[k−1]) + xᵀQx + u^[k−1]ᵀ R u^[k−1] at degree k + 1 (whose negative V^(k+1) must cancel)."""
    # closed-loop field F(x) = f(x, u^[k-1](x)) up to degree k
    Fcl = xb.zeros(n)
    for beta, c in fx_parts.items():
        if sum(beta) > k:
            continue
        ub = upow(beta, k)
        for i in range(n):
            Fcl[i] += xb.mul(c[i], ub, 0, k) if sum(beta) else c[i] * (xb.deg <= k)
    gradV = [xb.diff(V, i) for i in range(n)]
    H = xQx.copy()
    for i in range(n):
        H += xb.mul(gradV[i], Fcl[i], k + 1, k + 1)
    for a in range(m):
        for c_ in range(m):
            if R[a, c_] != 0:
                H += R[a, c_] * xb.mul(U[a], U[c_], k + 1, k + 1)
    return H


def _stationarity(xb, V, fx_parts, upow, k, n, m):
    """s = [f_u(x, u^[k−1])ᵀ V^[k+1]ᵀ_x] (m, M), whose degree-k part gives u^(k) = −½ R⁻¹ s_k."""
    gradV = [xb.diff(V, i) for i in range(n)]
    s = np.zeros((m, xb.M))
    for beta, c in fx_parts.items():
        if sum(beta) == 0 or sum(beta) > k:
            continue
        for j in range(m):
            if beta[j] == 0:
                continue
            prev = tuple(bj - (i == j) for i, bj in enumerate(beta))
            ub = beta[j] * upow(prev, k)
            for i in range(n):
                cu = xb.mul(c[i], ub, 0, k - 1)
                s[j] += xb.mul(cu, gradV[i], k, k)
    return s
