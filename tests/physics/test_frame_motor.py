"""The motor's compiled step (motor_frame_step) against its Python step, bit for bit (frame_testing): a valve-like
Q-type side at both ports (line waves), a spin-up against a load torque, every line setting, the steps from rest,
zero steps, slivers, changed steps, failing steps and the exported C entry."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ehsm_physics import frame
from ehsm_physics.motor import BentAxisMotor, Y_AC, Y_AZC, Y_BC, Y_BZC, Y_OMEGA, Y_PA

from frame_testing import assert_same, c_step, run_both, step_both, step_sequence

P_SUPPLY = 2e7
"""The valve's supply pressure (Pa); its return is the tank at 0 Pa."""
K_OPEN = 6e-8
"""Coefficient K of the valve's open orifices, q = K sqrt(dp) (m3/(s.Pa^0.5)): about 1.4e-4 m3/s at 5.5 MPa."""


def orifice_into_line(p_from: float, c: float, Zc: float, K: float) -> float:
    """Flow (m3/s) through an orifice q = K sgn(dp) sqrt(|dp|) from the pressure p_from into a TLM line of wave c
    and impedance Zc, whose port pressure is c + Zc q: the root of q^2 + K^2 Zc q = K^2 (p_from - c) (for q > 0)."""
    d = p_from - c
    if d == 0.0 or K == 0.0:
        return 0.0
    a = K * K * Zc
    return math.copysign(2.0 * K * K * abs(d) / (a + math.sqrt(a * a + 4.0 * K * K * abs(d))), d)


def valve_side(n_open: int, T_max: float, n_load: int):
    """The inputs of a valve-like Q-type side: A from the supply, B to tank, through orifices opening linearly over
    ``n_open`` points, from the motor's published waves; the load torque ramps to T_max from point ``n_load``."""
    def inputs(k, motor):
        K = K_OPEN * min(1.0, k / n_open)
        y = motor.y
        q_A = orifice_into_line(P_SUPPLY, y[Y_AC], y[Y_AZC], K)
        q_B = orifice_into_line(0.0, y[Y_BC], y[Y_BZC], K)
        T_load = T_max * min(1.0, max(0.0, (k - n_load) / n_load))
        return [q_A, y[Y_AC] + y[Y_AZC] * q_A, q_B, y[Y_BC] + y[Y_BZC] * q_B, T_load]
    return inputs


@pytest.mark.parametrize("wave", [0.0, 1.0], ids=["held", "linear"])
def test_the_compiled_steps_of_a_spin_up_against_a_load_equal_the_python_steps(wave):
    reference, compiled = run_both(lambda: BentAxisMotor(wave_interpolation=wave), valve_side(500, 2.0, 1000),
                                   step_sequence(3000, 1e-5))
    assert compiled.y[Y_OMEGA] > 100.0, "the motor did not spin up"
    assert compiled.u[4] == 2.0 and compiled.y[Y_PA] > 1e6, "the load torque or the line pressure is not there"


@pytest.mark.parametrize("wave", [0.0, 1.0], ids=["held", "linear"])
@pytest.mark.parametrize("delay_steps, T_line", [(0.0, 1e-5), (0.5, 1e-5), (1.0, 1e-5), (1.0, 0.0)],
                         ids=["fixed", "half", "one", "no-line"])
def test_every_line_setting_gives_the_same_steps(wave, delay_steps, T_line):
    run_both(lambda: BentAxisMotor(wave_interpolation=wave, line_delay_steps=delay_steps, T_line=T_line,
                                   p_c0=3e6),
             valve_side(50, 1.0, 100), step_sequence(400, 2e-5))


@pytest.mark.parametrize("wave", [0.0, 1.0], ids=["held", "linear"])
def test_the_first_steps_from_rest_zero_steps_and_slivers(wave):
    """A host's inputs at t = 0 are not the rest inputs (p_c0): the first steps must use the rest inputs alike."""
    H = 1e-5
    points = [(0.0, 0.0), (0.0, H), (H, 0.0), (H, H * 1e-9), (H + H * 1e-9, H), (2 * H + H * 1e-9, 3 * H)]
    points += [(points[-1][0] + 3 * H + k * H, H) for k in range(20)]
    reference, compiled = run_both(lambda: BentAxisMotor(wave_interpolation=wave, p_c0=5e6),
                                   valve_side(1, 0.5, 2), points)
    assert reference._steps == 2.0


def test_a_failing_step_leaves_the_frame_as_it_was_and_both_go_on_alike():
    reference, compiled = run_both(BentAxisMotor, valve_side(20, 0.0, 1000), step_sequence(40, 1e-5))
    inputs = valve_side(20, 0.0, 1000)
    for absurd in ([0.0, 0.0, 0.0, 0.0, 1e300],     # the integrator fails (its step size underflows)
                   [1e300, 0.0, 0.0, 0.0, 0.0]):    # the published wave overflows
        for model in (reference, compiled):
            model.u[:] = absurd                     # past the range checks
        with np.errstate(all="ignore"):
            assert not step_both(reference, compiled, compiled.t, 2 * 1e-5)     # a step of another length
        assert_same(reference, compiled, f"after the failed step with inputs {absurd}")
        for k in range(5):
            u = inputs(40 + k, reference)
            reference.set_inputs(u)
            compiled.set_inputs(u)
            assert step_both(reference, compiled, compiled.t, 1e-5)
            assert_same(reference, compiled, f"step {k} after the failed step")


@pytest.mark.parametrize("wave", [0.0, 1.0], ids=["held", "linear"])
def test_the_exported_c_entry_takes_the_same_step(wave):
    reference, compiled = run_both(lambda: BentAxisMotor(wave_interpolation=wave), valve_side(20, 1.0, 20),
                                   step_sequence(30, 1e-5))
    for k in range(30):
        t = compiled.t
        reference.step(t, 1e-5)
        assert c_step(compiled, t, 1e-5) == frame.STEP_OK
        assert_same(reference, compiled, f"C step {k}")
    assert c_step(compiled, math.nan, 1e-5) == frame.STEP_REFUSED
