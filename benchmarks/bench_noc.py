"""Benchmark of the Al'brekht NOC design (fricctl.design.noc.design).

Prints a table of design time (Taylor expansion, HJB recursion, total) per order and state
dimension, the 5-state LuGre-augmented cart-pole at order 7 against the 2 s target, and a
comparison with a plain sympy implementation of the same recursion (symbolic series, symbolic
polynomials, sympy ``linsolve`` per degree) on the 4-state cart-pole.

Run: ``python benchmarks/bench_noc.py [--naive-timeout SECONDS] [--quick]``
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

# The design works on small matrices: BLAS threads only add overhead (tens of ms per LAPACK call
# on a loaded machine). Set before numpy is imported; an explicit setting in the caller wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np
import scipy.linalg as sla
import sympy as sp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fricctl.design.noc import design  # noqa: E402

# ---------------------------------------------------------------------------------------------
# models
# ---------------------------------------------------------------------------------------------

M_, m_, l_, g_ = 0.57, 0.230, 0.3302, 9.81
J_ = m_ * 0.6413**2 / 12
FV, FC, FS, VS, S0, S1 = 3.0, 0.431, 0.844, 0.105, 121.0, 70.0


def _cartpole_own(lugre: bool, eps: float = 1e-4):
    """Cart-pole of docs/physics.md § Plant (frictionless), or with the smoothed LuGre state z (§3-4)."""
    p, th, v, om, z, u = sp.symbols("p theta v omega z u", real=True)
    states = [p, th, v, om]
    extra = []
    F = sp.Integer(0)
    if lugre:
        gv = (FC + (FS - FC) * sp.exp(-((v / VS) ** 2))) / S0
        zdot = v - sp.sqrt(v**2 + eps) * z / gv
        F = S0 * z + S1 * zdot + FV * v
        extra = [zdot]
        states.append(z)
    D = (M_ + m_) * (J_ + m_ * l_**2) - (m_ * l_ * sp.cos(th)) ** 2
    a = u - F + m_ * l_ * om**2 * sp.sin(th)
    b = m_ * g_ * l_ * sp.sin(th)
    pdd = ((J_ + m_ * l_**2) * a - m_ * l_ * sp.cos(th) * b) / D
    thdd = ((M_ + m_) * b - m_ * l_ * sp.cos(th) * a) / D
    return [v, om, pdd, thdd, *extra], states, [u]


def cartpole(lugre: bool):
    """Prefer the project's design model (fricctl.design.models) when it is importable."""
    try:
        from fricctl.design import models

        if lugre:
            dm = models.example_lugre_augmented(1e-4)
        else:
            dm = models.cartpole_design_model()
        return list(dm.f), list(dm.states), list(dm.inputs), "fricctl.design.models"
    except Exception:  # noqa: BLE001 - fall back to the equations of docs/physics.md
        return (*_cartpole_own(lugre), "benchmark's own (docs/physics.md § Plant)")


def pendulum():
    th, om, u = sp.symbols("theta omega u", real=True)
    return [om, 9.81 / 0.33 * sp.sin(th) - 0.1 * om + sp.cos(th) * u / 0.33], [th, om], [u]


def pendulum_chain(k: int):
    """k inverted pendula coupled by springs, torque on the first one: n = 2k states."""
    th = sp.symbols(f"th0:{k}", real=True)
    om = sp.symbols(f"om0:{k}", real=True)
    u = sp.Symbol("u", real=True)
    f = list(om)
    for i in range(k):
        left = th[i - 1] if i > 0 else 0
        right = th[i + 1] if i < k - 1 else 0
        acc = sp.sin(th[i]) - 0.1 * om[i] + 2.0 * (left - 2 * th[i] + right) * sp.cos(th[i])
        if i == 0:
            acc += sp.cos(th[i]) * u
        f.append(acc)
    return f, [*th, *om], [u]


def weights(n: int):
    if n == 4:
        return np.diag([10.0, 100.0, 1.0, 1.0]), np.eye(1)
    if n == 5:
        return np.diag([10.0, 100.0, 1.0, 1.0, 1e-3]), np.eye(1)
    return np.eye(n), np.eye(1)


# ---------------------------------------------------------------------------------------------
# naive sympy implementation of the same recursion (reference for the speed-up)
# ---------------------------------------------------------------------------------------------


def naive_design(f, xs, us, Q, R, N, progress=lambda *a: None):
    """Symbolic series + symbolic polynomial recursion + sympy linsolve per degree."""
    t0 = time.perf_counter()
    t = sp.Symbol("t")
    allv = list(xs) + list(us)
    zero = {s: 0 for s in allv}
    fser = []
    for fi in f:
        e = sp.sympify(fi).subs({s: t * s for s in allv}, simultaneous=True)
        try:
            ser = sp.series(e, t, 0, N + 1).removeO().subs(t, 1)
        except NotImplementedError:  # sympy's series gives up on this model: differentiate in t
            ser, d = e.subs(t, 0), e
            for k in range(1, N + 1):
                d = sp.diff(d, t)
                ser += d.subs(t, 0) / sp.factorial(k)
        fser.append(sp.expand(ser))
    fm = sp.Matrix(fser)
    progress("expansion", time.perf_counter() - t0)
    A = np.array(fm.jacobian(xs).subs(zero), dtype=float)
    B = np.array(fm.jacobian(us).subs(zero), dtype=float)
    P = sla.solve_continuous_are(A, B, Q, R)
    K = -np.linalg.solve(R, B.T @ P)
    X = sp.Matrix(xs)
    Qs, Rs, Ps = sp.Matrix(Q), sp.Matrix(R), sp.Matrix(P)
    V = sp.expand((X.T * Ps * X)[0])
    U = [sp.expand((sp.Matrix(K) * X)[j]) for j in range(len(us))]
    Rinv = sp.Matrix(np.linalg.inv(R))
    G = fm.jacobian(us)
    for k in range(2, N + 1):
        monos = sorted(sp.itermonomials(xs, k + 1, k + 1), key=sp.default_sort_key)
        cs = sp.symbols(f"c0:{len(monos)}")
        W = sum(c * mo for c, mo in zip(cs, monos))
        sub = dict(zip(us, U))
        Fcl = fm.subs(sub)
        Um = sp.Matrix(U)
        H = (sp.Matrix([V + W]).jacobian(xs) * Fcl)[0] + (X.T * Qs * X)[0] + (Um.T * Rs * Um)[0]
        poly = sp.Poly(sp.expand(H), *xs)
        eqs = [c for mo, c in zip(poly.monoms(), poly.coeffs()) if sum(mo) == k + 1]
        sol = sp.linsolve(eqs, cs)
        (vals,) = list(sol)
        V = sp.expand(V + W.subs(dict(zip(cs, vals))))
        gu = (G.subs(sub).T * sp.Matrix([V]).jacobian(xs).T)
        new = -sp.Rational(1, 2) * Rinv * gu
        for j in range(len(us)):
            pj = sp.Poly(sp.expand(new[j]), *xs)
            U[j] = sp.expand(U[j] + sum(c * sp.prod([s**e for s, e in zip(xs, mo)])
                                        for mo, c in zip(pj.monoms(), pj.coeffs()) if sum(mo) == k))
        progress("degree", k, time.perf_counter() - t0)
    return V, U


def _naive_worker(order, q):
    f, xs, us, _ = cartpole(False)
    Q, R = weights(4)
    t0 = time.perf_counter()
    V, U = naive_design(f, xs, us, Q, R, order, progress=lambda *a: q.put(a))
    el = time.perf_counter() - t0
    # value at a test point to cross-check the fast design
    x0 = {s: v for s, v in zip(xs, [0.1, 0.2, -0.1, 0.3])}
    q.put(("done", el, float(V.subs(x0)), float(U[0].subs(x0))))


def time_naive(order, timeout):
    """Run the naive design in a subprocess; returns a dict (total None if timed out)."""
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    proc = ctx.Process(target=_naive_worker, args=(order, q))
    t0 = time.perf_counter()
    proc.start()
    proc.join(timeout)
    wall = time.perf_counter() - t0
    if proc.is_alive():
        proc.terminate()
        proc.join()
    out = dict(total=None, wall=wall, expansion=None, degree=1, V=None, u=None)
    while True:
        try:
            msg = q.get(timeout=0.5)
        except Exception:  # noqa: BLE001 - queue empty
            break
        if msg[0] == "expansion":
            out["expansion"] = msg[1]
        elif msg[0] == "degree":
            out["degree"] = msg[1]
        elif msg[0] == "done":
            out.update(total=msg[1], V=msg[2], u=msg[3])
    return out


# ---------------------------------------------------------------------------------------------


def time_fast(f, xs, us, Q, R, N, repeat=3):
    runs = [design(f, xs, us, Q, R, N) for _ in range(repeat)]
    tt = [r.design_time for r in runs]
    best = min(tt, key=lambda t: t.total)  # min of repeats: least disturbed by other load
    return runs[-1], best.expansion, best.recursion, best.total


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--naive-timeout", type=float, default=120.0, help="seconds per naive run")
    ap.add_argument("--quick", action="store_true", help="skip the naive order-7 run")
    args = ap.parse_args(argv)

    cp4 = cartpole(False)
    cp5 = cartpole(True)
    print(f"cart-pole model source: {cp4[3]}")
    print(f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}, "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    systems = [
        ("pendulum", 2, pendulum()),
        ("cart-pole", 4, cp4[:3]),
        ("LuGre cart-pole", 5, cp5[:3]),
        ("pendulum chain", 6, pendulum_chain(3)),
        ("pendulum chain", 8, pendulum_chain(4)),
    ]
    print("\nDesign time of fricctl.design.noc.design (best of 3 runs, seconds)")
    hdr = f"{'system':<16}{'n':>3}{'order':>6}{'monomials V':>12}{'expansion':>11}{'recursion':>11}{'total':>9}"
    print(hdr)
    print("-" * len(hdr))
    fast = {}
    for name, n, (f, xs, us) in systems:
        Q, R = weights(n)
        for N in (1, 3, 5, 7, 9):
            if n >= 8 and N > 7:
                continue
            pol, te, tr, tt = time_fast(f, xs, us, Q, R, N)
            nmono = sum(len(t.coeffs) for t in pol.V_terms.values())
            print(f"{name:<16}{n:>3}{N:>6}{nmono:>12}{te:>11.4f}{tr:>11.4f}{tt:>9.4f}")
            fast[(n, N)] = (pol, tt)
    t57 = fast[(5, 7)][1]
    print(f"\nLuGre-augmented cart-pole (n=5), order 7: {t57:.4f} s total "
          f"(target < 2 s: {'met' if t57 < 2 else 'NOT met'})")

    print("\nNaive sympy implementation (symbolic series + linsolve), 4-state cart-pole")
    print(f"(each run in a subprocess, timeout {args.naive_timeout:.0f} s; |dV|, |du|: difference of")
    print(" V and u from fricctl.design.noc at x0 = (0.1, 0.2, -0.1, 0.3), a correctness cross-check)")
    hdr = (f"{'order':>5}{'naive exp.':>12}{'naive total':>13}{'fast [s]':>10}{'speed-up':>11}"
           f"{'|dV| at x0':>12}{'|du| at x0':>12}")
    print(hdr)
    print("-" * len(hdr))
    x0 = np.array([0.1, 0.2, -0.1, 0.3])
    orders = (3, 5) if args.quick else (3, 5, 7)
    for N in orders:
        r = time_naive(N, args.naive_timeout)
        pol, tt = fast[(4, N)]
        te = "> %.1f" % r["wall"] if r["expansion"] is None else "%.2f" % r["expansion"]
        if r["total"] is None:
            print(f"{N:>5}{te:>12}{'> %.1f' % r['wall']:>13}{tt:>10.4f}{'> %.0fx' % (r['wall'] / tt):>11}"
                  f"{'-':>12}{'-':>12}   timed out after degree {r['degree']} of u")
        else:
            dV = abs(r["V"] - pol.value(x0))
            du = abs(r["u"] - pol(x0)[0])
            print(f"{N:>5}{te:>12}{r['total']:>13.2f}{tt:>10.4f}{r['total'] / tt:>10.0f}x"
                  f"{dV:>12.1e}{du:>12.1e}")


if __name__ == "__main__":
    main()
