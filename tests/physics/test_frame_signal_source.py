"""The signal source's compiled step (ehsm_physics.signal_source.signal_frame_step) against its Python step, bit for
bit, for every kind, on and off the grid; its numba laws against those of ehsm_format.signals, at many points and at
every breakpoint."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ehsm_format import signals
from ehsm_format.signals import table_member
from ehsm_physics import frame
from ehsm_physics.component import StepError
from ehsm_physics.params import ParameterError
from ehsm_physics.signal_source import (SignalSource, ramp_value, signal_value, sine_value, step_value,
                                        table_value)

from frame_testing import assert_same, c_step, comparable, run_both, step_both

H = 7e-5
TIMES = np.array([0.0, 0.01, 0.01, 0.025, 0.025, 0.05, 0.0500000001])
VALUES = np.array([0.0, 1.0, 2.0, -0.5, 7.0, 3.0, -1e-3])
"""Repeated times (a jump), a point a hair after the last but one, values of both signs."""

KINDS = {
    "constant": dict(kind=0, value=0.25),
    "step": dict(kind=1, step_time=0.013, after=1.0, before=-0.5),
    "ramp": dict(kind=2, start_time=0.01, stop_time=0.04, start=0.1, stop=0.7),
    "sine": dict(kind=3, amplitude=0.3, frequency=47.0, phase=0.2, offset=0.05, start_time=0.012),
    **{f"table-{m}": dict(kind=4, table=2, interpolation=k) for k, m in enumerate(signals.INTERPOLATIONS)},
}


@pytest.fixture
def resources(tmp_path):
    (tmp_path / "tables").mkdir()
    signals.write_table(tmp_path / table_member(2), TIMES, VALUES)
    signals.write_table(tmp_path / table_member(3), TIMES[:3], VALUES[:3])
    signals.write_table(tmp_path / table_member(4), TIMES[:1], VALUES[:1])
    return tmp_path


def _near(points) -> np.ndarray:
    """Each point, the two floats either side of it and a few ulps off."""
    points = np.asarray(points, dtype=float)
    out = [points]
    for direction in (-np.inf, np.inf):
        p = points
        for _ in range(3):
            p = np.nextafter(p, direction)
            out.append(p)
    return np.concatenate(out)


def _sample(breakpoints, lo: float, hi: float) -> np.ndarray:
    return np.concatenate([_near(breakpoints), np.random.default_rng(7).uniform(lo, hi, 4000),
                           np.linspace(lo, hi, 2001)])


def test_step_ramp_and_sine_give_the_floats_of_ehsm_format():
    step_time = 0.013
    for t in _sample([step_time, signals.step_switch(step_time), 0.0], -0.01, 0.05):
        assert step_value(t, step_time, 1.0, -0.5) == signals.step(t, step_time, 1.0, -0.5), t
    for t in _sample([0.01, 0.04], 0.0, 0.05):
        assert ramp_value(t, 0.01, 0.04, 0.1, 0.7) == signals.ramp(t, 0.01, 0.04, 0.1, 0.7), t
    for t in _sample([0.012], 0.0, 3.0):
        assert sine_value(t, 0.3, 47.0, 0.2, 0.05, 0.012) == signals.sine(t, 0.3, 47.0, 0.2, 0.05, 0.012), t


@pytest.mark.parametrize("interpolation", signals.INTERPOLATIONS)
@pytest.mark.parametrize("rows", [7, 3, 1])
def test_the_table_gives_the_floats_of_ehsm_format(interpolation, rows):
    times, values = TIMES[:rows], VALUES[:rows]
    index = signals.INTERPOLATIONS.index(interpolation)
    midpoints = (TIMES[1:] + TIMES[:-1]) / 2
    for t in _sample(np.concatenate([TIMES, midpoints]), -0.01, 0.06):
        assert table_value(t, times, values, index) == signals.table(t, times, values, interpolation), t


@pytest.mark.parametrize("name", KINDS)
def test_the_packed_signal_is_the_python_signal(name, resources):
    model = SignalSource.for_instance(resources)(**KINDS[name])
    for t in _sample([0.0, 0.01, 0.012, 0.013, 0.025, 0.04, 0.05], -0.01, 0.06):
        assert signal_value(t, model.p) == model.value(t), t


def _steps(n: int, start: float, grid: bool):
    """n steps of H from ``start``: on the grid start + k H (``grid``), or accumulated t += H with a zero step, a
    sliver and a step of 0.3 H now and then (off the grid)."""
    if grid:
        return [(start + k * H, H) for k in range(n)]
    t, out = start, []
    for k in range(n):
        h = 0.0 if k % 97 == 13 else (H * 1e-7 if k % 89 == 5 else (0.3 * H if k % 31 == 7 else H))
        out.append((t, h))
        t += h
    return out


@pytest.mark.parametrize("name", KINDS)
@pytest.mark.parametrize("start, grid", [(0.0, True), (0.0037, True), (0.0037, False)],
                         ids=["grid", "grid-late-start", "off-grid"])
def test_compiled_steps_equal_the_python_steps_bit_for_bit(name, start, grid, resources):
    cls = SignalSource.for_instance(resources)
    cls.experiment_start = start
    reference, compiled = run_both(lambda: cls(**KINDS[name]), lambda k, m: [], _steps(1000, start, grid))
    assert compiled.t > 0.06, "the run did not pass every breakpoint"
    assert (compiled.y[0] != cls(**KINDS[name]).y[0]) == (name != "constant")


def test_the_start_time_a_host_sets_after_the_instance_exists_is_the_grid_origin(resources):
    """As fmi2SetupExperiment does (ehsm_fmi.per_instance.set_start_time): the class's start, the time, the outputs."""
    cls = SignalSource.for_instance(resources)
    reference, compiled = cls(**KINDS["sine"]), cls(**KINDS["sine"])
    start = 0.0037
    cls.experiment_start = start
    for model in (reference, compiled):
        model.t = start
        model.update_outputs()
    assert_same(reference, compiled, "after the start time was set")
    t = start
    for k in range(1000):          # t += H drifts off start + k H: the output is taken onto the grid from start
        step_both(reference, compiled, t, H)
        assert_same(reference, compiled, f"step {k}")
        t += H
    assert reference.signal_time() != t and reference.signal_time() == start + 1000 * H


def test_a_step_too_short_for_any_grid_takes_the_time_as_it_is(resources):
    reference, compiled = run_both(lambda: SignalSource(**KINDS["ramp"]), lambda k, m: [], [(0.02, 5e-324)])
    assert compiled.signal_time() == 0.02 and compiled.y[0] == signals.ramp(0.02, 0.01, 0.04, 0.1, 0.7)


def test_illegal_and_failing_steps_leave_the_frame_as_it_was():
    ramp = dict(kind=2, start_time=0.0, stop_time=1.0, start=-1e308, stop=1e308)     # its slope overflows
    reference, compiled = run_both(lambda: SignalSource(**ramp), lambda k, m: [], [(0.0, 0.0)])
    for t, h in ((math.nan, H), (0.0, -H), (0.0, math.inf)):
        before = comparable(compiled).copy()
        assert SignalSource.frame_step(t, h, compiled.frame, compiled.frame_ints) == frame.STEP_REFUSED
        assert np.array_equal(comparable(compiled), before)
        with pytest.raises(StepError):
            reference.step(t, h)
    with pytest.raises(StepError, match="output y is inf"):
        reference.step(0.0, H)
    assert not step_both(reference, compiled, 0.0, H)
    assert_same(reference, compiled, "after the failed step")
    assert compiled.t == 0.0 and compiled.extra_state() == [0.0]     # no step taken: no grid


def test_the_exported_c_entry_takes_the_same_step(resources):
    cls = SignalSource.for_instance(resources)
    reference, compiled = cls(**KINDS["table-linear"]), cls(**KINDS["table-linear"])
    for k in range(300):
        reference.step(k * H, H)
        assert c_step(compiled, k * H, H) == frame.STEP_OK
        assert_same(reference, compiled, f"C step {k}")
    assert c_step(compiled, math.nan, H) == frame.STEP_REFUSED


def test_a_table_of_another_length_needs_a_new_instance(resources):
    model = SignalSource.for_instance(resources)(kind=4, table=2)
    with pytest.raises(ParameterError, match="a table of 3 rows, but this instance holds 7 table rows in its frame"):
        model.set_parameter("table", 3)
    with pytest.raises(ParameterError, match="kind = 0, table = 2: no table, but this instance holds 7 table rows"):
        model.set_parameter("kind", 0)
    assert model.values["table"] == 2 and model.value(0.02) == signals.table(0.02, TIMES, VALUES, "linear")
