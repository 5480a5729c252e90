"""The whole experiment: :class:`Config` (plant, controller, compensator, simulation, metrics) and the
checks that span its sections."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from fricctl.experiment.config.base import FiniteFloat, PositiveFloat, _Model, described
from fricctl.experiment.config.compensators import CANCELLING, NEEDS_DESIGN
from fricctl.experiment.config.control import CompensatorConfig, ControllerConfig, LQRController, NoCompensator
from fricctl.experiment.config.plant import BlockPlant, CartPolePlant, PlantConfig
from fricctl.experiment.config.rig import RigConfig, apply_preset, rig_problems
from fricctl.experiment.controllers import registry as controllers
from fricctl.io.paths import check_name


class SimulationConfig(_Model):
    """Horizon, solver and budgets of one run."""

    t_final: PositiveFloat = described(20.0, "simulated horizon", "s")
    dt_save: PositiveFloat = described(0.002, "sampling of the stored time series, ≤ t_final/2", "s")
    method: Literal["auto", "RK45", "DOP853", "Radau", "BDF", "LSODA", "RK23"] = described(
        "auto", "scipy solve_ivp method; auto: Radau for a stiff friction state (LuGre or Dahl with a closed-loop spectral "
        "radius above 2000 1/s, docs/solvers.md), else LSODA for LuGre and Dahl, DOP853 otherwise")
    rtol: PositiveFloat = described(1e-8, "relative tolerance of the solver")
    atol: PositiveFloat = described(1e-10, "absolute tolerance of the solver (state units)")
    max_step: PositiveFloat | None = described(None, "largest solver step (none: the solver's choice)", "s")
    max_events: Annotated[int, Field(ge=1)] = described(20000, "stick/slip switch budget of one run")
    max_wall_time: PositiveFloat = described(120.0, "wall-clock budget of one run", "s")
    theta_bound: PositiveFloat = described(1.5, "|θ| above this ends the run as diverged", "rad")
    position_bound: PositiveFloat = described(50.0, "|p| above this ends the run as diverged", "m")
    max_samples: Annotated[int, Field(ge=10, le=10**12)] = described(
        5_000_000, "refuse runs that would store more samples (t_final/dt_save)")
    roundoff_check: Literal["auto", "on", "off"] = described(
        "auto", "re-run at rtol/1000, atol/1000 and flag tail metrics that move beyond max(floor, 10 %) as set by "
        "round-off (docs/physics.md § Round-off sensitivity); auto: on for set-valued friction under continuous "
        "lqr/noc feedback, off for smooth friction, sampled loops and sweep points")

    @field_validator("roundoff_check", mode="before")
    @classmethod
    def _yaml_on_off(cls, v):
        # YAML 1.1 reads a bare on/off as a boolean
        return {True: "on", False: "off"}.get(v, v) if isinstance(v, bool) else v

    @model_validator(mode="after")
    def _samples(self):
        n = self.t_final / self.dt_save
        if n > self.max_samples:
            raise ValueError(
                f"t_final/dt_save = {n:.3g} samples (≈{n * 8 * 8 / 1e9:.2g} GB) exceeds max_samples = {self.max_samples}; raise max_samples to allow it"
            )
        return self


class MetricsConfig(_Model):
    """How a run is measured (docs/physics.md § Metrics)."""

    p_ref: FiniteFloat = described(0.0, "position reference of the error metrics", "m")
    tail_fraction: Annotated[float, Field(gt=0, le=1)] = described(
        0.25, "the 'tail': this last fraction of the horizon, where limit cycles and steady state are measured")
    ball_theta: PositiveFloat = described(
        0.2, "stabilised: |θ| stays below this in the tail (a bounded limit cycle counts)", "rad")
    ball_p: PositiveFloat = described(1.0, "stabilised: |p − p_ref| stays below this in the tail", "m")
    converged_tol: PositiveFloat = described(
        0.01, "converged: tail |θ| (rad) and |p − p_ref| (m) below this", "rad, m")


class Config(_Model):
    """One experiment."""

    name: str = described("experiment", "name of the run: the default result file results/<name>.h5 "
                          "(default: the config file's stem)")
    description: str = described("", "free text, stored with the result")
    plant: PlantConfig = described(CartPolePlant(), "the plant and its friction, by kind (cartpole, block, cartpole_locked)")
    controller: ControllerConfig = described(LQRController(), "the controller, by kind (lqr, noc, open_loop, velocity_pi, none)")
    compensator: CompensatorConfig = described(
        NoCompensator(), "an added compensator, by kind (none, aad, model_feedforward, lugre_observer, "
        "adaptive_coulomb, integral, dither), or a list of them (a stack: their forces add)",
        shape="mapping with kind, or a list of such mappings")
    simulation: SimulationConfig = described(SimulationConfig(), "horizon, solver and budgets")
    metrics: MetricsConfig = described(MetricsConfig(), "how the run is measured")
    rig: RigConfig = described(RigConfig(), "the rig around the loop: ideal (default) or a preset such as "
                               "quanser_ip02, with sampling, sensors, motor and track (docs/rig.md)")

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        # the name is the default result file name (results/<name>.h5) and an HDF5 attribute; one
        # definition for experiment configs and sweep files (fricctl.io.paths.check_name)
        return check_name(v)

    @model_validator(mode="before")
    @classmethod
    def _default_kinds(cls, data):
        # a plant or controller mapping without `kind:` means the common case
        if isinstance(data, dict):
            data = apply_preset(dict(data))  # a rig preset's numbers are defaults under the given fields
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
        for i, c in enumerate(self.compensators):
            self._check_aad(c, s, self._comp_path(i))
        return self

    @property
    def compensators(self) -> tuple:
        """The compensators in the order given, without ``kind: none`` (one mapping or a list)."""
        c = self.compensator
        items = c if isinstance(c, (list, tuple)) else [c]
        return tuple(x for x in items if x.kind != "none")

    @property
    def compensator_label(self) -> str:
        """The compensator kinds, ``a + b`` for a stack, ``none`` for none."""
        return " + ".join(c.kind for c in self.compensators) or "none"

    def _comp_path(self, i: int) -> str:
        return f"compensator.{i}" if isinstance(self.compensator, (list, tuple)) else "compensator"

    @staticmethod
    def _check_aad(c, s, path):
        if c.kind == "aad":
            T_id = c.id_t_final or s.t_final
            if c.id_window is not None and not (c.id_window[0] < c.id_window[1] <= T_id + 1e-9):
                raise ValueError(f"{path}.id_window: [{c.id_window[0]:g}, {c.id_window[1]:g}] must satisfy "
                                 f"t0 < t1 ≤ the identification run length {T_id:g} s")
            ng = len(c.gamma) if isinstance(c.gamma, list) else 1
            if ng > 1 and c.harmonics > 0 and c.frequencies_hz is None:
                nb = (0 if getattr(c, "bias", "none") == "none" else 1) + int(c.sign_regressor)
                n = 2 * c.harmonics + nb
                if ng not in (n, n - nb):
                    raise ValueError(f"{path}.gamma: expected a scalar or {n} values (2 per frequency"
                                     f"{', +1 for the bias and the sign regressor' if nb else ''}), got {ng}")

    @model_validator(mode="after")
    def _consistency(self):
        ctrl = controllers.get(self.controller.kind)
        why = ctrl.check(self)  # the plant it runs on
        if why:
            raise ValueError(f"controller: {why}")
        items = self.compensator if isinstance(self.compensator, (list, tuple)) else [self.compensator]
        kinds = [c.kind for c in items]
        if "none" in kinds and len(kinds) > 1:
            raise ValueError("compensator: 'none' cannot be stacked with other compensators")
        for k in set(kinds):
            if kinds.count(k) > 1:
                raise ValueError(f"compensator: {k} is given {kinds.count(k)} times (a stack takes each kind once)")
        cancel = [k for k in kinds if k in CANCELLING]
        if len(cancel) > 1:
            raise ValueError(f"compensator: {' and '.join(cancel)} each cancel the whole friction force; stack at "
                             "most one of them")
        for i, c in enumerate(self.compensators):
            where = self._comp_path(i)
            if c.kind in NEEDS_DESIGN and not isinstance(self.plant, CartPolePlant):
                raise ValueError(f"{where}: {c.kind} needs the cart-pole (a designed lqr/noc controller)")
            if c.kind == "aad" and not ctrl.feedback:
                raise ValueError(f"{where}: aad needs an lqr or noc controller")
            if c.kind == "integral" and not ctrl.lqi:
                raise ValueError(f"{where}: integral needs an lqr controller (the LQI design augments the LQR; "
                                 "a NOC with integral state is not implemented)")
            if c.kind in CANCELLING and ctrl.feedback \
                    and self.controller.design.model == "augmented":
                raise ValueError(f"{where}: {c.kind} with an augmented design would cancel the friction the design "
                                 "already contains; use controller.design.model viscous or nominal")
            if c.kind == "lugre_observer" and self.plant.friction.F_c <= 0 and c.estimate.F_c is None:
                raise ValueError(f"{where}.estimate.F_c: the LuGre observer needs F_c > 0 (g(v) > 0)")
        problems = rig_problems(self)
        if problems:
            raise ValueError(problems[0])
        return self
