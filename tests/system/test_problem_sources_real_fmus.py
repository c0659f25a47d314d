"""Problems on the project's FMUs name their true source (issue 31): one missing FMU is one problem (no follow-on
"unknown component" for its bonds, no "input not connected" for its partners), a constraint a ``--set`` breaks
names the ``--set``, a parameter spelt in the wrong case gets its suggestion."""
from __future__ import annotations

import json
import textwrap

from ehsm.commands.cli import main


def _scenario(tmp_path, fmus, valve: str):
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(f"""\
        connections = ["motor.theta -> pid.theta", "pid.i -> valve.i"]
        bonds = ["hps.P -- valve.P", "valve.A -- motor.A", "valve.B -- motor.B"]
        [experiment]
        stop = 1e-4
        step = 1e-5
        [components.hps]
        fmu = "{fmus['HPS']}"
        [components.valve]
        fmu = "{valve}"
        ports = {{ T = {{ pressure = 0.0 }} }}
        [components.motor]
        fmu = "{fmus['BentAxisMotor']}"
        parameters = {{ T_load = 0.0 }}
        [components.pid]
        fmu = "{fmus['PID']}"
        parameters = {{ theta_ref = 0.0 }}
        """))
    return path


def _problems(path, tmp_path, capsys, *extra) -> tuple[int, list[str]]:
    code = main(["run", str(path), "--out", str(tmp_path / "out"), *extra])
    err = capsys.readouterr().err
    return code, [line.strip() for line in err.splitlines() if line.startswith("  ")]


def test_one_missing_fmu_is_one_problem(fmus, tmp_path, capsys):
    path = _scenario(tmp_path, fmus, str(tmp_path / "EHSV.fmu"))
    code, lines = _problems(path, tmp_path, capsys)
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith(f"{path}:9: [components.valve.fmu] FMU not found: {tmp_path / 'EHSV.fmu'}; build "
                               "the FMUs with `ehsm build`"), lines
    assert main(["validate", str(path), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)["reports"][0]
    assert [(f["severity"], f["line"], f["variable"]) for f in report["findings"]] == [
        ("error", 9, "components.valve.fmu")]
    path.write_text(path.read_text().replace(str(tmp_path / "EHSV.fmu"), str(fmus["EHSV"])))
    assert main(["validate", str(path), "--json"]) == 0  # and nothing else was wrong
    assert json.loads(capsys.readouterr().out)["reports"][0]["findings"] == []


def test_a_constraint_broken_by_set_names_the_set(fmus, tmp_path, capsys):
    path = _scenario(tmp_path, fmus, fmus["EHSV"])
    code, lines = _problems(path, tmp_path, capsys, "--set", "components.motor.parameters.d_p=0")
    assert code == 2
    assert lines == ["--set components.motor.parameters.d_p=0: [components.motor.parameters] BentAxisMotor: "
                     "d_p > 0.0 does not hold (d_p = 0): d_p must be above 0 m"]


def test_a_parameter_in_the_wrong_case_gets_its_suggestion(fmus, tmp_path, capsys):
    path = _scenario(tmp_path, fmus, fmus["EHSV"])
    code, lines = _problems(path, tmp_path, capsys, "--set", "components.pid.parameters.kp=30")
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith("--set components.pid.parameters.kp=30: [components.pid.parameters.kp] "), lines
    assert lines[0].endswith("has no variable 'kp'; did you mean 'Kp'?"), lines
