r"""A designed state-feedback controller as read from a run file, with the one policy evaluation.

The law is that of docs/physics.md § Controllers: on the design state

.. math:: x_d = [\,p - p_{ref},\ \theta,\ v,\ \omega\ (,\ \hat z)\,]

the controller applies the polynomial

.. math:: u(x_d) = \mathrm{sat}\Big(\sum_k c_k \prod_i x_{d,i}^{e_{ki}}\Big),
          \qquad \mathrm{sat}(u) = \min(\max(u, -u_{max}), u_{max}),

whose degree-1 part is :math:`K x_d` with fricctl's sign convention :math:`u = K x_d`,
:math:`K = -R^{-1}B^TP` (python-control's ``lqr`` returns :math:`-K`, for :math:`u = -Kx`). An
LQR is the degree-1 polynomial; a NOC of order N has the degrees 1..N of its power series.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fricctl.errors import UserError
from fricctl.export.compensator import from_run as compensator_from_run
from fricctl.io.runfile import RunFile
from fricctl.physics.plant import QUANSER_ROD_COM, rod_inertia

#: Units of the design states by name (docs/physics.md § Conventions and units).
STATE_UNITS = {"p": "m", "theta": "rad", "v": "m/s", "omega": "rad/s", "z": "m", "zhat": "m"}

SIGN_CONVENTION = ("u = K x_d with K = -R^-1 B^T P (fricctl's convention; python-control's lqr returns "
                   "K_pc = R^-1 B^T P for u = -K_pc x, so K = -K_pc)")

SAMPLING = ("continuous-time: fricctl simulates the law continuously (no sampling, no zero-order hold), "
            "so no sample rate is stored; choose the rig's rate well above the closed-loop bandwidth")

@dataclass
class Controller:
    """A state-feedback controller (LQR or NOC) of a run file: gains, polynomial, design summary.

    Attributes
    ----------
    kind : str
        ``"lqr"`` or ``"noc"``.
    order : int
        Highest degree of the polynomial (1 for the LQR).
    state_names : list of str
        Design-state order; ``x_d[0]`` is ``p − p_ref``.
    K, P, Q, R, A, B : ndarray
        Gains (1, n), Riccati solution, cost weights and the design model's linearisation.
    eigenvalues : ndarray
        Closed-loop eigenvalues of A + BK (complex).
    u_terms : dict[int, tuple[ndarray, ndarray]]
        Degree d → (exponents (M_d, n) int, coefficients (M_d,)) of u.
    V_terms : dict[int, tuple[ndarray, ndarray]]
        Degree d → (exponents, coefficients) of the value function V (NOC only; x_dᵀPx_d for the LQR).
    p_ref, u_max : float, float or None
        Position reference (m) and actuator limit (N; None: no saturation).
    design : dict
        The design model's summary (model, smoothing, friction model, order, states, parameters).
    attrs : dict
        Every stored attribute of /controller (design times included).
    source : dict
        Where it came from (file, run name, created, config_sha256, fricctl_version, git_commit).
    compensator : str
        The run's compensator kind (a compensator is not part of the exported law).
    compensator_c : LuGreObserverExport or None
        The run's compensator when it has a C export (:mod:`fricctl.export.compensator`: the LuGre
        observer); the C header then holds it, the other formats still name it only.
    """

    kind: str
    order: int
    state_names: list
    K: np.ndarray
    P: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    A: np.ndarray
    B: np.ndarray
    eigenvalues: np.ndarray
    u_terms: dict
    V_terms: dict
    p_ref: float
    u_max: float | None
    design: dict
    attrs: dict = field(default_factory=dict)
    source: dict = field(default_factory=dict)
    compensator: str = "none"
    compensator_c: object = None
    #: the run's sample rate (Hz; rig.sampling.rate_hz), None for a continuous-time run
    sample_rate_hz: float | None = None

    @property
    def n(self) -> int:
        """Number of design states."""
        return len(self.state_names)

    @property
    def sampling(self) -> str:
        """How the run applied the law in time (the exports say it with the rate)."""
        if self.sample_rate_hz is None:
            return SAMPLING
        zoh = self.design.get("discretize") == "zoh"
        return (f"sampled: the run computed the law at {self.sample_rate_hz:g} Hz (rig.sampling.rate_hz) on the "
                f"estimated state and held it (zero-order hold, {self.design.get('delay_samples', 0)} sample(s) of "
                f"delay); the gains are {'the ZOH (discrete) design at that rate' if zoh else 'the continuous design'}"
                "; run it at that rate")

    @property
    def units(self) -> list:
        """Unit of each design state, in :attr:`state_names` order."""
        return [STATE_UNITS.get(s, "") for s in self.state_names]

    def monomials(self) -> tuple[np.ndarray, np.ndarray]:
        """All terms of u, degrees in increasing order: exponents (M, n) int64 and coefficients (M,)."""
        exps = [self.u_terms[d][0] for d in sorted(self.u_terms)]
        coef = [self.u_terms[d][1] for d in sorted(self.u_terms)]
        return np.vstack(exps).astype(np.int64), np.concatenate(coef).astype(float)

    def unsaturated(self, x) -> np.ndarray:
        r""":math:`\sum_k c_k \prod_i x_i^{e_{ki}}` for design states ``x`` of shape (..., n)."""
        x = np.asarray(x, dtype=float)
        if x.shape[-1:] != (self.n,):
            raise ValueError(f"x must have shape (..., {self.n}) (design states {self.state_names}), got {x.shape}")
        E, c = self.monomials()
        return np.prod(x[..., None, :] ** E, axis=-1) @ c

    def policy(self, x) -> np.ndarray:
        r"""The applied law :math:`\mathrm{sat}(u(x_d))` for design states ``x`` of shape (..., n)."""
        u = self.unsaturated(x)
        return u if self.u_max is None else np.clip(u, -self.u_max, self.u_max)

    # -- python-control (optional extra: pip install 'fricctl[control]') ------------------------------
    @property
    def K_control(self) -> np.ndarray:
        """The gains in python-control's sign convention, u = −K x_d: ``−K`` (``control.lqr(A, B, Q, R)[0]``
        gives the same for an LQR design; docs/api.md § Interop)."""
        return -np.asarray(self.K, float)

    def statespace(self, closed_loop: bool = False):
        """The design model's linearisation as a ``control.StateSpace``: ẋ_d = A x_d + B u with the design states
        as outputs (C = I, D = 0), states, input ``u`` and outputs named; ``closed_loop=True``: the loop
        u = K x_d + r closed, ẋ_d = (A + BK) x_d + B r. UserError without python-control installed."""
        try:
            import control
        except ImportError:
            raise UserError("Controller.statespace: python-control is not installed "
                            "(pip install 'fricctl[control]' or pip install control)") from None
        A, B = np.asarray(self.A, float), np.asarray(self.B, float).reshape(len(self.A), -1)
        if closed_loop:
            A = A + B @ np.atleast_2d(np.asarray(self.K, float))
        n = A.shape[0]
        names = list(self.state_names)[:n]
        return control.ss(A, B, np.eye(n), np.zeros((n, B.shape[1])), states=names,
                          inputs=["r" if closed_loop else "u"], outputs=names)

    # -- from a run file ---------------------------------------------------------------------------
    @classmethod
    def from_run(cls, rf: RunFile) -> Controller:
        """The controller of a run file (UserError if it has no state-feedback controller)."""
        a, arr = rf.controller_attrs, rf.controller_arrays
        kind = str(a.get("kind", "none"))
        if kind not in ("lqr", "noc"):
            raise UserError(f"{rf.path}: controller {kind!r} is not a state-feedback law; only lqr and noc "
                            f"controllers can be exported")
        missing = [k for k in ("K", "P", "Q", "R", "A", "B") if k not in arr]
        if missing or (kind == "noc" and "u_terms" not in rf.controller_terms):
            what = ", ".join(missing) or "u_terms"
            raise UserError(f"{rf.path}: the stored controller is incomplete (no {what})")
        K = np.atleast_2d(np.asarray(arr["K"], float))
        names = list(a.get("design_states") or rf.state_names[: K.shape[1]])
        if kind == "noc":
            u_terms = {d: (e, np.asarray(c, float).reshape(len(e), -1)[:, 0])
                       for d, (e, c) in rf.controller_terms["u_terms"].items()}
            V_terms = {d: (e, np.asarray(c, float).reshape(-1)) for d, (e, c) in rf.controller_terms.get("V_terms", {}).items()}
        else:
            u_terms = {1: (np.eye(K.shape[1], dtype=np.int64), K[0].copy())}
            V_terms = {}
        cfg = rf.config
        c = cfg.get("controller", {}) or {}
        u_max = c.get("u_max")
        motor = ((cfg.get("rig") or {}).get("motor") or {}) if isinstance(cfg.get("rig"), dict) else {}
        if motor.get("enabled") and (cfg.get("rig") or {}).get("sampling", {}).get("rate_hz"):
            # the simulated motor loop limits the voltage (V_max), never the force: the exported law is the simulated one
            u_max = None
        design = _design_summary(rf, kind, names)
        sampling = ((cfg.get("rig") or {}).get("sampling") or {}) if isinstance(cfg.get("rig"), dict) else {}
        rate = sampling.get("rate_hz")
        if rate:
            design.update(discretize=sampling.get("discretize", "none"), delay_samples=sampling.get("delay_samples", 0))
        if motor.get("enabled") and rate:
            design["voltage_limit"] = float(motor.get("V_max", 0.0))  # V: the amplifier's, not the law's
        return cls(
            kind=kind, order=int(a.get("order", 1)), state_names=names, K=K,
            **{k: np.atleast_2d(np.asarray(arr[k], float)) for k in ("P", "Q", "R", "A", "B")},
            eigenvalues=np.asarray(arr.get("closed_loop_eigenvalues", np.zeros(0)), complex),
            u_terms=u_terms, V_terms=V_terms, p_ref=float((cfg.get("metrics") or {}).get("p_ref", 0.0) or 0.0),
            u_max=None if u_max is None else float(u_max), design=design, attrs=dict(a),
            source=_source(rf), compensator=_compensator_kinds(cfg.get("compensator")),
            compensator_c=compensator_from_run(rf, a.get("design_model", (c.get("design") or {}).get("model"))),
            sample_rate_hz=float(rate) if rate else None,
        )


def load_controller(result) -> Controller:
    """The state-feedback controller stored in a run file (ResultFileError / UserError otherwise)."""
    from fricctl.io.runfile import file_kind, read_run

    if file_kind(result) != "run":
        raise UserError(f"{result}: is a sweep result; export takes the result of one run (`fricctl run`)")
    return Controller.from_run(read_run(result))


def _design_summary(rf: RunFile, kind: str, names: list) -> dict:
    """The design model: model, smoothing, friction model, order, states, plant and friction parameters."""
    a, cfg = rf.controller_attrs, rf.config
    plant = dict(cfg.get("plant") or {})
    ctrl = cfg.get("controller") or {}
    design = ctrl.get("design") or {}
    friction = dict(plant.pop("friction", None) or {})
    for k in ("initial", "kind"):
        plant.pop(k, None)
    params = {k: v for k, v in plant.items() if not isinstance(v, dict)}
    if params.get("J") is None and "m" in params and (cfg.get("plant") or {}).get("kind", "cartpole") == "cartpole":
        # files written before the stored config held J: the value the design used, the default rod of m and l
        params["J"] = rod_inertia(float(params["m"]), float(params.get("l", QUANSER_ROD_COM)))
    params.update(design.get("nominal") or {})  # the design's nominal values override the truth's
    out = {
        "model": a.get("design_model", design.get("model")),
        "smoothing": a.get("smoothing", "exact"),
        "smoothing_settings": design.get("smoothing"),
        "friction_model": a.get("design_friction_model", friction.get("model")),
        "order": int(a.get("order", 1)),
        "controller": kind,
        "states": names,
        "plant_kind": (cfg.get("plant") or {}).get("kind", "cartpole"),
        "parameters": params,
        "friction_parameters": {k: v for k, v in friction.items() if k not in ("model", "smooth_plant")},
        "Q_weights": ctrl.get("Q"), "q_z": ctrl.get("q_z"), "R_weight": ctrl.get("R"),
    }
    if len(names) == 5:
        out["z_source"] = a.get("z_source", design.get("z_source"))
        out["observer_gain"] = design.get("observer_gain")
        # the observer of docs/physics.md § Smooth approximations
        out["z_note"] = ("x_d[4] is the LuGre bristle state: with z_source 'observer' the rig runs "
                         "zhat' = v - |v| zhat / g(v) - k (p - p_ref), zhat(0) = 0, k = observer_gain, "
                         "with the friction parameters above (fricctl's docs/physics.md, Smooth approximations)")
    return out


def _compensator_kinds(comp) -> str:
    """The compensator kind of a stored config (one mapping or a list: ``a + b``)."""
    items = comp if isinstance(comp, list) else [comp or {}]
    kinds = [str(c.get("kind", "none")) for c in items if isinstance(c, dict)]
    return " + ".join(k for k in kinds if k != "none") or "none"


def _source(rf: RunFile) -> dict:
    keys = ("name", "created", "config_sha256", "fricctl_version", "layout_version", "git_commit")
    return {"file": str(rf.path), **{k: rf.attrs.get(k) for k in keys if k in rf.attrs}}


__all__ = ["SAMPLING", "SIGN_CONVENTION", "STATE_UNITS", "Controller", "load_controller"]
