"""The compiled call path (ehsm_build/native/pythonfmu/CompiledPath.hpp) against the Python path, on every FMU.

Two instances of the same FMU in one fmpy host, one instantiated with ``EHSM_FMU_CALL_PATH=python`` (every call
through the Python model, the reference), one with the default: the same calls give the same values bit for bit
and the same statuses and messages, and the default instance's steady calls never enter Python (the host's
profiler sees the FMU's Python methods, which run on the host's thread).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from ehsm_fmi.core import CALL_PATH_VARIABLE
from fmu_testing import BOUNDARY, FMU_SUBSYSTEMS, Instance, PythonCalls, fmi_status, messages

def _pair(path, monkeypatch):
    instances = []
    for chosen in ("python", "compiled"):
        monkeypatch.setenv(CALL_PATH_VARIABLE, chosen)
        instances.append(Instance(path))
    monkeypatch.delenv(CALL_PATH_VARIABLE)
    return instances


def _observed(inst: Instance) -> list[str]:
    return [v.name for v in inst.md.modelVariables if v.causality == "output" or v.name.startswith("state.")]


def _drive(instances, name: str, k: int) -> dict:
    """The boundary inputs of the FMU's tests, moved a little at every step (so each step sees new inputs)."""
    values = {n: v * (1.0 + 0.02 * math.sin(0.3 * k)) for n, v in BOUNDARY[name]["inputs"].items()}
    for inst in instances:
        inst.set(values)
    return values


@pytest.mark.parametrize("name", list(FMU_SUBSYSTEMS))
def test_the_compiled_path_gives_the_python_paths_values_bit_for_bit_without_entering_python(name, built,
                                                                                            monkeypatch):
    python, compiled = pair = _pair(built[name], monkeypatch)
    try:
        for inst in pair:
            inst.init(BOUNDARY[name]["params"], BOUNDARY[name]["inputs"])
        observed = _observed(python)
        assert python.get(observed) == compiled.get(observed)
        for k in range(3):                      # the first step is the Python path's: it checks the step size
            _drive(pair, name, k)
            for inst in pair:
                inst.step()
        rows = {id(inst): [] for inst in pair}
        with PythonCalls() as calls:
            for k in range(3, 400):
                _drive(pair, name, k)
                for inst in pair:
                    inst.step()
                    rows[id(inst)].append(inst.get(observed))
        a, b = (np.array(rows[id(inst)]) for inst in pair)
        assert np.array_equal(a, b), f"{name}: first difference at step {np.argwhere(a != b)[0].tolist()}"
        assert np.isfinite(a).all() and np.ptp(a, axis=0).max() > 0.0, "the outputs never moved"
        steady = calls.totals()
        assert steady[-1]["do_step"] == 397, f"the Python instance's steps: {steady}"
        assert len(steady) == 1, f"{name}: the compiled instance entered Python: {steady}"
    finally:
        for inst in pair:
            inst.close()


def _statuses(call) -> int:
    try:
        call()
    except FMICallException as exc:
        return fmi_status(exc)
    return 0


def test_what_the_compiled_path_does_not_take_is_answered_by_python_as_before(built, monkeypatch):
    """A value out of range, a step of another size, a tunable parameter, an FMU state restored: the same statuses,
    messages and values on both instances, and the compiled path taken again afterwards."""
    pair = _pair(built["PID"], monkeypatch)
    vr = pair[0].vr
    try:
        for inst in pair:
            inst.init({}, {"theta_ref": 1.0, "theta": 0.0})
            inst.step(5)
        seen = []
        for inst in pair:
            status_set = _statuses(lambda: inst.fmu.setReal([vr["theta"]], [float("nan")]))
            status_step = _statuses(lambda: inst.fmu.doStep(inst.t, inst.h))
            seen.append((status_set, status_step, [m.split(": ", 1)[-1] for m in messages(inst.name)]))
        assert seen[0] == seen[1]
        assert seen[0][1] == 2 and any("theta = nan is not finite" in m for m in seen[0][2])   # Discard
        for inst in pair:
            inst.set({"theta": 0.1})
            inst.step(3)
            inst.fmu.doStep(inst.t, inst.h / 2)             # another step size (granted: the PID has no line to check)
            inst.t += inst.h / 2
            inst.set({"Kp": 30.0})                         # a tunable parameter between steps
            inst.step(3)
        state = [inst.fmu.getFMUstate() for inst in pair]
        first = [[inst.step(20), inst.get(["i", "state.J"])][1] for inst in pair]
        for inst, s in zip(pair, state):
            inst.fmu.setFMUstate(s)
        again = [[inst.step(20), inst.get(["i", "state.J"])][1] for inst in pair]
        assert first[0] == first[1] == again[0] == again[1]
        with PythonCalls() as calls:
            for inst in pair:
                inst.set({"theta": 0.2})
                inst.step(10)
                inst.get(["i"])
        assert len(calls.totals()) == 1, "the compiled path was not taken again"
    finally:
        for inst in pair:
            inst.close()


def test_an_unknown_call_path_is_named_and_the_compiled_one_used(built, monkeypatch):
    monkeypatch.setenv(CALL_PATH_VARIABLE, "fast")
    inst = Instance(built["PID"])
    try:
        inst.init({}, {"theta_ref": 1.0, "theta": 0.0})       # delivers what instantiation logged
        assert any("EHSM_FMU_CALL_PATH = 'fast' is not one of compiled, python" in m for m in messages(inst.name))
        inst.step(2)
        with PythonCalls() as calls:
            inst.set({"theta": 0.1})
            inst.step(5)
        assert not calls.totals()
    finally:
        inst.close()
