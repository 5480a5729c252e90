"""The graded monomial basis: truncated multivariate polynomials as coefficient vectors.

A polynomial of total degree <= D in nv variables is the vector of its coefficients on all
exponent tuples ``alpha`` with ``|alpha| <= D`` in graded order; degree d has
:math:`\binom{nv+d-1}{d}` of them (the symmetric basis, not the Kronecker space :math:`nv^d`).
Products, derivatives and evaluation are index maps on this basis.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from fricctl.errors import DesignError

__all__ = ["Basis"]


class Basis:
    """All monomials of total degree ``<= D`` in ``nv`` variables, graded order.

    A polynomial is a float vector ``p`` of length ``M``; ``p[i]`` is the coefficient of
    ``x**exps[i]``. Degree ``d`` occupies ``p[off[d]:off[d+1]]``. Exponent vectors are encoded
    as integers ``key = sum_i e_i (D+1)**i`` which are additive under multiplication, so
    products are located by ``searchsorted`` on the sorted keys.
    """

    def __init__(self, nv: int, D: int):
        self.nv, self.D = int(nv), int(D)
        base = self.D + 1
        if self.nv * math.log2(base) > 62:
            raise DesignError(f"monomial keys overflow int64 for {nv} variables at degree {D}")
        blocks, offs = [], [0]
        for d in range(self.D + 1):
            combos = np.array(
                list(itertools.combinations_with_replacement(range(self.nv), d)), dtype=np.intp
            ).reshape(-1, d) if d else np.zeros((1, 0), dtype=np.intp)
            e = np.zeros((combos.shape[0], self.nv), dtype=np.int64)
            if d:
                rows = np.repeat(np.arange(combos.shape[0]), d)
                np.add.at(e, (rows, combos.ravel()), 1)
            blocks.append(e)
            offs.append(offs[-1] + e.shape[0])
        self.exps = np.vstack(blocks) if blocks else np.zeros((1, self.nv), np.int64)
        self.off = np.array(offs)
        self.M = int(self.off[-1])
        self.deg = self.exps.sum(axis=1)
        self.weights = base ** np.arange(self.nv, dtype=np.int64)
        self.keys = self.exps @ self.weights
        self._sorter = np.argsort(self.keys, kind="stable")
        self._sorted = self.keys[self._sorter]
        self._pairs = None
        self._grad = {}

    # -- indexing ------------------------------------------------------------------------------
    def index_of_keys(self, keys: np.ndarray) -> np.ndarray:
        pos = np.searchsorted(self._sorted, keys)
        return self._sorter[pos]

    def index(self, exps) -> int:
        return int(self.index_of_keys(np.asarray([np.asarray(exps) @ self.weights]))[0])

    def block(self, d: int) -> slice:
        return slice(int(self.off[d]), int(self.off[d + 1]))

    def zeros(self, *lead) -> np.ndarray:
        return np.zeros((*lead, self.M))

    def const(self, c: float) -> np.ndarray:
        p = self.zeros()
        p[0] = c
        return p

    def var(self, i: int) -> np.ndarray:
        p = self.zeros()
        p[1 + i] = 1.0  # degree-1 block is x_0, x_1, ... in order
        return p

    # -- multiplication ------------------------------------------------------------------------
    def _pair_table(self):
        if self._pairs is None:
            I, J, cuts = [], [], [0]
            for s in range(self.D + 1):
                for da in range(s + 1):
                    a = np.arange(self.off[da], self.off[da + 1])
                    b = np.arange(self.off[s - da], self.off[s - da + 1])
                    I.append(np.repeat(a, b.size))
                    J.append(np.tile(b, a.size))
                cuts.append(cuts[-1] + sum(x.size for x in I[len(I) - s - 1 :]))
            I = np.concatenate(I).astype(np.int32)
            J = np.concatenate(J).astype(np.int32)
            T = self.index_of_keys(self.keys[I] + self.keys[J]).astype(np.int32)
            self._pairs = (I, J, T, np.array(cuts))
        return self._pairs

    def mul(self, a: np.ndarray, b: np.ndarray, lo: int = 0, hi: int | None = None) -> np.ndarray:
        """Product truncated to the degrees ``lo..hi``."""
        hi = self.D if hi is None else min(hi, self.D)
        out = self.zeros()
        if hi < lo:
            return out
        na = np.flatnonzero(a)
        nb = np.flatnonzero(b)
        if na.size == 0 or nb.size == 0:
            return out
        if na.size * nb.size <= 4096:
            da, db = self.deg[na], self.deg[nb]
            s = da[:, None] + db[None, :]
            ok = (s >= lo) & (s <= hi)
            ia, ib = np.nonzero(ok)
            if ia.size == 0:
                return out
            t = self.index_of_keys(self.keys[na[ia]] + self.keys[nb[ib]])
            np.add.at(out, t, a[na[ia]] * b[nb[ib]])
            return out
        I, J, T, cuts = self._pair_table()
        sl = slice(int(cuts[lo]), int(cuts[hi + 1]))
        I, J, T = I[sl], J[sl], T[sl]
        out += np.bincount(T, weights=a[I] * b[J], minlength=self.M)
        return out

    def compose_univariate(self, h: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``sum_k h[k] (p - p(0))**k`` (Horner), i.e. ``phi(p)`` for ``h = Taylor(phi, p(0))``."""
        q = p.copy()
        q[0] = 0.0
        K = min(len(h) - 1, self.D)
        r = self.const(h[K])
        for k in range(K - 1, -1, -1):
            r = self.mul(r, q)
            r[0] += h[k]
        return r

    def power(self, p: np.ndarray, n: int) -> np.ndarray:
        result, base = self.const(1.0), p
        while n:
            if n & 1:
                result = self.mul(result, base)
            n >>= 1
            if n:
                base = self.mul(base, base)
        return result

    # -- evaluation ----------------------------------------------------------------------------
    def _eval_plan(self):
        if "plan" not in self._grad:
            parent = np.zeros(self.M, dtype=np.intp)
            var = np.zeros(self.M, dtype=np.intp)
            if self.M > 1:
                e = self.exps[1:]
                # the last variable with a positive exponent
                last = self.nv - 1 - np.argmax(e[:, ::-1] > 0, axis=1)
                var[1:] = last
                parent[1:] = self.index_of_keys(self.keys[1:] - self.weights[last])
            self._grad["plan"] = (parent, var)
        return self._grad["plan"]

    def evaluate_monomials(self, x: np.ndarray, dmax: int | None = None) -> np.ndarray:
        """All monomials of degree <= dmax at points x (..., nv) → (..., M_dmax).

        Degree by degree: each monomial is its parent (one exponent less) times one variable.
        """
        dmax = self.D if dmax is None else dmax
        parent, var = self._eval_plan()
        x = np.asarray(x)
        x = x.astype(complex if np.iscomplexobj(x) else float, copy=False)
        flat = x.reshape(-1, self.nv).T  # (nv, B): monomial rows contiguous for the gathers
        Md = int(self.off[dmax + 1])
        out = np.empty((Md, flat.shape[1]), dtype=flat.dtype)
        out[0] = 1.0
        for d in range(1, dmax + 1):
            sl = self.block(d)
            out[sl] = out[parent[sl]] * flat[var[sl]]
        out = out.T
        return out.reshape(x.shape[:-1] + (Md,))

    # -- differentiation -----------------------------------------------------------------------
    def grad_map(self, i: int):
        """Index map of d/dx_i: ``out[dst] = p[src] * fac``."""
        if i not in self._grad:
            src = np.flatnonzero(self.exps[:, i] > 0)
            dst = self.index_of_keys(self.keys[src] - self.weights[i])
            self._grad[i] = (src, dst, self.exps[src, i].astype(float))
        return self._grad[i]

    def diff(self, p: np.ndarray, i: int) -> np.ndarray:
        src, dst, fac = self.grad_map(i)
        out = np.zeros(self.M, dtype=p.dtype)
        out[dst] = p[src] * fac
        return out

    def mulvar_map(self, j: int):
        """Index map of multiplication by x_j: ``dst[k]`` is the monomial of ``x_j * x**exps[src[k]]``."""
        key = ("mulvar", j)
        if key not in self._grad:
            src = np.flatnonzero(self.deg < self.D)
            dst = self.index_of_keys(self.keys[src] + self.weights[j])
            self._grad[key] = (src, dst)
        return self._grad[key]
