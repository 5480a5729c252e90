"""Experiment configuration: pydantic models, YAML loading and one-line error messages.

Every model forbids unknown keys (a typo is an error, not a silently ignored setting). Controller,
plant and compensator are ``kind:``-tagged unions. Physical checks (masses > 0, F_s ≥ F_c,
a > 0, ε > 0, Q ⪰ 0, R ≻ 0, …) are validators here, so a bad value is refused before anything
runs. The physical defaults (masses, lengths, g, friction levels, smoothing) are those of the
dataclasses in :mod:`fricctl.physics`, read from there. See docs/config.md for the reference.

Modules:

* :mod:`~fricctl.experiment.config.base` — number types, the strict base model
* :mod:`~fricctl.experiment.config.plant` — friction, smoothing, cart-pole and block sections
* :mod:`~fricctl.experiment.config.control` — controllers (and design model), compensators
* :mod:`~fricctl.experiment.config.models` — simulation, metrics and the whole :class:`Config`
* :mod:`~fricctl.experiment.config.loading` — YAML → ``Config``, ``--set``, error messages
* :mod:`~fricctl.experiment.config.reference` — JSON Schema and the Markdown reference
"""

from __future__ import annotations

from fricctl.errors import ConfigError
from fricctl.experiment.config.base import FiniteFloat, NonNegFloat, PositiveFloat, is_finite_number
from fricctl.experiment.config.control import (
    AADCompensator,
    CompensatorConfig,
    ControllerConfig,
    DesignConfig,
    LQRController,
    NOCController,
    NoCompensator,
    NoController,
    OpenLoopController,
)
from fricctl.experiment.config.loading import (
    MAX_CONFIG_BYTES,
    format_validation_error,
    load_config,
    parse_set,
    read_yaml,
    resolved_yaml,
    set_dotted,
    validate,
)
from fricctl.experiment.config.models import Config, MetricsConfig, SimulationConfig
from fricctl.experiment.config.plant import (
    BlockInitial,
    BlockPlant,
    CartPoleInitial,
    CartPolePlant,
    FrictionConfig,
    LockedCartPlant,
    PlantConfig,
    SmoothingConfig,
)
from fricctl.experiment.config.reference import config_reference_markdown, json_schema

__all__ = [
    "AADCompensator", "BlockInitial", "BlockPlant", "CartPoleInitial", "CartPolePlant", "CompensatorConfig",
    "Config", "ConfigError", "ControllerConfig", "DesignConfig", "FiniteFloat", "FrictionConfig", "LockedCartPlant",
    "LQRController", "MAX_CONFIG_BYTES", "MetricsConfig", "NOCController", "NoCompensator", "NoController",
    "NonNegFloat", "OpenLoopController", "PlantConfig", "PositiveFloat", "SimulationConfig", "SmoothingConfig",
    "config_reference_markdown", "format_validation_error", "is_finite_number", "json_schema", "load_config",
    "parse_set", "read_yaml", "resolved_yaml", "set_dotted", "validate",
]
