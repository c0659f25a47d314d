"""Adding an FMU touches one place (docs/architecture.md, "How to add an FMU"): a script naming its physics class.
A tiny subsystem and its script, written into a temporary folder, are found by the catalogue, built, validated and
smoke-run by the build, and the FMU computes what its physics class says."""
from __future__ import annotations

import textwrap

import pytest

PHYSICS = '''
"""A gain: y = k u, no state (the smallest Subsystem there is)."""
import numpy as np

from ehsm_physics.component import Subsystem, Variable
from ehsm_physics.params import ParameterSet, positive


class Gain(Subsystem):
    """Static gain y = k u (a test of how to add an FMU)."""

    name = "TinyGain"
    parameters = ParameterSet("TinyGain", [positive("k", 2.0, "1", "gain", "chosen", tunable=True)])
    inputs = (Variable("u", "m", "input signal", 0.0),)
    outputs = (Variable("y", "m", "gain times input"),)
    dependencies = {"y": ("u",)}

    def pack(self, values):
        return np.array([values["k"]])

    def compute_outputs(self):
        self.y[0] = self.p[0] * self.u[0]
'''

SCRIPT = '''
import ehsm_fmi

ehsm_fmi.script_prologue(globals())

from tiny_gain import Gain as _Model  # noqa: E402


class TinyGain(ehsm_fmi.SubsystemSlave):
    subsystem = _Model
'''


@pytest.fixture
def tiny(tmp_path, monkeypatch):
    """(fmu_src folder, physics module) of the tiny FMU; the physics module importable, as a package's would be."""
    (tmp_path / "physics").mkdir()
    (tmp_path / "fmu_src").mkdir()
    physics = tmp_path / "physics" / "tiny_gain.py"
    physics.write_text(textwrap.dedent(PHYSICS))
    (tmp_path / "fmu_src" / "TinyGain.py").write_text(textwrap.dedent(SCRIPT))
    monkeypatch.syspath_prepend(str(tmp_path / "physics"))
    return tmp_path / "fmu_src", physics


def test_the_catalogue_is_the_script_folder(tiny):
    from ehsm_fmi.catalog import catalogue

    src, _ = tiny
    entries = catalogue(src)
    assert list(entries) == ["TinyGain"]
    assert entries["TinyGain"].subsystem().__name__ == "Gain"


def test_a_script_in_another_form_is_refused_naming_what_is_missing(tiny):
    from ehsm_fmi.catalog import CatalogueError, read_entry

    src, _ = tiny
    bad = src / "Other.py"
    bad.write_text(textwrap.dedent(SCRIPT))           # class TinyGain in Other.py
    with pytest.raises(CatalogueError, match=r"Other.py: the slave class must be the one class named Other"):
        read_entry(bad)


def test_a_new_fmu_builds_validates_and_runs(tiny, tmp_path):
    from fmpy import read_model_description, simulate_fmu

    from ehsm_build.build import build_all

    src, physics = tiny
    [fmu] = build_all(tmp_path / "dist", ["TinyGain"], extra_files={"TinyGain": [physics]}, src=src)
    md = read_model_description(str(fmu))
    assert md.modelName == "TinyGain" and md.description == "Static gain y = k u (a test of how to add an FMU)."
    assert {v.name: v.causality for v in md.modelVariables} == {"k": "parameter", "u": "input", "y": "output"}
    res = simulate_fmu(str(fmu), stop_time=3e-5, step_size=1e-5, start_values={"k": 3.0, "u": 0.5},
                       output=["y"], fmi_type="CoSimulation")
    assert list(res["y"]) == [1.5] * len(res)
