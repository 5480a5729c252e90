"""The friction models by name: :data:`MODELS` maps each name to its model object (as scipy's ``METHODS``).

``plant.friction.model`` selects a model by its name or an alias (``davinci`` = ``coulomb``,
``stribeck`` = ``exponential``). An unknown name is a :class:`fricctl.errors.ConfigError` with the
closest names ("did you mean"). Adding a model: a module beside this one with a ``MODEL`` object, and
its import here (docs/architecture.md § How to add a friction model).
"""

from __future__ import annotations

import difflib

from fricctl.errors import ConfigError
from fricctl.physics.models import coulomb, dahl, gms, lugre, none, stribeck, viscous
from fricctl.physics.models.base import FrictionModel

#: name → model, in the order the config reference lists them
MODELS: dict[str, FrictionModel] = {m.MODEL.name: m.MODEL for m in (none, viscous, coulomb, stribeck, lugre, dahl, gms)}
#: alias → name
ALIASES: dict[str, str] = {a: m.name for m in MODELS.values() for a in m.aliases}


def names(aliases: bool = False) -> tuple[str, ...]:
    """The model names (each followed by its aliases with ``aliases=True``), in the registry's order."""
    if not aliases:
        return tuple(MODELS)
    return tuple(n for m in MODELS.values() for n in (m.name, *m.aliases))


def canonical(name: str) -> str:
    """The model name of ``name`` (an alias resolved; an unknown name is returned as it is)."""
    return ALIASES.get(name, name)


def get(name: str) -> FrictionModel:
    """The model object of a name or alias; ConfigError with the closest names for an unknown one."""
    m = MODELS.get(canonical(name))
    if m is None:
        close = difflib.get_close_matches(str(name), names(aliases=True), n=2, cutoff=0.6)
        hint = f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""
        raise ConfigError(f"unknown friction model {name!r}{hint}; known: {', '.join(names(aliases=True))}")
    return m


def model_of(p) -> FrictionModel:
    """The model object of a parameter record (its ``model`` field; specialised to its state count, GMS's N)."""
    return get(p.model).specialised(p)


def with_state() -> tuple[str, ...]:
    """Names of the models with an internal state."""
    return tuple(n for n, m in MODELS.items() if m.n_states)


__all__ = ["MODELS", "ALIASES", "names", "canonical", "get", "model_of", "with_state"]
