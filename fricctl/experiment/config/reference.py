"""The config's reference for users: JSON Schema and the Markdown field tables of docs/config.md.

Everything in the tables comes from the models: the description and unit of each field
(:func:`~fricctl.experiment.config.base.described`), its default, its bounds (the pydantic
constraints: gt, ge, lt, le, lengths) and its type as a reader writes it in YAML (``mapping``,
``list of numbers``, a ``[t0, t1]`` window, one of the literal choices, a section below).
"""

from __future__ import annotations

import typing

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from fricctl.experiment.config.models import Config

__all__ = ["json_schema", "config_reference_markdown", "type_text", "bounds_text"]

_SCALARS = {float: "number", int: "integer", str: "text", bool: "true/false"}


def json_schema() -> dict:
    """JSON Schema of an experiment config (``fricctl schema``)."""
    return Config.model_json_schema()


def _strip(ann):
    """(base annotation, constraint metadata, optional?) with Annotated and ``| None`` unwrapped."""
    meta, optional = [], False
    while True:
        origin, args = typing.get_origin(ann), typing.get_args(ann)
        if origin is typing.Annotated:
            ann = args[0]
            for m in args[1:]:
                meta += list(m.metadata) if isinstance(m, FieldInfo) else [m]
        elif origin in (typing.Union, getattr(__import__("types"), "UnionType", None)) and type(None) in args:
            optional = True
            rest = [a for a in args if a is not type(None)]
            ann = rest[0] if len(rest) == 1 else typing.Union[tuple(rest)]
        else:
            return ann, meta, optional


def bounds_text(meta) -> str:
    """``> 0``, ``0 … 50``, ``(0, 1)``, ``2 values`` … from pydantic/annotated-types constraints."""
    lo = hi = None
    parts = []
    for m in meta:
        if isinstance(m, at.Gt):
            lo = ("(", m.gt)
        elif isinstance(m, at.Ge):
            lo = ("[", m.ge)
        elif isinstance(m, at.Lt):
            hi = (")", m.lt)
        elif isinstance(m, at.Le):
            hi = ("]", m.le)
        elif isinstance(m, at.MinLen) and m.min_length:
            parts.append(f"≥ {m.min_length} values")
        elif isinstance(m, at.MaxLen):
            parts.append(f"≤ {m.max_length} values")
    num = ""
    if lo and hi:
        num = f"{lo[1]:g} … {hi[1]:g}" if (lo[0], hi[0]) == ("[", "]") else f"{lo[0]}{lo[1]:g}, {hi[1]:g}{hi[0]}"
    elif lo:
        num = f"{'>' if lo[0] == '(' else '≥'} {lo[1]:g}"
    elif hi:
        num = f"{'<' if hi[0] == ')' else '≤'} {hi[1]:g}"
    if len(parts) == 2 and parts[0][2:].split()[0] == parts[1][2:].split()[0]:
        parts = [f"{parts[0][2:].split()[0]} values"]
    return ", ".join(p for p in [num, *parts] if p)


def _models(ann) -> list:
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return [ann]
    return [m for a in typing.get_args(ann) for m in _models(a)]


def type_text(f: FieldInfo) -> tuple[str, str]:
    """(type as written in YAML, bounds) of a field."""
    extra = f.json_schema_extra if isinstance(f.json_schema_extra, dict) else {}
    ann, meta, optional = _strip(f.annotation)
    meta = list(f.metadata) + meta
    inner_bounds = ""
    if extra.get("shape"):
        text = str(extra["shape"])
    elif typing.get_origin(ann) is typing.Literal:
        text = "one of " + ", ".join(f"`{a}`" for a in typing.get_args(ann))
    elif _models(ann):
        ms = _models(ann)
        text = "section" if len(ms) == 1 else "section, by `kind`: " + ", ".join(
            f"`{m.model_fields['kind'].default}`" for m in ms)
    elif typing.get_origin(ann) is list:
        el, el_meta, _ = _strip(typing.get_args(ann)[0])
        text, inner_bounds = f"list of {_SCALARS.get(el, 'values')}s", bounds_text(el_meta)
    elif typing.get_origin(ann) is dict:
        k, v = typing.get_args(ann)
        v, v_meta, _ = _strip(v)
        text, inner_bounds = f"mapping: {_SCALARS.get(k, 'key')} → {_SCALARS.get(v, 'value')}", bounds_text(v_meta)
    else:
        text = _SCALARS.get(ann, getattr(ann, "__name__", str(ann)))
    if optional:
        text += ", or none"
    bounds = bounds_text(meta)
    if inner_bounds:
        bounds = ", ".join(b for b in (f"each {inner_bounds}", bounds) if b)
    return text, bounds


def _default_text(f: FieldInfo) -> str:
    d = f.default
    if isinstance(d, BaseModel):
        return "(section below)" if "kind" not in type(d).model_fields else f"`kind: {d.kind}`"
    if d is None:
        return "none"
    if isinstance(d, str):
        return f"`{d}`" if d else '`""`'
    if isinstance(d, float):
        return f"`{d:g}`"
    return f"`{d}`"


def _esc(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def config_reference_markdown() -> str:
    """Markdown reference of every config field (type, default, unit, bounds, description), from the models."""
    lines = ["# Config reference", "",
             "Generated from `fricctl/experiment/config/` by `fricctl schema --markdown`; do not edit by hand. "
             "Unknown keys are errors (with a suggestion for a near miss). Units are SI (m, kg, s, N, rad). "
             "Sections with a `kind` (plant, controller, compensator) take the fields of the kind given. "
             "Sweep files are described in [sweeps.md](sweeps.md).", ""]
    sections: list = []  # (model, prefix, heading, kind of the section it sits in)

    def collect(model, prefix: str, heading: str, ctx: str):
        if any(m is model and p == prefix for m, p, _, _ in sections):
            return
        sections.append((model, prefix, heading, ctx))
        kind = model.model_fields.get("kind")
        own = f"{prefix.rstrip('.')} kind {kind.default}" if kind is not None else ctx
        for name, f in model.model_fields.items():
            for m in _models(_strip(f.annotation)[0]):
                k = m.model_fields.get("kind")
                collect(m, f"{prefix}{name}.", f"`{prefix}{name}`" + (f" with `kind: {k.default}`" if k else ""), own)

    collect(Config, "", "Top level", "")
    shared = {p for _, p, _, _ in sections if sum(q == p for _, q, _, _ in sections) > 1}
    for model, prefix, heading, ctx in sections:
        if prefix in shared and "kind:" not in heading and ctx:
            heading += f" ({ctx})"
        doc = (model.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
        lines.extend([f"## {heading}", ""] + ([doc, ""] if doc else [])
                     + ["| field | type | default | unit | bounds | description |", "|---|---|---|---|---|---|"])
        for name, f in model.model_fields.items():
            typ, bounds = type_text(f)
            extra = f.json_schema_extra if isinstance(f.json_schema_extra, dict) else {}
            lines.append(f"| `{prefix}{name}` | {_esc(typ)} | {_esc(_default_text(f))} | {_esc(extra.get('unit', ''))} "
                         f"| {_esc(bounds)} | {_esc(f.description or '')} |")
        lines.append("")
    return "\n".join(lines) + "\n"
