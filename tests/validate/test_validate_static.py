"""Unit checks of the static rules on crafted model descriptions (no binary, static checks only), of the export
readers on pythonfmu's shipped binaries, and of the scenario adapter."""
from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from ehsm.scenario.locate import key_line
from ehsm.validate import validate_fmu, validate_path
from ehsm.validate.binary import exported_functions
from ehsm.validate.static import REQUIRED_FUNCTIONS

HEAD = ('<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="2.0" modelName="X" guid="{g}" '
        'variableNamingConvention="flat">\n<CoSimulation modelIdentifier="X"/>\n<ModelVariables>\n')


def _fmu(tmp_path: Path, variables: str, structure: str = "") -> Path:
    xml = HEAD + variables + "</ModelVariables>\n<ModelStructure>" + structure + "</ModelStructure>\n" \
          "</fmiModelDescription>\n"
    path = tmp_path / "x.fmu"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
    return path


def _var(name, causality, variability, initial=None, start=None, vr=0, type_="Real", extra=""):
    attrs = f'name="{name}" valueReference="{vr}" causality="{causality}" variability="{variability}"'
    if initial:
        attrs += f' initial="{initial}"'
    return f'<ScalarVariable {attrs}><{type_}{f" start={start!r}" if start else ""}{extra}/></ScalarVariable>\n'


def _errors(path, check):
    return [f for f in validate_fmu(path, dynamic=False).findings if f.check == check and f.severity == "error"]


@pytest.mark.parametrize("causality, variability, initial, start, legal", [
    ("parameter", "fixed", None, "1", True),
    ("parameter", "tunable", "exact", "1", True),
    ("parameter", "continuous", None, "1", False),       # (f)
    ("parameter", "constant", None, "1", False),         # (a)
    ("input", "fixed", None, "1", False),                # (d)
    ("input", "continuous", "exact", "1", False),        # inputs have no initial
    ("input", "continuous", None, None, False),          # an input needs a start value
    ("output", "tunable", None, None, False),            # (e)
    ("output", "constant", None, "1", True),             # (A)
    ("local", "fixed", "approx", "1", True),             # (D)
    ("local", "fixed", "exact", "1", False),             # (D) allows calculated or approx only
    ("local", "continuous", "approx", None, False),      # approx needs a start value
    ("calculatedParameter", "fixed", None, "1", False),  # calculated (default) forbids a start value
])
def test_causality_variability_initial_table(tmp_path, causality, variability, initial, start, legal):
    path = _fmu(tmp_path, _var("v", causality, variability, initial, start))
    errors = _errors(path, "variables")
    assert (not errors) == legal, errors


def test_value_references_are_per_base_type_and_constant_aliases_are_checked(tmp_path):
    ok = _var("a", "local", "discrete", None, None, 0, "Integer") + _var("b", "local", "continuous", vr=0)
    assert not _errors(_fmu(tmp_path, ok), "aliases")
    bad = _var("a", "local", "constant", None, "1", 0) + _var("b", "local", "continuous", vr=0)
    assert any("constant" in f.message for f in _errors(_fmu(tmp_path, bad), "aliases"))


def test_outputs_must_be_listed_in_index_order(tmp_path):
    variables = _var("y1", "output", "continuous", vr=0) + _var("y2", "output", "continuous", vr=1)
    structure = ('<Outputs><Unknown index="2"/><Unknown index="1"/></Outputs>'
                 '<InitialUnknowns><Unknown index="1"/><Unknown index="2"/></InitialUnknowns>')
    errors = _errors(_fmu(tmp_path, variables, structure), "structure")
    assert [f.message for f in errors] == ["Outputs is not in ascending index order ([2, 1])"]


def test_missing_binary_for_this_platform_is_an_error(tmp_path):
    path = _fmu(tmp_path, _var("p", "parameter", "fixed", start="1"))
    errors = _errors(path, "binary")
    assert errors and errors[0].rule == "FMI2 2.3" and "no binary for this platform" in errors[0].message


def test_export_readers_on_pythonfmu_binaries():
    import pythonfmu

    folder = Path(pythonfmu.__file__).parent / "resources" / "binaries"
    for lib, fmt in ((folder / "linux64" / "libpythonfmu-export.so", "ELF"),
                     (folder / "win64" / "pythonfmu-export.dll", "PE")):
        if not lib.exists():
            continue
        names, desc = exported_functions(lib)
        assert desc["format"] == fmt and desc["bits"] == 64
        assert set(REQUIRED_FUNCTIONS) <= names


def test_scenario_problems_become_findings(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[experiment\nstop = 1\n", encoding="utf-8")
    report = validate_path(bad)
    assert report.kind == "scenario" and report.errors
    assert all(f.rule == "scenario" for f in report.findings)


def test_scenario_key_lines():
    lines = ["title = 'x'", "[experiment]", "stop = 1", "step = 1e-5", "[components.valve]", "fmu = 'a.fmu'"]
    assert key_line("experiment.step", lines) == 4
    assert key_line("components.valve", lines) == 5
    assert key_line("title", lines) == 1


LOOP = """connections = ["s1.y -> s2.u", "s2.y -> s1.u"]
[experiment]
stop = 1.0
step = 0.1
algorithm = "{algorithm}"
[components.s1]
model = "ehsm.slaves.mock:linear"
options = {{ D = [[0.5]], inputs = ["u"], outputs = ["y"] }}
[components.s2]
model = "ehsm.slaves.mock:linear"
options = {{ D = [[0.5]], inputs = ["u"], outputs = ["y"] }}
"""


def test_feedthrough_cycle_is_a_system_finding_with_its_key_and_line(tmp_path):
    path = tmp_path / "loop.toml"
    path.write_text(LOOP.format(algorithm="gauss-seidel"), encoding="utf-8")
    report = validate_path(path)
    [f] = report.errors
    assert (f.rule, f.variable, f.line) == ("scenario", "experiment.algorithm", 5)
    path.write_text(LOOP.format(algorithm="iterative"), encoding="utf-8")
    report = validate_path(path)
    assert not report.errors and not report.warnings
    assert report.system["connections"] == 2
