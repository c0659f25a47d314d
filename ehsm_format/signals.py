"""The scenario's signal laws as plain functions of time: constant, step, ramp, sine and table.

Written once for both places that evaluate a signal: the master (``ehsm.scenario.signals``, an ``[[inputs]]`` entry of a
scenario file) and the SignalSource FMU (``ehsm_physics.signal_source``, the same entry inside an SSP package), so
that both give the same value to the last bit for the same time. It lives in :mod:`ehsm_format`, the vocabulary
both sides of the FMI boundary share, because the master imports nothing of the physics. No FMI, no numba: plain
Python and numpy.

A table is two arrays (times non-decreasing, values) and an interpolation: ``linear`` (``numpy.interp``, held
outside the table), ``previous`` (the last point at or before t) or ``nearest`` (the nearer point, the earlier one
on a tie). :func:`write_table` / :func:`read_table` store one as a two-column CSV whose numbers read back to the
same floats (``repr``).
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

KINDS = ("constant", "step", "ramp", "sine", "table")
"""Signal kinds; the SignalSource FMU's parameter ``kind`` is the index into this tuple."""
INTERPOLATIONS = ("linear", "previous", "nearest")
"""Table interpolations; the FMU's parameter ``interpolation`` is the index into this tuple."""
TABLE_HEADER = ("time", "value")
TABLE_FOLDER = "tables"
"""Where the SignalSource FMU finds its tables, in its resources folder (``ehsm export-ssp`` writes them there)."""


def table_member(n: int) -> str:
    """Path of table N inside the FMU's resources folder."""
    return f"{TABLE_FOLDER}/table{n}.csv"


def step_switch(time: float) -> float:
    """The time from which a step has its ``after`` value: the step time less a rounding allowance, so that a
    communication point computed as start + k H a few ulps short of the step time still sees the step."""
    return time - 1e-12 * max(1.0, abs(time))


def step(t: float, time: float, after: float, before: float) -> float:
    return after if t >= step_switch(time) else before


def ramp(t: float, start_time: float, stop_time: float, start: float, stop: float) -> float:
    if t <= start_time:
        return start
    if t >= stop_time:
        return stop
    return start + (stop - start) * (t - start_time) / (stop_time - start_time)


def sine(t: float, amplitude: float, frequency: float, phase: float, offset: float, start_time: float) -> float:
    """offset + amplitude sin(2 pi f (t - start_time) + phase), held at its start value before start_time."""
    if t < start_time:
        return offset + amplitude * math.sin(phase)
    return offset + amplitude * math.sin(2 * math.pi * frequency * (t - start_time) + phase)


def table(t: float, times: np.ndarray, values: np.ndarray, interpolation: str) -> float:
    if interpolation == "linear":
        return float(np.interp(t, times, values))
    k = int(np.searchsorted(times, t, side="right")) - 1
    if interpolation == "previous":
        return float(values[max(k, 0)])
    k = min(max(k, 0), len(times) - 1)
    if k + 1 < len(times) and abs(times[k + 1] - t) < abs(t - times[k]):
        k += 1
    return float(values[k])


def table_text(times, values) -> str:
    """A table as the two-column CSV :func:`read_table` reads (every number as ``repr``: it reads back exactly)."""
    rows = [",".join(TABLE_HEADER)] + [f"{float(a)!r},{float(b)!r}" for a, b in zip(times, values)]
    return "\n".join(rows) + "\n"


def write_table(path: Path, times, values) -> None:
    """:func:`table_text` into a file."""
    Path(path).write_text(table_text(times, values))


def read_table(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The (times, values) of a table written by :func:`write_table`; ValueError naming the file and what is wrong
    (missing, wrong header, a bad number, no row, time decreasing)."""
    try:
        with open(path, newline="") as f:
            rows = [r for r in csv.reader(f) if r]
    except OSError as exc:
        raise ValueError(f"table {path} cannot be read: {exc}") from None
    if not rows or tuple(h.strip() for h in rows[0]) != TABLE_HEADER:
        raise ValueError(f"table {path}: expected the header row {','.join(TABLE_HEADER)}")
    try:
        data = np.array([[float(r[0]), float(r[1])] for r in rows[1:]], dtype=float).reshape(-1, 2)
    except (ValueError, IndexError) as exc:
        raise ValueError(f"table {path}: cannot read a number: {exc}") from None
    if len(data) == 0:
        raise ValueError(f"table {path}: no data row")
    if not np.all(np.isfinite(data)):
        raise ValueError(f"table {path}: a number is not finite")
    if np.any(np.diff(data[:, 0]) < 0):
        raise ValueError(f"table {path}: the time column must be non-decreasing")
    return data[:, 0].copy(), data[:, 1].copy()
