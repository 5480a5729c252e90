"""The block under a recorded force, simulated for many candidate parameter sets at once (output error).

* :func:`simulate_lugre`: the LuGre block, a fixed-step classical Runge–Kutta over numpy arrays of
  candidates (the plant and friction functions of :mod:`fricctl.physics`, so one definition), u linear
  between samples, with substeps so that h·λ ≤ 0.25 for the fastest rate λ of the candidates;
* :func:`simulate_static`: a hard static model (stick/slip) on the scipy event engine.

The measured u is low-passed before it drives a model (:func:`filtered_u`), and each record's mean
residual is removed (:func:`demean`): its start position is measured to the encoder's resolution only.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

import fricctl.physics.friction as fr
import fricctl.physics.models.registry as models
from fricctl.identify.data import Data

U_FILTER_HZ = 25.0  # low-pass of the measured u fed to the output-error simulation (Hz)


def _lugre_rhs(x, v, z, u, m, P):
    zd = fr.lugre_zdot(v, z, P)
    F = P.sigma0 * z + P.sigma1 * zd + P.F_v * v  # = fr.lugre_force, with ż computed once
    return v, (u - F) / m, zd


def simulate_lugre(t: np.ndarray, u: np.ndarray, mass: float, static: dict, sigma0, sigma1,
                   x0: float = 0.0, vmax: float | None = None) -> np.ndarray:
    """p(t) of the LuGre block for each candidate (σ0, σ1) (arrays of shape (K,)); returns (n_t, K).

    ``u`` is the input (n_t,), or (n_t, K): one input per candidate.

    Fixed-step RK4, u linear between samples; from rest with z = 0 (see the module docstring).
    ``vmax`` bounds |v| for the step-size rule (default: the largest speed u could drive).
    """
    sigma0 = np.atleast_1d(np.asarray(sigma0, float))
    sigma1 = np.atleast_1d(np.asarray(sigma1, float))
    P = fr.FrictionParams(model="lugre", sigma0=sigma0, sigma1=sigma1, **static)
    h_data = float(np.median(np.diff(t)))
    # fastest rates: mechanical (σ1+σ2)/m and √(σ0/m); bristles |v| σ0 / F_c at the fastest speed a body
    # driven by u could reach in the record (|u|max/F_v bounds it in sliding)
    if vmax is None:
        vmax = min(np.max(np.abs(u)) / max(np.min(static["F_v"]), 1e-9), np.max(np.abs(u)) * (t[-1] - t[0]) / mass)
    lam = float(np.max((sigma1 + static["F_v"]) / mass + np.sqrt(sigma0 / mass)
                       + vmax * sigma0 / np.maximum(static["F_c"], 1e-12)))
    n_sub = max(1, int(np.ceil(h_data * lam / 0.25)))
    K = sigma0.size
    x = np.full(K, float(x0))
    v = np.zeros(K)
    z = np.zeros(K)
    out = np.empty((t.size, K))
    out[0] = x
    for k in range(t.size - 1):
        h = (t[k + 1] - t[k]) / n_sub
        for j in range(n_sub):
            f0 = j / n_sub
            ua = u[k] + (u[k + 1] - u[k]) * f0
            um = u[k] + (u[k + 1] - u[k]) * (f0 + 0.5 / n_sub)
            ub = u[k] + (u[k + 1] - u[k]) * (f0 + 1.0 / n_sub)
            k1 = _lugre_rhs(x, v, z, ua, mass, P)
            k2 = _lugre_rhs(x + h / 2 * k1[0], v + h / 2 * k1[1], z + h / 2 * k1[2], um, mass, P)
            k3 = _lugre_rhs(x + h / 2 * k2[0], v + h / 2 * k2[1], z + h / 2 * k2[2], um, mass, P)
            k4 = _lugre_rhs(x + h * k3[0], v + h * k3[1], z + h * k3[2], ub, mass, P)
            x = x + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v = v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            z = z + h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
        out[k + 1] = x
    return out


def simulate_static(t: np.ndarray, u: np.ndarray, mass: float, model: str, params: dict, x0: float = 0.0):
    """p(t) of the block with a hard static model under the recorded u: the scipy event engine (stick/slip)."""
    from fricctl.physics.plant import BlockParams
    from fricctl.sim.problem import Horizon, Plant, Problem
    from fricctl.sim.result import SolverOptions
    from fricctl.sim.scipy_engine import simulate

    names = models.get(model).field_names  # the parameters the static model declares
    plant = Plant("block", BlockParams(mass=mass), fr.FrictionParams(model=model, **{k: params[k] for k in names}),
                  np.array([x0, 0.0]))
    dt = float(np.median(np.diff(t)))
    prob = Problem(plant=plant, controller=_Recorded(t - t[0], u), horizon=Horizon(float(t[-1] - t[0]), dt),
                   solver=SolverOptions(method="DOP853", rtol=1e-8, atol=1e-10, max_step=dt))
    sim = simulate(prob)
    return np.interp(t - t[0], sim.t, sim.x[:, 0])


class _Recorded:
    """Open-loop block replaying a recorded u(t) (linear between samples)."""

    n_states, state_names, kind, label = 0, (), "recorded", "recorded"

    def __init__(self, t, u):
        self.t, self.u = t, u

    def initial_state(self):
        return np.zeros(0)

    def output(self, t, xp, xc):
        return float(np.interp(t, self.t, self.u))

    def derivative(self, t, xp, xc, u):
        return np.zeros(0)


def record_slices(records) -> list:
    """The slice of each record [(Data, t, u, p), …] in their concatenated samples."""
    edges = np.cumsum([0] + [r[1].size for r in records])
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]


def demean(R: np.ndarray, slices) -> np.ndarray:
    """Residuals (n,) or (n, K) with each record's mean removed: its unknown starting position profiled out.

    Friction does not depend on x and the block has no spring, so p_sim(x₀ + c) = p_sim(x₀) + c exactly:
    the start p₀ is measured with the encoder's error (up to q/2), which would otherwise bias σ0.
    """
    R = np.array(R, float)
    for sl in slices:
        R[sl] -= R[sl].mean(axis=0)
    return R


def filtered_u(d: Data) -> np.ndarray:
    """The measured u low-passed for the output-error input: zero-phase Butterworth, order 4, ``U_FILTER_HZ``.

    A force sensor's white noise fed to the model would bias σ0 (the noise jitters v, and |v| in
    ż = v − |v| z / g(v) rectifies it into extra bristle slip); the experiments' forcing is far below
    the cutoff. Records sampled slower than 4 × the cutoff are used unfiltered.
    """
    return lowpass(d["t"], d["u"])


def lowpass(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``u`` (n,) or (n, K) through the zero-phase filter of :func:`filtered_u` (along time)."""
    fs = 1.0 / float(np.median(np.diff(t)))
    if fs < 4 * U_FILTER_HZ or u.shape[0] < 30:
        return u
    b, a = scipy.signal.butter(4, U_FILTER_HZ / (fs / 2))
    return scipy.signal.filtfilt(b, a, u, axis=0)


__all__ = ["simulate_lugre", "simulate_static", "demean", "record_slices", "filtered_u", "lowpass", "U_FILTER_HZ"]
