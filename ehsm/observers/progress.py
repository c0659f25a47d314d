"""Progress on stderr for long runs (no dependency); silent unless enabled.

Before the first step it says what the process is doing, one line per phase, as soon as the phase starts: reading
the scenario, loading the FMUs, compiling kernels (only when a model compiles numba code in this process, with the
reason its cache gives; nothing is said when every kernel is loaded from the cache), initialising. Then a progress
line, at most twice a second, whose real-time factor and ETA count the time spent stepping only: the set-up and any
compilation during the run are left out. On a terminal the line is rewritten in place; into a file or a pipe
(``--progress`` without a terminal) a full line is written every ``log_interval`` seconds instead, so a log holds
a readable history and not one line of carriage returns.
"""
from __future__ import annotations

import importlib.util
import sys
import time

from ehsm.observers.base import Observer


class Compilations:
    """numba's ``numba:compile`` events in this process: announces the first one, counts every compiled function
    (``count``) and sums the wall time of the outermost compilations (``seconds``)."""

    def __init__(self, on_first):
        from numba.core import event

        self._event = event
        self._on_first = on_first
        self._depth = 0
        self._t = 0.0
        self.count = 0
        self.seconds = 0.0

        class Listener(event.Listener):
            def on_start(inner, ev):
                self._start()

            def on_end(inner, ev):
                self._end()

        self._listener = Listener()
        event.register("numba:compile", self._listener)

    def _start(self):
        if self.count == 0:
            self._on_first()
        self.count += 1
        if self._depth == 0:
            self._t = time.monotonic()
        self._depth += 1

    def _end(self):
        self._depth -= 1
        if self._depth == 0:
            self.seconds += time.monotonic() - self._t

    def close(self):
        self._event.unregister("numba:compile", self._listener)


def compile_reason() -> str:
    """Why numba compiles here: the reason of the EHSM physics' kernel cache when a model loaded it, else generic."""
    cache = sys.modules.get("ehsm_physics._numba_cache")
    reason = getattr(cache, "compile_reason", None)
    return reason() if reason else "a model compiles numba code that is not in its cache"


class Progress(Observer):
    """Phase lines from the first call of :meth:`phase`, then a progress line (see the module docstring)."""

    every_step = False
    """The line is written at most twice a second: after a run of steps is as good as after each."""

    def __init__(self, stream=None, delay: float = 1.0, width: int = 30, log_interval: float = 30.0):
        self.stream = stream or sys.stderr
        self.delay, self.width = delay, width
        isatty = getattr(self.stream, "isatty", None)
        self.terminal = bool(isatty()) if isatty else False
        self.interval = 0.5 if self.terminal else log_interval
        self._next_tick = 0
        self._shown = False
        self._t_command = time.monotonic()
        self._compilations = None

    def _line(self, text: str) -> None:
        self.stream.write(f"[{time.monotonic() - self._t_command:5.1f} s] {text}\n")
        self.stream.flush()

    def phase(self, text: str) -> None:
        self._line(text + " ...")
        if self._compilations is None and importlib.util.find_spec("numba") is not None:
            self._compilations = Compilations(
                lambda: self._line(f"compiling kernels ({compile_reason()}) ..."))

    def start(self, execution):
        self.tb = execution.timebase
        self.t0 = time.monotonic()
        self.next = self.t0 + self.delay
        self._compile_at_start = self._compile_seconds()

    def _compile_seconds(self) -> float:
        return self._compilations.seconds if self._compilations is not None else 0.0

    def step_complete(self, tick, t):
        if tick < self._next_tick:
            return
        self._next_tick = tick + 256          # the clock is read every 256 ticks (or every step when longer)
        now = time.monotonic()
        if now < self.next:
            return
        self.next = now + self.interval
        frac = tick / self.tb.n_ticks
        wall = now - self.t0 - (self._compile_seconds() - self._compile_at_start)
        eta = wall * (1 - frac) / frac if frac > 0 else 0.0
        sim = t - self.tb.start
        rate = f"{100 * frac:5.1f}%  t = {t:.6g} s  {sim / wall if wall > 0 else 0:.3g}x real time  ETA {eta:.0f} s"
        if self.terminal:
            bar = "#" * int(self.width * frac)
            self.stream.write(f"\r[{bar:<{self.width}}] {rate} ")
            self._shown = True
        else:
            self._line(rate)
        self.stream.flush()

    def finish(self, execution):
        if self._compilations is not None:
            self._compilations.close()
            self._compilations = None
        if self._shown:
            self.stream.write("\n")
            self.stream.flush()
