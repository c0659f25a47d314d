"""``ehsm validate`` checks the TLM port declarations of an FMU against its variables and lists them."""
from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from ehsm.validate import validate_fmu


@pytest.fixture(scope="module")
def motor_fmu(catalogue_fmus):
    return catalogue_fmus(["BentAxisMotor"])["BentAxisMotor"]


def _with_description(src: Path, dst: Path, edit) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode("utf-8")).encode("utf-8")
            zout.writestr(item, data)
    return dst


def _port_errors(report):
    return [f.message for f in report.findings if f.check == "ports" and f.severity == "error"]


def test_the_motor_declares_two_consistent_c_type_ports(motor_fmu):
    report = validate_fmu(motor_fmu, dynamic=False)
    assert _port_errors(report) == []
    ports = {p["name"]: p for p in report.summary["tlm_ports"]}
    assert {k: p["role"] for k, p in ports.items()} == {"A": "C", "B": "C"}
    assert ports["A"]["members"] == {"c": "A_c", "Zc": "A_Zc", "q": "A_q", "p": "A_p"}
    assert ports["B"]["node"] == ["p_B", "Q_B", -1.0, "E_B"]


@pytest.mark.parametrize("old, new, words", [
    ('variable="A_Zc"', 'variable="A_Zcc"', ["member Zc names no variable ('A_Zcc')"]),
    ('variable="A_q" causality="input"', 'variable="theta" causality="input"',
     ["member q (theta) has causality output; a C-type port's q must be an input"]),
    ('<Port name="B" role="C"', '<Port name="B" role="X"', ["port B: role 'X' is not C or Q"]),
    ('steps="line_delay_steps"', 'steps="line_delays"', ["LineDelay names 'line_delays', which is not a parameter"]),
    ('variable="B_c"', 'variable="A_c"', ["A_c is also a member of port A"]),
    ('pressure="p_A"', 'pressure="A_q"', ["Node names 'A_q', which is not an output"]),
])
def test_broken_declarations_are_errors(motor_fmu, tmp_path, old, new, words):
    bad = _with_description(motor_fmu, tmp_path / "bad.fmu", lambda text: text.replace(old, new, 1))
    errors = _port_errors(validate_fmu(bad, dynamic=False))
    for w in words:
        assert any(w in e for e in errors), errors
