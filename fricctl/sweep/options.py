"""The checks on a sweep's options (``--workers``, ``--chunk``, ``--rtol``, ...), shared by the command
line, :func:`fricctl.sweep.sweep` and :func:`fricctl.sweep.execute.run_sweep`."""

from __future__ import annotations

from fricctl.errors import UserError
from fricctl.sweep.spec import batch_value

#: Most worker processes ``--workers`` starts.
MAX_WORKERS = 256


def check_options(workers, dask, traj_samples, chunk, max_points, rtol=None, atol=None, method=None) -> None:
    """The checks ``fricctl sweep`` makes on its options, with its messages (``--chunk``, ``--rtol``,
    ``--atol``, ``--max-points``: the rule of a sweep file's ``batch:``, :func:`fricctl.sweep.spec.batch_value`)."""
    if workers is not None and workers < 0:
        raise UserError(f"--workers {workers}: must be ≥ 0 (0 or 1 runs in this process)")
    if workers is not None and workers > MAX_WORKERS:
        raise UserError(f"--workers {workers}: at most {MAX_WORKERS} (a worker per core is the fastest)")
    if workers and dask:
        raise UserError("--workers and --dask exclude each other")
    if traj_samples < 2:
        raise UserError("--traj-samples must be at least 2")
    for key, value in (("chunk", chunk), ("max_points", max_points), ("rtol", rtol), ("atol", atol), ("method", method)):
        if value is not None:
            try:
                batch_value(key, value)
            except ValueError as exc:
                raise UserError(f"--{key.replace('_', '-')} {value!r}: {exc}") from None


__all__ = ["MAX_WORKERS", "check_options"]
