"""The servo valve's compiled step (ehsm_physics.servo_valve.ehsv_frame_step) against its Python step, bit for
bit, at a working point of the servo motor: a current step, then its reversal, with the supply line near supply
pressure, the return line near tank and the motor lines A and B fed by the valve into a load."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ehsm_physics import frame
from ehsm_physics.component import StepError
from ehsm_physics.servo_valve import ServoValve, Y_A_Q, Y_B_Q

from frame_testing import assert_same, c_step, comparable, run_both, step_both

H = 1e-5
REST = dict(P_p0=210e5, T_p0=2e5, A_p0=100e5, B_p0=100e5)
"""Lines at rest at the supply's and the tank's pressure, the motor lines at half supply."""
BULK, LINE_VOLUME, LOAD_CONDUCTANCE = 1.5e9, 1e-3, 1e-12
"""The motor-like load: lines of 1 L (so that their explicit update below is stable at H), joined by a
leak-like conductance (m3/(s Pa)) that stands for the motor turning against its load."""


def _steps(n: int):
    """n steps of H, with zero steps, slivers and doubled steps among them."""
    t, out = 0.0, []
    for k in range(n):
        h = 0.0 if k % 97 == 13 else (H * 1e-7 if k % 89 == 5 else (2 * H if k % 31 == 7 else H))
        out.append((t, h))
        t += h
    return out


def _working_point(seed: int, plain_supply: bool = False):
    """Inputs of each step: the current stepping to 6 mA, then to -8 mA; the supply's wave near 210 bar and the
    return's near 2 bar, noisy; lines A and B nodes of the motor-like load, charged by the valve's published flows
    (``model`` is the reference), their waves c = p - Zc q (so that p = c + Zc q is the node pressure at steady
    state). ``plain_supply``: the supply and return ports as plain pressures (Zc = 0)."""
    rng = np.random.default_rng(seed)
    node = {"A": REST["A_p0"], "B": REST["B_p0"]}
    z_line = BULK * H / LINE_VOLUME

    def inputs(k, model):
        y = model.y
        load = LOAD_CONDUCTANCE * (node["A"] - node["B"])
        node["A"] += BULK / LINE_VOLUME * H * (y[Y_A_Q] - load)
        node["B"] += BULK / LINE_VOLUME * H * (y[Y_B_Q] + load)
        current = 0.0 if k < 100 else (6e-3 if k < 1500 else -8e-3)
        z_p, z_t = (0.0, 0.0) if plain_supply else (1.5e8, 1e8)
        return [current, 210e5 + rng.normal(0.0, 2e4) - z_p * y[0], z_p, 2e5 + rng.normal(0.0, 1e3) - z_t * y[2], z_t,
                node["A"] - z_line * y[Y_A_Q], z_line, node["B"] - z_line * y[Y_B_Q], z_line]
    return inputs


@pytest.mark.parametrize("plain_supply", [False, True], ids=["lines", "plain-supply"])
def test_compiled_steps_equal_the_python_steps_bit_for_bit(plain_supply):
    reference, compiled = run_both(lambda: ServoValve(**REST), _working_point(1, plain_supply),
                                   _steps(3000 if not plain_supply else 1000))
    assert compiled.extra_state()[0] == 2.0     # the count of steps taken (tlm.StartsAtRest)
    spool = compiled.output("x")
    assert (spool < -1e-5) if not plain_supply else (spool > 1e-5), spool    # the spool followed the current
    assert compiled.stats[0] > compiled.t / H, "the integrator took no substeps: the ODE was not exercised"


def test_the_first_step_sees_the_lines_at_rest():
    reference, compiled = run_both(lambda: ServoValve(**REST), _working_point(2), [(0.0, H)])
    # the host's waves are not the rest pressures; over the first step every port is held at its rest pressure
    assert compiled.output("P_p") == REST["P_p0"] and compiled.output("T_p") == REST["T_p0"]
    assert compiled.output("A_p") == REST["A_p0"] and compiled.output("B_p") == REST["B_p0"]
    step_both(reference, compiled, H, H)
    assert_same(reference, compiled, "second step")
    assert compiled.output("P_p") != REST["P_p0"]           # the line's impedance acts from the second step


def test_a_zero_step_keeps_the_state_and_a_sliver_advances_it():
    reference, compiled = run_both(lambda: ServoValve(**REST), _working_point(3), _steps(200))
    for h in (0.0, 1e-7 * H):
        t, x = compiled.t, compiled.x.copy()
        step_both(reference, compiled, t, h)
        assert_same(reference, compiled, f"step of {h!r}")
        assert compiled.t == t + h
        assert np.array_equal(compiled.x, x) == (h == 0.0), h


def _step_state(model) -> np.ndarray:
    """What a step may change and a failed one restores: t, hwork, the slots, x and y (not the integrator's work)."""
    return np.concatenate([model.frame[:3], model.extra, model.x, model.y])


def test_illegal_and_failing_steps_leave_the_frame_as_it_was():
    reference, compiled = run_both(lambda: ServoValve(**REST), _working_point(4), _steps(150))
    for t, h in ((math.nan, H), (0.0, -H), (0.0, math.inf)):
        before = comparable(compiled).copy()
        assert ServoValve.frame_step(t, h, compiled.frame, compiled.frame_ints) == frame.STEP_REFUSED
        assert np.array_equal(comparable(compiled), before)
        with pytest.raises(StepError):
            reference.step(t, h)
    u = compiled.u.copy()
    # past any range check (set directly): a current the ODE cannot follow (the integrator fails), a supply wave
    # whose port solve does not converge
    for k, value, message in ((0, 1e300, "failed: integrator"), (1, 1e308, "port solve did not converge")):
        for model in (reference, compiled):
            model.u[:] = u
            model.u[k] = value
            if k == 1:
                model.u[2] = 0.0
        with np.errstate(all="ignore"):
            with pytest.raises(StepError, match=message):
                reference.step(reference.t, H)
            before = _step_state(compiled)
            assert ServoValve.frame_step(compiled.t, H, compiled.frame, compiled.frame_ints) == frame.STEP_FAILED
        assert np.array_equal(_step_state(compiled), before), message
        assert_same(reference, compiled, f"after the failed step ({message})")
    for model in (reference, compiled):
        model.u[:] = u
    step_both(reference, compiled, compiled.t, H)
    assert_same(reference, compiled, "the step after the failures")


def test_the_exported_c_entry_takes_the_same_step():
    reference, compiled = run_both(lambda: ServoValve(**REST), _working_point(5), _steps(150))
    for k in range(30):
        t = compiled.t
        reference.step(t, H)
        assert c_step(compiled, t, H) == frame.STEP_OK
        assert_same(reference, compiled, f"C step {k}")
    assert c_step(compiled, math.nan, H) == frame.STEP_REFUSED

