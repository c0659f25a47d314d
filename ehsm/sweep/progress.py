"""A one-line progress bar on stderr: runs done of the total, failures, rate and the remaining time."""
from __future__ import annotations

import sys
import time


class ProgressBar:
    """Redrawn in place on a terminal; on a pipe or file one line per tenth of the runs (and the last)."""

    def __init__(self, total: int, skipped: int = 0, stream=None, width: int = 28):
        self.total, self.skipped, self.width = total, skipped, width
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = 0
        self.bad = 0
        self.t0 = time.perf_counter()
        self._last_decile = -1
        self._draw()

    def update(self, status: str) -> None:
        self.done += 1
        if status not in ("completed", "stopped"):
            self.bad += 1
        self._draw()

    def _line(self) -> str:
        n = self.total
        frac = self.done / n if n else 1.0
        fill = int(round(frac * self.width))
        dt = time.perf_counter() - self.t0
        rate = self.done / dt if dt > 0 else 0.0
        eta = (n - self.done) / rate if rate > 0 else float("nan")
        eta_s = f"{eta:5.0f} s" if eta == eta else "    ? s"
        return (f"sweep [{'#' * fill}{'.' * (self.width - fill)}] {self.done}/{n} runs"
                f"  not ok {self.bad}  skipped {self.skipped}  {rate:5.2f} runs/s  ETA {eta_s}")

    def _draw(self) -> None:
        if self.tty:
            self.stream.write("\r" + self._line())
            self.stream.flush()
            return
        decile = int(10 * self.done / self.total) if self.total else 10
        if decile != self._last_decile or self.done == self.total:
            self._last_decile = decile
            self.stream.write(self._line() + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
