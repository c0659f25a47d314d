"""Metric definitions against analytic responses (first- and second-order step responses)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ehsm.sweep.summary import Metric, summary

TAU = 0.1
DT = 1e-3
T = np.arange(0.0, 2.5 + DT / 2, DT)
T_STEP = 0.2


def first_order(t):
    """Unit step at T_STEP through 1 / (tau s + 1), from y = 0.5 to y = 2.5 (gain 2)."""
    return 0.5 + 2.0 * np.where(t >= T_STEP, 1.0 - np.exp(-(t - T_STEP) / TAU), 0.0)


def m(kind, **kw):
    return Metric.parse({"name": "m", "kind": kind, "variable": "c.y", **kw})


def test_first_order_step_metrics():
    """Analytic: rise time 10-90 % = tau ln 9; 2 % settling = tau ln 50; no overshoot; steady 2.5 (the final
    window starts 22 tau after the step: e^-22 = 3e-10 of the change, hence rel 1e-9). Tolerances: crossings
    are interpolated linearly between points DT apart; the error is <= DT^2 |y''| / (8 |y'|) = DT^2 / (8 tau)
    ~ 1.3e-6 s, so 1e-5 s."""
    y = first_order(T)
    assert m("steady", window=0.1).evaluate(T, y) == pytest.approx(2.5, rel=1e-9)
    assert m("rise_time", start=T_STEP).evaluate(T, y) == pytest.approx(TAU * math.log(9), abs=1e-5)
    assert m("settling_time", start=T_STEP).evaluate(T, y) == pytest.approx(TAU * math.log(50), abs=1e-5)
    assert m("overshoot", start=T_STEP).evaluate(T, y) == pytest.approx(0.0, abs=1e-9)  # y still rises by e^-22
    assert m("crossing_time", level=1.5).evaluate(T, y) == pytest.approx(T_STEP + TAU * math.log(2), abs=1e-5)
    assert m("value_at", time=T_STEP + TAU).evaluate(T, y) == pytest.approx(0.5 + 2 * (1 - math.exp(-1)), abs=1e-12)
    assert math.isnan(m("crossing_time", level=3.0).evaluate(T, y))


def test_second_order_overshoot_and_a_falling_step():
    """Underdamped x'' + 2 zeta w x' + w^2 x = w^2 u: overshoot exp(-pi zeta / sqrt(1 - zeta^2)). The peak is
    flat (y' = 0), so sampling at DT misses at most w^2 DT^2 / 8 of it: 1e-4 of the change. A falling step is
    measured the same way (the sign of the change is taken into account)."""
    zeta, w = 0.3, 40.0
    wd = w * math.sqrt(1 - zeta**2)
    s = np.clip(T - T_STEP, 0.0, None)
    x = np.where(T >= T_STEP, 1 - np.exp(-zeta * w * s) * (np.cos(wd * s) + zeta / math.sqrt(1 - zeta**2)
                                                          * np.sin(wd * s)), 0.0)
    expected = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert m("overshoot", start=T_STEP).evaluate(T, x) == pytest.approx(expected, abs=1e-4)
    assert m("overshoot", start=T_STEP).evaluate(T, 3.0 - 2.0 * x) == pytest.approx(expected, abs=1e-4)


def test_mean_rms_integral_of_a_sine():
    """Over whole periods: mean 0, rms A / sqrt 2, integral of y^2 = A^2 T / 2. The trapezoidal rule over whole
    periods of a trigonometric polynomial of low degree is exact to rounding: 1e-12."""
    y = 3.0 * np.sin(2 * np.pi * 2.0 * T)
    assert m("mean", **{"from": 0.0, "to": 1.0}).evaluate(T, y) == pytest.approx(0.0, abs=1e-12)
    assert m("rms", **{"from": 0.0, "to": 1.0}).evaluate(T, y) == pytest.approx(3.0 / math.sqrt(2), rel=1e-12)
    assert m("integral", **{"from": 0.0, "to": 1.0}).evaluate(T, y * y) == pytest.approx(4.5, rel=1e-12)


def test_summary_has_named_metrics_then_final_max_min():
    data = np.column_stack([T, first_order(T), -first_order(T)])
    out = summary(data, ["c.y", "c.z"], [m("steady", window=0.1)])
    assert list(out)[:4] == ["m", "final(c.y)", "max(c.y)", "min(c.y)"]
    assert out["final(c.y)"] == data[-1, 1] and out["max(c.z)"] == -0.5 and out["min(c.y)"] == 0.5


@pytest.mark.parametrize("table, text", [
    ({"name": "m", "kind": "rise_time", "variable": "c.y", "low": 0.9, "high": 0.1}, "low, high"),
    ({"name": "m", "kind": "value_at", "variable": "c.y"}, "needs 'time'"),
    ({"name": "m", "kind": "steady", "variable": "c.y", "start": 1.0}, "unknown key 'start'"),
    ({"name": "m", "kind": "steady", "variable": "y"}, "variable"),
])
def test_bad_metric_tables(table, text):
    with pytest.raises(ValueError, match=text):
        Metric.parse(table)
