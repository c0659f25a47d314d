"""The monolithic reference model: two independent integrators agree, flows balance, the closed loop settles."""
import math

import numpy as np
import pytest

from ehsm_physics.fluid import P_VAPOUR_GAUGE
from ehsm_physics.params import ParameterError
from ehsm_physics.reference import ReferenceModel

STEP_T = 0.005


def current_step(t):
    return (0.01 if t >= STEP_T else 0.0, 0.0, 0.0)


@pytest.fixture(scope="module")
def open_loop():
    model = ReferenceModel(controller="open", supply="constant")
    return model, model.simulate_scipy(0.08, 1e-4, current_step, breakpoints=(STEP_T,))


def test_compiled_sdirk2_agrees_with_radau():
    # Two unrelated integrators on the same right-hand side over a 10 mA step: angle to 1e-6 rad (the tolerances
    # ask for about 1e-8 relative; 1e-6 rad leaves a margin of 100 on a 1.6 rad angle), spool to 1e-8 m.
    model = ReferenceModel(controller="open", supply="constant")
    a = model.simulate(0.02, 1e-4, current_step, rtol=1e-8)
    b = model.simulate_scipy(0.02, 1e-4, current_step, breakpoints=(STEP_T,))
    assert np.abs(a["theta"] - b["theta"]).max() < 1e-6
    assert np.abs(a["x_spool"] - b["x_spool"]).max() < 1e-8
    assert np.abs(a["omega"] - b["omega"]).max() < 1e-3 * np.abs(b["omega"]).max()


def test_open_loop_speed_balances_the_flows(open_loop):
    # Steady state at the end of the run (speed change < 1 % over the last 5 ms): the valve's flow into line A
    # equals what the pistons swallow, D_m omega / 2 pi, plus the leakage of the chambers on the A side. The
    # leakage is bounded by all nine chambers at p_A (upper) and none (lower); the speed must lie in between.
    model, tr = open_loop
    omega = tr["omega"]
    assert abs(omega[-1] - omega[-50]) < 0.01 * omega[-1]
    D_m = model.motor.displacement
    R_i = model.motor.values["R_i"]
    q_valve = _valve_flow_A(model, tr)
    q_leak_max = 9 * tr["p_A"][-1] / R_i
    q_swallowed = D_m * omega[-1] / (2 * math.pi)
    assert q_valve - q_leak_max - 0.01 * q_valve <= q_swallowed <= q_valve * 1.01


def _valve_flow_A(model, tr):
    from ehsm_physics.servo_valve import main_stage_flows
    Q_A, *_ = main_stage_flows(tr["x_spool"][-1], 200e5, 0.0, tr["p_A"][-1], tr["p_B"][-1], model.valve.p)
    return Q_A


def test_angle_grows_while_current_is_held(open_loop):
    _, tr = open_loop
    after = tr.t > STEP_T + 0.01
    assert np.all(np.diff(tr["theta"][after]) > 0.0)


def test_pressures_never_below_vacuum(open_loop):
    _, tr = open_loop
    for name in ("p_A", "p_B", "P1", "P2", "P3", "p_chamber_min"):
        assert tr[name].min() >= P_VAPOUR_GAUGE


def test_closed_loop_pid_settles_on_the_set_point():
    # The paper's gains Kp = 21, Ki = 5 under a feedback scaling of 0.1 (the literal reading, 1, limit-cycles:
    # physics notes). The motor integrates, so the P action alone removes most of the error; what is left is held
    # by the leakage asymmetry of the chambers and removed by the integral action (integral time Kp/Ki = 4.2 s).
    # Tolerance: within 2.5 % of the 1 rad step after 0.4 s, the error shrinking, and no limit cycle (the current
    # varies by less than 0.01 mA over the last 50 ms).
    model = ReferenceModel(controller="PID", supply="constant", controller_params={"K_fb": 0.1})
    tr = model.simulate_scipy(0.4, 5e-4, lambda t: (0.0, 1.0 if t >= 0.02 else 0.0, 0.0), breakpoints=(0.02,))
    theta, i = tr["theta"], tr["i"]
    assert abs(theta[-1] - 1.0) < 0.025
    assert abs(theta[-1] - 1.0) <= abs(theta[int(0.25 / 5e-4)] - 1.0)
    assert np.ptp(i[-100:]) < 1e-5
    assert np.abs(i).max() <= 0.01 + 1e-12


def test_literal_gains_limit_cycle():
    # K_fb = 1 (error in rad, current in mA): the loop gain is about 1200 1/s and the current bangs between the
    # +-10 mA limits (physics notes, section 1).
    model = ReferenceModel(controller="PID", supply="constant", controller_params={"K_fb": 1.0})
    tr = model.simulate_scipy(0.15, 5e-4, lambda t: (0.0, 1.0 if t >= 0.02 else 0.0, 0.0), breakpoints=(0.02,))
    late = tr.t > 0.08
    assert tr["i"][late].max() == pytest.approx(0.01) and tr["i"][late].min() == pytest.approx(-0.01)


def test_bad_reference_settings_are_named():
    with pytest.raises(ParameterError, match="controller"):
        ReferenceModel(controller="LQR")
    with pytest.raises(ParameterError, match="p_supply"):
        ReferenceModel(p_supply=-1.0)
    with pytest.raises(ParameterError, match="V_A"):
        ReferenceModel(motor={"V_A": -1.0})   # validated by the motor's own declaration
