"""``fricctl validate``: check an experiment config or a sweep file without simulating."""

from __future__ import annotations

import math
from pathlib import Path
from typing import List

import typer

from fricctl.term import echo

#: Sweeps up to this many points are resolved point by point; larger ones get each axis value checked
#: on the base (every point is still validated before a sweep runs).
FULL_CHECK_POINTS = 5000


def is_sweep_file(data: dict) -> bool:
    """A sweep file has ``axes``, ``base`` or ``base_config`` at its top level (an experiment config has none)."""
    return isinstance(data, dict) and bool({"axes", "base", "base_config"} & set(data))


def warn(line: str) -> None:
    """One warning line on stderr."""
    typer.echo(f"fricctl: warning: {line}", err=True)


def check_sweep_options(sw, strict: bool) -> None:
    """Warn about options of a sweep's base (with the first value of every axis) that change nothing."""
    from fricctl.experiment.config import set_dotted, validate
    from fricctl.experiment.config.loading import check_ineffective

    data = sw.base
    for ax in sw.axes:
        data = _linked(set_dotted(data, ax.name, ax.values[0], what=f"{sw.source}: axes."), sw.link, ax.name,
                       ax.values[0])
    pl = sw.places or {}
    sweep_src, sweep_text = pl.get("sweep", (sw.source, None))

    def place_of(line: str) -> str:
        """Where the field of a warning is given: --set/--axis, the sweep's set: or axes: line, or the base's."""
        from fricctl.experiment.config.loading import file_line, warning_place

        fld = line.split(": ", 1)[0]
        under = lambda key: fld == key or fld.startswith(key + ".") or key.startswith(fld + ".")  # noqa: E731
        for key in reversed(pl.get("axes_cli", [])):
            if under(key):
                return f"{sw.source}: --axis {line}" if fld == key else f"{sw.source}: --axis {key}: {line}"
        for sec in ("axes", "set"):  # a key of these sections is a whole dotted name
            for key in pl.get(sec, []):
                if under(key):
                    at = file_line([key], [(sweep_src, sweep_text, (sec,))]) or sw.source
                    return f"{at}: {line}" if fld == key else f"{at}: {sec}.{key}: {line}"
        return warning_place(line, sw.source, [pl["base"]] if pl.get("base") else [], pl.get("set_cli", []))

    check_ineffective(validate(data, sw.source), data, sw.source, strict, warn, place=place_of)


def check_sweep(path: Path, set_: list, strict: bool = False) -> str:
    """Validate a sweep file: its keys, axes and study, each axis value on the base (errors name the
    axis's line), then every point of grids up to :data:`FULL_CHECK_POINTS`; the one-line summary."""
    from fricctl.experiment.config import read_yaml, set_dotted, validate
    from fricctl.sweep import load_sweep, resolve
    from fricctl.sweep.spec import locator

    sw = load_sweep(path, set_cli=set_)
    check_sweep_options(sw, strict)
    at = locator(str(path), read_yaml(path)[1])
    for dim in sw.dims:  # one dimension (an axis or a zip group) at a time, the others at the base value
        for j in range(len(dim[0])):
            data = sw.base
            for ax in dim:
                data = set_dotted(data, ax.name, ax.values[j], what=f"{at('axes', ax.name)}: axes.")
                data = _linked(data, sw.link, ax.name, ax.values[j])
            label = ", ".join(f"{ax.name}={ax.values[j]!r}" for ax in dim)
            validate(data, f"{at('axes', dim[0].name)}: axes: {label}")
    n = math.prod(sw.shape) if sw.shape else 1
    if n <= FULL_CHECK_POINTS:
        resolve(sw)
        how = f"all {n} points valid"
    else:
        how = f"{n} points; every axis value valid on the base (all points are checked when the sweep starts)"
    shape = " × ".join(f"{len(d[0])} {'+'.join(a.name for a in d)}" for d in sw.dims) or "1 point"
    study = (sw.study or {}).get("kind", "grid")
    return f"{path}: ok (sweep {sw.name}: {study}, {shape}; {how})"


def _linked(data: dict, link: dict, axis: str, value) -> dict:
    """``data`` with every field linked to ``axis`` set to ``value``."""
    from fricctl.experiment.config import set_dotted

    for tgt, axn in link.items():
        if axn == axis:
            data = set_dotted(data, tgt, value)
    return data


def validate(
    config: Path = typer.Argument(..., metavar="CONFIG|SWEEP", help="YAML experiment config or sweep file"),
    set_: List[str] = typer.Option([], "--set", metavar="KEY=VALUE", help="override a field: dotted.key=value"),
    strict: bool = typer.Option(False, "--strict", help="treat warnings (options that change nothing) as errors"),
):
    """Check a config or sweep file (no simulation); print one line on success. `fricctl schema --markdown` lists every field."""
    from fricctl.experiment.config import load_config, read_yaml

    data, _ = read_yaml(config)
    if is_sweep_file(data):
        echo(check_sweep(config, set_, strict))
        return
    cfg, _ = load_config(config, set_, strict=strict, warn=warn)
    echo(f"{config}: ok ({cfg.plant.kind}, friction {cfg.plant.friction.model}, controller {cfg.controller.kind})")
