"""The validator on a corpus of conforming FMI 2.0 Co-Simulation FMUs written in C to the standard (``corpus/``):
no error on any of them, and the three behaviours that used to be false alarms reported for what they are.

- ``Counter`` asks the master to stop (doStep Discard with fmi2Terminated = true): an info, not a lifecycle error.
- ``Feedthrough`` and ``Sampler`` pass NaN and infinite inputs on to their outputs: infos ("propagated"), kept
  apart from non-finite outputs produced from finite inputs (the zoo's ``c_overflow``, an error).
- ``BouncingBall`` lets der(v) depend on the parameter g (as the standard's example does): a note (info), which
  ``--strict`` does not raise either.

The models' behaviour is checked as well (a validator run on FMUs that compute nonsense would prove little): the
counter's count and stop time, the ball's first impact at sqrt(2 h0 / g) and the restitution of its speed, the
sampler's clock, the thermostat's band and switching times from the closed-form solution.
"""
from __future__ import annotations

import math
import platform
import shutil
from pathlib import Path

import pytest

from ehsm.commands.cli import main

CORPUS_NAMES = sorted(p.stem for p in (Path(__file__).parent / "corpus").glob("*.c"))

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or platform.system() != "Linux",
                                reason="gcc on Linux is needed to compile the C corpus")


def _show(report) -> str:
    return "\n".join(f"{f.severity} {f.rule} {f.variable} [{f.check}] {f.message}" for f in report.findings)


@pytest.mark.parametrize("name", CORPUS_NAMES)
def test_conforming_fmu_has_no_error(corpus_reports, name):
    report = corpus_reports[name]
    assert report.count("error") == 0, _show(report)
    assert any(f.check == "dynamic:lifecycle" and "median doStep" in f.message for f in report.findings), \
        "the dynamic checks must have run"


@pytest.mark.parametrize("name", [n for n in CORPUS_NAMES if n != "BouncingBall"])
def test_conforming_fmu_has_no_warning(corpus_reports, name):
    assert corpus_reports[name].count("warning") == 0, _show(corpus_reports[name])


def test_stop_request_is_reported_as_the_fmus_request(corpus_reports):
    report = corpus_reports["Counter"]
    stops = [f for f in report.findings if f.rule == "FMI2 4.2.3"]
    assert len(stops) == 1 and stops[0].severity == "info", _show(report)
    assert "asks the master to stop" in stops[0].message and "t = 25 s" in stops[0].message


@pytest.mark.parametrize("name, inp, outputs", [("Feedthrough", "u_r", ["y_r"]), ("Sampler", "u", ["y", "yf"])])
def test_propagated_non_finite_inputs_are_information(corpus_reports, name, inp, outputs):
    report = corpus_reports[name]
    propagated = [f for f in report.findings if f.check.startswith(f"dynamic:bad_input:{inp}:")]
    kinds = sorted(f.check.rsplit(":", 1)[1] for f in propagated)
    assert kinds == ["-inf", "inf", "nan"], _show(report)
    for f in propagated:
        assert f.severity == "info" and f.variable == inp and "non-finite input propagated" in f.message
        assert all(f"{y} = " in f.message for y in outputs), f.message


def test_parameter_dependency_is_a_note_that_strict_does_not_raise(corpus, corpus_reports):
    """BouncingBall's der(v) depends on the parameter g, as the standard's own example does: a note, and the
    conforming corpus passes --strict (Feedthrough's outputs on its parameters likewise)."""
    report = corpus_reports["BouncingBall"]
    notes = [f for f in report.findings if f.severity == "info" and f.rule == "FMI2 2.2.8"]
    assert [f.variable for f in notes] == ["der(v)"] and "depends on the parameter g" in notes[0].message, \
        _show(report)
    assert not report.warnings and not report.errors, _show(report)
    assert main(["validate", "--static-only", "--strict", *[str(p) for p in corpus.values()]]) == 0


def test_command_exits_0_on_the_whole_corpus(corpus, capsys):
    assert main(["validate", "--no-summary", "--steps", "40", *[str(p) for p in corpus.values()]]) == 0
    assert "0 error(s)" in capsys.readouterr().out


# --- the models compute what they say ---------------------------------------------------------------------------
def _slave(path, tmp_path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(path)
    unzipped = extract(path, unzipdir=str(tmp_path / md.coSimulation.modelIdentifier))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="check")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, {v.name: v.valueReference for v in md.modelVariables}


def test_counter_counts_to_its_limit_then_asks_to_stop(corpus, tmp_path):
    from fmpy.fmi1 import FMICallException

    slave, vr = _slave(corpus["Counter"], tmp_path)
    for k in range(25):
        slave.doStep(float(k), 1.0)
    assert slave.getInteger([vr["count"]]) == [25] and slave.getReal([vr["fraction"]]) == [1.0]
    with pytest.raises(FMICallException) as stop:
        slave.doStep(25.0, 1.0)
    assert stop.value.status == 2  # fmi2Discard
    assert slave.getBooleanStatus(3) is True  # fmi2Terminated
    assert slave.getRealStatus(2) == 25.0  # fmi2LastSuccessfulTime
    slave.terminate()
    slave.freeInstance()


def test_bouncing_ball_first_impact_and_restitution(corpus, tmp_path):
    slave, vr = _slave(corpus["BouncingBall"], tmp_path)
    g, e, h0 = 9.81, 0.7, 1.0
    t_impact = math.sqrt(2 * h0 / g)
    slave.doStep(0.0, t_impact - 1e-6)
    assert slave.getInteger([vr["bounces"]]) == [0]
    slave.doStep(t_impact - 1e-6, 2e-6)
    assert slave.getInteger([vr["bounces"]]) == [1]
    v_after = slave.getReal([vr["v"]])[0]
    assert v_after == pytest.approx(e * g * t_impact - g * 1e-6, rel=1e-9)
    # the energy after the bounce is e^2 of the energy before it
    h, v = slave.getReal([vr["h"], vr["v"]])
    assert (g * h + v * v / 2) == pytest.approx(e * e * g * h0, rel=1e-9)
    slave.terminate()
    slave.freeInstance()


def test_sampler_ticks_on_its_own_clock(corpus, tmp_path):
    slave, vr = _slave(corpus["Sampler"], tmp_path)
    assert slave.getInteger([vr["n"]]) == [1] and slave.getReal([vr["y"]]) == [1.0]
    t = 0.0
    for k in range(7):  # 0.07 s in steps of 0.01 s: ticks at 0.02, 0.04, 0.06
        slave.setReal([vr["u"]], [float(k)])
        slave.doStep(t, 0.01)
        t += 0.01
    assert slave.getInteger([vr["n"]]) == [4]
    assert slave.getReal([vr["y"]]) == [5.0]  # held over (0.05, 0.06]: the input set before that step
    slave.terminate()
    slave.freeInstance()


def test_thermostat_switches_at_the_closed_form_times_and_stays_in_its_band(corpus, tmp_path):
    slave, vr = _slave(corpus["Thermostat"], tmp_path)
    tau, K, T_amb, T_on, T_off = 100.0, 0.5, 10.0, 19.0, 21.0
    cool = tau * math.log((20.0 - T_amb) / (T_on - T_amb))  # 20 -> 19 with the heater off
    heat = tau * math.log((T_on - T_amb - tau * K) / (T_off - T_amb - tau * K))  # 19 -> 21 with the heater on
    slave.doStep(0.0, cool + heat - 1e-6)
    assert slave.getInteger([vr["switches"]]) == [1] and slave.getBoolean([vr["heater"]]) == [True]
    slave.doStep(cool + heat - 1e-6, 2e-6)
    assert slave.getInteger([vr["switches"]]) == [2] and slave.getBoolean([vr["heater"]]) == [False]
    t = cool + heat + 1e-6
    for _ in range(600):
        slave.doStep(t, 1.0)
        t += 1.0
        assert T_on - 1e-9 <= slave.getReal([vr["T"]])[0] <= T_off + 1e-9
    slave.terminate()
    slave.freeInstance()
