"""``fricctl tune``: rank candidate designs over the uncertainty of an identified friction fit (docs/tune.md).

- :mod:`~fricctl.tune.fitdist`: FIT.yaml → the identified distribution, and its samples;
- :mod:`~fricctl.tune.candidates`: the default candidates and a candidates file;
- :mod:`~fricctl.tune.objective`: metrics, statistics, objective, constraints, the ranking;
- :mod:`~fricctl.tune.run`: the sweep, the summary, the ``/tune`` group, the figure, chosen.yaml, the export.
"""

from __future__ import annotations

__all__ = ["fitdist", "candidates", "objective", "run"]
