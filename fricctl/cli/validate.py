"""``fricctl validate``: check a config without simulating."""

from __future__ import annotations

from pathlib import Path
from typing import List

import typer



def validate(
    config: Path = typer.Argument(..., help="YAML experiment config"),
    set_: List[str] = typer.Option([], "--set", help="override a field: dotted.key=value"),
):
    """Check a config (no simulation); print one line on success. `fricctl schema --markdown` lists every field."""
    from fricctl.experiment.config import load_config

    cfg, _ = load_config(config, set_)
    typer.echo(f"{config}: ok ({cfg.plant.kind}, friction {cfg.plant.friction.model}, controller {cfg.controller.kind})")
