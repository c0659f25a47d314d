"""A plain progress line on stderr for long runs (no dependency); silent unless enabled."""
from __future__ import annotations

import sys
import time

from . import Observer


class Progress(Observer):
    """Updates at most twice a second and only after the run has lasted ``delay`` seconds of wall time."""

    def __init__(self, stream=None, delay: float = 1.0, width: int = 30):
        self.stream = stream or sys.stderr
        self.delay, self.width = delay, width
        self._k = 0
        self._shown = False

    def start(self, execution):
        self.tb = execution.timebase
        self.t0 = time.monotonic()
        self.next = self.t0 + self.delay

    def step_complete(self, tick, t):
        self._k += 1
        if self._k & 255:
            return
        now = time.monotonic()
        if now < self.next:
            return
        self.next = now + 0.5
        frac = tick / self.tb.n_ticks
        wall = now - self.t0
        eta = wall * (1 - frac) / frac if frac > 0 else 0.0
        sim = t - self.tb.start
        bar = "#" * int(self.width * frac)
        self.stream.write(f"\r[{bar:<{self.width}}] {100 * frac:5.1f}%  t = {t:.6g} s  "
                          f"{sim / wall if wall > 0 else 0:.3g}x real time  ETA {eta:.0f} s ")
        self.stream.flush()
        self._shown = True

    def finish(self, execution):
        if self._shown:
            self.stream.write("\n")
            self.stream.flush()
