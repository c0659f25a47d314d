"""Parameter values are checked before anything runs: the declared range of every FMU variable and the relations
between parameters the FMUs declare; exit 2 before any FMU is instantiated, naming the key, value, range, unit."""
from __future__ import annotations

import pytest

from conftest import SCENARIOS, fmu_overrides
from ehsm.commands.cli import main


@pytest.fixture
def no_instantiation(monkeypatch):
    from ehsm.slaves import slave

    def refuse(self):
        raise AssertionError(f"{self.name} instantiated although the scenario is invalid")

    monkeypatch.setattr(slave.FmuSlave, "instantiate", refuse)
    monkeypatch.setattr(slave.Fmu3Slave, "instantiate", refuse)


def _run(fmus, tmp_path, name, *sets):
    args = ["run", str(SCENARIOS / f"{name}.toml"), "--out", str(tmp_path / "out")]
    for k, v in {**fmu_overrides(SCENARIOS / f"{name}.toml", fmus)}.items():
        args += ["--set", f'{k}="{v}"']
    for s in sets:
        args += ["--set", s]
    return main(args)


def test_a_value_outside_the_declared_range_is_refused_first(fmus, tmp_path, capsys, no_instantiation):
    assert _run(fmus, tmp_path, "fig13_open_loop", "components.motor.parameters.V_A=-1e-5") == 2
    err = capsys.readouterr().err
    assert "[components.motor.parameters.V_A] V_A = -1e-05 m3 is outside the declared range [0, 0.01] m3" in err
    assert "1 problem in the scenario" in err   # the strict bound (V_A > 0) is not reported a second time
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.partial").exists()


def test_a_strict_bound_is_checked_too(fmus, tmp_path, capsys, no_instantiation):
    # FMI's min/max are inclusive; the FMU declares V_A > 0 as a constraint
    assert _run(fmus, tmp_path, "fig13_open_loop", "components.motor.parameters.V_A=0.0") == 2
    assert "V_A > 0.0 does not hold (V_A = 0): V_A must be above 0 m3" in capsys.readouterr().err


def test_a_violated_relation_between_parameters_is_refused(fmus, tmp_path, capsys, no_instantiation):
    assert _run(fmus, tmp_path, "default", "components.valve1.parameters.x_fL=1e-3") == 2
    err = capsys.readouterr().err
    assert "EHSV: x_fL <= x_i does not hold (x_fL = 0.001, x_i = 3e-05): the limiter must stop the flapper" in err


def test_an_event_value_outside_the_range_is_refused(fmus, tmp_path, capsys, no_instantiation):
    path = tmp_path / "s.toml"
    text = (SCENARIOS / "fig13_open_loop.toml").read_text()
    path.write_text(text.replace('fmu = "../dist/', f'fmu = "{SCENARIOS.parent}/dist/') +
                    '\n[[events]]\ntime = 0.01\nset = { "motor.T_load" = 1e6 }\n')
    assert main(["run", str(path), "--out", str(tmp_path / "out"),
                 "--set", f'components.motor.fmu="{fmus["BentAxisMotor"]}"',
                 "--set", f'components.valve.fmu="{fmus["EHSV"]}"']) == 2
    assert "T_load = 1e+06 N.m is outside the declared range [-100000, 100000] N.m" in capsys.readouterr().err


def test_the_validator_reports_the_same(fmus, tmp_path):
    from ehsm.validate import validate_scenario

    path = tmp_path / "bad.toml"
    text = (SCENARIOS / "fig13_open_loop.toml").read_text()
    text = text.replace("p_c0 = 67.54e5", "p_c0 = 67.54e5, V_A = -1e-5")
    for name, fmu in (("BentAxisMotor", fmus["BentAxisMotor"]), ("EHSV", fmus["EHSV"])):
        text = text.replace(f'"../dist/{name}.fmu"', f'"{fmu}"')
    path.write_text(text)
    report = validate_scenario(path)
    assert any("V_A = -1e-05 m3 is outside the declared range" in f.message for f in report.findings
               if f.severity == "error"), report.findings
