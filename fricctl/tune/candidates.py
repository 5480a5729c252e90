"""The designs ``fricctl tune`` compares: a controller (with its design model) and a compensator (or a stack).

The default set is the compensator benchmark's (``configs/benchmarks/compensators.yaml``: LQR on the
viscous design with each compensator, the stack integral + LuGre observer, both AADs), plus the NOC of
orders 3 and 5 alone and with the model feedforward, and the augmented designs (LQR and NOC 3 on the
fitted model, smoothed: sigmoid sign for a static model, sqrt |v| for LuGre). The mismatch settings of the
benchmark (estimate.scale 0.7 / 1.3) are not candidates: the mismatch is what the samples supply.

``--candidates FILE.yaml``: a YAML list of ``{name?, controller: {...}, compensator: ...}`` (the
compensator a mapping, a list of mappings, or left out for none).

Every candidate's controller is designed on the **nominal** identified friction: ``fricctl tune`` sets its
``controller.design.friction`` to the fit's estimates, so the design (and the compensators' default
estimates, the z observer, the AAD's design friction) stays that one design while the plant's friction is
each sample's.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

from fricctl.errors import ConfigError

#: Keys of one entry of a candidates file.
CANDIDATE_KEYS = ("name", "controller", "compensator")


@dataclass
class Candidate:
    name: str
    controller: dict
    compensator: object  # a mapping or a list of mappings
    skipped: str = ""  # why it does not run (empty: it runs)
    engine: str = ""  # "batched" | "single" (after the check)
    meta: dict = field(default_factory=dict)


def compensator_text(comp) -> str:
    from fricctl.report.compensators import compensator_label

    return compensator_label(comp)[0]


def controller_text(c: dict) -> str:
    kind = str(c.get("kind", "lqr"))
    d = c.get("design") or {}
    out = kind + (str(c["order"]) if c.get("order") is not None else "")  # noc3, noc5
    model = d.get("model", "viscous")
    if model != "viscous":
        out += f" ({model})"
    return out


def default_candidates(model: str) -> list[Candidate]:
    """The default set for a fit of ``model`` (at least 12 designs, see the module docstring)."""
    # the augmented designs smooth what the model's force reads (its declaration): |v| (LuGre, Dahl) or sign(v)
    from fricctl.physics.models.registry import get as friction_model

    reads_abs = "abs" in friction_model(model).smoothing_fields
    aug_sm = {"abs": "sqrt", "eps": 1.0e-4} if reads_abs else {"sign": "sigmoid", "a": 10.0}
    lqr = {"kind": "lqr", "design": {"model": "viscous"}}
    noc3 = {"kind": "noc", "order": 3, "design": {"model": "viscous"}}
    noc5 = {"kind": "noc", "order": 5, "design": {"model": "viscous"}}
    out = []
    comps = [
        {"kind": "none"},
        {"kind": "model_feedforward"},
        {"kind": "lugre_observer"},
        {"kind": "adaptive_coulomb"},
        {"kind": "integral"},
        {"kind": "dither", "amplitude": 1.0, "frequency_hz": 10.0},
        [{"kind": "integral"}, {"kind": "lugre_observer"}],
        {"kind": "aad"},
        {"kind": "aad", "sigma": 0.1, "bias": "cancel", "sign_regressor": True},
    ]
    for c in comps:
        out.append((lqr, c))
    out += [(noc3, {"kind": "none"}), (noc5, {"kind": "none"}), (noc3, {"kind": "model_feedforward"}),
            ({"kind": "lqr", "design": {"model": "augmented", "smoothing": aug_sm}}, {"kind": "none"}),
            ({"kind": "noc", "order": 3, "design": {"model": "augmented", "smoothing": aug_sm}}, {"kind": "none"})]
    return [Candidate(f"{controller_text(c)} + {compensator_text(k)}", copy.deepcopy(c), copy.deepcopy(k))
            for c, k in out]


def load_candidates(path: str | Path) -> list[Candidate]:
    """A candidates file: a YAML list of ``{name?, controller, compensator?}`` (one-line errors with the line)."""
    import yaml

    from fricctl.experiment.config.suggest import did_you_mean

    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: no such file")
    text = path.read_text(encoding="utf-8", errors="replace")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else str(path)
        raise ConfigError(f"{where}: not valid YAML ({getattr(exc, 'problem', None) or exc})") from None
    at = _locator(str(path), text)
    if isinstance(data, dict) and "candidates" in data:
        data = data["candidates"]
        at0 = lambda *p: at("candidates", *p)  # noqa: E731
    else:
        at0 = at
    if not isinstance(data, list) or not data:
        raise ConfigError(f"{path}: expected a non-empty list of candidates ({{name?, controller, compensator?}})")
    out, names = [], set()
    for i, e in enumerate(data):
        if not isinstance(e, dict):
            raise ConfigError(f"{at0(i)}: candidate {i}: expected a mapping with controller (and compensator)")
        bad = [k for k in e if k not in CANDIDATE_KEYS]
        if bad:
            raise ConfigError(f"{at0(i, bad[0])}: candidate {i}: {bad[0]}: unknown key"
                              f"{did_you_mean(str(bad[0]), CANDIDATE_KEYS)} (expected {', '.join(CANDIDATE_KEYS)})")
        ctrl = e.get("controller")
        if not isinstance(ctrl, dict):
            raise ConfigError(f"{at0(i)}: candidate {i}: controller: expected a mapping (e.g. {{kind: lqr}})")
        comp = e.get("compensator", {"kind": "none"})
        if comp is None:
            comp = {"kind": "none"}
        if not isinstance(comp, (dict, list)):
            raise ConfigError(f"{at0(i, 'compensator')}: candidate {i}: compensator: expected a mapping or a list")
        name = str(e.get("name") or f"{controller_text(ctrl)} + {compensator_text(comp)}")
        if name in names:
            raise ConfigError(f"{at0(i)}: candidate {i}: name {name!r} given twice")
        names.add(name)
        out.append(Candidate(name, copy.deepcopy(ctrl), copy.deepcopy(comp), meta={"line": at0(i)}))
    return out


def _locator(src: str, text: str):
    """``at(*path)`` → ``"src:LINE"`` of the YAML node at ``path`` (mapping keys and list indices)."""
    import yaml

    try:
        root = yaml.compose(text)
    except yaml.YAMLError:
        root = None

    def at(*path) -> str:
        node, line = root, None
        for k in path:
            if isinstance(node, yaml.SequenceNode) and isinstance(k, int) and k < len(node.value):
                node = node.value[k]
            elif isinstance(node, yaml.MappingNode):
                hit = next(((kn, vn) for kn, vn in node.value if kn.value == str(k)), None)
                if hit is None:
                    break
                line = hit[0].start_mark.line + 1
                node = hit[1]
                continue
            else:
                break
            line = node.start_mark.line + 1
        return f"{src}:{line}" if line else src

    return at


def pinned(c: Candidate, nominal_friction: dict) -> dict:
    """The candidate's controller with ``design.friction`` set to the nominal identified friction (a value the
    user gave there is kept)."""
    from fricctl.experiment.controllers import registry as controllers

    ctrl = copy.deepcopy(c.controller)
    try:
        feedback = controllers.get(str(ctrl.get("kind", "lqr"))).feedback  # designed on the design model
    except ConfigError:
        return ctrl  # an unknown kind: the config's validation names it (the candidate is skipped)
    if feedback:
        d = ctrl.setdefault("design", {})
        if not isinstance(d, dict):
            return ctrl  # the config's validation names the problem
        given = d.get("friction") or {}
        d["friction"] = {**nominal_friction, **given}
    return ctrl


__all__ = ["Candidate", "default_candidates", "load_candidates", "pinned", "compensator_text", "controller_text"]
