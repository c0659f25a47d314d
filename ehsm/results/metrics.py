"""Step-response metrics of a sampled signal: rise time, overshoot, settling time, steady-state error, ITAE.

Generic signal metrics (nothing here knows what the signal means). A response ``y(t)`` sampled at increasing times
``t`` answers a step of the target from ``y0`` (the value just before the step, at ``t_step``) to ``target``; the
step size is ``A = target - y0`` and ``s = sign(A)``. Every metric is measured against the *target* (the set
point), not against the final value the response happens to reach, so that a slow residual error shows up in the
settling time and the steady-state error instead of being absorbed into the reference level. Crossing times are
linearly interpolated between samples. A metric that does not exist for the record (the response never crosses
the level, or never settles) is ``nan``.

- rise time ``t_r``: from the first time ``y`` reaches ``y0 + low A`` to the first time it reaches ``y0 + high A``
  (``low`` = 0.1, ``high`` = 0.9), both after ``t_step``.
- overshoot ``M_p``: ``max(0, max over t >= t_step of s (y - target)) / |A|``, a fraction (0.1 is 10 %).
- settling time ``t_s``: from ``t_step`` to the last time ``|y - target| > band |A|`` (``band`` = 0.02), i.e. the
  response stays inside the band from ``t_step + t_s`` to the end of the record; ``nan`` if the last sample is
  outside the band. It can only be as long as the record: state the horizon next to it.
- steady-state error ``e_ss``: ``target - mean(y over the last window)`` (``window`` seconds, default 5 % of the
  span after the step), in the signal's unit, signed; also reported relative to ``|A|``.
- IAE and ITAE: ``int |target - y| dt`` and ``int (t - t_step) |target - y| dt`` over ``[t_step, t_end]``
  (trapezoidal on the samples). ITAE weights late error, so it punishes slow convergence and residual error.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step response (times in s from the step, errors in the signal's unit)."""

    rise_time: float
    overshoot: float
    settling_time: float
    steady_state_error: float
    steady_state_error_rel: float
    iae: float
    itae: float
    horizon: float

    def as_dict(self) -> dict:
        return asdict(self)


def _check(t, y) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape:
        raise ValueError(f"metrics: t and y must be 1-D arrays of the same length, got {t.shape} and {y.shape}")
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("metrics: t must hold at least two strictly increasing times")
    if not np.all(np.isfinite(y)):
        raise ValueError("metrics: y contains NaN or inf")
    return t, y


def _after(t, y, t_step):
    """Samples from t_step on, with the value at t_step interpolated in front."""
    keep = t > t_step
    if not keep.any():
        raise ValueError(f"metrics: no sample after the step time {t_step!r}")
    y_step = float(np.interp(t_step, t, y))
    return np.concatenate(([t_step], t[keep])), np.concatenate(([y_step], y[keep]))


def crossing_time(t, y, level: float, start: float | None = None) -> float:
    """First time at or after ``start`` where ``y`` reaches ``level`` (from either side), interpolated; nan if
    never."""
    t, y = _check(t, y)
    if start is not None:
        t, y = _after(t, y, start)
    d = y - level
    if d[0] == 0.0:
        return float(t[0])
    hit = np.nonzero(np.sign(d[1:]) != np.sign(d[0]))[0]
    if hit.size == 0:
        return math.nan
    k = hit[0]
    return float(t[k] + (t[k + 1] - t[k]) * d[k] / (d[k] - d[k + 1]))


def integral_errors(t, y, target: float, t_step: float) -> tuple[float, float]:
    """(IAE, ITAE) of ``target - y`` over [t_step, t_end]."""
    t, y = _check(t, y)
    ta, ya = _after(t, y, t_step)
    e = np.abs(target - ya)
    return float(np.trapezoid(e, ta)), float(np.trapezoid((ta - t_step) * e, ta))


def step_metrics(t, y, target: float, t_step: float, y0: float | None = None, low: float = 0.1,
                 high: float = 0.9, band: float = 0.02, window: float | None = None) -> StepMetrics:
    """All metrics of the response ``y(t)`` to a step of the target at ``t_step`` (module docstring)."""
    t, y = _check(t, y)
    if not (0.0 <= low < high <= 1.0):
        raise ValueError(f"metrics: need 0 <= low < high <= 1, got low = {low!r}, high = {high!r}")
    if not band > 0.0:
        raise ValueError(f"metrics: band must be positive, got {band!r}")
    ta, ya = _after(t, y, t_step)
    y0 = float(ya[0]) if y0 is None else float(y0)
    A = target - y0
    if A == 0.0:
        raise ValueError("metrics: the step size target - y0 is zero")
    s = math.copysign(1.0, A)
    t_lo = crossing_time(ta, ya, y0 + low * A)
    t_hi = crossing_time(ta, ya, y0 + high * A)
    rise = t_hi - t_lo if math.isfinite(t_lo) and math.isfinite(t_hi) else math.nan
    overshoot = max(0.0, float(np.max(s * (ya - target)))) / abs(A)
    outside = np.nonzero(np.abs(ya - target) > band * abs(A))[0]
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == ya.size - 1:
        settling = math.nan
    else:
        k = outside[-1]
        # interpolate the exit from the band between the last sample outside and the next one inside
        lvl = target + math.copysign(band * abs(A), ya[k] - target)
        d0, d1 = ya[k] - lvl, ya[k + 1] - lvl
        frac = d0 / (d0 - d1) if d0 != d1 else 0.0
        settling = float(ta[k] + frac * (ta[k + 1] - ta[k]) - t_step)
    span = ta[-1] - t_step
    w = 0.05 * span if window is None else float(window)
    if not 0.0 < w <= span:
        raise ValueError(f"metrics: window {w!r} s must lie in (0, {span:g}] s")
    last = ta >= ta[-1] - w
    e_ss = float(target - np.mean(ya[last]))
    iae, itae = integral_errors(ta, ya, target, t_step)
    return StepMetrics(rise, overshoot, settling, e_ss, e_ss / abs(A), iae, itae, float(span))
