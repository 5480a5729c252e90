"""Tests of the Al'brekht power-series nonlinear optimal controller (fricctl.design.noc)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.linalg as sla
import sympy as sp
from scipy.integrate import solve_ivp

import fricctl.design.noc as noc
from fricctl.design.noc import design

x, u = sp.symbols("x u", real=True)
x1, x2 = sp.symbols("x1 x2", real=True)


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------


def _coeff_of(term: noc.HomogeneousTerm, exps) -> np.ndarray:
    rows = np.flatnonzero(np.all(term.exponents == np.asarray(exps), axis=1))
    assert rows.size == 1
    return term.coeffs[rows[0]]


def _series_coeffs(expr, syms, degree):
    """Taylor coefficients {exponent tuple: value} of expr up to total degree."""
    t = sp.Symbol("t")
    e = expr.subs({s: t * s for s in syms}, simultaneous=True)
    ser = sp.expand(sp.series(e, t, 0, degree + 1).removeO().subs(t, 1))
    poly = sp.Poly(ser, *syms)
    return {m: float(c) for m, c in zip(poly.monoms(), poly.coeffs())}


def _cartpole(M=0.57, m=0.23, l=0.3302, J=None, g=9.81, Fv=0.0):
    """4-state cart-pole of docs/physics.md § Plant (state p, θ, v, ω), friction F = Fv v."""
    J = m * 0.6413**2 / 12 if J is None else J
    p, th, v, om, uu = sp.symbols("p theta v omega u", real=True)
    D = (M + m) * (J + m * l**2) - (m * l * sp.cos(th)) ** 2
    a = uu - Fv * v + m * l * om**2 * sp.sin(th)
    b = m * g * l * sp.sin(th)
    pdd = ((J + m * l**2) * a - m * l * sp.cos(th) * b) / D
    thdd = ((M + m) * b - m * l * sp.cos(th) * a) / D
    return [v, om, pdd, thdd], [p, th, v, om], [uu]


def _lugre_cartpole(eps=1e-4):
    """5-state cart-pole with the smoothed LuGre bristle state z (docs/physics.md § Friction, Table 1)."""
    f, xs, us = _cartpole()
    p, th, v, om = xs
    z = sp.Symbol("z", real=True)
    gv = (0.431 + (0.844 - 0.431) * sp.exp(-((v / 0.105) ** 2))) / 121.0
    zdot = v - sp.sqrt(v**2 + eps) * z / gv
    F = 121.0 * z + 70.0 * zdot + 3.0 * v
    # frictionless cart-pole with u -> u - F
    f = [fi.subs(us[0], us[0] - F) for fi in f] + [zdot]
    return f, [p, th, v, om, z], us


def _pendulum(extra=0):
    """Torque-actuated inverted pendulum θ̈ = sin θ − 0.2 ω + cos θ · u (+ extra)."""
    th, om, uu = sp.symbols("theta omega u", real=True)
    return [om, sp.sin(th) - 0.2 * om + sp.cos(th) * uu + extra * (th, om)[0] ** 2], [th, om], [uu]


# ---------------------------------------------------------------------------------------------
# exact solutions
# ---------------------------------------------------------------------------------------------


SCALAR_CASES = [
    (x - x**3, sp.Integer(1), 1.0, 1.0),
    (sp.sin(x), 1 + x**2 / 2, 2.0, 0.5),
    (x + x**2, 1 + x / 2, 1.0, 3.0),  # not odd: even terms present
    (-x + sp.tanh(x) ** 3, sp.exp(x / 3), 1.5, 1.0),
]


@pytest.mark.parametrize("fx, gx, q, r", SCALAR_CASES)
def test_scalar_matches_exact_series(fx, gx, q, r):
    # HJB: V' f - V'^2 g^2/(4r) + q x^2 = 0; stabilising root (closed loop f + g u = -x sqrt(.)):
    # V' = 2r (f + x sqrt((f/x)^2 + g^2 q / r)) / g^2,  u = -g V' / (2r)
    N = 8
    h = sp.cancel(fx / x) if (fx / x).is_rational_function(x) else fx / x
    Vp = 2 * r * (fx + x * sp.sqrt(h**2 + gx**2 * q / r)) / gx**2
    ucl = sp.series(fx + gx * (-gx * Vp / (2 * r)), x, 0, 3).removeO()
    assert float(ucl.coeff(x, 1)) < 0  # the branch chosen is the stabilising one
    Vser = sp.integrate(sp.series(Vp, x, 0, N + 1).removeO(), x)
    user = sp.series(-gx * Vp / (2 * r), x, 0, N + 1).removeO()
    pol = design([fx + gx * u], [x], [u], q, r, N)
    for d in range(2, N + 2):
        exact = float(Vser.coeff(x, d))
        assert abs(pol.V_terms[d].coeffs[0] - exact) <= 1e-8 * max(1.0, abs(exact)), d
    for d in range(1, N + 1):
        exact = float(user.coeff(x, d))
        assert abs(pol.u_terms[d].coeffs[0, 0] - exact) <= 1e-8 * max(1.0, abs(exact)), d


def test_doyle_primbs_converse_hjb():
    # Converse construction: V = x1^2/2 + x2^2, g = (0, cos 2x1 + 2), u* = -(cos 2x1 + 2) x2
    c = sp.cos(2 * x1) + 2
    f = [-x1 + x2, -x1 / 2 - x2 / 2 * (1 - c**2) + c * u]
    V = x1**2 / 2 + x2**2
    ustar = -c * x2
    Vx = sp.Matrix([[sp.diff(V, x1), sp.diff(V, x2)]])
    fm = sp.Matrix(f)
    assert sp.simplify((Vx * fm.subs(u, ustar))[0] + x1**2 + x2**2 + ustar**2) == 0
    assert sp.simplify(ustar + sp.Rational(1, 2) * (Vx * fm.diff(u))[0]) == 0

    N = 7
    pol = design(f, [x1, x2], [u], np.eye(2), 1.0, N)
    np.testing.assert_allclose(pol.P, [[0.5, 0], [0, 1]], atol=1e-10)
    np.testing.assert_allclose(pol.V_terms[2].coeffs, [0.5, 0.0, 1.0], atol=1e-10)
    for d in range(3, N + 2):
        assert np.abs(pol.V_terms[d].coeffs).max() < 1e-8, d
    exact = _series_coeffs(ustar, [x1, x2], N)
    for d in range(1, N + 1):
        term = pol.u_terms[d]
        for e, cval in zip(term.exponents, term.coeffs[:, 0]):
            assert abs(cval - exact.get(tuple(e), 0.0)) < 1e-8, (e, cval)


def test_order1_is_lqr():
    f, xs, us = _cartpole(Fv=3.0)
    Q, R = np.diag([10.0, 100.0, 1.0, 1.0]), np.array([[0.5]])
    pol = design(f, xs, us, Q, R, 1)
    A = np.array(sp.Matrix(f).jacobian(xs).subs({s: 0 for s in xs + us}), dtype=float)
    B = np.array(sp.Matrix(f).jacobian(us).subs({s: 0 for s in xs + us}), dtype=float)
    np.testing.assert_allclose(pol.A, A, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(pol.B, B, rtol=1e-12, atol=1e-12)
    P = sla.solve_continuous_are(A, B, Q, R)
    K = -np.linalg.solve(R, B.T @ P)
    np.testing.assert_allclose(pol.P, P, rtol=1e-10)
    np.testing.assert_allclose(pol.K, K, rtol=1e-10)
    np.testing.assert_allclose(pol.u_terms[1].coeffs.T, K, rtol=1e-10)
    xs_test = np.random.default_rng(0).normal(size=(7, 4))
    np.testing.assert_allclose(pol(xs_test), xs_test @ K.T, rtol=1e-12)
    np.testing.assert_allclose(pol.value(xs_test), np.einsum("ki,ij,kj->k", xs_test, P, xs_test))
    assert np.all(np.linalg.eigvals(A + B @ K).real < 0)
    assert set(pol.u_terms) == {1} and set(pol.V_terms) == {2}


# ---------------------------------------------------------------------------------------------
# structure
# ---------------------------------------------------------------------------------------------


def test_even_terms_vanish_for_odd_system_only():
    f, xs, us = _pendulum()
    pol = design(f, xs, us, np.diag([1.0, 0.5]), 1.0, 6)
    scale = max(np.abs(t.coeffs).max() for t in pol.u_terms.values())
    for d in (2, 4, 6):
        assert np.abs(pol.u_terms[d].coeffs).max() < 1e-12 * scale
        assert np.abs(pol.V_terms[d + 1].coeffs).max() < 1e-12 * scale  # V degrees 3, 5, 7
    for d in (3, 5):
        assert np.abs(pol.u_terms[d].coeffs).max() > 1e-3
    # cart-pole is odd as well
    f, xs, us = _cartpole()
    pol = design(f, xs, us, np.diag([10.0, 100.0, 1.0, 1.0]), 1.0, 4)
    assert np.abs(pol.u_terms[2].coeffs).max() < 1e-10 and np.abs(pol.u_terms[4].coeffs).max() < 1e-10
    assert np.abs(pol.V_terms[3].coeffs).max() < 1e-10 and np.abs(pol.V_terms[5].coeffs).max() < 1e-10
    # a quadratic term breaks the symmetry
    f, xs, us = _pendulum(extra=0.3)
    pol = design(f, xs, us, np.diag([1.0, 0.5]), 1.0, 4)
    assert np.abs(pol.u_terms[2].coeffs).max() > 1e-3
    assert np.abs(pol.V_terms[3].coeffs).max() > 1e-3
    assert np.abs(pol.u_terms[4].coeffs).max() > 1e-5


def _sympy_check_hjb(pol, f, xs, us, N):
    """Independent check: HJB residual and dH/du vanish through degrees N+1 and N.

    f is replaced by its sympy Taylor polynomial in (x, u) (enough terms for degree N+2 of H),
    and H = V_x f(x, u(x)) + x'Qx + u'Ru is formed with sympy polynomial arithmetic.
    """
    P = lambda e: sp.Poly(e, *xs, domain="RR")  # noqa: E731
    mono = lambda e: sp.prod([s**int(k) for s, k in zip(xs, e)])  # noqa: E731
    Vp = P(sum(float(c) * mono(e) for t in pol.V_terms.values() for e, c in zip(t.exponents, t.coeffs)))
    up = [P(sum(float(c[j]) * mono(e) for t in pol.u_terms.values() for e, c in zip(t.exponents, t.coeffs)))
          for j in range(len(us))]
    allv = list(xs) + list(us)
    m = len(us)

    def compose(expr):  # expr(x, u) polynomial -> Poly in x after u = u(x)
        cf = _series_coeffs(sp.sympify(expr), allv, N + 1)
        out = P(0)
        for e, c in cf.items():
            term = P(c * mono(e[: len(xs)]))
            for j in range(m):
                term = term * up[j] ** e[len(xs) + j]
            out = out + term
        return out

    Fcl = [compose(fi) for fi in f]
    G = [[compose(sp.diff(fi, uj)) for uj in us] for fi in f]
    Vx = [Vp.diff(s) for s in xs]
    X = [P(s) for s in xs]
    H = sum((Vx[i] * Fcl[i] for i in range(len(xs))), P(0))
    H = H + sum((X[i] * X[k] * float(pol.Q[i, k]) for i in range(len(xs)) for k in range(len(xs))), P(0))
    H = H + sum((up[a] * up[b] * float(pol.R[a, b]) for a in range(m) for b in range(m)), P(0))
    dH = [sum((Vx[i] * G[i][j] for i in range(len(xs))), P(0))
          + sum((up[b] * (2 * float(pol.R[b, j])) for b in range(m)), P(0)) for j in range(m)]
    for poly, deg in [(H, N + 1)] + [(d, N) for d in dH]:
        low = [float(c) for mo, c in zip(poly.monoms(), poly.coeffs()) if sum(mo) <= deg]
        assert max((abs(v) for v in low), default=0.0) < 1e-8
        if poly is H:  # the check is not vacuous: the first neglected degree is not zero
            high = [float(c) for mo, c in zip(poly.monoms(), poly.coeffs()) if sum(mo) == deg + 1]
            assert max(abs(v) for v in high) > 1e-6


def test_hjb_series_identity_affine_and_non_affine():
    f, xs, us = _pendulum(extra=0.3)
    pol = design(f, xs, us, np.diag([1.0, 0.5]), 1.0, 5)
    _sympy_check_hjb(pol, f, xs, us, 5)
    # bonus: not input-affine (u enters through sin and u^2 terms)
    fna = [x2, sp.sin(x1) + sp.sin(u) + 0.3 * u**2 + 0.2 * x1 * u**2 - 0.1 * u**3]
    pol = design(fna, [x1, x2], [u], np.eye(2), 2.0, 5)
    _sympy_check_hjb(pol, fna, [x1, x2], [u], 5)
    assert np.abs(pol.u_terms[2].coeffs).max() > 1e-4  # u^2 term makes it non-odd


def test_hjb_residual_falls_with_order_cartpole():
    f, xs, us = _cartpole(Fv=3.0)
    Q = np.diag([10.0, 100.0, 1.0, 1.0])
    rng = np.random.default_rng(1)
    X = rng.normal(size=(200, 4))
    X = 0.05 * X / np.linalg.norm(X, axis=1, keepdims=True)
    worst = []
    for N in (1, 3, 5, 7):
        pol = design(f, xs, us, Q, 1.0, N)
        r = np.abs(pol.hjb_residual(X)).max()
        # residual is O(|x|^{N+2}): halving the state divides it by ~2^{N+2}
        ratio = np.abs(pol.hjb_residual(X)).max() / np.abs(pol.hjb_residual(X / 2)).max()
        assert ratio > 0.7 * 2 ** (N + 2), (N, ratio)
        worst.append(r)
    assert all(b < 0.2 * a for a, b in zip(worst, worst[1:])), worst


def test_lugre_augmented_cartpole_residual_order():
    f, xs, us = _lugre_cartpole()
    Q = np.diag([10.0, 100.0, 1.0, 1.0, 1e-3])
    rng = np.random.default_rng(2)
    X = rng.normal(size=(100, 5))
    X = 1e-3 * X / np.linalg.norm(X, axis=1, keepdims=True)  # inside the sqrt(v²+ε) radius
    prev = np.inf
    for N in (1, 3, 5, 7):
        pol = design(f, xs, us, Q, 1.0, N)
        r = np.abs(pol.hjb_residual(X)).max()
        # odd system: the residual (even in x) starts at degree N+3
        ratio = r / np.abs(pol.hjb_residual(X / 2)).max()
        assert 0.7 * 2 ** (N + 3) < ratio < 1.4 * 2 ** (N + 3), (N, ratio)
        assert r < 0.3 * prev
        prev = r
    assert np.abs(pol.u_terms[4].coeffs).max() <= 1e-12 * np.abs(pol.u_terms[3].coeffs).max()


def test_value_predicts_closed_loop_cost():
    f, xs, us = _pendulum()
    Q, R = np.diag([1.0, 0.5]), np.array([[1.0]])
    x0 = np.array([0.6, -0.2])
    errs = []
    for N in (1, 3, 5, 7):
        pol = design(f, xs, us, Q, R, N)
        fn = pol._f_numeric

        def rhs(t, y):
            xx = y[:2]
            uu = pol(xx)
            return np.r_[fn(xx, uu), xx @ Q @ xx + uu @ R @ uu]

        sol = solve_ivp(rhs, (0, 40.0), np.r_[x0, 0.0], rtol=1e-11, atol=1e-13, method="DOP853")
        assert np.linalg.norm(sol.y[:2, -1]) < 1e-8
        errs.append(abs(sol.y[2, -1] - pol.value(x0)))
    assert all(b < 0.5 * a for a, b in zip(errs, errs[1:])), errs


# ---------------------------------------------------------------------------------------------
# numerics
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("solver", ["splu", "schur"])
@pytest.mark.parametrize("n, d", [(2, 4), (3, 3), (3, 4)])
def test_structured_solver_matches_dense_kronecker(n, d, solver):
    rng = np.random.default_rng(n * 10 + d)
    Acl = rng.normal(size=(n, n)) - 3 * np.eye(n)
    assert np.all(np.linalg.eigvals(Acl).real < 0)
    basis = noc._Basis(n, d)
    sl = basis.block(d)
    rhs = rng.normal(size=sl.stop - sl.start)
    if n == 3:  # a complex pair of closed-loop eigenvalues (exercises the complex Schur form)
        Acl[0, 1], Acl[1, 0] = 2.5, -2.5
    assert np.all(np.linalg.eigvals(Acl).real < 0)
    w = noc._solve_degree(basis, Acl, d, rhs, solver)
    # Kronecker: W(x) = c^T x^{⊗d}; W_x A x = (Σ_k I⊗..⊗A⊗..⊗I)^T c · x^{⊗d}
    Lk = np.zeros((n**d, n**d))
    for k in range(d):
        mats = [np.eye(n)] * d
        mats[k] = Acl
        term = mats[0]
        for mm in mats[1:]:
            term = np.kron(term, mm)
        Lk += term
    b = np.zeros(n**d)
    for coef, e in zip(rhs, basis.exps[sl]):
        idx = [i for i in range(n) for _ in range(e[i])]  # sorted multi-index
        b[np.ravel_multi_index(idx, [n] * d)] += coef
    c = np.linalg.solve(Lk.T, b)
    pts = rng.normal(size=(20, n))
    kron_vals = np.array([c @ functools_reduce_kron(p, d) for p in pts])
    mono_vals = noc._monomials(pts, basis.exps[sl]) @ w
    np.testing.assert_allclose(mono_vals, kron_vals, rtol=1e-9, atol=1e-10)
    # and the operator itself: L(w) reproduces rhs
    L = noc._lyapunov_operator(basis, Acl, d)
    np.testing.assert_allclose(L @ w, rhs, atol=1e-10)


def functools_reduce_kron(p, d):
    out = p
    for _ in range(d - 1):
        out = np.kron(out, p)
    return out


def test_solvers_agree_on_a_design():
    f, xs, us = _cartpole(Fv=3.0)
    Q = np.diag([10.0, 100.0, 1.0, 1.0])
    ref = design(f, xs, us, Q, 1.0, 5, solver="dense")
    for solver in ("splu", "schur", "auto"):
        a = design(f, xs, us, Q, 1.0, 5, solver=solver)
        assert set(a.solve_info) == {3, 4, 5, 6}
        assert all(r < 1e-10 for _, r in a.solve_info.values())
        if solver != "auto":
            assert {s for s, _ in a.solve_info.values()} == {solver}
        for d in a.V_terms:
            scale = np.abs(ref.V_terms[d].coeffs).max()
            np.testing.assert_allclose(a.V_terms[d].coeffs, ref.V_terms[d].coeffs, rtol=1e-8,
                                       atol=1e-10 * scale)
        for d in a.u_terms:
            scale = np.abs(ref.u_terms[d].coeffs).max()
            np.testing.assert_allclose(a.u_terms[d].coeffs, ref.u_terms[d].coeffs, rtol=1e-8,
                                       atol=1e-10 * scale)


def test_linear_substitution_is_composition():
    # p(M y) computed by the shear factorisation equals direct evaluation
    rng = np.random.default_rng(5)
    n, D = 4, 5
    basis = noc._Basis(n, D)
    p = rng.normal(size=basis.M)
    M = rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))
    q = noc._LinearSubstitution(basis, M)(p)
    Y = rng.normal(size=(10, n))
    direct = noc._monomials(Y @ M.T, basis.exps) @ p
    np.testing.assert_allclose(noc._monomials(Y, basis.exps) @ q, direct, rtol=1e-10)


def test_taylor_expansion_matches_sympy():
    a, b, c = sp.symbols("a b c", real=True)
    exprs = [
        sp.exp(a - b) * sp.sin(b + 0.3) / (2 + sp.cos(a)),
        sp.tanh(a + 0.5 * c) + sp.erf(b - 0.2) + sp.sqrt(c**2 + 0.5 + a),
        sp.atan(a * b + 0.4) + sp.log(1.5 + c) * sp.cosh(a) + (1 + b) ** 2.5,
        sp.asin(0.3 + a) - sp.sinh(b * c) + sp.atanh(c - 0.1) + sp.asinh(a + 0.7) + sp.tan(b + 0.2),
        sp.acos(0.2 + b) + sp.erfc(a) + sp.Abs(a - 2) * c + 2**a + sp.sec(b),
    ]
    D = 5
    exps, coeffs = noc.taylor_expand(exprs, [a, b, c], D)
    for k, e in enumerate(exprs):
        ref = _series_coeffs(e, [a, b, c], D)
        for ex, val in zip(exps, coeffs[k]):
            r = ref.get(tuple(int(v) for v in ex), 0.0)
            assert abs(val - r) <= 1e-10 * max(1.0, abs(r)), (k, ex, val, r)


def test_policy_shapes_and_arrays_roundtrip():
    f, xs, us = _cartpole(Fv=3.0)
    pol = design(f, xs, us, np.diag([10.0, 100.0, 1.0, 1.0]), 1.0, 5)
    X = np.random.default_rng(3).normal(scale=0.05, size=(3, 4, 4))
    assert pol(X).shape == (3, 4, 1) and pol(X[0, 0]).shape == (1,)
    assert pol.value(X).shape == (3, 4) and pol.hjb_residual(X).shape == (3, 4)
    np.testing.assert_allclose(pol(X)[1, 2], pol(X[1, 2]))
    assert pol.value(X).min() > 0
    assert pol.design_time.total >= pol.design_time.expansion > 0 and float(pol.design_time) > 0
    for d, t in pol.V_terms.items():
        assert t.exponents.shape == (len(t.coeffs), 4) and np.all(t.exponents.sum(1) == d)
    for d, t in pol.u_terms.items():
        assert t.coeffs.shape == (len(t.exponents), 1) and np.all(t.exponents.sum(1) == d)
    arr = pol.to_arrays()
    assert all(isinstance(v, np.ndarray) for v in arr.values())
    back = noc.NOCPolicy.from_arrays(arr)
    np.testing.assert_allclose(back(X), pol(X), rtol=1e-14)
    np.testing.assert_allclose(back.value(X), pol.value(X), rtol=1e-14)
    assert back.order == 5


# ---------------------------------------------------------------------------------------------
# errors
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(f=[x2, x1 + u + 1]), "f\\(0, 0\\)"),
        (dict(f=[x1, u]), "stabilisable"),
        (dict(Q=np.diag([1.0, -1.0])), "semi-definite"),
        (dict(R=0.0), "positive definite"),
        (dict(R=-1.0), "positive definite"),
        (dict(order=0), "order"),
        (dict(order=2.5), "order"),
        (dict(f=[x2, sp.sign(x1) + u]), "not differentiable"),
        (dict(f=[x2, sp.Abs(x1) + u]), "not differentiable"),
        (dict(f=[x2, sp.Symbol("k") * x1 + u]), "neither a state nor an input"),
        (dict(f=[x2]), "components"),
        (dict(Q=np.eye(3)), "Q must be 2x2"),
        (dict(solver="magic"), "unknown solver"),
        (dict(f=[x2, sp.sqrt(x1**2 + x2**2) + u]), "not analytic"),
    ],
)
def test_errors(kwargs, match):
    args = dict(f=[x2, sp.sin(x1) + u], states=[x1, x2], inputs=[u], Q=np.eye(2), R=1.0, order=3)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        design(**args)
