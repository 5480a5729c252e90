r"""Nonlinear optimal control by Al'brekht's power-series solution of the HJB equation.

Problem
-------
For the system :math:`\dot x = f(x, u)`, :math:`f(0, 0) = 0`, and the cost

.. math:: J = \int_0^\infty x^T Q x + u^T R u \, dt,

the optimal value :math:`V(x)` and feedback :math:`u^*(x)` satisfy the Hamilton-Jacobi-Bellman
equation

.. math::

    0 = \min_u H(x, u), \qquad H(x, u) = V_x(x) f(x, u) + x^T Q x + u^T R u,

    0 = \partial H / \partial u = V_x f_u(x, u^*) + 2 u^{*T} R .

For an input-affine system :math:`f = a(x) + g(x) u` this gives
:math:`u^* = -\tfrac12 R^{-1} g(x)^T V_x^T`.

Power series (Al'brekht 1961, Lukes 1969, Garrard 1969/1977)
-----------------------------------------------------------
Write :math:`f(x,u) = Ax + Bu + f^{(2)} + f^{(3)} + \dots`,
:math:`V = x^T P x + V^{(3)} + V^{(4)} + \dots` and
:math:`u^* = Kx + u^{(2)} + u^{(3)} + \dots` (superscript = homogeneous degree).

* Degree 2 of HJB is the algebraic Riccati equation
  :math:`A^T P + P A - P B R^{-1} B^T P + Q = 0`, :math:`K = -R^{-1} B^T P`
  (sign convention ``u = K x``).
* For :math:`k = 2, \dots, N`: with the known lower-order truncations
  :math:`V^{[k]} = \sum_{j=2}^{k} V^{(j)}` and :math:`u^{[k-1]} = \sum_{j=1}^{k-1} u^{(j)}`,

  .. math::

      V^{(k+1)}_x (A + BK) x = -\Big[ V^{[k]}_x\, f\big(x, u^{[k-1]}(x)\big)
          + x^T Q x + u^{[k-1]T} R\, u^{[k-1]} \Big]_{k+1}

  where :math:`[\cdot]_{d}` is the homogeneous part of degree :math:`d`. The terms containing
  :math:`u^{(k)}` at degree :math:`k+1` are :math:`2x^T(PB + K^T R)u^{(k)} = 0` and cancel because
  :math:`K` is optimal, which is why :math:`u^{(k)}` is not needed. The linear map
  :math:`\mathcal L_d(W) = W_x (A+BK) x` on homogeneous polynomials of degree :math:`d` has the
  eigenvalues :math:`\sum_i \alpha_i \lambda_i` (:math:`|\alpha| = d`, :math:`\lambda_i` the
  closed-loop eigenvalues), so it is invertible when :math:`A+BK` is Hurwitz.
* Then, from the degree-:math:`k` part of :math:`\partial H/\partial u = 0`,

  .. math::

      u^{(k)} = -\tfrac12 R^{-1} \Big[ f_u\big(x, u^{[k-1]}(x)\big)^T\, V^{[k+1]T}_x \Big]_k ,

  which for an input-affine system is :math:`-\tfrac12 R^{-1}[g(x)^T V_x^T]_k`.

Order :math:`N` means :math:`u` up to degree :math:`N` and :math:`V` up to degree :math:`N+1`.
Systems that are not input-affine are supported by the same recursion (it is the Taylor series
of the stationarity condition, valid near the origin since :math:`R \succ 0`).

Numerics
--------
* Homogeneous polynomials live in the symmetric monomial basis (exponent tuples of total
  degree :math:`d`, graded lexicographic order), :math:`\binom{n+d-1}{d}` coefficients per degree,
  not the Kronecker space :math:`n^d`.
* The Taylor expansion of ``f`` is computed by evaluating the sympy expression tree over a
  numeric truncated-power-series algebra (add, multiply, compose with univariate series of
  exp, sin, cos, log, powers, tanh, erf, atan, ...): exact to float precision and fast.
* Each :math:`\mathcal L_d` is assembled as a sparse matrix on the monomial basis (at most
  :math:`n^2` entries per column). Small degrees are solved by a sparse LU
  (``scipy.sparse.linalg.splu``). Large ones (fill-in makes the LU nearly dense) use the
  complex Schur form :math:`A+BK = Z T Z^H`: in :math:`y = Z^H x` the operator is lower
  triangular in the sorted-multi-index order (diagonal :math:`\sum_i \alpha_i T_{ii}`), so
  it is solved by substitution; the basis change :math:`p(x) \mapsto p(Zy)` is applied as a
  product of elementary shears from an LU factorisation of Z, never as a dense matrix.

Modules: :mod:`~fricctl.design.noc.basis` (monomial basis), :mod:`~fricctl.design.noc.series`
(truncated power series, :func:`taylor_expand`), :mod:`~fricctl.design.noc.solvers` (the
:math:`\mathcal L_d` solves), :mod:`~fricctl.design.noc.policy` (:class:`NOCPolicy`) and
:mod:`~fricctl.design.noc.design` (:func:`design`).
"""

from fricctl.design.noc.design import design
from fricctl.design.noc.policy import DesignTiming, HomogeneousTerm, NOCPolicy
from fricctl.design.noc.series import taylor_expand

__all__ = ["design", "NOCPolicy", "HomogeneousTerm", "DesignTiming", "taylor_expand"]
