"""A fresh sweep on a local pool: its first chunks run while the rest of the grid is still being resolved.

Resolving a grid (every point set, validated, hashed: :mod:`fricctl.sweep.grid`) is serial work in the
parent, about 0.08 ms a point: 0.8 s for a 100 × 100 map, during which the workers would wait. A sweep
that starts from nothing (no result file and no journal, or ``--force``) therefore forks its pool first
and hands each chunk to it, with the chunk's validated configs, as soon as the chunk's points are
resolved. As in :func:`fricctl.sweep.worker.make_tasks`, a chunk holds points of one batch group in index
order, and a point that cannot be batched runs alone; rows do not depend on which rows share their chunk,
so every row is the one the ordinary path computes. The chunk sizes are guided (self-scheduling): a
chunk takes ⌈R / 2W⌉ points, R the points not yet handed out and W the workers, within
[``chunk``/8, ``chunk``]: large chunks while much is left (fewer chunks to journal and write), small ones
at the end, so that the workers finish together (the floor is lower for a grid of fewer than 8 chunks a worker).

Nothing is written before the whole grid is resolved: an invalid point still stops the sweep with its
one-line error before any file or journal exists (the chunks already running are dropped with the
pool), and chunks that finish meanwhile are kept in memory until the caller has created the result
file and the journal, then journalled and written like every other chunk.
"""

from __future__ import annotations

from array import array

from fricctl.sweep.grid import Grid, ResolvedPoints, grid_size


class PipelinedStart:
    """Resolve ``sweep`` point by point (:meth:`resolve`), submitting each chunk to ``pool`` once its
    points are resolved; then :meth:`results` yields the chunk results as they finish.

    Parameters
    ----------
    sweep : SweepDef
    pool : LocalPool
        Started without a grid to inherit (the tasks carry their configs).
    chunk : int
        Largest number of points of a batched chunk.
    workers : int
        The pool's workers (W of the chunk sizes).
    options : dict
        The workers' options (engine, tolerances, trajectory samples), as in every task.
    """

    def __init__(self, sweep, pool, chunk: int, workers: int, options: dict):
        self.sweep, self.pool, self.options = sweep, pool, options
        self.chunk, self.workers = max(1, int(chunk)), max(1, int(workers))
        self.futures: list = []
        self.left = self.total = grid_size(sweep)  # points not yet handed out, of all

    def limit(self) -> int:
        """Points of the next chunk: ⌈left / 2W⌉ within [chunk/8, chunk] (module docstring); the floor is
        lower for a small grid, so that it still makes at least 8 chunks a worker (a 16-point grid of slow
        points is not one chunk on one worker, the other idle, all lost to a kill)."""
        floor = min(self.chunk // 8, -(-self.total // (8 * self.workers)))
        return max(max(1, floor), min(self.chunk, -(-self.left // (2 * self.workers))))

    def _submit(self, idx: list, batch: bool, keys: list, configs: list) -> None:
        task = {"indices": idx, "keys": [keys[i] for i in idx], "batch": batch, "options": self.options,
                "sweep": self.sweep, "configs": [configs[i] for i in idx]}
        self.futures.append(self.pool.submit(task))
        self.left -= len(idx)

    def resolve(self) -> Grid:
        """The resolved grid (as :func:`fricctl.sweep.grid.resolve` returns it, configs kept), its chunks
        submitted along the way; raises the first invalid point's ConfigError."""
        n = grid_size(self.sweep)
        keys, configs = [""] * n, [None] * n
        groups = array("i", [-1]) * n
        filling: dict = {}  # batch group → its points not yet in a chunk
        points = ResolvedPoints(self.sweep)
        for i, cfg, key, g in points:
            keys[i], configs[i], groups[i] = key, cfg, g
            if g < 0:
                self._submit([i], False, keys, configs)
                continue
            part = filling.setdefault(g, [])
            part.append(i)
            if len(part) >= self.limit():
                self._submit(part, True, keys, configs)
                filling[g] = []
        for part in filling.values():  # what is left of each group, in chunks of the guided size
            while part:
                k = self.limit()
                self._submit(part[:k], True, keys, configs)
                part = part[k:]
        return Grid(self.sweep, keys, configs, groups, points.batch_keys)

    def results(self):
        """Chunk results as they finish (each once); the unfinished ones are cancelled when the caller stops."""
        yield from self.pool.collect(self.futures)


__all__ = ["PipelinedStart"]
