"""The sweep's progress line on stderr: points done/total, failed, rate, time left."""

from __future__ import annotations

import math
import sys
import time


class Progress:
    """One stderr line: points done/total, failed, rate, time left."""

    def __init__(self, total: int, already: int, enabled: bool = True, stream=None, workers: int = 1):
        self.total, self.done, self.failed, self.already = total, already, 0, already
        self.t0 = time.perf_counter()
        #: wall seconds spent compiling kernels (left out of the rate: a compile is paid once, not per point);
        #: the workers compile or wait for one compile at the same time, so their seconds count once
        self.compile_s = 0.0
        self.workers = max(1, workers)
        self.last = 0.0
        self.enabled = enabled
        self.stream = stream or sys.stderr

    def update(self, n_done: int, n_failed: int, force: bool = False, compile_s: float = 0.0):
        self.done += n_done
        self.failed += n_failed
        self.compile_s += compile_s / self.workers
        now = time.perf_counter()
        if not self.enabled or (not force and now - self.last < 0.5):
            return
        self.last = now
        el = max(now - self.t0 - self.compile_s, 1e-3)
        new = self.done - self.already
        rate = new / el if el > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        w = 30
        fill = int(w * self.done / max(self.total, 1))
        eta = f"{left / 60:.0f}m{left % 60:02.0f}s" if math.isfinite(left) else "?"
        self.stream.write(f"\r[{'#' * fill}{'.' * (w - fill)}] {self.done}/{self.total} done, {self.failed} failed, "
                          f"{rate:.1f} pts/s, {eta} left ")
        self.stream.flush()

    def close(self):
        if self.enabled:
            self.update(0, 0, force=True)
            self.stream.write("\n")
            self.stream.flush()

