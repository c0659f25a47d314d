"""Summary metrics of one recorded time series, generic (the sweep knows nothing of what the signal means).

Every run gets ``final(v)``, ``max(v)`` and ``min(v)`` of each recorded variable ``v``. A scenario names more
in ``[[sweep.metrics]]`` (``name``, ``kind``, ``variable`` and the options below). Notation: ``t0`` the first
recorded time, ``tN`` the last, ``y0`` the value at ``start`` (default ``t0``), ``yf`` the steady value (mean
over the final ``window`` seconds, default 10 % of the recorded span). Crossing times are linearly
interpolated between recorded points. A metric that does not exist for the signal (no crossing, no change
``yf == y0``) is NaN, written as an empty cell.

- ``steady``: ``yf``.
- ``mean`` / ``rms`` / ``integral``: over ``[from, to]`` (default the whole run), trapezoidal.
- ``value_at``: ``y(time)``, linear interpolation.
- ``crossing_time``: first time at or after ``start`` where ``y`` reaches ``level`` (from either side).
- ``rise_time``: time from the first crossing of ``y0 + low (yf - y0)`` to the first crossing of
  ``y0 + high (yf - y0)`` after ``start`` (``low`` 0.1, ``high`` 0.9).
- ``overshoot``: ``max over t >= start of s (y - yf) / |yf - y0|`` with ``s = sign(yf - y0)``, at least 0
  (a fraction: 0.2 is 20 %).
- ``settling_time``: from ``start`` to the time after which ``|y - yf| <= band |yf - y0|`` holds to the end
  (``band`` 0.02).

Crossing, rise, overshoot and settling are those of :mod:`ehsm.results.metrics` (the figures' step metrics) with the
steady value ``yf`` as the target.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ehsm.results import metrics as shared

OPTIONS = {
    "steady": ("window",),
    "mean": ("from", "to"),
    "rms": ("from", "to"),
    "integral": ("from", "to"),
    "value_at": ("time",),
    "crossing_time": ("level", "start"),
    "rise_time": ("start", "window", "low", "high"),
    "overshoot": ("start", "window"),
    "settling_time": ("start", "window", "band"),
}
METRIC_KINDS = tuple(OPTIONS)
REQUIRED = {"value_at": ("time",), "crossing_time": ("level",)}


@dataclass(frozen=True)
class Metric:
    name: str
    kind: str
    variable: str
    options: dict = field(default_factory=dict)

    @classmethod
    def parse(cls, t) -> "Metric":
        """From a ``[[sweep.metrics]]`` table; raises ValueError saying what is wrong."""
        if not isinstance(t, dict):
            raise ValueError("expected a table with name, kind, variable")
        kind = t.get("kind")
        if kind not in OPTIONS:
            raise ValueError(f"kind: expected one of {', '.join(METRIC_KINDS)}, got {kind!r}")
        allowed = ("name", "kind", "variable") + OPTIONS[kind]
        unknown = [k for k in t if k not in allowed]
        if unknown:
            raise ValueError(f"unknown key '{unknown[0]}' for kind \"{kind}\"; expected: {', '.join(allowed)}")
        name, var = t.get("name"), t.get("variable")
        if not isinstance(name, str) or not name:
            raise ValueError(f"name: expected a non-empty string, got {name!r}")
        if not isinstance(var, str) or "." not in var:
            raise ValueError(f"variable: expected 'component.variable', got {var!r}")
        opts = {k: t[k] for k in OPTIONS[kind] if k in t}
        for k in REQUIRED.get(kind, ()):
            if k not in opts:
                raise ValueError(f"kind \"{kind}\" needs '{k}'")
        for k, v in opts.items():
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)):
                raise ValueError(f"{k}: expected a number, got {v!r}")
        if "window" in opts and opts["window"] <= 0:
            raise ValueError(f"window: expected a positive duration in s, got {opts['window']!r}")
        if "band" in opts and opts["band"] <= 0:
            raise ValueError(f"band: expected a positive fraction, got {opts['band']!r}")
        lo, hi = opts.get("low", 0.1), opts.get("high", 0.9)
        if not 0 <= lo < hi <= 1:
            raise ValueError(f"low, high: expected 0 <= low < high <= 1, got {lo}, {hi}")
        if "from" in opts and "to" in opts and not opts["from"] < opts["to"]:
            raise ValueError("from, to: expected from < to")
        return cls(name, kind, var, {k: float(v) for k, v in opts.items()})

    def evaluate(self, t: np.ndarray, y: np.ndarray) -> float:
        return float(FUNCTIONS[self.kind](np.asarray(t, float), np.asarray(y, float), **self.options))


def steady(t, y, window=None) -> float:
    if len(t) == 0:
        return math.nan
    w = window if window is not None else 0.1 * (t[-1] - t[0])
    sel = t >= t[-1] - w - 1e-12 * max(1.0, abs(t[-1]))
    if sel.sum() < 2:
        return float(y[-1])
    return float(np.trapezoid(y[sel], t[sel]) / (t[sel][-1] - t[sel][0]))


def _slice(t, y, lo, hi):
    lo = t[0] if lo is None else lo
    hi = t[-1] if hi is None else hi
    sel = (t >= lo - 1e-12) & (t <= hi + 1e-12)
    return t[sel], y[sel]


def mean(t, y, **kw) -> float:
    ts, ys = _slice(t, y, kw.get("from"), kw.get("to"))
    if len(ts) < 2:
        return float(ys[0]) if len(ys) else math.nan
    return float(np.trapezoid(ys, ts) / (ts[-1] - ts[0]))


def rms(t, y, **kw) -> float:
    ts, ys = _slice(t, y, kw.get("from"), kw.get("to"))
    if len(ts) < 2:
        return float(abs(ys[0])) if len(ys) else math.nan
    return float(math.sqrt(np.trapezoid(ys * ys, ts) / (ts[-1] - ts[0])))


def integral(t, y, **kw) -> float:
    ts, ys = _slice(t, y, kw.get("from"), kw.get("to"))
    return float(np.trapezoid(ys, ts)) if len(ts) >= 2 else 0.0


def value_at(t, y, time) -> float:
    if len(t) == 0 or time < t[0] - 1e-12 or time > t[-1] + 1e-12:
        return math.nan
    return float(np.interp(time, t, y))


def crossing_time(t, y, level, start=None) -> float:
    try:
        return shared.crossing_time(t, y, level, start)
    except ValueError:              # too few or non-finite samples, nothing after start: the metric does not exist
        return math.nan


def _step(t, y, start, window, **options) -> shared.StepMetrics | None:
    """The step metrics of :mod:`ehsm.results.metrics` for the response from ``start``, measured against its steady
    value ``yf`` (the sweep has no set point); None where they do not exist (``yf == y0``, too few samples)."""
    if len(t) < 2:
        return None
    try:
        return shared.step_metrics(t, y, target=steady(t, y, window), t_step=t[0] if start is None else start,
                                   **options)
    except ValueError:
        return None


def rise_time(t, y, start=None, window=None, low=0.1, high=0.9) -> float:
    m = _step(t, y, start, window, low=low, high=high)
    return math.nan if m is None else m.rise_time


def overshoot(t, y, start=None, window=None) -> float:
    m = _step(t, y, start, window)
    return math.nan if m is None else m.overshoot


def settling_time(t, y, start=None, window=None, band=0.02) -> float:
    m = _step(t, y, start, window, band=band)
    return math.nan if m is None else m.settling_time


FUNCTIONS = {"steady": steady, "mean": mean, "rms": rms, "integral": integral, "value_at": value_at,
             "crossing_time": crossing_time, "rise_time": rise_time, "overshoot": overshoot,
             "settling_time": settling_time}


def summary(recorder_data: np.ndarray, names: list[str], metrics: list[Metric]) -> dict:
    """Named metrics first, then final / max / min of every recorded variable. ``recorder_data`` has time in
    column 0 and ``names[k]`` in column k + 1. A metric whose variable is not recorded is an error."""
    out: dict = {}
    t = recorder_data[:, 0]
    for m in metrics:
        if m.variable not in names:
            raise KeyError(f"metric '{m.name}': variable '{m.variable}' is not recorded "
                           f"(recorded: {', '.join(names)})")
        y = recorder_data[:, names.index(m.variable) + 1]
        out[m.name] = m.evaluate(t, y) if len(t) else math.nan
    for k, n in enumerate(names):
        y = recorder_data[:, k + 1]
        out[f"final({n})"] = float(y[-1]) if len(y) else math.nan
        out[f"max({n})"] = float(np.max(y)) if len(y) else math.nan
        out[f"min({n})"] = float(np.min(y)) if len(y) else math.nan
    return out
