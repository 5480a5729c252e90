"""The AAD compensator figure: whatever of its panels the run's ``/aad`` group has datasets for."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from fricctl.report.collect import RunData
from fricctl.report.figures.base import FigureOut, new_figure, safe_name, save, thin

__all__ = ["plot_aad"]


def _find(ds: dict, patterns, ndim=None):
    """First dataset whose (last path component of the) name matches one of ``patterns``."""
    for pat in patterns:
        rx = re.compile(pat, re.IGNORECASE)
        for k, v in ds.items():
            leaf = k.split("/")[-1]
            if rx.fullmatch(leaf) or rx.fullmatch(k):
                arr = np.asarray(v)
                if arr.dtype.kind not in "fiub" or arr.size == 0:
                    continue
                if ndim is not None and arr.ndim not in ((ndim,) if isinstance(ndim, int) else ndim):
                    continue
                return k, arr.astype(float)
    return None, None


def _get(ds: dict, names, ndim=None):
    """First dataset of ``names`` (exact), then by regex fullmatch; numeric arrays only."""
    for n in names:
        if n in ds:
            arr = np.asarray(ds[n])
            if arr.dtype.kind in "fiub" and arr.size and (ndim is None or arr.ndim in np.atleast_1d(ndim)):
                return arr.astype(float)
    _, arr = _find(ds, names, ndim=tuple(np.atleast_1d(ndim)) if ndim is not None else None)
    return arr


#: A_j larger than this many times the largest |d̂| over the tail: the amplitudes do not describe the force.
ROTATING_RATIO = 5.0


def rotating_note(t, amps, d_hat, tail: float = 0.25):
    """(panel note, caption sentence) when the amplitude estimates dwarf the compensation force over the last
    ``tail`` of the run, else None.

    That happens when the disturbance is not periodic — a stuck cart holds a constant force (F_s): the
    gradient law then fits that constant with the sinusoids by turning θ_j with the regressor (φ_j drifts
    at −ω_j), so |θ_j| grows while θᵀψ, the force applied, stays small. A_j = |θ_j| is then not the
    amplitude of anything the compensator applies.
    """
    if t is None or amps is None or d_hat is None or not t.size or amps.shape[0] != t.size:
        return None
    sel = t >= t[-1] - tail * (t[-1] - t[0])
    a_max, d_max = float(np.nanmax(amps[sel])), float(np.nanmax(np.abs(d_hat[sel])))
    if not np.isfinite(a_max) or a_max <= ROTATING_RATIO * max(d_max, 1e-12):
        return None
    note = (f"A_j = |θ_j| reaches {a_max:.3g} N while the force applied, d̂ = θᵀψ, stays within ±{d_max:.2g} N:\n"
            "the disturbance is not periodic here (a stuck cart holds a constant force),\n"
            "so θ turns with the regressor (φ_j drifts) instead of matching an oscillation")
    cap = (f"The amplitude estimates reach {a_max:.3g} N while the compensation force d̂ = θᵀψ stays within "
           f"±{d_max:.2g} N over the last quarter: the disturbance is not periodic there (the cart sticks and its "
           "friction holds a constant force), and the gradient law fits a constant with the sinusoids by turning "
           "θ with the regressor, so |θ_j| grows without a force to show for it.")
    return note, cap


def plot_aad(run: RunData, fig_dir: Path) -> FigureOut | None:
    """AAD compensator panels from the run's ``/aad`` group (whatever exists).

    Panels, each only if its datasets exist: cart position without (identification run) and with
    AAD; true, observed and estimated disturbance (seed Fig. 4); spectrum of the identification
    signal with the picked frequencies; adapted parameters θ(t); amplitude and phase estimates.
    """
    if not run.aad:
        return None
    sig = _signals(run)
    panels = _panels(run, sig)
    if not panels:
        return None
    sig["rotating"] = rotating_note(sig["tt"], sig["amps"], sig["d_hat"])
    ncol = 1 if len(panels) == 1 else 2
    nrow = -(-len(panels) // ncol)
    fig, ax = new_figure(nrow, ncol, size=(5.2 * ncol + 0.4, 2.5 * nrow + 0.5))
    for j in range(len(panels), nrow * ncol):
        ax.ravel()[j].set_visible(False)
    for i, kind in enumerate(panels):
        a = ax.ravel()[i]
        _DRAW[kind](a, run, sig)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=6, loc="upper right")
    rotating = sig["rotating"]
    attrs = run.aad["attrs"]
    desc = {"position": "cart position without (identification run) and with AAD (seed Fig. 5)",
            "disturbance": "true, observed and estimated disturbance (seed Fig. 4)",
            "spectrum": "spectrum of the identification signal with the picked frequencies",
            "theta": "adapted parameters θ(t)", "amplitude": "amplitude estimates of the adapted parameters θ(t)",
            "phase": "phase estimates"}
    src = attrs.get("source")
    cap = (f"Run {run.name}: adaptive anti-disturbance compensator" + (f" (source: {src})" if src else "")
           + " — " + "; ".join(desc[p] for p in panels) + "."
           + (f" {rotating[1]}" if rotating and "amplitude" in panels else ""))
    return save(fig, fig_dir, f"{safe_name(run.name)}_aad", cap)


def _signals(run: RunData) -> dict:
    """The AAD group's signals under one name each (the datasets' alternative names resolved); None where absent."""
    ds, attrs = run.aad["datasets"], run.aad["attrs"]
    tt = _get(ds, ["time", "t", "times"], 1)
    if tt is None and run.t.size:
        tt = run.t

    def on_t(a, t=tt):
        return a if a is not None and t is not None and a.ndim >= 1 and a.shape[0] == t.size else None

    picked = _get(ds, ["frequencies_hz", "identified_frequencies_hz", "picked_frequencies_hz"], (0, 1))
    if picked is None:
        om = _get(ds, ["omegas", "omega"], (0, 1))
        picked = om / (2 * np.pi) if om is not None else None
    if picked is None and "identified_frequencies_hz" in attrs:
        try:
            picked = np.atleast_1d(np.asarray(attrs["identified_frequencies_hz"], dtype=float))
        except (TypeError, ValueError):
            picked = None
    theta = on_t(_get(ds, ["theta", "theta_t", "alpha"], 2))
    amps = on_t(_get(ds, ["amplitude", "amplitudes", "A"], 2))
    phases = on_t(_get(ds, ["phase", "phases", "phi"], 2))
    if amps is None and theta is not None and theta.shape[1] % 2 == 0 and theta.shape[1]:
        amps, phases = np.hypot(theta[:, 0::2], theta[:, 1::2]), np.arctan2(theta[:, 1::2], theta[:, 0::2])
    return {
        "tt": tt, "id_t": _get(ds, ["id_time", "id_t"], 1), "id_p": _get(ds, ["id_p", "id_position"], 1),
        "d_true": on_t(_get(ds, ["d_true", "true_disturbance", "disturbance_true"], 1)),
        "d_hat": on_t(_get(ds, ["d_hat", "d_est", "d_estimate", "estimated_disturbance"], 1)),
        "d_obs": on_t(_get(ds, ["d_observer", "d_obs", "observer"], 1)),
        "sf": _get(ds, ["spectrum_freqs", "spectrum_freq", "spectrum_frequencies", "spectrum_hz", "fft_freqs"], 1),
        "sa": _get(ds, ["spectrum_magnitude", "spectrum", "spectrum_amplitude", "fft_magnitude", "psd"], 1),
        "picked": np.atleast_1d(picked) if picked is not None and np.size(picked) else None,
        "theta": theta, "bias": on_t(_get(ds, ["bias", "theta_bias", "bias_estimate"], 1)),
        "amps": amps, "phases": phases,
    }


def _panels(run: RunData, sig: dict) -> list[str]:
    """The panels whose signals exist, in the figure's order."""
    panels = []
    id_t, id_p = sig["id_t"], sig["id_p"]
    if id_t is not None and id_p is not None and id_t.size == id_p.size and run.state("p") is not None:
        panels.append("position")
    if any(sig[k] is not None for k in ("d_true", "d_hat", "d_obs")):
        panels.append("disturbance")
    if sig["sf"] is not None and sig["sa"] is not None and sig["sf"].size == sig["sa"].size:
        panels.append("spectrum")
    if sig["theta"] is not None and sig["theta"].shape[1]:
        panels.append("theta")
    amps, phases = sig["amps"], sig["phases"]
    if amps is not None and amps.shape[1]:
        panels.append("amplitude")
        if phases is not None and phases.shape == amps.shape:
            panels.append("phase")
    if "amplitude" in panels and "theta" in panels:  # A_j and φ_j say what θ(t) says, readably
        panels.remove("theta")
    return panels


def _draw_position(a, run, sig):
    a.plot(*thin(sig["id_t"], sig["id_p"]), lw=1.0, color="0.5", label="without AAD (identification run)")
    a.plot(*thin(run.t, run.state("p")), lw=1.1, color="C0", label="with AAD")
    a.set_xlabel("time t [s]")
    a.set_ylabel("cart position p [m]")
    a.set_title("cart position without and with AAD (seed Fig. 5)", fontsize=9)


def _draw_disturbance(a, run, sig):
    tt = sig["tt"]
    if sig["d_true"] is not None:
        a.plot(*thin(tt, sig["d_true"]), lw=1.0, color="k", label="true disturbance d = F − F_design (simulator)")
    if sig["d_obs"] is not None:
        a.plot(*thin(tt, sig["d_obs"]), lw=0.9, color="C2", alpha=0.8, label="observer output r (low-passed d)")
    if sig["d_hat"] is not None:
        a.plot(*thin(tt, sig["d_hat"]), lw=1.1, ls="--", color="C3", label="AAD estimate d̂ = θᵀψ")
    a.set_xlabel("time t [s]")
    a.set_ylabel("disturbance force [N]")
    a.set_title("true and estimated disturbance (seed Fig. 4)", fontsize=9)


def _draw_spectrum(a, run, sig):
    sf, picked = sig["sf"], sig["picked"]
    mag = np.abs(sig["sa"])
    top = float(mag.max()) if mag.size else 1.0
    a.semilogy(sf, np.maximum(mag, 1e-6 * top), lw=1.0, label="|spectrum| of the identification signal")
    if picked is not None:
        for j, fj in enumerate(picked):
            a.axvline(fj, color=f"C{(j + 1) % 10}", ls=":", lw=1.5, label=f"picked: {fj:.3g} Hz")
        hi = max(3.0 * float(np.max(picked)), 2.0)
        a.set_xlim(0, min(hi, float(sf.max())))
    a.set_ylim(max(1e-5 * top, float(mag[mag > 0].min()) if np.any(mag > 0) else 1e-5 * top) * 0.5, top * 2)
    a.set_xlabel("frequency f [Hz]")
    a.set_ylabel("amplitude |Y| [N]")
    a.set_title("identification: spectrum and picked frequencies", fontsize=9)


def _draw_theta(a, run, sig):
    tt, theta = sig["tt"], sig["theta"]
    for j in range(theta.shape[1]):
        a.plot(*thin(tt, theta[:, j]), lw=1.0, label=f"α_{j // 2 + 1},{1 + j % 2}")
    if sig["bias"] is not None:
        a.plot(*thin(tt, sig["bias"]), lw=1.0, color="k", ls="--", label="bias (constant regressor)")
    a.set_xlabel("time t [s]")
    a.set_ylabel("adapted parameter [N]")
    a.set_title("adapted parameters θ(t) = [α_11, α_12, α_21, …]", fontsize=9)


def _freq_label(picked, j) -> str:
    return f" ({picked[j]:.3g} Hz)" if picked is not None and j < picked.size else ""


def _draw_amplitude(a, run, sig):
    tt, amps, rotating = sig["tt"], sig["amps"], sig["rotating"]
    for j in range(amps.shape[1]):
        a.plot(*thin(tt, amps[:, j]), lw=1.1, color=f"C{j}", label=f"A_{j + 1}{_freq_label(sig['picked'], j)}")
    a.set_xlabel("time t [s]")
    a.set_ylabel("amplitude A_j [N]")
    a.set_title("amplitude estimates A_j = √(α_j1² + α_j2²)", fontsize=9)
    if rotating:
        a.text(0.98, 0.04, rotating[0], transform=a.transAxes, fontsize=6.5, va="bottom", ha="right",
               bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "0.7", "lw": 0.5})


def _draw_phase(a, run, sig):
    tt, phases = sig["tt"], sig["phases"]
    for j in range(phases.shape[1]):
        a.plot(*thin(tt, phases[:, j]), ".", ms=1.2, color=f"C{j}", label=f"φ_{j + 1}{_freq_label(sig['picked'], j)}")
    a.set_xlabel("time t [s]")
    a.set_ylabel("phase φ_j [rad]")
    a.set_ylim(-np.pi * 1.05, np.pi * 1.05)
    a.set_title("phase estimates φ_j = atan2(α_j2, α_j1)", fontsize=9)


_DRAW = {"position": _draw_position, "disturbance": _draw_disturbance, "spectrum": _draw_spectrum,
         "theta": _draw_theta, "amplitude": _draw_amplitude, "phase": _draw_phase}

