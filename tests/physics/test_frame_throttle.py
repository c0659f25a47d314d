"""The throttle's compiled step (ehsm_physics.throttle.throttle_frame_step) against its Python step, bit for bit."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ehsm_physics import frame
from ehsm_physics.component import StepError
from ehsm_physics.throttle import Throttle

from frame_testing import assert_same, c_step, comparable, run_both, step_both

H = 1e-5
AREA = 1e-6
"""The paper's throttle (figure 2): about 0.8 L/min at 90 bar."""


def _steps(n: int):
    """n steps of H, with zero steps, slivers and doubled steps among them."""
    t, out = 0.0, []
    for k in range(n):
        h = 0.0 if k % 97 == 13 else (H * 1e-7 if k % 89 == 5 else (2 * H if k % 31 == 7 else H))
        out.append((t, h))
        t += h
    return out


def _inputs(seed: int):
    """A throttle between a supply node near 200 bar and a load node, both TLM lines, the area stepping between
    closed, the paper's area and twice it; the waves noisy, the load's crossing the supply's now and then (flow
    reversal)."""
    rng = np.random.default_rng(seed)

    def inputs(k, model):
        area = (0.0, AREA, 2 * AREA)[(k // 250) % 3]
        c_a = 200e5 + 5e5 * math.sin(0.003 * k) + rng.normal(0.0, 1e4)
        c_b = 150e5 + 80e5 * math.sin(0.002 * k) + rng.normal(0.0, 1e4)
        return [area, c_a, 2e11 * (1 + 0.1 * math.sin(0.01 * k)), c_b, 5e10]
    return inputs


def test_compiled_steps_equal_the_python_steps_bit_for_bit():
    rest = dict(A_p0=190e5, B_p0=3e5)
    reference, compiled = run_both(lambda: Throttle(**rest), _inputs(1), _steps(3000))
    assert compiled.extra_state()[0] == 2.0 and compiled.t > 0.03
    q = compiled.output("q")
    assert math.isfinite(q) and q != 0.0


def test_the_first_step_sees_the_lines_at_rest_and_the_second_the_inputs():
    rest = dict(A_p0=190e5, B_p0=3e5)
    reference, compiled = run_both(lambda: Throttle(**rest), lambda k, m: [AREA, 210e5, 1e11, 0.0, 1e11],
                                   [(0.0, H)])
    # over the first step both ports are held at their rest pressures (Zc = 0): the flow of a 187 bar drop
    first = Throttle(**rest)
    first.set_inputs([AREA, rest["A_p0"], 0.0, rest["B_p0"], 0.0])
    first.set_extra_state([2.0])        # past the first step: the outputs of the inputs as they are
    first.compute_outputs()
    assert compiled.output("q") == first.output("q") > 0.0
    assert compiled.output("A_p") == rest["A_p0"] and compiled.output("B_p") == rest["B_p0"]
    step_both(reference, compiled, H, H)
    assert_same(reference, compiled, "second step")
    assert compiled.output("A_p") < 210e5 and compiled.output("B_p") > 0.0     # the lines' impedances now act


def test_a_closed_throttle_passes_no_flow_and_publishes_the_waves():
    reference, compiled = run_both(Throttle, lambda k, m: [0.0, 200e5, 1e11, 5e5, 1e11], _steps(10))
    assert compiled.output("q") == 0.0
    assert compiled.output("A_p") == 200e5 and compiled.output("B_p") == 5e5


def test_illegal_and_failing_steps_leave_the_frame_as_it_was():
    reference, compiled = run_both(Throttle, _inputs(2), _steps(20))
    for t, h in ((math.nan, H), (0.0, -H), (0.0, math.inf)):
        before = comparable(compiled).copy()
        assert Throttle.frame_step(t, h, compiled.frame, compiled.frame_ints) == frame.STEP_REFUSED
        assert np.array_equal(comparable(compiled), before)
        with pytest.raises(StepError):
            reference.step(t, h)
    for model in (reference, compiled):
        model.u[:] = [1.0, 1e308, 0.0, -1e308, 0.0]     # finite, in range: the drop overflows, the flow is NaN
    with np.errstate(over="ignore", invalid="ignore"):
        assert not step_both(reference, compiled, compiled.t, H)
    assert_same(reference, compiled, "after the failed step")
    assert compiled.extra_state()[0] == 2.0     # the count of steps taken (tlm.StartsAtRest)


def test_the_exported_c_entry_takes_the_same_step():
    reference, compiled = run_both(Throttle, _inputs(3), _steps(30))
    for k in range(30):
        t = compiled.t
        reference.step(t, H)
        assert c_step(compiled, t, H) == frame.STEP_OK
        assert_same(reference, compiled, f"C step {k}")
    assert c_step(compiled, math.nan, H) == frame.STEP_REFUSED
