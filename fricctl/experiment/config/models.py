"""The whole experiment: :class:`Config` (plant, controller, compensator, simulation, metrics) and the
checks that span its sections."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from fricctl.experiment.config.base import FiniteFloat, PositiveFloat, _Model
from fricctl.experiment.config.control import CompensatorConfig, ControllerConfig, LQRController, NoCompensator
from fricctl.experiment.config.plant import BlockPlant, CartPolePlant, PlantConfig


class SimulationConfig(_Model):
    t_final: PositiveFloat = 20.0
    dt_save: PositiveFloat = Field(0.002, description="sampling of the stored time series (s)")
    method: Literal["auto", "RK45", "DOP853", "Radau", "BDF", "LSODA", "RK23"] = Field(
        "auto", description="scipy solve_ivp method; auto: LSODA for LuGre, DOP853 otherwise"
    )
    rtol: PositiveFloat = 1e-8
    atol: PositiveFloat = 1e-10
    max_step: PositiveFloat | None = None
    max_events: Annotated[int, Field(ge=1)] = Field(20000, description="stick/slip switch budget")
    max_wall_time: PositiveFloat = Field(120.0, description="wall-clock budget of one run (s)")
    theta_bound: PositiveFloat = Field(1.5, description="|θ| above this ends the run as diverged (rad)")
    position_bound: PositiveFloat = Field(50.0, description="|p| above this ends the run as diverged (m)")
    max_samples: Annotated[int, Field(ge=10, le=10**12)] = Field(5_000_000, description="refuse runs that would store more samples")

    @model_validator(mode="after")
    def _samples(self):
        n = self.t_final / self.dt_save
        if n > self.max_samples:
            raise ValueError(
                f"t_final/dt_save = {n:.3g} samples (≈{n * 8 * 8 / 1e9:.2g} GB) exceeds max_samples = {self.max_samples}; raise max_samples to allow it"
            )
        return self


class MetricsConfig(_Model):
    p_ref: FiniteFloat = 0.0
    tail_fraction: Annotated[float, Field(gt=0, le=1)] = Field(0.25, description="'last part' of the horizon")
    ball_theta: PositiveFloat = Field(0.2, description="stabilised: |θ| in the tail below this (rad); a bounded limit cycle counts")
    ball_p: PositiveFloat = Field(1.0, description="stabilised: |p − p_ref| in the tail below this (m)")
    converged_tol: PositiveFloat = Field(0.01, description="converged: tail |θ| (rad) and |p − p_ref| (m) below this")


class Config(_Model):
    """One experiment."""

    name: str = "experiment"
    description: str = ""
    plant: PlantConfig = CartPolePlant()
    controller: ControllerConfig = LQRController()
    compensator: CompensatorConfig = NoCompensator()
    simulation: SimulationConfig = SimulationConfig()
    metrics: MetricsConfig = MetricsConfig()

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        # the name is the default result file name (results/<name>.h5) and an HDF5 attribute
        if not v.strip() or v in (".", ".."):
            raise ValueError("must be a non-empty file-name stem")
        if any(c in v for c in "/\\") or any(ord(c) < 32 or ord(c) == 127 for c in v):
            raise ValueError("must not contain path separators or control characters (it names the result file)")
        try:
            v.encode("utf-8")
        except UnicodeEncodeError:
            raise ValueError("must be valid Unicode text") from None
        return v

    @model_validator(mode="before")
    @classmethod
    def _default_kinds(cls, data):
        # a plant or controller mapping without `kind:` means the common case
        if isinstance(data, dict):
            data = dict(data)
            for key, default in (("plant", "cartpole"), ("controller", "lqr")):
                sub = data.get(key)
                if isinstance(sub, dict) and "kind" not in sub:
                    data[key] = {"kind": default, **sub}
        return data

    @model_validator(mode="after")
    def _checks_that_span_sections(self):
        s = self.simulation
        if s.dt_save > s.t_final / 2:
            raise ValueError(f"simulation.dt_save ({s.dt_save:g} s) must be at most t_final/2 = {s.t_final / 2:g} s "
                             "(at least 3 stored samples)")
        if isinstance(self.plant, CartPolePlant) and abs(self.plant.initial.theta) >= s.theta_bound:
            raise ValueError(f"plant.initial.theta ({self.plant.initial.theta:g}) is beyond simulation.theta_bound "
                             f"({s.theta_bound:g} rad): the run would end as diverged at t = 0")
        c = self.compensator
        if c.kind == "aad":
            T_id = c.id_t_final or s.t_final
            if c.id_window is not None and not (c.id_window[0] < c.id_window[1] <= T_id + 1e-9):
                raise ValueError(f"compensator.id_window: [{c.id_window[0]:g}, {c.id_window[1]:g}] must satisfy "
                                 f"t0 < t1 ≤ the identification run length {T_id:g} s")
            ng = len(c.gamma) if isinstance(c.gamma, list) else 1
            if ng > 1 and c.harmonics > 0 and c.frequencies_hz is None:
                nb = 0 if getattr(c, "bias", "none") == "none" else 1
                n = 2 * c.harmonics + nb
                if ng not in (n, n - nb):
                    raise ValueError(f"compensator.gamma: expected a scalar or {n} values (2 per frequency"
                                     f"{', +1 for the bias' if nb else ''}), got {ng}")
        return self

    @model_validator(mode="after")
    def _consistency(self):
        if isinstance(self.plant, BlockPlant) and self.controller.kind in ("lqr", "noc"):
            raise ValueError("controller: the block plant takes only 'open_loop' or 'none' controllers")
        if isinstance(self.plant, BlockPlant) and self.compensator.kind != "none":
            raise ValueError("compensator: only the cart-pole takes a compensator")
        if self.compensator.kind == "aad" and self.controller.kind not in ("lqr", "noc"):
            raise ValueError("compensator: aad needs an lqr or noc controller")
        return self
