"""The FMI 3.0 FMUs' compiled call path (fmi3SetFloat64, fmi3GetFloat64, fmi3DoStep; CompiledPath.hpp) against
their Python path, on every FMU: the same values bit for bit and no Python call in steady stepping
(tests/fmu/test_compiled_path.py is the FMI 2.0 counterpart)."""
from __future__ import annotations

import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

from ehsm_build.build import FMU_NAMES
from ehsm_fmi.core import CALL_PATH_VARIABLE

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "fmu"))

from fmu_testing import BOUNDARY, PythonCalls  # noqa: E402

STEPS = 300


class Instance3:
    def __init__(self, path: Path, name: str):
        self.md = read_model_description(str(path))
        self.unzip = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.h = float(self.md.defaultExperiment.stepSize)
        self.t = 0.0

    def set(self, values: dict) -> None:
        if values:
            self.fmu.setFloat64([self.vr[k] for k in values], [float(v) for v in values.values()])

    def get(self, names) -> list[float]:
        return self.fmu.getFloat64([self.vr[k] for k in names])

    def step(self) -> None:
        self.fmu.doStep(self.t, self.h)
        self.t += self.h

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.unzip, ignore_errors=True)


def _trace(path: Path, name: str, chosen: str, monkeypatch, calls: PythonCalls | None = None) -> np.ndarray:
    monkeypatch.setenv(CALL_PATH_VARIABLE, chosen)
    inst = Instance3(path, f"{name}_{chosen}")
    monkeypatch.delenv(CALL_PATH_VARIABLE)
    try:
        inst.fmu.enterInitializationMode(startTime=0.0)
        inst.set(BOUNDARY[name]["params"])
        inst.set(BOUNDARY[name]["inputs"])
        inst.fmu.exitInitializationMode()
        observed = [v.name for v in inst.md.modelVariables if v.causality == "output" or v.name.startswith("state.")]
        rows = []
        for k in range(STEPS):
            inst.set({n: v * (1.0 + 0.02 * math.sin(0.3 * k)) for n, v in BOUNDARY[name]["inputs"].items()})
            if k == 3 and calls is not None:
                calls.__enter__()
            inst.step()
            rows.append(inst.get(observed))
        if calls is not None:
            calls.__exit__()
        return np.array(rows)
    finally:
        inst.close()


@pytest.mark.parametrize("name", FMU_NAMES)
def test_the_fmi3_compiled_path_gives_the_python_paths_values_without_entering_python(name, fmi_builds, monkeypatch):
    path = fmi_builds[3] / f"{name}.fmu"
    reference = _trace(path, name, "python", monkeypatch)
    calls = PythonCalls()
    compiled = _trace(path, name, "compiled", monkeypatch, calls)
    assert np.array_equal(reference, compiled), f"{name}: first difference at {np.argwhere(reference != compiled)[0]}"
    assert np.isfinite(compiled).all() and np.ptp(compiled, axis=0).max() > 0.0
    assert not calls.totals(), f"{name}: the compiled instance entered Python in steady stepping: {calls.totals()}"
