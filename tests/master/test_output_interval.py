"""The output interval under a changed step (issue 31): the scenario's step x decimation stays, the decimation
follows (interval / step); an interval that is not a whole number of the new step is refused with the steps that
would divide it; one shorter than the step records every step, with a warning; a decimation given with the step
is kept; a scenario of a variable-step algorithm has no fixed interval to keep."""
from __future__ import annotations

import numpy as np
import pytest

import ehsm
from ehsm.commands.cli import main
from ehsm.errors import ScenarioError

from master_helpers import oscillator

INTERVAL = 0.04
"""step 0.01 s x decimation 4."""


@pytest.fixture
def path(scenario):
    return scenario(oscillator("jacobi", 0.01, stop=1.0) + "\n[recording]\ndecimation = 4\n")


@pytest.mark.parametrize("step", [0.01, 0.005, 0.02, 0.004])
def test_the_interval_stays_the_scenarios(path, step):
    r = ehsm.simulate(path, step=step)
    assert r.ok and np.allclose(r["time"], np.arange(26) * INTERVAL, rtol=0, atol=1e-12)


def test_ehsm_run_step_keeps_the_interval(path, tmp_path, capsys):
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--step", "0.002"]) == 0
    rows = (tmp_path / "out" / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 26 and rows[2].startswith("0.04,")


def test_an_interval_that_is_no_whole_number_of_steps_is_refused(path):
    with pytest.raises(ScenarioError) as err:
        ehsm.simulate(path, step=0.025)
    (problem,) = err.value.problems
    assert problem.key == "experiment.step"
    assert problem.message == ("the scenario's output interval 0.04 s (experiment.step 0.01 s x recording.decimation "
                               "4) is 1.6 steps of 0.025 s, not a whole number; choose a step that divides it (e.g. "
                               "0.04 s or 0.02 s), or set recording.decimation as well (e.g. 1: an interval of "
                               "0.025 s)")


def test_an_interval_shorter_than_the_step_records_every_step(path):
    r = ehsm.simulate(path, step=0.1)
    assert r.ok and np.allclose(r["time"], np.arange(11) * 0.1, rtol=0, atol=1e-12)
    assert any("output interval 0.04 s" in w and "every step is recorded (an interval of 0.1 s)" in w
               for w in r.warnings), r.warnings


def test_a_decimation_given_with_the_step_is_kept(path):
    r = ehsm.simulate(path, step=0.005, overrides={"recording.decimation": 2})
    assert np.allclose(r["time"], np.arange(101) * 0.01, rtol=0, atol=1e-12)


def test_the_scenarios_own_decimation_without_a_new_step(path):
    r = ehsm.simulate(path, stop=0.4)
    assert np.allclose(r["time"], np.arange(11) * INTERVAL, rtol=0, atol=1e-12)


def test_a_variable_step_scenario_has_no_interval_to_keep(scenario):
    """The file's adaptive algorithm counts its decimation in steps taken: run at a fixed step, the decimation is
    the file's."""
    path = scenario(oscillator("adaptive", 0.01, stop=1.0) + "\n[recording]\ndecimation = 4\n")
    r = ehsm.simulate(path, step=0.005, overrides={"experiment.algorithm": "jacobi"})
    assert np.allclose(r["time"], np.arange(51) * 0.02, rtol=0, atol=1e-12)
