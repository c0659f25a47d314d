"""The compiled line logic of the C-type kinds (the njit functions at the end of ehsm_physics/tlm.py) against the
Python functions and methods it mirrors, on the kinds that use it."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from ehsm_physics import tlm
from ehsm_physics.motor import BentAxisMotor
from ehsm_physics.supply import HydraulicPowerSupply, SharedSupply2, SharedSupply4

KINDS = [BentAxisMotor, HydraulicPowerSupply, SharedSupply2, SharedSupply4]
WITHOUT_LINES = [BentAxisMotor]
"""The kinds whose ports may be plain pressure ports (T_line = 0); the supply always has its line."""

DELAY_STEPS = (0.0, 0.25, 0.5, 1.0, 2.0)
T_LINES = (0.0, 1e-5, 3e-4)
STEPS = (0.0, 1e-12, 1e-7, 1e-5, 2e-5)


def test_the_line_delay_is_that_of_line_delay():
    for k, T_line, H in itertools.product(DELAY_STEPS, T_LINES, STEPS):
        values = {"line_delay_steps": k, "T_line": T_line}
        assert tlm.compiled_line_delay(k, T_line, H) == tlm.line_delay(values, H), (k, T_line, H)


def test_the_line_step_is_that_of_line_step_slivers_included():
    motor = BentAxisMotor()
    for h_line, H in itertools.product(STEPS, STEPS):
        motor._h_line = h_line
        expected = motor._line_step(H)
        assert tlm.compiled_line_step(H, h_line) == (expected, motor._h_line), (h_line, H)
    assert tlm.compiled_line_step(1e-12, 1e-5) == (1e-5, 1e-5), "a sliver keeps the last full step"


def test_the_wave_reference_is_that_of_wave_reference_time():
    for k, T_line, t, H in itertools.product(DELAY_STEPS, T_LINES, (0.0, 0.37), STEPS[1:]):
        ref = tlm.wave_reference_time({"line_delay_steps": k, "T_line": T_line}, t, H)
        expected = (True, *ref) if ref is not None else (False, t + H, False)
        assert tlm.compiled_wave_reference(k, T_line, t, H) == expected, (k, T_line, t, H)


@pytest.mark.parametrize("kind", KINDS)
def test_the_slot_offsets_are_those_of_the_kinds(kind):
    table, _ = kind.slots()
    assert (table["_steps"][0], table["_h_last"][0], table["_h_line"][0], table["_u_last"]) == (
        tlm.E_STEPS, tlm.E_H_LAST, tlm.E_H_LINE, (tlm.E_U_LAST, len(kind.inputs)))
    assert table["_ode"] == (tlm.E_U_LAST + len(kind.inputs), kind.n_ode)


@pytest.mark.parametrize("kind, T_line", [(k, 1e-5) for k in KINDS] + [(k, 0.0) for k in WITHOUT_LINES])
def test_the_step_inputs_are_those_of_step_inputs(kind, T_line):
    rest = kind.ports[0].rest
    model = kind(T_line=T_line, **{rest: 4e6})
    model.u[:] = np.linspace(1e-5, 2e-4, model.u.size)      # not the rest inputs
    n_ports = len(model.ports)
    assert all(p.role == "C" and p.rest == rest for p in model.ports)
    for steps in (0.0, 1.0, 2.0):
        model._steps = steps
        out = np.empty(model.u.size)
        if tlm.compiled_uses_rest_inputs(steps, T_line):
            tlm.compiled_rest_inputs(model.u, n_ports, 4e6, out)
        else:
            out[:] = model.u
        assert np.array_equal(out, model.step_inputs()), (steps, out, model.step_inputs())
        assert np.array_equal(out, model.u) == (steps == 2.0 or (steps == 1.0 and T_line == 0.0))
