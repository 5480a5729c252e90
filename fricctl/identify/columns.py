"""``--columns``: which CSV column holds each quantity, and in which unit, so a rig's file need not be renamed.

Syntax: comma-separated ``NAME=COLUMN``, each optionally followed by a scale factor ``*FACTOR`` or a
unit ``:UNIT`` (the factor that takes the column to SI)::

    --columns v=speed,F=force                 # columns named speed and force, already m/s and N
    --columns "v=speed:mm/s,F=load*9.80665"   # speed in mm/s; load in kgf (× 9.80665 N/kgf)

NAME is one of the quantities of :mod:`fricctl.identify.data` (t, u, p, v, F). Every mistake is one
line naming the file, the field of ``--columns`` and the problem: an unknown quantity or a column
the file lacks (with "did you mean"), a factor that is not a finite non-zero number, an unknown unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fricctl.errors import UserError

#: SI unit of each quantity and the units accepted for it (factor to SI)
UNITS = {
    "t": ("s", {"s": 1.0, "ms": 1e-3, "us": 1e-6, "min": 60.0}),
    "u": ("N", {"N": 1.0, "mN": 1e-3, "kN": 1e3, "kgf": 9.80665, "gf": 9.80665e-3, "lbf": 4.4482216152605}),
    "F": ("N", {"N": 1.0, "mN": 1e-3, "kN": 1e3, "kgf": 9.80665, "gf": 9.80665e-3, "lbf": 4.4482216152605}),
    "p": ("m", {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6, "in": 0.0254}),
    "v": ("m/s", {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2, "um/s": 1e-6, "m/min": 1 / 60, "mm/min": 1e-3 / 60,
                  "in/s": 0.0254}),
}


@dataclass(frozen=True)
class Column:
    """Quantity ``name`` is file column ``source`` times ``factor`` (``unit``: how it was given)."""

    name: str
    source: str
    factor: float = 1.0
    unit: str = ""

    def describe(self) -> str:
        how = f" in {self.unit}" if self.unit else (f" × {self.factor:g}" if self.factor != 1.0 else "")
        return f"{self.name} = column {self.source!r}{how}"


def parse(spec: str, path) -> list[Column]:
    """The :class:`Column` list of a ``--columns`` value; UserError (one line, naming ``path``) if malformed."""
    from fricctl.experiment.config.suggest import did_you_mean

    out: list[Column] = []
    for field_ in [f.strip() for f in str(spec).split(",")]:
        if not field_:
            continue
        if "=" not in field_:
            raise UserError(f"{path}: --columns {field_!r}: expected NAME=COLUMN[*FACTOR|:UNIT] "
                            f"(NAME one of {', '.join(UNITS)})")
        name, rest = (x.strip() for x in field_.split("=", 1))
        if name not in UNITS:
            raise UserError(f"{path}: --columns {field_!r}: {name!r} is not a quantity{did_you_mean(name, list(UNITS))}; "
                            f"expected one of {', '.join(UNITS)}")
        factor, unit = 1.0, ""
        if "*" in rest:
            rest, text = (x.strip() for x in rest.rsplit("*", 1))
            try:
                factor = float(text)
            except ValueError:
                raise UserError(f"{path}: --columns {field_!r}: scale factor {text!r} of column {rest!r} is not a "
                                "number") from None
            if not math.isfinite(factor) or factor == 0:
                raise UserError(f"{path}: --columns {field_!r}: scale factor {text!r} of column {rest!r} must be a "
                                "finite non-zero number")
        elif ":" in rest:
            rest, unit = (x.strip() for x in rest.rsplit(":", 1))
            si, known = UNITS[name]
            if unit not in known:
                raise UserError(f"{path}: --columns {field_!r}: unit {unit!r} of {name}{did_you_mean(unit, list(known))}; "
                                f"known: {', '.join(known)} (or a factor to {si}: {name}={rest}*FACTOR)")
            factor = known[unit]
        if not rest:
            raise UserError(f"{path}: --columns {field_!r}: no column name after '{name}='")
        if any(c.name == name for c in out):
            raise UserError(f"{path}: --columns: {name!r} mapped twice")
        out.append(Column(name, rest, factor, unit))
    if not out:
        raise UserError(f"{path}: --columns {spec!r}: empty; expected e.g. v=speed,F=force")
    return out


def rename(header: list[str], cols: list[Column], path, hrow: int) -> list[str]:
    """The header with each mapped source column renamed to its quantity (a file column already named
    like a mapped quantity is set aside); a source the header lacks: one line with "did you mean"."""
    from fricctl.experiment.config.suggest import did_you_mean

    names = list(header)
    for c in cols:
        if c.source not in names:
            raise UserError(f"{path}: row {hrow}: --columns {c.name}={c.source}: no column {c.source!r}"
                            f"{did_you_mean(c.source, names)}; the file's columns: {', '.join(names)}")
    targets = {c.name for c in cols}
    sources = {c.source: c.name for c in cols}
    return [sources[n] if n in sources else (f"{n} (unused)" if n in targets else n) for n in names]


__all__ = ["Column", "parse", "rename", "UNITS"]
