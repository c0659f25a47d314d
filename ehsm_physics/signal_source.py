"""Signal source: one scenario input signal (``[[inputs]]``) as a subsystem, so that an SSP package can carry it.

A scenario's signals are evaluated by the master; a tool that runs an SSP package knows nothing of them. The
SignalSource FMU is the same signal as a component: its parameters choose the law (``kind``: constant, step,
ramp, sine, table, the laws of :mod:`ehsm_format.signals`) and its output ``y`` is connected to the input it
drives. No input, no state: ``y`` is the signal at the FMU's current time.

Timing, so that a package reproduces ``ehsm run`` of its scenario bit for bit: the master evaluates a signal at the
start of each communication step and holds it; here ``y`` after a step to t + H is the signal at t + H, which the
host hands to the driven input for the step from t + H (a held, Jacobi exchange). The master's communication points
are ``start + k H``; a step's end ``t + H`` can differ from that in the last bits, so when it lies within 1e-9 H of
``start + k H`` (``start`` from fmi2SetupExperiment, H the step just taken) the signal is evaluated at the grid
point. The output is declared discrete (it changes only at communication points): a master that extrapolates its
connected inputs holds this one.

A table comes from the file ``resources/tables/table<N>.csv`` of the FMU (N: parameter ``table``; the two-column
format of :func:`ehsm_format.signals.write_table`), which ``ehsm export-ssp`` writes into the package's copy of
the FMU. Read at construction, it is packed into the frame (after the parameters: the grid's origin, the number of
rows, the times, the values), so that the compiled step (:func:`signal_frame_step`, the laws of
:mod:`ehsm_format.signals` in numba, the same floats) finds it; its length is therefore fixed for the instance.
The signal's values (``value``, ``after``, ``amplitude``, ...) and ``y`` carry no unit of their own: they are in the
unit of the input they drive, whatever it is (a declared unit would make every connection a unit mismatch).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

import numpy as np
from numba import njit

from ehsm_format import signals
from ehsm_format.signals import table_member

from . import frame
from .component import PhysicsError, Slot, Subsystem, Variable
from .params import Param, ParameterError, ParameterSet

GRID_TOLERANCE = 1e-9
"""A step's end within this fraction of the step of a grid point start + k H is taken as that point."""


def _p(name, value, unit, description, **kw) -> Param:
    return Param(name, value, unit, description, "chosen", **kw)


SIGNAL_PARAMETERS = ParameterSet("SignalSource", (
    _p("kind", 0.0, "1", "signal law: 0 constant, 1 step, 2 ramp, 3 sine, 4 table", lo=0.0, hi=4.0,
       note="an integer: the index into ehsm_format.signals.KINDS"),
    _p("value", 0.0, "", "constant: the value (in the unit of the input driven)"),
    _p("step_time", 0.0, "s", "step: the step time",
       note="not 'time': the name of an FMI 3.0 FMU's independent variable"),
    _p("before", 0.0, "", "step: the value before the step time (in the unit of the input driven)"),
    _p("after", 0.0, "", "step: the value from the step time on (in the unit of the input driven)"),
    _p("start_time", 0.0, "s", "ramp and sine: the time the signal starts to move"),
    _p("stop_time", 1.0, "s", "ramp: the time the ramp ends", note="greater than start_time"),
    _p("start", 0.0, "", "ramp: the value until start_time (in the unit of the input driven)"),
    _p("stop", 0.0, "", "ramp: the value from stop_time on (in the unit of the input driven)"),
    _p("amplitude", 0.0, "", "sine: the amplitude (in the unit of the input driven)"),
    _p("frequency", 0.0, "Hz", "sine: the frequency"),
    _p("phase", 0.0, "rad", "sine: the phase at start_time"),
    _p("offset", 0.0, "", "sine: the offset (in the unit of the input driven)"),
    _p("table", 1.0, "1", "table: the number N of the table file resources/tables/tableN.csv", lo=1.0, hi=1e9,
       note="an integer"),
    _p("interpolation", 0.0, "1", "table: 0 linear, 1 previous, 2 nearest", lo=0.0, hi=2.0,
       note="an integer: the index into ehsm_format.signals.INTERPOLATIONS"),
))
INTEGERS = ("kind", "table", "interpolation")

# --- packed parameters: the parameters in declaration order, then the grid's origin and the table ------------------
_AT = {name: k for k, name in enumerate(SIGNAL_PARAMETERS.names())}
I_KIND, I_VALUE, I_STEP_TIME = _AT["kind"], _AT["value"], _AT["step_time"]
I_BEFORE, I_AFTER = _AT["before"], _AT["after"]
I_START_TIME, I_STOP_TIME, I_START, I_STOP = _AT["start_time"], _AT["stop_time"], _AT["start"], _AT["stop"]
I_AMPLITUDE, I_FREQUENCY, I_PHASE, I_OFFSET = _AT["amplitude"], _AT["frequency"], _AT["phase"], _AT["offset"]
I_INTERPOLATION = _AT["interpolation"]
I_ORIGIN = len(_AT)
"""The experiment's start time (``SignalSource.experiment_start``), the origin of the grid start + k H."""
I_ROWS = I_ORIGIN + 1
"""The number n of table rows (0 for the other kinds); the n times follow, then the n values."""
I_TABLE = I_ROWS + 1
KIND_CONSTANT, KIND_STEP, KIND_RAMP, KIND_SINE = (signals.KINDS.index(k) for k in ("constant", "step", "ramp", "sine"))
LINEAR, PREVIOUS = signals.INTERPOLATIONS.index("linear"), signals.INTERPOLATIONS.index("previous")


# --- the laws of ehsm_format.signals in numba (the same floating-point operations, the same floats) ----------------
@njit(cache=True)
def step_value(t, time, after, before):
    """:func:`ehsm_format.signals.step` (with its :func:`~ehsm_format.signals.step_switch`)."""
    return after if t >= time - 1e-12 * max(1.0, abs(time)) else before


@njit(cache=True)
def ramp_value(t, start_time, stop_time, start, stop):
    """:func:`ehsm_format.signals.ramp`."""
    if t <= start_time:
        return start
    if t >= stop_time:
        return stop
    return start + (stop - start) * (t - start_time) / (stop_time - start_time)


@njit(cache=True)
def sine_value(t, amplitude, frequency, phase, offset, start_time):
    """:func:`ehsm_format.signals.sine`."""
    if t < start_time:
        return offset + amplitude * math.sin(phase)
    return offset + amplitude * math.sin(2 * math.pi * frequency * (t - start_time) + phase)


@njit(cache=True)
def _rows_at_or_before(t, times):
    """How many times are <= t (``numpy.searchsorted(times, t, side="right")``) for non-decreasing times."""
    lo, hi = 0, times.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if times[mid] <= t:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def table_value(t, times, values, interpolation):
    """:func:`ehsm_format.signals.table` (interpolation: the index into ``signals.INTERPOLATIONS``); linear as
    ``numpy.interp`` computes it: held outside the table, a breakpoint's own value at it, else the slope from the
    last point at or before t, retried from the next point if that gives NaN."""
    n = times.shape[0]
    k = _rows_at_or_before(t, times) - 1
    if interpolation == LINEAR:
        if k < 0:
            return values[0]
        if k >= n - 1 or times[k] == t:
            return values[k]
        slope = (values[k + 1] - values[k]) / (times[k + 1] - times[k])
        v = slope * (t - times[k]) + values[k]
        if math.isnan(v):
            v = slope * (t - times[k + 1]) + values[k + 1]
            if math.isnan(v) and values[k] == values[k + 1]:
                v = values[k]
        return v
    if interpolation == PREVIOUS:
        return values[max(k, 0)]
    k = min(max(k, 0), n - 1)
    if k + 1 < n and abs(times[k + 1] - t) < abs(t - times[k]):
        k += 1
    return values[k]


@njit(cache=True)
def signal_value(t, p):
    """The signal at t of the packed parameters ``p`` (:meth:`SignalSource.value`)."""
    kind = p[I_KIND]
    if kind == KIND_CONSTANT:
        return p[I_VALUE]
    if kind == KIND_STEP:
        return step_value(t, p[I_STEP_TIME], p[I_AFTER], p[I_BEFORE])
    if kind == KIND_RAMP:
        return ramp_value(t, p[I_START_TIME], p[I_STOP_TIME], p[I_START], p[I_STOP])
    if kind == KIND_SINE:
        return sine_value(t, p[I_AMPLITUDE], p[I_FREQUENCY], p[I_PHASE], p[I_OFFSET], p[I_START_TIME])
    n = int(p[I_ROWS])
    return table_value(t, p[I_TABLE:I_TABLE + n], p[I_TABLE + n:I_TABLE + 2 * n], int(p[I_INTERPOLATION]))


@njit(cache=True)
def grid_time(t, h, t0):
    """:meth:`SignalSource.signal_time`: t, or the grid point t0 + k h within ``GRID_TOLERANCE`` h of it."""
    if h > 0.0:
        k = (t - t0) / h
        if math.isfinite(k):
            g = t0 + np.rint(k) * h
            if abs(g - t) <= GRID_TOLERANCE * h:
                return g
    return t


@njit(cache=True)
def signal_frame_step(t, H, f, i):
    """``SignalSource.step`` on its frame, bit for bit the Python step: the step's length kept (the grid's), the
    output at the step's end (on the grid when it lies on it), the finite check; the frame restored on failure."""
    if not frame.legal_step(t, H):
        return frame.STEP_REFUSED
    _, _, y, _, p, _, extra, _, _, _, _ = frame.views(f, i)
    frame.save(f, i)
    extra[GRID_STEP_SLOT] = H
    f[0] = t + H
    y[0] = signal_value(grid_time(f[0], H, p[I_ORIGIN]), p)
    return frame.finish(f, i, y)


class SignalSource(Subsystem):
    """One input signal of a scenario (constant, step, ramp, sine or table) as its output y, evaluated at each
    communication point; no input, no state."""

    name = "SignalSource"
    parameters = SIGNAL_PARAMETERS
    outputs = (Variable("y", "", "the signal at the communication point (in the unit of the input it drives)"),)
    output_variability = "discrete"
    """The FMI variability of the outputs (the binding reads it): y changes at communication points only."""
    resource_dir: Path | None = None
    """The FMU's resources folder, where table files are found (set per FMU instance: :meth:`for_instance`)."""
    experiment_start: float = 0.0
    """The experiment's start time, the origin of the grid start + k H (set per FMU instance from
    fmi2SetupExperiment)."""
    frame_step = staticmethod(signal_frame_step)
    _grid_step = Slot()
    """The length of the last step: the grid the output is taken onto (0 before the first step)."""

    @classmethod
    def slot_layout(cls):
        return (("_grid_step", 1),)

    @classmethod
    def for_instance(cls, resources) -> type["SignalSource"]:
        """A subclass of its own for one FMU instance: its resources folder and, later, its start time (an FMU
        re-creates its subsystem from the class when initialisation ends)."""
        return type(cls.__name__, (cls,), {"__doc__": cls.__doc__, "__module__": cls.__module__,
                                           "resource_dir": Path(resources) if resources else None})

    def __init__(self, **overrides: float):
        super().__init__(**overrides)
        self.t = float(type(self).experiment_start)
        self.update_outputs()

    def check_parameters(self, values: Mapping[str, float]) -> None:
        bad = [f"{n} = {values[n]:g}" for n in INTEGERS if values[n] != math.floor(values[n])]
        if bad:
            raise ParameterError(f"{self.name}: {', '.join(bad)}: must be an integer")
        kind = signals.KINDS[int(values["kind"])]
        if kind == "ramp" and not values["stop_time"] > values["start_time"]:
            raise ParameterError(f"{self.name}: ramp stop_time = {values['stop_time']:g} s must be greater than "
                                 f"start_time = {values['start_time']:g} s")
        table = self._load_table(int(values["table"])) if kind == "table" else None
        rows, held = 0 if table is None else table[0].size, getattr(self, "p", None)
        if held is not None and rows != held[I_ROWS]:
            wanted = f"a table of {rows} rows" if rows else "no table"
            raise ParameterError(f"{self.name}: kind = {values['kind']:g}, table = {values['table']:g}: {wanted}, "
                                 f"but this instance holds {held[I_ROWS]:g} table rows in its frame, whose length "
                                 "is fixed: make a new instance to change it")
        self._table = table

    def _load_table(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        folder = type(self).resource_dir
        if folder is None:
            raise ParameterError(f"{self.name}: kind 4 (table) needs the FMU's resources folder, which the host "
                                 "did not give")
        try:
            return signals.read_table(folder / table_member(n))
        except ValueError as exc:
            raise ParameterError(f"{self.name}: table = {n}: {exc}") from None

    def pack(self, values: Mapping[str, float]) -> np.ndarray:
        """The parameters, the grid's origin, the table (its number of rows, times, values; none but for a table)."""
        times, table = self._table if self._table is not None else (np.empty(0), np.empty(0))
        return np.concatenate([[values[p.name] for p in self.parameters],
                               [type(self).experiment_start, times.size], times, table])

    def _advance(self, t: float, H: float) -> None:
        self._grid_step = H

    def signal_time(self) -> float:
        """The time the output is evaluated at: the current time, or the grid point start + k H it lies on."""
        t, h, t0 = self.t, self._grid_step, type(self).experiment_start
        if h > 0.0 and math.isfinite(k := (t - t0) / h):     # not finite: a step too short for a grid to reach t
            g = t0 + round(k) * h
            if abs(g - t) <= GRID_TOLERANCE * h:
                return g
        return t

    def value(self, t: float) -> float:
        """The signal at t (the law and parameters of this instance)."""
        v = self.values
        kind = signals.KINDS[int(v["kind"])]
        if kind == "constant":
            return v["value"]
        if kind == "step":
            return signals.step(t, v["step_time"], v["after"], v["before"])
        if kind == "ramp":
            return signals.ramp(t, v["start_time"], v["stop_time"], v["start"], v["stop"])
        if kind == "sine":
            return signals.sine(t, v["amplitude"], v["frequency"], v["phase"], v["offset"], v["start_time"])
        times, values = self._table
        return signals.table(t, times, values, signals.INTERPOLATIONS[int(v["interpolation"])])

    def compute_outputs(self) -> None:
        self.p[I_ORIGIN] = type(self).experiment_start   # the class's, which a host sets after this instance exists
        self.y[0] = self.value(self.signal_time())

    def extra_state(self) -> list[float]:
        return [self._grid_step]

    def set_extra_state(self, extra: list[float]) -> None:
        if len(extra) != 1:
            raise PhysicsError(f"{self.name}: expected an extra state of length 1, got {len(extra)}")
        self._grid_step = float(extra[0])


GRID_STEP_SLOT = SignalSource.slots()[0]["_grid_step"][0]
"""Where the last step's length is in the frame's slots (read by :func:`signal_frame_step`)."""
