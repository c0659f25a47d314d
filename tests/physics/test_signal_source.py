"""The signal source (ehsm_physics.signal_source): the same value as the master's scenario signal
(ehsm.scenario.signals) to the last bit, for every kind, at the grid points start + k H of a run; its table file;
refused parameters."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ehsm.scenario.signals import Constant, Ramp, Sine, Step, Table
from ehsm_format import signals
from ehsm_physics.params import ParameterError
from ehsm_format.signals import table_member
from ehsm_physics.signal_source import SignalSource

TIMES = np.array([0.0, 0.01, 0.01, 0.025, 0.05])
VALUES = np.array([0.0, 1.0, 2.0, -0.5, 3.0])

CASES = [
    (Constant(0.25), dict(kind=0, value=0.25)),
    (Step(0.05, 1.0, -0.5), dict(kind=1, step_time=0.05, after=1.0, before=-0.5)),
    (Ramp(0.01, 0.04, 0.1, 0.7), dict(kind=2, start_time=0.01, stop_time=0.04, start=0.1, stop=0.7)),
    (Sine(0.3, 47.0, 0.2, 0.05, 0.012), dict(kind=3, amplitude=0.3, frequency=47.0, phase=0.2, offset=0.05,
                                             start_time=0.012)),
] + [(Table(TIMES, VALUES, m), dict(kind=4, table=2, interpolation=k)) for k, m in enumerate(signals.INTERPOLATIONS)]


@pytest.fixture
def resources(tmp_path):
    (tmp_path / "tables").mkdir()
    signals.write_table(tmp_path / table_member(2), TIMES, VALUES)
    return tmp_path


@pytest.mark.parametrize("signal, params", CASES, ids=lambda c: getattr(c, "kind", "") or str(c.get("kind")))
@pytest.mark.parametrize("start", [0.0, 0.0037])
def test_a_run_of_the_source_equals_the_scenario_signal_at_every_communication_point(signal, params, start,
                                                                                    resources):
    """Stepped as a host steps it (doStep(t, H) with t = start + k H, the master's time base), the output after
    each step is the scenario signal at start + (k + 1) H, the time the master evaluates it at, bit for bit."""
    cls = SignalSource.for_instance(resources)
    cls.experiment_start = start
    model = cls(**params)
    h = 1e-5
    assert model.y[0] == signal(start)
    for k in range(6000):
        model.step(start + k * h, h)
        assert model.y[0] == signal(start + (k + 1) * h), k


def test_accumulated_time_is_taken_onto_the_grid_and_other_times_as_they_are(resources):
    cls = SignalSource.for_instance(resources)
    model = cls(kind=3, amplitude=1.0, frequency=13.0)
    sine, t, h = Sine(1.0, 13.0), 0.0, 1e-5
    off_grid = 0
    for k in range(3000):   # fmpy's and Ecos's t += H drifts from k H by some ulps: the output is on the grid
        model.step(t, h)
        t += h
        off_grid += t != (k + 1) * h
        assert model.y[0] == sine((k + 1) * h)
    assert off_grid > 0
    model.step(0.5, 0.3e-3)   # a step whose end is not on a grid of its own length: the time as it is
    assert model.y[0] == sine(0.5 + 0.3e-3) and model.signal_time() == 0.5 + 0.3e-3


def test_state_round_trip(resources):
    model = SignalSource.for_instance(resources)(kind=4, table=2)
    model.step(0.0, 0.004)
    saved = model.get_state()
    model.step(0.004, 0.004)
    after = model.y.copy()
    model.set_state(saved)
    model.step(0.004, 0.004)
    assert np.array_equal(model.y, after)


@pytest.mark.parametrize("params, message", [
    (dict(kind=1.5), "kind = 1.5: must be an integer"),
    (dict(kind=5), "kind = 5: outside the allowed range"),
    (dict(kind=2, start_time=0.2, stop_time=0.1), "ramp stop_time = 0.1 s must be greater than start_time"),
    (dict(kind=4, table=3), "table = 3: table"),
    (dict(kind=4, interpolation=0.5), "interpolation = 0.5: must be an integer"),
])
def test_refused_parameters_name_what_is_wrong(params, message, resources):
    with pytest.raises(ParameterError, match=message.replace("(", r"\(")):
        SignalSource.for_instance(resources)(**params)


def test_a_table_needs_the_resources_folder():
    with pytest.raises(ParameterError, match="needs the FMU's resources folder"):
        SignalSource(kind=4)


@pytest.mark.parametrize("text, message", [
    ("t,v\n0,1\n", "expected the header row time,value"),
    ("time,value\n", "no data row"),
    ("time,value\n0,1\nx,2\n", "cannot read a number"),
    ("time,value\n1,1\n0,2\n", "non-decreasing"),
    ("time,value\n0,nan\n", "not finite"),
])
def test_read_table_refuses_a_bad_file_naming_it(text, message, tmp_path):
    path = tmp_path / "t.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as exc:
        signals.read_table(path)
    assert str(path) in str(exc.value)


def test_written_tables_read_back_exactly(tmp_path):
    times = np.cumsum(np.random.default_rng(1).random(50)) / 7.0
    values = np.random.default_rng(2).standard_normal(50) * math.pi
    signals.write_table(tmp_path / "t.csv", times, values)
    t, v = signals.read_table(tmp_path / "t.csv")
    assert np.array_equal(t, times) and np.array_equal(v, values)
