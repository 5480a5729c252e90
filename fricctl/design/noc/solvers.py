r"""Solves of the degree-d Lyapunov operator :math:`\mathcal L_d(W) = W_x A_{cl} x`.

:math:`\mathcal L_d` acts on homogeneous polynomials of degree d; its eigenvalues are
:math:`\sum_i \alpha_i \lambda_i` (:math:`|\alpha| = d`, :math:`\lambda_i` the eigenvalues of
:math:`A_{cl}`), so it is invertible when :math:`A_{cl}` is Hurwitz. Small degrees: sparse LU of its
matrix on the monomial basis. Large ones: the complex Schur form :math:`A_{cl} = Z T Z^H`, in whose
coordinates the operator is triangular (substitution, no fill-in).
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from fricctl.design.noc.basis import Basis
from fricctl.errors import DesignError

__all__ = ["lyapunov_operator", "LinearSubstitution", "SchurSolver", "solve_degree", "AUTO_SPLU_MAX", "SOLVERS",
           "check_solver"]


def lyapunov_operator(basis: Basis, Acl: np.ndarray, d: int) -> sps.csc_matrix:
    r"""Sparse matrix of :math:`W \mapsto W_x A_{cl} x` on the degree-``d`` monomial block.

    Column of :math:`x^\alpha`: :math:`\sum_{i,j} \alpha_i (A_{cl})_{ij} x^{\alpha - e_i + e_j}`.
    """
    sl = basis.block(d)
    E = basis.exps[sl]
    keys = basis.keys[sl]
    Nd = E.shape[0]
    col, i, j = np.nonzero((E[:, :, None] > 0) & (Acl[None, :, :] != 0))
    vals = E[col, i] * Acl[i, j]
    rows = basis.index_of_keys(keys[col] - basis.weights[i] + basis.weights[j]) - sl.start
    return sps.csc_matrix((vals, (rows, col)), shape=(Nd, Nd))


class LinearSubstitution:
    r"""The map :math:`p(x) \mapsto p(My)` on the monomial basis, degree by degree.

    :math:`M = P L D \tilde U` (LU with partial pivoting, :math:`\tilde U` unit upper). A
    permutation and a diagonal scaling are re-indexings; :math:`L` and :math:`\tilde U` are
    products of elementary factors :math:`G = I + g e_j^T`, and
    :math:`p(z + z_j g) = \sum_k z_j^k (g \cdot \nabla)^k p / k!` costs :math:`O(d\,n\,N)`.
    The whole substitution is :math:`O(n^2 d N)` for N monomials: no dense N x N matrix.
    """

    def __init__(self, basis: Basis, M: np.ndarray):
        self.b = basis
        n = M.shape[0]
        P, L, U = sla.lu(M)
        perm = P.argmax(axis=1)  # (P z)_i = z_perm[i]
        self.perm_idx = basis.index_of_keys(basis.exps @ basis.weights[perm])
        dvec = np.diag(U).copy()
        Ut = U / dvec[:, None]
        self.lower = [(j, L[:, j] * (np.arange(n) > j)) for j in range(n - 1)]
        self.scale = np.prod(dvec[None, :] ** basis.exps, axis=1)
        self.upper = [(j, Ut[:, j] * (np.arange(n) < j)) for j in range(n - 1, 0, -1)]

    def _shear(self, p, j, g):
        b = self.b
        terms = [p]
        T = p
        for k in range(1, b.D + 1):
            nz = np.flatnonzero(g)
            acc = np.zeros_like(p)
            for i in nz:
                src, dst, fac = b.grad_map(i)
                acc[dst] += g[i] * fac * T[src]
            T = acc / k
            if not np.any(T):
                break
            terms.append(T)
        src, dst = b.mulvar_map(j)
        q = terms[-1]
        for T in terms[-2::-1]:
            nq = np.zeros_like(p)
            nq[dst] = q[src]
            q = nq + T
        return q

    def __call__(self, p: np.ndarray) -> np.ndarray:
        q = np.zeros(self.b.M, dtype=complex)
        q[self.perm_idx] = p  # p(Pz)
        for j, g in self.lower:
            q = self._shear(q, j, g)
        q = q * self.scale
        for j, g in self.upper:
            q = self._shear(q, j, g)
        return q


class SchurSolver:
    r"""Solve :math:`W_x A_{cl} x = r` with :math:`A_{cl} = Z T Z^H` (complex Schur).

    In :math:`y = Z^H x` the equation is :math:`\tilde W_y T y = \tilde r(y)` with
    :math:`\tilde r(y) = r(Zy)`; since T is upper triangular the operator maps
    :math:`y^\alpha` to itself (eigenvalue :math:`\sum_i \alpha_i T_{ii}`) and to monomials
    with exponent moved to a later variable, which are later in the sorted-multi-index
    order: the matrix is lower triangular and solved by substitution.
    """

    def __init__(self, basis: Basis, Acl: np.ndarray):
        self.b = basis
        T, Z = sla.schur(Acl.astype(complex), output="complex")
        self.T = T
        self.to_y = LinearSubstitution(basis, Z)  # r(x) -> r(Zy)
        self.to_x = LinearSubstitution(basis, Z.conj().T)  # W~(y) -> W~(Z^H x)

    def solve(self, d: int, rhs: np.ndarray) -> np.ndarray:
        b = self.b
        sl = b.block(d)
        full = np.zeros(b.M, dtype=complex)
        full[sl] = rhs
        ry = self.to_y(full)[sl]
        Lt = lyapunov_operator(b, self.T, d).tocsr()
        wy = spla.spsolve_triangular(Lt, ry, lower=True)
        full[:] = 0
        full[sl] = wy
        w = self.to_x(full)[sl]
        return w.real


AUTO_SPLU_MAX = 800  # monomials per degree below which sparse LU is used by "auto"
SOLVERS = ("auto", "splu", "schur", "dense")


def check_solver(solver) -> None:
    """Raise DesignError unless ``solver`` names one of :data:`SOLVERS`."""
    if solver not in SOLVERS:
        raise DesignError(f"unknown solver {solver!r} (use 'auto', 'splu', 'schur' or 'dense')")


def solve_degree(basis: Basis, Acl: np.ndarray, d: int, rhs: np.ndarray, solver,
                 schur: "SchurSolver | None" = None, info: dict | None = None) -> np.ndarray:
    r"""Solve :math:`\mathcal L_d(w) = rhs`; the residual is checked on the sparse operator
    and up to two steps of iterative refinement are taken if it is above 1e-12 (relative)."""
    check_solver(solver)
    if solver == "auto":
        solver = "splu" if rhs.size <= AUTO_SPLU_MAX else "schur"
    L = lyapunov_operator(basis, Acl, d)
    if solver == "splu":
        solve = spla.splu(L).solve
    elif solver == "schur":
        S = schur or SchurSolver(basis, Acl)
        solve = lambda r: S.solve(d, r)  # noqa: E731
    else:  # "dense"
        solve = functools.partial(np.linalg.solve, L.toarray())
    w = solve(rhs)
    scale = max(np.abs(rhs).max(), 1e-300)
    res = np.abs(L @ w - rhs).max() / scale
    for _ in range(2):
        if res <= 1e-12:
            break
        w2 = w - solve(L @ w - rhs)
        res2 = np.abs(L @ w2 - rhs).max() / scale
        if res2 >= res:
            break
        w, res = w2, res2
    if info is not None:
        info[d] = (solver, float(res))
    return w
