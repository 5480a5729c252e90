"""The ``rig:`` section: sampled-data control, sensors, motor, track, and the rig presets (docs/rig.md).

Every block is off by default (``rig: ideal``): the continuous controller sees the exact state and
applies any force on an infinite track. ``rig: quanser_ip02`` (or ``rig: {preset: quanser_ip02,
…}``) fills in the defaults of :data:`fricctl.physics.rig.QUANSER_IP02` (:func:`apply_preset`):
the plant's masses, length, pivot damping and B_eq (as the viscous coefficient F_v), the motor,
the encoder resolutions, the track's end stops and the sample rate. Any field the config gives
wins, field by field; the stored resolved config holds the values used.
"""

from __future__ import annotations

import functools
from typing import Annotated, Literal

from pydantic import Field, model_validator

from fricctl.experiment.config.base import NonNegFloat, PositiveFloat, _Model, described
from fricctl.experiment.controllers import registry as controllers
from fricctl.physics.rig import PRESETS, MotorParams

_MP = MotorParams  # the motor defaults live there
Efficiency = Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)]


class SamplingConfig(_Model):
    """Sampled-data control: the controller runs at t_k = k/rate_hz and its command is held (ZOH)."""

    rate_hz: PositiveFloat | None = described(
        None, "control sample rate; none: the continuous loop. 1/rate_hz and simulation.dt_save must be whole "
        "multiples of one another", "Hz")
    delay_samples: Annotated[int, Field(ge=0)] = described(
        0, "computation delay: the command computed at t_k is applied at t_{k+d}", "samples")
    discretize: Literal["none", "zoh"] = described(
        "none", "LQR design: none (the continuous gain, sampled) or zoh (discrete Riccati on the ZOH-discretised "
        "design model); the NOC keeps its continuous design")
    slew: PositiveFloat | None = described(
        None, "largest change of the applied command per sample (none: no limit)", "V (motor) or N")


class SensorsConfig(_Model):
    """Encoders and velocity estimation (used only with sampling.rate_hz)."""

    resolution_p: PositiveFloat | None = described(None, "cart encoder resolution (none: exact)", "m/count")
    resolution_theta: PositiveFloat | None = described(None, "pendulum encoder resolution (none: exact)", "rad/count")
    noise_p: NonNegFloat = described(0.0, "standard deviation of Gaussian noise on the measured p", "m")
    noise_theta: NonNegFloat = described(0.0, "standard deviation of Gaussian noise on the measured θ", "rad")
    seed: Annotated[int, Field(ge=0)] = described(0, "seed of the run's noise generator")
    velocity: Literal["exact", "difference", "lowpass", "observer"] = described(
        "exact", "how v and ω are obtained: exact (idealised: the true values), difference (backward difference), "
        "lowpass (difference + first-order low-pass at cutoff_hz), observer (steady-state Kalman filter on the "
        "design model)")
    cutoff_hz: PositiveFloat = described(50.0, "cut-off of the lowpass velocity filter", "Hz")
    process_noise: PositiveFloat = described(
        1.0, "observer: standard deviation of the force disturbance the Kalman filter assumes", "N")


class MotorConfig(_Model):
    """DC motor with gearbox and back-EMF, F = a V − b v (inductance neglected); sampled loops only."""

    enabled: bool = described(False, "drive the cart by the motor (false: an ideal force actuator)")
    command: Literal["force", "voltage"] = described(
        "force", "the controller's output: force (inverted ideally to V = (u + b v̂)/a, up to V_max) or voltage "
        "(the LQR is designed on the plant with the motor)")
    R_m: PositiveFloat = described(_MP.R_m, "armature resistance", "Ω")
    k_t: PositiveFloat = described(_MP.k_t, "torque constant", "N m/A")
    k_m: PositiveFloat = described(_MP.k_m, "back-EMF constant", "V s/rad")
    eta_m: Efficiency = described(_MP.eta_m, "motor efficiency, in (0, 1]", "1")
    K_g: PositiveFloat = described(_MP.K_g, "gearbox ratio", "1")
    eta_g: Efficiency = described(_MP.eta_g, "gearbox efficiency, in (0, 1]", "1")
    r_mp: PositiveFloat = described(_MP.r_mp, "motor pinion radius", "m")
    J_m: NonNegFloat = described(_MP.J_m, "rotor inertia (the preset adds η_g K_g² J_m/r_mp² to the cart mass M)",
                                 "kg m²")
    V_max: PositiveFloat = described(_MP.V_max, "amplifier voltage limit |V| ≤ V_max", "V")

    def to_params(self) -> MotorParams:
        return MotorParams(**{k: getattr(self, k) for k in MotorParams.__dataclass_fields__})


class TrackConfig(_Model):
    """Finite track: end stops at ±half_length about the centre."""

    half_length: PositiveFloat | None = described(
        None, "end stops at p = ±half_length; reaching one ends the run as hit_track_limit (none: infinite track)",
        "m")


class RigConfig(_Model):
    """The rig around the loop: preset, sampling, sensors, motor, track (docs/rig.md)."""

    preset: Literal["ideal", "quanser_ip02"] = described(
        "ideal", "ideal (the idealised loop) or quanser_ip02 (its numbers become the defaults of plant and rig)")
    sampling: SamplingConfig = described(SamplingConfig(), "sampled-data control")
    sensors: SensorsConfig = described(SensorsConfig(), "encoders and velocity estimation")
    motor: MotorConfig = described(MotorConfig(), "DC motor drive")
    track: TrackConfig = described(TrackConfig(), "track end stops")

    @model_validator(mode="before")
    @classmethod
    def _name_only(cls, data):
        return {"preset": data} if isinstance(data, str) else data

    @property
    def sampled(self) -> bool:
        return self.sampling.rate_hz is not None


def preset_defaults(name: str) -> dict:
    """The config defaults of a preset, as a nested mapping (plant fields and rig sections)."""
    P = PRESETS[name]
    e = P.encoders
    return {
        "plant": {"M": P.M, "m": P.pole_mass, "l": P.pole_com, "b_p": P.b_p, "friction": {"F_v": P.B_eq}},
        "rig": {"sampling": {"rate_hz": P.sample_rate_hz},
                "sensors": {"resolution_p": e.cart_resolution, "resolution_theta": e.pendulum_resolution,
                            "velocity": "lowpass"},
                "motor": {"enabled": True, **{k: getattr(P.motor, k) for k in MotorParams.__dataclass_fields__}},
                "track": {"half_length": P.position_limit}},
    }


def _under(defaults: dict, given: dict) -> dict:
    """``given`` with ``defaults`` filled in where it has no value (nested mappings merged key by key)."""
    out = dict(defaults)
    for k, v in given.items():
        out[k] = _under(defaults[k], v) if isinstance(v, dict) and isinstance(defaults.get(k), dict) else v
    return out


def apply_preset(data):
    """The raw config mapping with its rig preset's defaults under it (an unknown name is left for the
    validator to refuse). The preset's plant numbers apply to a cart-pole plant only."""
    if not isinstance(data, dict) or "rig" not in data:
        return data
    rig = data["rig"]
    name = rig if isinstance(rig, str) else rig.get("preset") if isinstance(rig, dict) else None
    if name not in PRESETS:
        return data
    d = preset_defaults(name)
    rig = {"preset": name} if isinstance(rig, str) else rig
    out = dict(data)
    out["rig"] = _under(d["rig"], rig)
    plant = data.get("plant", {})
    if isinstance(plant, dict) and plant.get("kind", "cartpole") == "cartpole":
        # M = cart + the rotor's reflected mass η_g K_g² J_m / r_mp² of the motor as configured
        # (a changed gearbox or rotor changes the cart mass the dynamics see)
        motor = out["rig"].get("motor", {})
        if isinstance(motor, dict):
            try:
                mp = MotorParams(**{k: float(motor[k]) for k in ("eta_g", "K_g", "J_m", "r_mp") if k in motor})
                d["plant"]["M"] = PRESETS[name].cart_mass + mp.reflected_mass
            except (TypeError, ValueError, ZeroDivisionError):
                pass  # a bad motor field: the validator names it
        out["plant"] = _under(d["plant"], plant)
    return out


@functools.cache
def _defaults() -> tuple:
    """The default sensors, motor and sampling sections (compared against, never handed out)."""
    return SensorsConfig(), MotorConfig(), SamplingConfig()


def rig_problems(cfg) -> list[str]:
    """Cross-section checks of the rig section (``field: problem``), given the whole Config."""
    r = cfg.rig
    out = []
    s = r.sampling
    sim = cfg.simulation
    c = cfg.controller
    if r.motor.command == "voltage" and not r.motor.enabled:
        out.append("rig.motor.command: voltage needs a motor model (rig.motor.enabled: true)")
    if not r.sampled:
        if r.preset != "ideal":  # a preset with sampling switched off: its plant and track, continuous
            return out
        for name, sec, dflt in zip(("sensors", "motor", "sampling"), (r.sensors, r.motor, s), _defaults()):
            if sec != dflt and (name != "motor" or sec.enabled):
                out.append(f"rig.{name}: needs a sampled loop (rig.sampling.rate_hz)")
        return out
    T = 1.0 / s.rate_hz
    n_k = sim.t_final * s.rate_hz
    if n_k > sim.max_samples:  # the sampled loop stores every controller sample: its memory, not dt_save's
        out.append(f"rig.sampling.rate_hz: {s.rate_hz:g} Hz over simulation.t_final = {sim.t_final:g} s is "
                   f"{n_k:.3g} controller samples, more than simulation.max_samples = {sim.max_samples}; lower "
                   "the rate (a real rig samples at 1e2-1e4 Hz) or raise max_samples")
        return out
    n_k = int(round(n_k))
    if s.delay_samples >= max(n_k, 1):
        out.append(f"rig.sampling.delay_samples: {s.delay_samples} samples is not shorter than the run "
                   f"({sim.t_final:g} s = {n_k} samples)")
    hi, lo = max(T, sim.dt_save), min(T, sim.dt_save)
    if abs(hi / lo - round(hi / lo)) > 1e-9 * hi / lo:
        out.append(f"rig.sampling.rate_hz: the sample period {T:g} s and simulation.dt_save {sim.dt_save:g} s must "
                   "be whole multiples of one another")
    ctrl = controllers.get(c.kind)
    if s.discretize == "zoh" and ctrl.zoh is False:
        out.append("rig.sampling.discretize: zoh applies to the LQR only; the NOC keeps its continuous design "
                   "(use discretize: none)")
    if ctrl.unsampled:
        out.append(f"rig.sampling: {ctrl.unsampled} (use rig: ideal)")
    if any(x.kind == "integral" for x in cfg.compensators):  # the LQI is designed continuous, on force input
        if s.discretize == "zoh":
            out.append("rig.sampling.discretize: zoh applies to the plain LQR; with the integral compensator the "
                       "LQI keeps its continuous design (use discretize: none)")
        if r.motor.enabled and r.motor.command == "voltage":
            out.append("rig.motor.command: voltage with the integral compensator is not supported (the block adds "
                       "a force; use command: force)")
    if cfg.plant.kind != "cartpole":
        out.append("rig.sampling: only the cart-pole runs sampled")
    if r.sensors.velocity == "observer" and c.kind == "none":
        out.append("rig.sensors.velocity: the observer needs a designed controller (lqr or noc)")
    return out


__all__ = ["RigConfig", "SamplingConfig", "SensorsConfig", "MotorConfig", "TrackConfig", "apply_preset",
           "preset_defaults", "rig_problems"]
