"""Scenario inputs and events (libcosim's "manipulators"): signal generators, parameter changes, stop conditions.

A signal is evaluated at the start of each communication step of the slave it drives and held over the step
(zero-order hold, like every other input). ``breakpoints()`` lists the times where a signal is not smooth, so
that a variable-step algorithm lands on them instead of stepping over them. The laws themselves are
:mod:`ehsm_format.signals`, shared with the SignalSource FMU that carries a signal in an SSP package.
"""
from __future__ import annotations

import csv
import math
import operator
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ehsm_format import signals as _laws


class Signal:
    """A function of time driving one input."""

    kind = "signal"
    piecewise_constant = False
    """True when the value changes only at ``breakpoints()`` (a plot draws it as steps, not as a line)."""

    def __call__(self, t: float) -> float: raise NotImplementedError

    def breakpoints(self) -> list[float]:
        return []

    def constant_span(self, t: float) -> tuple[float, float]:
        """An interval [since, until) holding t on which the signal keeps its value at t, so that a caller need
        not evaluate it again there; (t, t) when none is known (evaluate at every time)."""
        return (t, t)


@dataclass
class Constant(Signal):
    value: float
    kind = "constant"
    piecewise_constant = True

    def __call__(self, t):
        return self.value

    def constant_span(self, t):
        return (-math.inf, math.inf)


@dataclass
class Step(Signal):
    time: float
    after: float
    before: float = 0.0
    kind = "step"
    piecewise_constant = True

    def __call__(self, t):
        return _laws.step(t, self.time, self.after, self.before)

    def _switch(self) -> float:
        """The time from which the value is ``after`` (the step time, less a rounding allowance)."""
        return _laws.step_switch(self.time)

    def constant_span(self, t):
        switch = self._switch()
        return (switch, math.inf) if t >= switch else (-math.inf, switch)

    def breakpoints(self):
        return [self.time]


@dataclass
class Ramp(Signal):
    start_time: float
    stop_time: float
    start: float
    stop: float
    kind = "ramp"

    def __call__(self, t):
        return _laws.ramp(t, self.start_time, self.stop_time, self.start, self.stop)

    def breakpoints(self):
        return [self.start_time, self.stop_time]


@dataclass
class Sine(Signal):
    amplitude: float
    frequency: float
    phase: float = 0.0
    offset: float = 0.0
    start_time: float = 0.0
    kind = "sine"

    def __call__(self, t):
        return _laws.sine(t, self.amplitude, self.frequency, self.phase, self.offset, self.start_time)

    def breakpoints(self):
        return [self.start_time]


class Table(Signal):
    """Values from a CSV file (header row, time column and value column), interpolated, held outside."""

    kind = "table"
    METHODS = _laws.INTERPOLATIONS

    def __init__(self, times: np.ndarray, values: np.ndarray, interpolation: str = "linear", source: str = ""):
        self.t = np.asarray(times, float)
        self.v = np.asarray(values, float)
        self.interpolation = interpolation
        self.source = source

    @property
    def piecewise_constant(self) -> bool:
        return self.interpolation == "previous"

    @classmethod
    def from_csv(cls, path: Path, column: str | None, time_column: str | None, interpolation: str):
        """Read a CSV table; raises ValueError naming what is wrong (missing column, unsorted time, bad number)."""
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        if len(rows) < 2:
            raise ValueError("needs a header row and at least one data row")
        header = [h.strip() for h in rows[0]]
        tcol = time_column or header[0]
        vcol = column or (header[1] if len(header) > 1 else None)
        for name in (tcol, vcol):
            if name not in header:
                raise ValueError(f"no column '{name}' (columns: {', '.join(header)})")
        it, iv = header.index(tcol), header.index(vcol)
        try:
            data = np.array([[float(r[it]), float(r[iv])] for r in rows[1:] if r])
        except (ValueError, IndexError) as exc:
            raise ValueError(f"cannot read a number: {exc}") from None
        if np.any(np.diff(data[:, 0]) < 0):
            raise ValueError(f"column '{tcol}' must be non-decreasing")
        return cls(data[:, 0], data[:, 1], interpolation, str(path))

    def __call__(self, t):
        return _laws.table(t, self.t, self.v, self.interpolation)

    def breakpoints(self):
        return self.t.tolist()


_OPS = {">": operator.gt, "<": operator.lt, ">=": operator.ge, "<=": operator.le, "==": operator.eq,
        "!=": operator.ne}
_COND_RE = re.compile(r"^\s*([A-Za-z_][\w]*\.[\w.\[\]]+)\s*(>=|<=|==|!=|>|<)\s*(\S+)\s*$")


@dataclass(frozen=True)
class StopCondition:
    """``"comp.var OP value"``: the run ends normally after the first communication step where it holds."""

    text: str
    variable: str
    op: str
    value: float

    @classmethod
    def parse(cls, text: str) -> "StopCondition":
        m = _COND_RE.match(text)
        if not m:
            raise ValueError("expected 'component.variable OP number' with OP one of > < >= <= == !=")
        try:
            value = float(m.group(3))
        except ValueError:
            raise ValueError(f"'{m.group(3)}' is not a number") from None
        return cls(text, m.group(1), m.group(2), value)

    def compile(self, values: np.ndarray, index: int):
        op, v = _OPS[self.op], self.value
        return lambda: op(values[index], v)


@dataclass
class Event:
    """Assignments applied at the first communication point at or after ``time``."""

    time: float
    assignments: dict  # VarRef -> value
    key: str = ""
