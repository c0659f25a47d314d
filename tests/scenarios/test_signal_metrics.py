"""ehsm.results.metrics against closed-form step responses."""
import math

import numpy as np
import pytest

from ehsm.results.metrics import crossing_time, step_metrics

TAU = 0.01
t = np.linspace(0.0, 0.3, 30001)   # 10 us samples: interpolation error of the crossings below 1e-9 s


def first_order(t_step=0.05):
    return np.where(t >= t_step, 1.0 - np.exp(-(t - t_step) / TAU), 0.0)


def test_first_order_response():
    # y = 1 - exp(-t / tau): rise time tau ln 9, no overshoot, 2 % settling tau ln 50, IAE tau, ITAE tau^2 (the
    # horizon of 25 tau leaves exp(-25) of the integrals out). Tolerances: 1e-6 relative for the crossings (linear
    # interpolation on 10 us samples), 1e-6 for the trapezoidal integrals.
    m = step_metrics(t, first_order(), 1.0, 0.05)
    assert m.rise_time == pytest.approx(TAU * math.log(9.0), rel=1e-6)
    assert m.overshoot == 0.0
    assert m.settling_time == pytest.approx(TAU * math.log(50.0), rel=1e-6)
    assert m.iae == pytest.approx(TAU, rel=1e-6)
    assert m.itae == pytest.approx(TAU ** 2, rel=1e-6)
    assert abs(m.steady_state_error) < 1e-9 and m.horizon == pytest.approx(0.25)


def test_second_order_overshoot_and_residual_error():
    # Underdamped second order, zeta = 0.5: overshoot exp(-pi zeta / sqrt(1 - zeta^2)) = 16.3 %. Scaled to settle
    # at 0.98 of a target 1: the steady-state error is 0.02 and the overshoot is measured against the target.
    z, wn = 0.5, 200.0
    wd = wn * math.sqrt(1 - z * z)
    s = t - 0.05
    y = np.where(s >= 0, 1 - np.exp(-z * wn * s) * (np.cos(wd * s) + z / math.sqrt(1 - z * z) * np.sin(wd * s)), 0)
    m = step_metrics(t, y, 1.0, 0.05)
    assert m.overshoot == pytest.approx(math.exp(-math.pi * z / math.sqrt(1 - z * z)), rel=1e-4)
    m2 = step_metrics(t, 0.98 * y, 1.0, 0.05, band=0.05)
    assert m2.steady_state_error == pytest.approx(0.02, rel=1e-6)
    assert m2.overshoot == pytest.approx(0.98 * (1 + m.overshoot) - 1, rel=1e-4)
    # a downward step mirrors everything
    m3 = step_metrics(t, -y, -1.0, 0.05)
    assert m3.overshoot == pytest.approx(m.overshoot) and m3.rise_time == pytest.approx(m.rise_time)


def test_never_settling_and_bad_input():
    y = first_order() * 0.9   # ends 10 % short: outside the 2 % band at the end
    m = step_metrics(t, y, 1.0, 0.05)
    assert math.isnan(m.settling_time) and math.isnan(m.rise_time)   # never reaches 90 % of the target
    assert math.isnan(crossing_time(t, y, 0.95, start=0.05))
    with pytest.raises(ValueError, match="NaN"):
        step_metrics(t, np.full_like(t, np.nan), 1.0, 0.05)
    with pytest.raises(ValueError, match="zero"):
        step_metrics(t, first_order(), 0.0, 0.05, y0=0.0)
