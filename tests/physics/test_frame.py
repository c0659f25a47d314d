"""The frame (ehsm_physics.frame) and the compiled steps of the controllers against their Python steps."""
from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
from numba import njit

from ehsm_physics import frame
from ehsm_physics.component import StepError
from ehsm_physics.controllers import PDPI, PID

from frame_testing import assert_same, c_step, comparable, run_both, step_both


def test_the_subsystem_arrays_are_the_sections_of_its_frame():
    m = PID()
    hwork, u, y, x, p, atol, extra, saved, work, stats, iwork = frame.views(m.frame, m.frame_ints)
    for mine, section in ((m.u, u), (m.y, y), (m.x, x), (m.p, p), (m.atol, atol), (m.extra, extra),
                          (m.work, work), (m.stats, stats), (m.iwork, iwork)):
        assert mine.ctypes.data == section.ctypes.data and mine.size == section.size
    lengths = [1, 2, u.size, y.size, x.size, p.size, atol.size, extra.size, saved.size, work.size]
    assert sum(lengths) == m.frame.size == m.frame_ints[frame.H_FLEN]
    assert saved.size == 3 + extra.size + x.size + y.size
    m.t = 0.25
    assert m.frame[0] == 0.25 and m.t == 0.25
    m._theta_prev = 0.5
    assert extra[PID.slots()[0]["_theta_prev"][0]] == 0.5


def _controller_inputs(seed: int, scale: float, saturated: list | None = None):
    rng = np.random.default_rng(seed)

    def inputs(k, model):
        if saturated is not None:
            saturated.append(abs(model.y[0]) == model.values["i_max"] != abs(model.y[2]))
        return [scale * math.sin(0.01 * k), scale * math.sin(0.01 * k) + rng.normal(0.0, 0.2 * scale)]
    return inputs


def _steps(n: int, H: float):
    """n steps of H, with a zero step, a sliver and a doubled step among them."""
    t, out = 0.0, []
    for k in range(n):
        h = 0.0 if k % 97 == 13 else (H * 1e-7 if k % 89 == 5 else (2 * H if k % 31 == 7 else H))
        out.append((t, h))
        t += h
    return out


@pytest.mark.parametrize("kind", [PID, PDPI])
@pytest.mark.parametrize("interpolation", [0.0, 1.0])
@pytest.mark.parametrize("scale", [0.01, 50.0], ids=["linear", "saturating"])
def test_controller_compiled_steps_equal_the_python_steps_bit_for_bit(kind, interpolation, scale):
    saturated = []
    reference, compiled = run_both(lambda: kind(theta_interpolation=interpolation),
                                   _controller_inputs(7, scale, saturated), _steps(1500, 1e-4))
    assert compiled.t > 0.1
    assert any(saturated) == (scale > 1.0), "the saturating case never saturated, or the linear case did"


def test_a_tunable_parameter_changed_between_steps_is_seen_by_both():
    reference, compiled = run_both(PID, _controller_inputs(3, 0.1), _steps(200, 1e-4))
    for model in (reference, compiled):
        model.set_parameter("Kp", 42.0)
    t = compiled.t
    for k in range(50):
        step_both(reference, compiled, t + k * 1e-4, 1e-4)
        assert_same(reference, compiled, f"step {k} after Kp changed")


def test_illegal_and_failing_steps_leave_the_frame_as_it_was():
    reference, compiled = run_both(PID, _controller_inputs(5, 0.1), _steps(20, 1e-4))
    for t, H in ((math.nan, 1e-4), (0.0, -1e-4), (0.0, math.inf)):
        before = comparable(compiled).copy()
        assert PID.frame_step(t, H, compiled.frame, compiled.frame_ints) == frame.STEP_REFUSED
        assert np.array_equal(comparable(compiled), before)
        with pytest.raises(StepError):
            reference.step(t, H)
    for model in (reference, compiled):
        model.u[0] = 1e308      # past any range check: the error overflows, the outputs are not finite
        model.u[1] = -1e308
    with np.errstate(over="ignore"):
        assert not step_both(reference, compiled, compiled.t, 1e-4)
    assert_same(reference, compiled, "after the failed step")


@pytest.mark.parametrize("kind", [PID, PDPI])
def test_the_exported_c_entry_takes_the_same_step(kind):
    reference, compiled = run_both(lambda: kind(theta_interpolation=1.0), _controller_inputs(11, 0.2),
                                   _steps(30, 1e-4))
    for k in range(30):
        t = compiled.t
        reference.step(t, 1e-4)
        assert c_step(compiled, t, 1e-4) == frame.STEP_OK
        assert_same(reference, compiled, f"C step {k}")
    assert c_step(compiled, math.nan, 1e-4) == frame.STEP_REFUSED


@njit
def _raising_step(t, H, f, i):
    """A kind's step that raises half-way (after save, as the contract says): a division by zero."""
    if not frame.legal_step(t, H):
        return frame.STEP_REFUSED
    frame.save(f, i)
    _, _, y, x, _, _, _, _, _, _, _ = frame.views(f, i)
    x[0] = 123.0
    y[0] = 1.0 / (x[1] * 0.0)
    return frame.STEP_OK


def test_a_compiled_exception_inside_a_step_is_undone_by_the_c_entry():
    model = PID()
    model.x[:] = [0.25, 0.5]
    before = comparable(model).copy()
    entry = frame.c_entry(_raising_step)
    fn = ctypes.CFUNCTYPE(ctypes.c_int32, ctypes.c_double, ctypes.c_double, ctypes.c_void_p,
                          ctypes.c_void_p)(entry.address)
    assert fn(0.0, 1e-4, model.frame.ctypes.data, model.frame_ints.ctypes.data) == 0
    assert np.array_equal(comparable(model), before)
