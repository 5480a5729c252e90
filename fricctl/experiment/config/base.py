"""What every config section shares: the number types, the strict base model, the input-size guard."""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


def described(default, description: str, unit: str = "", shape: str = "", **kw):
    """A pydantic ``Field`` with its description, unit and (for the reference) the shape a reader writes.

    ``unit`` and ``shape`` go into the JSON Schema as ``unit`` and ``shape`` and into docs/config.md.
    """
    extra = {k: v for k, v in (("unit", unit), ("shape", shape)) if v}
    return Field(default, description=description, json_schema_extra=extra or None, **kw)


class _Model(BaseModel):
    # unknown keys are errors (a typo must not be a silently ignored setting); defaults are validated too
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


def _check_small(value, name: str, max_len: int, max_depth: int) -> None:
    """Refuse oversized or deeply nested input before numpy expands it (YAML alias bombs)."""
    stack = [(value, 0)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, (list, tuple)):
            if d >= max_depth or len(v) > max_len:
                raise ValueError(f"{name} has too many entries or is nested too deeply")
            stack.extend((x, d + 1) for x in v)
        elif isinstance(v, dict):
            raise ValueError(f"{name} must be numbers (scalar, list or matrix), not a mapping")


def is_finite_number(x) -> bool:
    """True for an int or float that is neither NaN nor ±inf."""
    return isinstance(x, (int, float)) and math.isfinite(x)
