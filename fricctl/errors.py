"""fricctl's exceptions: one base, :class:`FricctlError`, and a specific class per kind of problem.

A *user* error (a bad config, a missing or damaged file, a design that cannot be made) is raised as one
of these and turned by the CLI into one line on stderr and exit code 2. A *numerical* outcome (divergence,
solver failure, a budget exhausted) is never an exception: it is a :class:`fricctl.sim.status.Status`
stored with the result.
"""

from __future__ import annotations


class FricctlError(Exception):
    """Base of every error fricctl raises on purpose."""


class ConfigError(FricctlError):
    """A config (or --set override) that does not validate: the message names file:line, field and problem."""


class SweepError(ConfigError):
    """A sweep definition that does not validate (axes, zip/link groups, study, base config)."""


class DesignError(FricctlError):
    """The controller cannot be designed (e.g. no stabilising Riccati solution, an unstabilisable model)."""


class ResultFileError(FricctlError):
    """A result file that is missing, truncated, foreign or of an incompatible layout."""


class NotBatchable(FricctlError):
    """A closed loop the batched engine cannot run (the scipy event-driven engine is used instead)."""


class UserError(FricctlError):
    """Any other mistake of the caller's (a bad option, an output path that is a folder, ...)."""


class Interrupted(FricctlError):
    """The user interrupted a command (Ctrl-C, SIGTERM); what was finished is kept. Exit code 130."""


__all__ = ["FricctlError", "ConfigError", "SweepError", "DesignError", "ResultFileError", "NotBatchable",
           "UserError", "Interrupted"]
