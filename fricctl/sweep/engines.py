"""The sweep engines a user can name (``--engine``, ``batch.engine``) and their one check."""

from __future__ import annotations

from fricctl.errors import SweepError

#: --engine / batch.engine: the batched compiled integrator (auto = numba) or one run_experiment per
#: point (scipy). The fixed-step numpy RK4 engine was removed (numba is a required dependency).
ENGINES = ("auto", "numba", "scipy")


def engine_choice(engine: str | None, where: str) -> str:
    """``engine`` if it is one of :data:`ENGINES` (``None`` → ``"auto"``), else a one-line SweepError."""
    if engine is None:
        return "auto"
    if engine == "numpy":
        raise SweepError(f"{where} 'numpy': the numpy RK4 engine was removed; use auto or numba (the compiled "
                         "Dormand–Prince engine) or scipy (one event-driven run per point)")
    if engine not in ENGINES:
        raise SweepError(f"{where} {engine!r}: expected {', '.join(ENGINES[:-1])} or {ENGINES[-1]}")
    return engine


__all__ = ["ENGINES", "engine_choice"]
