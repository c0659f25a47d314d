"""Every problem names its true source (issue 31): the scenario file and line (the same line ``ehsm validate``
names), or the ``--set KEY=VALUE``, ``--step``, ``--fmu-dir`` or ``ehsm.simulate`` argument that caused it; a
component that cannot be loaded is one problem, not one per reference to it; suggestions ignore case; a stop time
off the step grid names the nearest valid values."""
from __future__ import annotations

import json
import textwrap

import pytest

import ehsm.api
from ehsm.commands.cli import main
from ehsm.errors import ScenarioError, did_you_mean
from master_helpers import MOCK_AXIS

AXIS = MOCK_AXIS


def run(path, tmp_path, capsys, *extra) -> tuple[int, list[str]]:
    """``ehsm run``: (exit status, the problem lines it printed)."""
    code = main(["run", str(path), "--out", str(tmp_path / "out"), *extra])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, [line.strip() for line in err.splitlines() if line.startswith("  ")]


def test_a_missing_component_is_one_problem_not_one_per_reference(scenario, tmp_path, capsys):
    text = AXIS.replace('model = "ehsm.slaves.mock:linear"', 'fmu = "missing.fmu"', 1) + """\
[[inputs]]
to = "motor.u2"
signal = "constant"
value = 1.0
[recording]
variables = ["motor.y", "valve.y"]
[[plots]]
variables = ["motor.y"]
"""
    path = scenario(text)
    code, lines = run(path, tmp_path, capsys)
    assert code == 2
    assert lines == [f"{path}:6: [components.motor.fmu] FMU not found: {tmp_path / 'missing.fmu'}; build the FMUs "
                     "with `ehsm build` (it writes ./dist/ in the working directory), or name the folder holding "
                     "them with --fmu-dir DIR or EHSM_FMU_DIR=DIR"]


def test_options_naming_a_missing_component_add_no_problem(scenario, tmp_path, capsys):
    text = AXIS.replace('model = "ehsm.slaves.mock:linear"', 'fmu = "missing.fmu"', 1).replace(
        "step = 0.1", 'step = 0.1\nalgorithm = "adaptive"\noptions = { monitor = ["motor.y", "valve.y"], order = '
                      '["valve", "motor"] }')
    code, lines = run(scenario(text), tmp_path, capsys)
    assert code == 2 and len(lines) == 1 and "[components.motor.fmu] FMU not found" in lines[0], lines


def test_an_unknown_component_is_still_reported_with_the_declared_ones(scenario, tmp_path, capsys):
    path = scenario(AXIS.replace('"valve.y -> motor.u"', '"valv.y -> motor.u"')
                    .replace('model = "ehsm.slaves.mock:linear"', 'fmu = "missing.fmu"', 1))
    code, lines = run(path, tmp_path, capsys)
    assert code == 2 and len(lines) == 2, lines
    assert lines[1] == (f"{path}:1: [connections[1].from] unknown component 'valv' (components: motor, valve); "
                        "did you mean 'valve'?")


def test_no_components_table_is_one_problem(scenario, tmp_path, capsys):
    path = scenario(AXIS.split("[components.motor]")[0])
    code, lines = run(path, tmp_path, capsys)
    assert code == 2
    assert lines == [f"{path}: [components] missing table [components.<name>] (at least one component with 'fmu' "
                     "or 'model')"]


def test_problems_of_the_file_name_the_file_and_line_as_validate_does(scenario, tmp_path, capsys):
    path = scenario(AXIS.replace("step = 0.1", "step = 0.1\nsteps = 3").replace(
        'outputs = ["y"] }\n[components.valve]', 'outputs = ["y"] }\nparameters = { bias_yy = 1.0 }\n'
                                                 '[components.valve]'))
    code, lines = run(path, tmp_path, capsys)
    assert code == 2 and not any("--set" in line for line in lines), lines
    assert lines[0].startswith(f"{path}:5: [experiment.steps] unknown key"), lines
    assert lines[1].startswith(f"{path}:9: [components.motor.parameters.bias_yy] LinearSlave[motor] has no "
                               "variable 'bias_yy'; did you mean 'bias_y'?"), lines
    assert main(["validate", str(path), "--json"]) == 1
    findings = json.loads(capsys.readouterr().out)["reports"][0]["findings"]
    assert [(f["line"], f["variable"]) for f in findings if f["severity"] == "error"] == [
        (5, "experiment.steps"), (9, "components.motor.parameters.bias_yy")]


@pytest.mark.parametrize("extra, expected", [
    (["--set", "experiment.start=1"],
     "--set experiment.start=1: [experiment.stop] must be greater than start (1.0), got 0.3"),
    (["--set", "experiment.stop=0.25"],
     "--set experiment.stop=0.25: [experiment.stop] (stop - start) / step = 2.5 is not a whole number of steps; the "
     "nearest valid values are stop = 0.2 or 0.3 (step 0.1 kept), or step = 0.125 or 0.0833333333 (stop 0.25 kept)"),
    (["--step", "0.07"],
     "--step 0.07: [experiment.stop] (stop - start) / step = 4.28571429 is not a whole number of steps; the nearest "
     "valid values are stop = 0.28 or 0.35 (step 0.07 kept), or step = 0.075 or 0.06 (stop 0.3 kept)"),
    (["--set", "experiment.stop=1e9"],
     "--set experiment.stop=1e9: [experiment.stop] this run would take about 333 h of wall time (1e+10 steps of 2 "
     "FMUs) and write about 671 GB of results; pass --yes to run it anyway, or shorten experiment.stop, lengthen "
     "experiment.step or raise recording.decimation"),
    (["--set", "components.motor.parameters.Bias_Y=1.0"],
     "--set components.motor.parameters.Bias_Y=1.0: [components.motor.parameters.Bias_Y] LinearSlave[motor] has no "
     "variable 'Bias_Y'; did you mean 'bias_y'?"),
])
def test_a_problem_an_option_causes_names_the_option(scenario, tmp_path, capsys, extra, expected):
    code, lines = run(scenario(AXIS), tmp_path, capsys, *extra)
    assert code == 2 and lines == [expected]


def test_a_stop_off_the_step_grid_names_the_nearest_valid_values(scenario, tmp_path, capsys):
    path = scenario(AXIS.replace("stop = 0.3", "stop = 0.123456").replace("step = 0.1", "step = 1e-5"))
    code, lines = run(path, tmp_path, capsys)
    assert code == 2
    assert lines == [f"{path}:3: [experiment.stop] (stop - start) / step = 12345.6 is not a whole number of steps; "
                     "the nearest valid values are stop = 0.12345 or 0.12346 (step 1e-05 kept), or step = "
                     "1.0000486e-05 or 9.99967601e-06 (stop 0.123456 kept)"]


def test_a_missing_fmu_in_the_fmu_dir_names_fmu_dir(scenario, tmp_path, capsys):
    path = scenario(AXIS.replace('model = "ehsm.slaves.mock:linear"', 'fmu = "motor.fmu"', 1))
    (tmp_path / "fmus").mkdir()
    code, lines = run(path, tmp_path, capsys, "--fmu-dir", str(tmp_path / "fmus"))
    assert code == 2 and len(lines) == 1
    assert lines[0].startswith(f"--fmu-dir {tmp_path / 'fmus'}: [components.motor.fmu] FMU not found: "
                               f"{tmp_path / 'fmus' / 'motor.fmu'}"), lines


def test_the_python_api_names_its_arguments_not_set(scenario, tmp_path):
    path = scenario(AXIS.replace("step = 0.1", "step = 0.1\nsteps = 3"))
    with pytest.raises(ScenarioError) as err:
        ehsm.api.simulate(path, stop=0.25, overrides={"experiment.start": 0.5})
    assert [str(p) for p in err.value.problems] == [
        f"{path}:5: [experiment.steps] unknown key; expected one of: algorithm, call_timeout, options, start, step, "
        "stop, stop_when, tolerance; did you mean 'step'?",
        "stop=0.25, overrides['experiment.start'] = 0.5: [experiment.stop] must be greater than start (0.5), got 0.25"]
    assert "--set" not in str(err.value)


@pytest.mark.parametrize("word, choices, hint", [
    ("kp", ["Kp", "Ki", "Kd"], "; did you mean 'Kp'?"),
    ("K_FB", ["K_fb", "K_pc"], "; did you mean 'K_fb'?"),
    ("theta_rf", ["theta_ref", "theta"], "; did you mean 'theta_ref'?"),
    ("zzz", ["Kp", "Ki"], ""),
])
def test_suggestions_ignore_case(word, choices, hint):
    assert did_you_mean(word, choices) == hint


def test_a_shipped_scenario_without_fmus_names_the_folder_it_looked_in(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("EHSM_FMU_DIR", raising=False)
    code, lines = run("fig06_ehsv", tmp_path, capsys)
    assert code == 2
    assert lines == ["the FMU folder of a shipped scenario (./dist without --fmu-dir or EHSM_FMU_DIR): "
                     f"[components.valve.fmu] FMU not found: {tmp_path / 'dist' / 'EHSV.fmu'}; build the FMUs with "
                     "`ehsm build` (it writes ./dist/ in the working directory), or name the folder holding them "
                     "with --fmu-dir DIR or EHSM_FMU_DIR=DIR"]
    monkeypatch.setenv("EHSM_FMU_DIR", str(tmp_path))
    code, lines = run("fig06_ehsv", tmp_path, capsys)
    assert code == 2 and len(lines) == 1 and lines[0].startswith(f"EHSM_FMU_DIR={tmp_path}: [components.valve.fmu]")


def test_key_lines_of_a_scenario_file():
    from ehsm.scenario.locate import key_line

    lines = textwrap.dedent('''\
        title = "x"
        description = """
        stop = 3 inside a string
        """
        connections = [
            "a.y -> b.u",  # a comment
            { from = "b.y", to = "a.u" },
        ]
        [experiment]
        stop = 1.0
        [components.a]
        parameters = { Kp = 1.0, "K i" = 2.0 }
        [[inputs]]
        to = "a.u"
        [[inputs]]
        to = "b.u"
        ''').splitlines()
    assert [key_line(k, lines) for k in ("description", "connections[1].from", "experiment.stop",
                                         "components.a.parameters.Kp", "components.a.parameters.K i",
                                         "components.a.fmu", "inputs[1].to", "inputs[1].signal", "plots[0]")] == [
        2, 7, 10, 12, 12, 11, 16, 15, None]
