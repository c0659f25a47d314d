"""The start-up is the system's, not the master's (docs/fmus.md, "Start-up"): every FMU's state and outputs at t = 0
follow from its parameters, each bond's line rests at one pressure the scenario states once, and over the first
step every hydraulic port sees its line at rest, so any schedule, any order, any exchange in initialisation mode
(or none, or fmpy's zeros on every input) starts the same system from the same state.

The axis: HPS, servo valve, motor and PID of scenarios/default.toml, the supply line at rest at 30 bar (stated on
the HPS), lines A and B at 67.54 bar (stated on both bonds, the motor's p_c0), the set point 0 until 0.05 s.
"""
from __future__ import annotations

import itertools
import textwrap

import numpy as np
import pytest

from ssp_schedules import FmpyScheduleExecution, run_recorded

P_SUPPLY0, P_LINES0 = 30e5, 67.54e5
AT_T0 = ["hps.p", "hps.P_c", "valve1.P_p", "valve1.P_q", "valve1.A_p", "valve1.A_q", "valve1.B_p", "valve1.T_p",
         "valve1.P1", "valve1.P2", "valve1.P3", "valve1.x", "motor1.p_A", "motor1.p_B", "motor1.A_c", "motor1.B_c",
         "motor1.theta", "pid.i"]
RUN = ["motor1.theta", "motor1.omega", "motor1.p_A", "motor1.p_B", "hps.p", "pid.i", "valve1.x", "valve1.P1"]


@pytest.fixture(scope="module")
def axis(ssp_fmus, tmp_path_factory):
    f = ssp_fmus
    text = textwrap.dedent(f"""
        title = "One axis starting from stated rest pressures"
        connections = ["motor1.theta -> pid.theta", "pid.i -> valve1.i"]
        bonds = [
            "valve1.P -- hps.P",
            {{ ports = "valve1.A -- motor1.A", p0 = {P_LINES0!r} }},
            {{ ports = "valve1.B -- motor1.B", p0 = {P_LINES0!r} }},
        ]
        [experiment]
        stop = 2e-3
        step = 1e-5
        algorithm = "jacobi"
        [components.hps]
        fmu = "{f['HPS']}"
        parameters = {{ D_p = 1.5e-5, p_cr = 195e5, P_p0 = {P_SUPPLY0!r} }}
        [components.valve1]
        fmu = "{f['EHSV']}"
        ports = {{ T = {{ pressure = 0.0 }} }}
        [components.motor1]
        fmu = "{f['BentAxisMotor']}"
        parameters = {{ T_load = 0.0 }}
        [components.pid]
        fmu = "{f['PID']}"
        parameters = {{ K_fb = 0.1 }}
        [[inputs]]
        to = "pid.theta_ref"
        signal = "step"
        time = 0.05
        after = 1.0
        """)
    path = tmp_path_factory.mktemp("startup") / "axis.toml"
    path.write_text(text)
    return path


def _state_at_start(path, overrides):
    """The variables of AT_T0 at t = 0, as the master records the start point of a run of one step."""
    from ehsm.execution.loop import Execution
    from ehsm.observers import Recorder
    from ehsm.scenario.system import load_system
    from ehsm.varref import VarRef

    system = load_system(path, {"experiment.stop": 1e-5, **overrides})
    refs = [VarRef(*v.split(".", 1)) for v in AT_T0]
    system.recording.variables = refs
    rec = Recorder(refs, 1)
    result = Execution(system, [rec]).run()
    assert result.status == "completed", f"{overrides}: {result.status} {result.reason} {result.message}"
    assert rec.column("time")[0] == 0.0
    return np.array([rec.column(v)[0] for v in AT_T0])


def test_every_algorithm_and_order_starts_from_the_stated_rest(axis):
    from ehsm_physics.servo_valve import ServoValve, pilot_null_pressures
    from ehsm_physics.supply import HPS_PARAMETERS

    runs = {"jacobi": _state_at_start(axis, {})}
    for algorithm in ("iterative", "variable", "adaptive"):
        runs[algorithm] = _state_at_start(axis, {"experiment.algorithm": algorithm})
    for order in itertools.permutations(["hps", "valve1", "motor1", "pid"]):
        runs[order] = _state_at_start(axis, {"experiment.algorithm": "gauss-seidel",
                                             "experiment.options": {"order": list(order)}})
    first = runs["jacobi"]
    for key, state in runs.items():
        same = state == first
        assert same.all(), f"{key}: {[v for v, s in zip(AT_T0, same) if not s]} differ from the Jacobi start"

    at = dict(zip(AT_T0, first))
    for name, want in (("valve1.P_p", P_SUPPLY0), ("valve1.A_p", P_LINES0), ("valve1.B_p", P_LINES0),
                       ("valve1.T_p", 0.0), ("motor1.p_A", P_LINES0), ("motor1.p_B", P_LINES0)):
        assert at[name] == pytest.approx(want, rel=1e-12, abs=1e-9), name
    for name in ("valve1.P_q", "valve1.A_q", "valve1.x", "motor1.theta", "pid.i"):
        assert at[name] == 0.0, name
    # the pump node: the rest wave plus the pump's flow into the line's impedance, p0 + B T_line / V_hps Q_pump
    d = HPS_PARAMETERS.resolve({"D_p": 1.5e-5})
    q_pump = d["D_p"] * d["n_p"] / 60.0
    assert at["hps.p"] == pytest.approx(P_SUPPLY0 + d["B"] * d["T_line"] / d["V_hps"] * q_pump, rel=1e-12)
    # the pilot chambers at their null pressures for the supply's rest pressure (not for any host's input)
    p_n, p_3 = pilot_null_pressures(P_SUPPLY0, 0.0, ServoValve().p)
    assert (at["valve1.P1"], at["valve1.P2"], at["valve1.P3"]) == pytest.approx((p_n, p_n, p_3), rel=1e-12)


class _NoInitialisationExchange(FmpyScheduleExecution):
    """fmpy's schedule (nothing exchanged in initialisation mode, 0.0 on every connected input at the first
    step) with the master's time stamps start + k H."""

    def __init__(self, system, observers=()):
        super().__init__(system, observers)
        start, h = system.experiment.start, system.experiment.step
        self.algorithm.stamps = lambda tick: (start + tick * h, h)


class _NoPasses:
    """The master's own schedule without its exchanges in initialisation mode."""

    def __new__(cls, system, observers=()):
        from ehsm.execution.loop import Execution

        ex = Execution(system, observers)
        ex.INITIALIZATION_PASSES = 0
        return ex


def test_the_initialisation_exchange_changes_nothing(axis, tmp_path):
    """The master with its three exchange passes in initialisation mode, without them, and with no exchange at all
    before the first step (every connected input 0.0, fmpy's simulate_ssp): bit for bit the same run."""
    from ehsm.execution.loop import Execution
    from ehsm.scenario.system import load_system

    runs = {label: run_recorded(load_system(axis), execution, RUN)
            for label, execution in (("master", Execution), ("no passes", _NoPasses),
                                     ("zeros at the first step", _NoInitialisationExchange))}
    master = runs["master"]
    assert np.ptp(master[:, RUN.index("hps.p")]) > 1e5        # the supply charges: a start that moves
    for label, values in runs.items():
        for k, name in enumerate(RUN):
            diff = np.flatnonzero(values[:, k] != master[:, k])
            assert diff.size == 0, f"{label}: {name} differs from step {diff[0] + 1} on"


def test_inputs_set_at_the_start_are_not_used_by_the_hydraulic_ports():
    """Over the first step every hydraulic FMU sees its lines at rest whatever its port inputs hold; from the
    second step on, its inputs (the physics modules, without a master)."""
    from ehsm_physics.motor import BentAxisMotor
    from ehsm_physics.servo_valve import ServoValve
    from ehsm_physics.supply import HydraulicPowerSupply

    for cls, garbage in ((ServoValve, {"P_c": 1.5e7, "P_Zc": 3e9, "A_c": 9e6, "A_Zc": 1e9}),
                         (HydraulicPowerSupply, {"P_q": 1e-4, "P_p": 1.7e7}),
                         (BentAxisMotor, {"A_q": 2e-4, "A_p": 1.2e7, "B_q": -1e-4, "B_p": 3e6})):
        quiet, fed = cls(), cls()
        fed.set_inputs(garbage)
        assert np.array_equal(quiet.y, fed.y), f"{cls.name}: outputs at t = 0 follow an input"
        quiet.step(0.0, 1e-5)
        fed.step(0.0, 1e-5)
        assert np.array_equal(quiet.y, fed.y) and np.array_equal(quiet.x, fed.x), f"{cls.name}: first step"
        quiet.set_inputs(garbage)
        quiet.step(1e-5, 1e-5)
        fed.step(1e-5, 1e-5)
        assert np.array_equal(quiet.y, fed.y)
        changed = cls()
        changed.step(0.0, 1e-5)
        changed.step(1e-5, 1e-5)                  # the second step with the start inputs: a different answer
        assert not np.array_equal(changed.y, fed.y), f"{cls.name}: the second step ignores its inputs"


def test_a_bond_whose_ends_disagree_is_refused(axis):
    from ehsm.errors import ScenarioError
    from ehsm.scenario.system import load_system

    with pytest.raises(ScenarioError) as exc:
        load_system(axis, {"components.valve1.parameters.P_p0": 10e5})
    text = str(exc.value)
    assert "P_p0 = 1e+06 Pa disagrees with components.hps.parameters.P_p0 = 3e+06 Pa" in text, text
    with pytest.raises(ScenarioError) as exc:
        load_system(axis, {"bonds": ["valve1.P -- hps.P", {"ports": "valve1.A -- motor1.A", "p0": 1e6},
                                     {"ports": "valve1.B -- motor1.B", "p0": 2e6}]})
    assert "'motor1.p_c0' is the rest pressure of several ports" in str(exc.value), str(exc.value)


def test_the_master_writes_the_stated_rest_pressure_to_both_ends(axis):
    from ehsm.scenario.system import load_system

    system = load_system(axis)
    params = {name: comp.parameters for name, comp in system.components.items()}
    assert params["valve1"]["P_p0"] == params["hps"]["P_p0"] == P_SUPPLY0
    assert params["valve1"]["A_p0"] == params["valve1"]["B_p0"] == params["motor1"]["p_c0"] == P_LINES0
    assert params["valve1"]["T_p0"] == 0.0
    assert len(system.rest_pressures) == 4


@pytest.mark.parametrize("cls_name, zc", [("BentAxisMotor", "A_Zc"), ("HydraulicPowerSupply", "P_Zc")])
def test_a_closing_sliver_keeps_the_lines_of_the_last_full_step(cls_name, zc):
    """A host's last step of 6e-16 s (OMSimulator rounding its time to the stop time) leaves the line's impedance
    what the step set, and so the pressures; a step of half the last follows the step, as line_delay_steps says."""
    from ehsm_physics import motor, supply

    cls = {"BentAxisMotor": motor.BentAxisMotor, "HydraulicPowerSupply": supply.HydraulicPowerSupply}[cls_name]
    m = cls(p_c0=50e5) if cls is motor.BentAxisMotor else cls(P_p0=50e5)
    H = 1e-5
    for k in range(3):
        m.step(k * H, H)
    full = m.output(zc)
    m.step(3 * H, 6e-16)
    assert m.output(zc) == full
    state = m.get_state()
    m.set_state(state)                       # a restored state keeps the full step's lines too
    assert m.output(zc) == full
    m.step(3 * H + 6e-16, H / 2)
    assert m.output(zc) == pytest.approx(full / 2, rel=1e-12)
