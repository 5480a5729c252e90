"""Options that change nothing: fields a config gives explicitly whose value cannot affect the run.

A valid config may still hold a setting the chosen models ignore (smoothing under a viscous design
model, an augmented design on a plant without friction, LuGre parameters for Coulomb friction, …).
:func:`ineffective_options` names each one; the CLI prints them as warnings, and ``--strict``
makes them errors.
"""

from __future__ import annotations

import fricctl.physics.models.registry as models
from fricctl.experiment.controllers import registry as controllers
from fricctl.experiment.config.models import Config

__all__ = ["ineffective_options", "USED_FRICTION_FIELDS"]

#: Friction fields each model reads (its declared parameters, and ``smooth_plant`` where it has something to
#: smooth: :mod:`fricctl.physics.models`); the others change nothing.
USED_FRICTION_FIELDS = {n: set(m.field_names) | ({"smooth_plant"} if m.smoothing_fields else set())
                        for n, m in models.MODELS.items()}
#: Smoothing fields each friction model's force uses: the sign (memoryless models), |v| (LuGre).
_USED_SMOOTHING = {n: set(m.smoothing_fields) for n, m in models.MODELS.items() if m.smoothing_fields}


def _with_z() -> str:
    """The friction models with a state z, for a message ("lugre")."""
    return " or ".join(models.with_state())


def _readers(field: str) -> str:
    """`` (a field of lugre)``: the models that read friction field ``field`` (empty if none does)."""
    who = [n for n, used in USED_FRICTION_FIELDS.items() if field in used]
    return f" (a field of {', '.join(who)})" if who else ""


def _given(raw, *path) -> bool:
    cur = raw
    for k in path:
        if not isinstance(cur, dict) or k not in cur:
            return False
        cur = cur[k]
    return True


def _keys(raw, *path) -> list:
    cur = raw
    for k in path:
        cur = cur.get(k) if isinstance(cur, dict) else None
    return list(cur) if isinstance(cur, dict) else []


def _rig_ineffective(cfg: Config, raw: dict) -> list[str]:
    """Rig fields that change nothing: estimator settings of another estimator, motor constants of a
    disabled motor, sensors and motor of a preset whose sampling is switched off."""
    r = cfg.rig
    out = []
    if not r.sampled:
        for sec in ("sensors", "motor"):
            for k in _keys(raw, "rig", sec):
                out.append(f"rig.{sec}.{k}: has no effect without sampling (rig.sampling.rate_hz)")
        return out
    if r.sensors.velocity != "lowpass" and _given(raw, "rig", "sensors", "cutoff_hz"):
        out.append(f"rig.sensors.cutoff_hz: has no effect with velocity {r.sensors.velocity} (only lowpass)")
    if r.sensors.velocity != "observer" and _given(raw, "rig", "sensors", "process_noise"):
        out.append(f"rig.sensors.process_noise: has no effect with velocity {r.sensors.velocity} (only observer)")
    c = cfg.controller
    if r.motor.enabled and getattr(c, "u_max", None) is not None and _given(raw, "controller", "u_max") \
            and not any(k.kind == "integral" and k.anti_windup for k in cfg.compensators):
        out.append(f"controller.u_max: has no effect with the motor (rig.motor.enabled): the loop limits the motor "
                   f"voltage to ±rig.motor.V_max = {r.motor.V_max:g} V and does not clip the force")
    if not r.motor.enabled:
        for k in _keys(raw, "rig", "motor"):
            if k != "enabled":
                out.append(f"rig.motor.{k}: has no effect with the motor disabled (rig.motor.enabled: false)")
    return out


def ineffective_options(cfg: Config, raw: dict) -> list[str]:
    """``field: why it changes nothing`` for every explicitly given field ``raw`` holds that ``cfg`` ignores."""
    out = []
    fr = cfg.plant.friction
    model, law = fr.model, fr.law
    for k in _keys(raw, "plant", "friction"):
        if k != "model" and k not in USED_FRICTION_FIELDS.get(model, set()):
            out.append(f"plant.friction.{k}: has no effect with friction model {model}{_readers(k)}")
    if fr.smooth_plant is not None and model in _USED_SMOOTHING:
        for k in _keys(raw, "plant", "friction", "smooth_plant"):
            if k not in _USED_SMOOTHING[model]:
                out.append(f"plant.friction.smooth_plant.{k}: has no effect on {model} friction "
                           f"(it uses only {', '.join(sorted(_USED_SMOOTHING[model]))})")
    c = cfg.controller
    if controllers.get(c.kind).feedback and cfg.plant.kind == "cartpole":
        d = c.design
        if d.model != "augmented":
            for k in ("smoothing", "z_source", "observer_gain"):
                if _given(raw, "controller", "design", k):
                    out.append(f"controller.design.{k}: has no effect with design model {d.model} "
                               "(only an augmented design model is smoothed or has z)")
        else:
            same = law.design_as  # the design kind an augmented design of this model amounts to
            if same is not None:
                out.append(f"controller.design.model: augmented with friction model {model} is the {same} design "
                           "(there is nothing to smooth)")
            used = _USED_SMOOTHING.get(model, set())
            for k in _keys(raw, "controller", "design", "smoothing"):
                if used and k not in used:
                    out.append(f"controller.design.smoothing.{k}: has no effect on the augmented {model} design "
                               f"(it uses only {', '.join(sorted(used))})")
            if not law.n_states:
                for k in ("z_source", "observer_gain"):
                    if _given(raw, "controller", "design", k):
                        out.append(f"controller.design.{k}: has no effect: only an augmented design of {_with_z()} has z")
        if _given(raw, "controller", "q_z") and not (d.model == "augmented" and law.n_states):
            out.append(f"controller.q_z: has no effect: only an augmented design of {_with_z()} has z")
    out += _rig_ineffective(cfg, raw)
    stack = isinstance(cfg.compensator, (list, tuple))
    raw_comp = raw.get("compensator") if isinstance(raw, dict) else None
    for i, comp in enumerate(cfg.compensators):
        where = f"compensator.{i}" if stack else "compensator"
        sub = raw_comp[i] if stack and isinstance(raw_comp, list) and i < len(raw_comp) else raw_comp
        raw_c = {"compensator": sub if isinstance(sub, dict) else {}}
        if comp.kind == "aad":
            if comp.frequencies_hz is not None:
                for k in ("harmonics", "power_threshold", "id_t_final", "id_window"):
                    if _given(raw_c, "compensator", k):
                        out.append(f"{where}.{k}: has no effect: frequencies_hz skips the identification")
            elif comp.harmonics > 0 and _given(raw_c, "compensator", "power_threshold"):
                out.append(f"{where}.power_threshold: has no effect unless harmonics = 0 (automatic)")
            if not comp.sign_regressor and _given(raw_c, "compensator", "v_eps"):
                out.append(f"{where}.v_eps: has no effect without sign_regressor")
        if comp.kind == "model_feedforward" and not comp.breakaway_assist and _given(raw_c, "compensator", "u_eps"):
            out.append(f"{where}.u_eps: has no effect without breakaway_assist")
        if comp.kind == "integral" and comp.anti_windup and _given(raw_c, "compensator", "anti_windup") \
                and getattr(c, "u_max", None) is None:
            motor = " (the motor's V_max is not watched)" if cfg.rig.motor.enabled else ""
            out.append(f"{where}.anti_windup: has no effect without controller.u_max: nothing saturates the "
                       f"controller's force{motor}")
    return out
