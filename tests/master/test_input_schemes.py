"""Input schemes (``experiment.options.inputs``, ehsm/execution/algorithms/extrapolation.py) on mock slaves: the
observed order of the coupling, the per-connection choice the manifest reports, the history in checkpoints.

The mocks integrate their own linear dynamics exactly over a step with the input held (ehsm.slaves.mock), so the error
measured is the coupling error. The benchmark axis on the project's FMUs: tests/scenarios/test_coupling_order.py.
"""
from __future__ import annotations

import numpy as np
import pytest

from ehsm.execution.checkpoint import Schedule, read, unpack
from ehsm.errors import ScenarioError
from ehsm.execution.loop import Execution
from ehsm.observers import Recorder
from ehsm.runner import run_scenario
from ehsm.scenario.system import load_system
from master_helpers import oscillator

STEPS = (0.02, 0.01, 0.005)


def _options(algorithm: str, inputs: str, H: float) -> str:
    if algorithm == "adaptive":
        return f'options = {{ inputs = "{inputs}", coupling = "gauss-seidel", rtol = 1e3, max_step = {2 * H} }}'
    return f'options = {{ inputs = "{inputs}" }}'


def _error(scenario, algorithm: str, inputs: str, H: float, stop: float = 1.0):
    system = load_system(scenario(oscillator(algorithm, H, stop, _options(algorithm, inputs, H))
                                  + '\n[recording]\nvariables = ["a.y", "b.y"]\n'))
    rec = Recorder(system.recording.variables, 1)
    ex = Execution(system, [rec])
    result = ex.run()
    assert result.status == "completed", result.message
    t = rec.column("time")
    err = max(np.max(np.abs(rec.column("a.y") - np.cos(t))), np.max(np.abs(rec.column("b.y") + np.sin(t))))
    return err, ex


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel", "adaptive"])
def test_linear_inputs_are_second_order_and_hold_first(scenario, algorithm):
    """x1' = x2, x2' = -x1 split over two slaves (Gauss-Seidel; Jacobi gives the same orders and errors within 7 %).
    Held inputs: observed order log2(e(H)/e(H/2)) 1.00 (measured 0.999); linear inputs at the middle of the step
    (no feedthrough): 2.00 (measured 2.000 on the fixed step). The adaptive step (a loose rtol) takes one tick, then two
    ticks to the end: steps of unequal length through the same scheme. Errors at H = 0.005: held 2.1e-3, linear 2.5e-5
    (fixed step; the adaptive step's are those of 2 H; Jacobi's linear 2.7e-5); bounds at twice those."""
    errors = {inputs: [_error(scenario, algorithm, inputs, H)[0] for H in STEPS] for inputs in ("hold", "linear")}
    orders = {k: np.log2(np.array(e[:-1]) / np.array(e[1:])) for k, e in errors.items()}
    assert np.all(np.abs(orders["hold"] - 1.0) < 0.1), (errors, orders)
    assert np.all(orders["linear"] > 1.8), (errors, orders)
    k = 2 if algorithm == "adaptive" else 1
    assert errors["linear"][-1] < 2 * 2.7e-5 * k ** 2
    assert errors["hold"][-1] < 2 * 2.1e-3 * k


def test_the_manifest_names_the_choice_per_connection(scenario):
    """Middle of the step for a consumer without feedthrough, end for one with it (the ModelStructure);
    ``hold`` reports no per-connection choice."""
    _, ex = _error(scenario, "gauss-seidel", "linear", 0.1, 0.2)
    coupling = ex.settings()["coupling"]
    assert coupling["inputs"] == "linear"
    assert coupling["connections"] == {"b.y -> a.u": "linear, middle of step: no direct feedthrough",
                                       "a.y -> b.u": "linear, middle of step: no direct feedthrough"}
    _, ex = _error(scenario, "gauss-seidel", "hold", 0.1, 0.2)
    assert ex.settings()["coupling"] == {"inputs": "hold"}
    text = oscillator("gauss-seidel", 0.1, 0.2, 'options = { inputs = "linear" }').replace(
        'D = [[0.0]], x0 = [0.0]', 'D = [[0.5]], x0 = [0.0]')
    ex = Execution(load_system(scenario(text, "feedthrough.toml")), [])
    assert ex.run().status == "completed"
    assert ex.settings()["coupling"]["connections"]["a.y -> b.u"] == \
        "linear, end of step: the consumer has direct feedthrough"


def test_an_unknown_scheme_is_refused(scenario):
    with pytest.raises(ScenarioError, match="experiment.options.inputs.*'hold', 'linear'"):
        load_system(scenario(oscillator("gauss-seidel", 0.1, 0.2, 'options = { inputs = "cubic" }')))


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel", "adaptive"])
def test_resume_keeps_the_history_bit_for_bit(scenario, tmp_path, algorithm):
    """The checkpoint holds the outputs before the last publication and the times of both; a run resumed from it
    gives the results of the run never stopped, to the bit. Without the history the resumed run would hold its
    inputs for a step, which changes the results (checked: the state is there and is not all zero)."""
    text = oscillator(algorithm, 0.001, 0.6, _options(algorithm, "linear", 0.001)) + \
        '\n[recording]\nvariables = ["a.y", "b.y"]\nformats = ["csv"]\n'
    path = scenario(text)
    whole = run_scenario(path, tmp_path / "whole", checkpoints=Schedule(at=(0.3137,)))
    assert whole.status == "completed"
    ck = read(whole.files["checkpoint0"])
    state = unpack(ck.meta["master"]["algorithm"]["state"], ck.arrays)["inputs"]
    assert set(state) == {"prev", "tau", "tau_prev", "points"}
    assert np.all(state["points"] >= 2) and np.all(state["tau"] > state["tau_prev"]) and np.any(state["prev"] != 0)
    resumed = run_scenario(None, tmp_path / "resumed", resume=whole.files["checkpoint0"])
    assert resumed.status == "completed"
    for f in ("results.csv", "quality.json"):
        assert (whole.out_dir / f).read_bytes() == (resumed.out_dir / f).read_bytes(), f


def test_a_branch_restarts_the_history_as_an_event_does(scenario, tmp_path):
    """``--from CHECKPOINT --set`` of a tunable parameter equals the run with an event at the checkpoint's time,
    bit for bit: the event is a breakpoint, after which every input is held until its source has two new points,
    and the branch restarts the history in the same way."""
    text = oscillator("gauss-seidel", 0.001, 0.6, 'options = { inputs = "linear" }') + \
        '\n[recording]\nvariables = ["a.y", "b.y"]\nformats = ["csv"]\n'
    path = scenario(text)
    first = run_scenario(path, tmp_path / "first", checkpoints=Schedule(at=(0.3137,)))
    ck = first.files["checkpoint0"]
    branch = run_scenario(path, tmp_path / "branch", overrides={"components.a.parameters.bias_x0": 0.5},
                          start_from=ck)
    event = run_scenario(path, tmp_path / "event", overrides={
        "events": [{"time": read(ck).time, "set": {"a.bias_x0": 0.5}}]})
    assert branch.status == event.status == "completed"
    assert (branch.out_dir / "results.csv").read_bytes() == (event.out_dir / "results.csv").read_bytes()
    assert (branch.out_dir / "results.csv").read_bytes() != (first.out_dir / "results.csv").read_bytes()
