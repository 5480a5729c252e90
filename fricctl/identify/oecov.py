"""Covariance of the output-error estimate θ = (σ0, σ1): what the residuals show, and what they cannot.

The fit minimises Σ (p_sim(θ; u_f) − y)² over φ = ln θ, with u_f the low-passed measured force and y the
measured position. Linearised at the optimum, with J = ∂r/∂φ and J⁺ = (JᵀJ)⁻¹Jᵀ, a measurement error Δp
in the residuals moves the estimate by Δφ = −J⁺ Δp. Two measurement errors of a rig are known from the
data themselves, and the residuals cannot show either of them fully:

* **encoder quantisation** (:func:`resolution`): y = q round((p + δ)/q) − δ, with the counts' offset δ
  unknown. Under a periodic forcing, p is periodic and so is the quantisation error e_q(t): the same
  pattern repeats in every period, so the record holds the information of about one period, not of
  all of them. The scores J_tᵀ r_t of a least-squares fit sum to zero at the optimum, so no lag window
  of a residual-based (HAC) covariance can see an error that is correlated across the whole record:
  measured over 50 replicates of the pre-sliding sine, the Newey–West standard error of σ1 was 0.070 %
  against a scatter of 0.176 % from quantisation alone. Its share is drawn instead: e*_q(t) from the
  estimated trajectory (:func:`trajectory`) at offsets δ* ~ U(0, q), C_q = Cov(J⁺ e*_q);
* **force noise in the model's input** (errors in variables, :func:`noise_sd`): draws ε* ~ N(0, σ̂_u²),
  low-passed like u, move the simulated positions by Δp*_in = p_sim(u_f + ε*) − p_sim(u_f); the fit
  absorbs most of that (a change of amplitude looks like a change of σ0), so it is drawn too:
  C_in = Cov(J⁺ Δp*_in).

What else the residuals hold (a model error, noise the measurement model does not have) is left to the
residual-based covariance, corrected for the share of the two known errors that it already counts::

    C_φ = HAC_L(r) + C_q + C_in − E* HAC_L(r*),    r* = (I − J J⁺)(Δp*_in − e*_q)

with HAC_L the Newey–West covariance at the lag window L chosen from r (:func:`~fricctl.identify.
uncertainty.newey_west`) and r* the residual the fit would leave of each draw's error: when the two
measurement errors are all there is, E HAC_L(r) = E* HAC_L(r*) and C_φ = C_q + C_in; otherwise the
excess is the residuals' own evidence. C_φ is made positive semi-definite (negative eigenvalues of the
sum, from Monte-Carlo noise, set to zero), and C_θ = θ̂θ̂ᵀ ⊙ C_φ. The static parameters' uncertainty is
added by :func:`static_cov` (two-step route).
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from fricctl.identify.blocksim import U_FILTER_HZ, demean, lowpass, record_slices, simulate_lugre
from fricctl.identify.uncertainty import bandwidth, newey_west

#: Draws of the force noise (one vectorised simulation for all of them) and of the encoder offset (no simulation).
N_INPUT_DRAWS = 100
N_QUANT_DRAWS = 400


def resolution(p: np.ndarray) -> float:
    """The encoder step q if the positions lie on a lattice p = p₀ + q k (k integer), else 0.

    q̂ starts from the smallest non-zero |Δp| and is refined by least squares over all steps
    (Δp_i ≈ q k_i); the lattice holds if every p is within 1 % of a step of it (a CSV's printed digits
    and float rounding are far below that; unquantised data miss it by half a step on average).
    """
    p = np.asarray(p, float)
    dp = np.abs(np.diff(p))
    dp = dp[dp > 1e-12 * max(float(np.max(np.abs(p))), 1e-300)]
    if dp.size < 2:
        return 0.0
    q0 = float(np.min(dp))
    k = np.round(dp / q0)
    q = float(np.sum(k * dp) / np.sum(k * k))
    off = (p - p[0]) / q
    if np.max(np.abs(off - np.round(off))) > 0.01 or np.ptp(off) < 2:
        return 0.0
    return q


def noise_sd(t: np.ndarray, u: np.ndarray, uf: np.ndarray) -> float:
    """σ̂_u of white force noise: the RMS of u above the low-pass cutoff, scaled to the full band."""
    fs = 1.0 / float(np.median(np.diff(t)))
    frac = max(1 - 2 * U_FILTER_HZ / fs, 0.05)
    return float(np.std(u - uf)) / np.sqrt(frac) if uf is not u else 0.0


def trajectory(psim: np.ndarray, resid: np.ndarray, wn: float) -> np.ndarray:
    """The positions the encoder quantised, estimated: p̃ = p_sim − LP(r), r = p_sim − y.

    The quantisation pattern depends on p to a small fraction of q: a trajectory off by q/20 changes
    the drawn σ1 share by < 5 %, off by q/7 by up to 50 % (measured on the pre-sliding sine). p_sim is
    off by more: it is driven by the noisy u, which moves the model's p through the contact's
    mass-spring-damper (m, σ1 + σ2, σ0), a low-pass of corner f_n = √(σ0/m)/2π — with Table 1 a drift
    of ≈ 3 µm = q/7 from the body's true motion. That part is the residual's content below the
    contact's band, and is removed with it: LP is a zero-phase Butterworth (order 2) at 2 f_n
    (``wn`` = 2 f_c / f_s, :func:`covariance`), which keeps most of the white quantisation error
    (a share 2 f_c / f_s of its variance passes). Measured on 4–8 replicates of each sine, the share
    drawn this way against the share on the true trajectory: σ1 0.160 % vs 0.170 % (Table 1, f_c =
    3.5 Hz; 0.131 % on p_sim itself), σ0 0.111 % vs 0.112 % and σ1 0.25 % vs 0.31 % (second set,
    f_c = 14 Hz; 0.032 % and 0.068 % on p_sim).
    """
    if resid.size < 30:
        return psim
    b, a = scipy.signal.butter(2, min(wn, 0.5))
    return psim - scipy.signal.filtfilt(b, a, resid)


def quantisation_errors(psim: np.ndarray, q: float, rng, k: int) -> np.ndarray:
    """k draws (n, k) of the encoder's error q round((p + δ)/q) − δ − p on the trajectory ``psim``."""
    delta = rng.uniform(0.0, q, k)
    x = psim[:, None] + delta[None, :]
    return q * np.round(x / q) - x


def input_responses(records, mass, static, theta, vmaxes, rng, k: int) -> np.ndarray:
    """k draws (n, k) of Δp*_in = p_sim(u_f + lowpass(ε*)) − p_sim(u_f), ε* ~ N(0, σ̂_u²) white (see the module)."""
    out = []
    for (d, t, uf, p), vmax in zip(records, vmaxes):
        sd = noise_sd(t, d["u"], uf)
        if sd == 0.0:
            out.append(np.zeros((t.size, k)))
            continue
        U = np.column_stack([uf, uf[:, None] + lowpass(t, rng.normal(0, sd, (t.size, k)))])
        P = simulate_lugre(t, U, mass, static, np.full(k + 1, theta[0]), np.full(k + 1, theta[1]), x0=p[0], vmax=vmax)
        out.append(P[:, 1:] - P[:, :1])
    return np.concatenate(out)


def contact_band(t: np.ndarray, mass: float, theta) -> float:
    """2 f_c / f_s with f_c = 2 f_n, f_n = √(σ0/m)/2π the contact's natural frequency (see :func:`trajectory`)."""
    fs = 1.0 / float(np.median(np.diff(t)))
    return 4 * float(np.sqrt(theta[0] / mass)) / (2 * np.pi) / fs


def _psd(C: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh((C + C.T) / 2)
    return (V * np.clip(w, 0, None)) @ V.T


def covariance(records, mass, static, phi, resid, Jphi, vmaxes, seed: int, full=None) -> tuple[np.ndarray, dict]:
    """C_θ of (σ0, σ1) (see the module docstring) and the standard error of each share, {name: [se σ0, se σ1]}.

    ``phi`` holds the free parameters' logarithms (σ0, σ1, or σ0 alone for Dahl), ``full`` the (σ0, σ1) the
    block runs with (default exp(phi))."""
    rng = np.random.default_rng(seed + 7919)
    theta = np.exp(phi)
    full = theta if full is None else full
    slices = record_slices(records)
    Jpinv = np.linalg.pinv(Jphi)  # (k, n)
    y = np.concatenate([r[3] for r in records])
    psim = y + resid
    n = resid.size
    E_q = np.zeros((n, N_QUANT_DRAWS))
    qs = []
    for sl, (d, t, *_rest) in zip(slices, records):
        q = resolution(d["p"])
        qs.append(q)
        if q > 0:
            E_q[sl] = quantisation_errors(trajectory(psim[sl], resid[sl], contact_band(t, mass, full)), q, rng,
                                          N_QUANT_DRAWS)
    E_q = demean(E_q, slices)
    dP = demean(input_responses(records, mass, static, full, vmaxes, rng, N_INPUT_DRAWS), slices)
    parts = {"quantisation": np.atleast_2d(np.cov(Jpinv @ E_q)), "input noise": np.atleast_2d(np.cov(Jpinv @ dP))}
    L = bandwidth(resid)
    parts["residuals (HAC)"] = newey_west(resid, Jpinv, L)
    k = min(N_INPUT_DRAWS, N_QUANT_DRAWS)
    Rs = dP[:, :k] - E_q[:, :k]
    Rs = Rs - Jphi @ (Jpinv @ Rs)  # the residual the fit leaves of each draw
    parts["HAC of the known errors (subtracted)"] = -np.mean(newey_west(Rs, Jpinv, L), axis=0)
    C = _psd(sum(parts.values()))
    T = np.outer(theta, theta)
    shares = {name: np.sqrt(np.abs(np.diag(c * T))).tolist() for name, c in parts.items()}
    shares["encoder step (m)"] = qs
    shares["lag window"] = int(L)
    return C * T, shares


def static_cov(records, mass, static, static_cov, phi, Jphi, vmaxes, full=None, names=None, ties=None) -> np.ndarray:
    """Covariance of (σ0, σ1) from the uncertainty of the fixed static parameters (two-step route), linearised.

    D = ∂θ/∂θ_s = −θ̂ ⊙ J⁺ ∂p_sim/∂θ_s (central differences, one vectorised pass over the 8 perturbed
    static sets); the added covariance is D C_s Dᵀ, C_s the static step's covariance (Murphy & Topel,
    J. Business & Economic Statistics 3, 1985: the second step's covariance corrected for the first's).

    ``names``: the map step's parameters (``static_cov``'s order; default the four of LuGre's exponential map);
    ``ties``: the LuGre static parameters not among them {name: value or the map parameter it equals}
    (Dahl: F_s = F_c, v_s any), which follow the perturbed ones; ``phi``, ``full``: as in :func:`covariance`.
    """
    names = tuple(names or ("F_c", "F_s", "v_s", "F_v"))
    ties = ties or {}
    m = len(names)
    C = np.nan_to_num(np.asarray(static_cov, float), nan=0.0, posinf=0.0)
    theta = np.exp(phi)
    full = theta if full is None else full
    base = np.array([static[n] for n in names])
    h = 1e-4 * np.maximum(np.abs(base), 1e-9)
    rows = np.array([base + sgn * h[i] * e for i, e in enumerate(np.eye(m)) for sgn in (1, -1)])  # (2m, m)
    arr = {n: rows[:, j] for j, n in enumerate(names)}
    for n, v in ties.items():
        arr[n] = arr[v] if isinstance(v, str) else np.full(2 * m, float(v))
    if arr["F_c"].min() <= 0 or np.any(arr["F_s"] < arr["F_c"]):
        return np.zeros((theta.size, theta.size))
    S = []
    for (d, t, uf, p), vmax in zip(records, vmaxes):
        P = simulate_lugre(t, uf, mass, arr, np.full(2 * m, full[0]), np.full(2 * m, full[1]), x0=p[0], vmax=vmax)
        S.append(np.column_stack([(P[:, 2 * i] - P[:, 2 * i + 1]) / (2 * h[i]) for i in range(m)]))
    D = -theta[:, None] * np.linalg.lstsq(Jphi, demean(np.concatenate(S), record_slices(records)),
                                          rcond=None)[0]  # (k, m)
    return D @ C @ D.T


__all__ = ["covariance", "static_cov", "resolution", "noise_sd", "quantisation_errors", "input_responses",
           "trajectory", "contact_band",
           "N_INPUT_DRAWS", "N_QUANT_DRAWS"]
