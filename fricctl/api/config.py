"""A config given to the API — a YAML path, a mapping or a :class:`Config` — with ``--set``-style overrides.

Each form goes through the CLI's own readers (:func:`~fricctl.experiment.config.load_config`,
:func:`~fricctl.experiment.config.validate`), so a bad config raises the same
:class:`~fricctl.errors.ConfigError` with the same one-line message as ``fricctl run``, never a raw
pydantic error.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path

from fricctl.errors import ConfigError
from fricctl.experiment.config import (
    Config,
    load_config,
    parse_set,
    read_yaml,
    set_dotted,
    validate,
)

#: The source name of a mapping in error messages (a file's errors name the file and line).
DICT_SOURCE = "<config>"


def _apply(data: dict, overrides, source: str) -> dict:
    """``data`` with the overrides applied, as ``--set`` does (ConfigError naming ``source``)."""
    if isinstance(overrides, Mapping):
        items = [(str(k), v) for k, v in overrides.items()]
    else:
        items = []
        for expr in [overrides] if isinstance(overrides, str) else list(overrides or []):
            try:
                items.append(parse_set(str(expr)))
            except ConfigError as exc:
                raise ConfigError(f"{source}: {exc}") from None
    for key, value in items:
        try:
            data = set_dotted(data, key, value)
        except ConfigError as exc:
            raise ConfigError(f"{source}: {exc}") from None
        except RecursionError:
            raise ConfigError(f"{source}: --set {key}: value nested too deeply") from None
    return data


def as_config(config, overrides: Iterable[str] | Mapping | None = None) -> tuple[Config, str]:
    """The validated Config and the name errors use for it (the file path, or ``<config>``).

    Parameters
    ----------
    config : str, os.PathLike, dict or Config
        A YAML file (as ``fricctl run FILE``), a mapping of the same fields, or a Config.
    overrides : list of str or dict, optional
        ``"dotted.key=value"`` strings, values parsed as YAML (as ``--set``), or a mapping
        ``{"dotted.key": value}`` whose values are used as given.
    """
    if isinstance(config, (str, os.PathLike)):
        if isinstance(overrides, Mapping):
            data, _ = read_yaml(config)
            data = _apply(data, overrides, str(config))
            data.setdefault("name", Path(config).stem)
            return validate(data, str(config)), str(config)
        cfg, _ = load_config(config, [overrides] if isinstance(overrides, str) else list(overrides or []))
        return cfg, str(config)
    if isinstance(config, Config):
        data, source = config.model_dump(mode="json"), "<Config>"
        if not overrides:
            return validate(data, source), source  # runs the cross-field checks a bare Config(...) skips
    elif isinstance(config, Mapping):
        data, source = dict(config), DICT_SOURCE
    else:
        raise ConfigError(f"config must be a YAML path, a mapping or a Config, not {type(config).__name__}")
    return validate(_apply(data, overrides, source), source), source


__all__ = ["as_config"]
