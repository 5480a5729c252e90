"""The config's reference for users: JSON Schema and the Markdown field table (docs/config.md)."""

from __future__ import annotations

import re
import typing

from pydantic import BaseModel

from fricctl.experiment.config.models import Config


def json_schema() -> dict:
    """JSON Schema of an experiment config (``fricctl schema``)."""
    return Config.model_json_schema()


def config_reference_markdown() -> str:
    """Markdown reference of every config field (type, default, description), from the models."""

    def tname(ann) -> str:
        s = str(ann).replace("typing.", "")
        s = s.replace("<class '", "").replace("'>", "")
        s = re.sub(r"fricctl\.(?:\w+\.)+", "", s)  # module paths of the models: keep the class name
        if "Annotated[" in s:  # drop pydantic constraint metadata: keep the base type
            base = s.split("Annotated[", 1)[1].split(",", 1)[0]
            s = f"{base} or None" if s.startswith("Optional") else base
        return s.replace("|", "\\|")

    seen: set = set()
    lines = ["# Config reference", "", "Generated from `fricctl/experiment/config/` (`fricctl schema --markdown`). "
             "Unknown keys are errors. Units: SI (m, kg, s, N, rad).", ""]

    def walk(model, prefix: str, title: str):
        if model in seen and prefix:
            pass
        seen.add(model)
        lines.extend([f"## {title}", "", (model.__doc__ or "").strip().splitlines()[0] if model.__doc__ else "", "",
                      "| field | type | default | description |", "|---|---|---|---|"])
        subs = []
        for name, f in model.model_fields.items():
            d = f.default
            if isinstance(d, BaseModel):
                d = "(see below)"
            lines.append(f"| `{prefix}{name}` | {tname(f.annotation)} | `{d}` | {(f.description or '').replace('|', chr(92) + '|')} |")
            ann = f.annotation
            for arg in (typing.get_args(ann) or (ann,)):
                for a2 in (typing.get_args(arg) or (arg,)):
                    if isinstance(a2, type) and issubclass(a2, BaseModel):
                        subs.append((a2, f"{prefix}{name}.", f"`{prefix}{name}` — {a2.__name__}"))
        lines.append("")
        for m, p, t in subs:
            walk(m, p, t)

    walk(Config, "", "Config (top level)")
    return "\n".join(lines) + "\n"
