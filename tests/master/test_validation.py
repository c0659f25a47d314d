"""Malformed scenarios: each gives a clear message naming file and key, exit status 2, never a traceback."""
from __future__ import annotations

import json

import pytest

from ehsm.commands.cli import main
from ehsm.errors import ScenarioError
from ehsm.scenario.system import load_system

from master_helpers import oscillator

MOCK = 'model = "ehsm.slaves.mock:linear"'


def cli(path, tmp_path, capsys, *extra):
    code = main(["run", str(path), "--out", str(tmp_path / "out"), *extra])
    err = capsys.readouterr().err
    return code, err


CASES = {
    "missing_key": (oscillator("jacobi", 0.1).replace("stop = 1.0\n", ""), "experiment.stop", "missing key"),
    "wrong_type": (oscillator("jacobi", 0.1).replace("step = 0.1", 'step = "fast"'), "experiment.step",
                   "expected a number"),
    "unknown_variable": (oscillator("jacobi", 0.1).replace('"b.y -> a.u"', '"b.nope -> a.u"'),
                         "connections[1].from", "has no variable 'nope'"),
    "unknown_component": (oscillator("jacobi", 0.1).replace('"a.y -> b.u"', '"z.y -> b.u"'),
                          "connections[0].from", "unknown component 'z'"),
    "causality": (oscillator("jacobi", 0.1).replace('"a.y -> b.u"', '"a.u -> b.u"'), "connections[0].from",
                  "causality input"),
    "unknown_algorithm": (oscillator("magic", 0.1), "experiment.algorithm", "unknown algorithm"),
    "option_type": (oscillator("iterative", 0.1, extra='options = { rtol = "tight" }'), "experiment.options.rtol",
                    "expected a number"),
    "option_range": (oscillator("iterative", 0.1, extra="options = { relaxation = 1.5 }"),
                     "experiment.options.relaxation", "expected 0 < relaxation <= 1"),
    "not_toml": ("[experiment\nstop = 1", "-", "not valid TOML"),
    "fmu_not_found": (oscillator("jacobi", 0.1).replace(MOCK, 'fmu = "missing.fmu"', 1), "components.a.fmu",
                      "FMU not found"),
    "steps_not_integer": (oscillator("jacobi", 0.3), "experiment.stop",
                          "(stop - start) / step = 3.33333333 is not a whole number of steps; the nearest valid values "
                          "are stop = 0.9 or 1.2 (step 0.3 kept), or step = 0.333333333 or 0.25 (stop 1 kept)"),
    "unit_mismatch": (oscillator("jacobi", 0.1).replace('outputs = ["y"] }\n    [components.b]',
                                                        'outputs = ["y"], units = { y = "m" } }\n'
                                                        '    [components.b]', 1)
                      .replace('x0 = [0.0], inputs = ["u"], outputs = ["y"] }',
                               'x0 = [0.0], inputs = ["u"], outputs = ["y"], units = { u = "s" } }'),
                      "connections[0]", "unit mismatch"),
    "scale_mismatch": (oscillator("jacobi", 0.1).replace('outputs = ["y"] }\n    [components.b]',
                                                         'outputs = ["y"], units = { y = "bar" } }\n'
                                                         '    [components.b]', 1)
                       .replace('x0 = [0.0], inputs = ["u"], outputs = ["y"] }',
                                'x0 = [0.0], inputs = ["u"], outputs = ["y"], units = { u = "Pa" } }'),
                       "connections[0]", "convert = true (factor 100000"),
    "loop_without_scheme": ("""
        connections = ["s1.y -> s2.u", "s2.y -> s1.u"]
        [experiment]
        stop = 1.0
        step = 0.1
        algorithm = "gauss-seidel"
        [components.s1]
        model = "ehsm.slaves.mock:linear"
        options = { D = [[0.5]], inputs = ["u"], outputs = ["y"] }
        [components.s2]
        model = "ehsm.slaves.mock:linear"
        options = { D = [[0.5]], inputs = ["u"], outputs = ["y"] }
        """, "experiment.algorithm", "algebraic loop (direct feedthrough cycle) through s1.u, s1.y, s2.u, s2.y"),
    "unknown_key": (oscillator("jacobi", 0.1).replace("[experiment]", "[experiment]\nsteps = 3"),
                    "experiment.steps", "unknown key"),
    "bad_stop_condition": (oscillator("jacobi", 0.1).replace("[experiment]", '[experiment]\nstop_when = ["a.y >"]'),
                           "experiment.stop_when[0]", "expected 'component.variable OP number'"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_malformed_scenario_gives_a_clear_error(case, scenario, tmp_path, capsys):
    text, key, message = CASES[case]
    path = scenario(text)
    code, err = cli(path, tmp_path, capsys)
    assert code == 2
    assert "Traceback" not in err
    assert f"[{key}]" in err and message in err and str(path) in err, err


def test_all_problems_are_reported_at_once(scenario):
    text = (oscillator("jacobi", 0.1).replace('"b.y -> a.u"', '"b.nope -> a.u"')
            .replace("step = 0.1", "step = -1.0").replace("[experiment]", "[experiment]\nfoo = 1"))
    with pytest.raises(ScenarioError) as err:
        load_system(scenario(text))
    keys = {p.key for p in err.value.problems}
    assert {"experiment.foo", "experiment.step", "connections[1].from"} <= keys


def test_unconnected_input_is_a_warning(scenario):
    system = load_system(scenario(oscillator("jacobi", 0.1).replace(', "b.y -> a.u"', "")))
    assert any("input 'u' is not connected" in w.message and w.key == "components.a" for w in system.warnings)


def test_declared_unit_conversion_is_applied(scenario, tmp_path):
    """bar -> Pa with convert = true: b integrates -u with u = 1e5 a.y, so b.y(H) = -1e5 H exactly."""
    text = (oscillator("jacobi", 0.1).replace('outputs = ["y"] }\n    [components.b]',
                                               'outputs = ["y"], units = { y = "bar" } }\n    [components.b]', 1)
            .replace('x0 = [0.0], inputs = ["u"], outputs = ["y"] }',
                     'x0 = [0.0], inputs = ["u"], outputs = ["y"], units = { u = "Pa" } }')
            .replace('connections = ["a.y -> b.u", "b.y -> a.u"]',
                     'connections = [{ from = "a.y", to = "b.u", convert = true }, "b.y -> a.u"]'))
    from ehsm.runner import run_scenario
    res = run_scenario(scenario(text), tmp_path / "o", overrides={"experiment.stop": 0.1})
    assert res["b.y"][1] == pytest.approx(-1e5 * 0.1, rel=1e-12)


def test_set_override_on_the_command_line(scenario, tmp_path, capsys):
    code = main(["run", str(scenario(oscillator("jacobi", 0.1))), "--out", str(tmp_path / "o"),
                 "--set", "experiment.stop=0.5"])
    assert code == 0
    manifest = json.loads((tmp_path / "o" / "manifest.json").read_text())
    assert manifest["master"]["stop"] == 0.5 and manifest["scenario"]["overrides"] == {"experiment.stop": 0.5}


def test_unit_grammar():
    """Equivalences of the project grammar, exact up to rounding (1e-12 relative)."""
    from ehsm.units import conversion, parse_unit
    assert parse_unit("N.m").same_dimension(parse_unit("J")) and parse_unit("N.m").same_scale(parse_unit("J"))
    assert parse_unit("m3/(s.Pa)").exponents == parse_unit("m4.s/kg").exponents
    assert conversion(parse_unit("bar"), parse_unit("Pa"))[0] == pytest.approx(1e5, rel=1e-12)
    assert conversion(parse_unit("rpm"), parse_unit("rad/s"))[0] == pytest.approx(2 * 3.141592653589793 / 60)
    assert not parse_unit("rad/s").same_dimension(parse_unit("1/s"))
    assert conversion(parse_unit("L/min"), parse_unit("m3/s"))[0] == pytest.approx(1e-3 / 60, rel=1e-12)
