"""Figs 2, 6 and 9: the HPS, the servo valve and the motor, each scenario run through the FMUs and the master."""
import math

import numpy as np

BAR = 1e5


def test_fig02_hps_pressures_reach_the_papers_values(run):
    # Full run (0.1 s). The paper's two pressures within 0.2 bar (the acceptance). The relief is calibrated to them
    # (physics notes), so this checks that the coupled HPS and throttle FMUs reach the calibrated static points;
    # the dead-headed supply must stay above the loaded one throughout the settled part.
    res = run("fig02_hps")
    p1, p2 = res["hps1.p"], res["hps2.p"]
    assert abs(p1[-1] - 91.4 * BAR) < 0.2 * BAR
    assert abs(p2[-1] - 90.5 * BAR) < 0.2 * BAR
    t = res["time"]
    assert np.all(p1[t > 0.05] > p2[t > 0.05])
    # the loaded supply passes the orifice flow Cd A sqrt(2 p / rho) of its 1e-6 m2 throttle, to 0.5 %
    q = res["thr2.q"][-1]
    assert abs(q / (0.61 * 1e-6 * math.sqrt(2 * p2[-1] / 867.0)) - 1) < 5e-3


def test_fig06_pilot_pressures_symmetric_at_null_and_split_with_current(run):
    # Full run (40 ms), 10 mA at 5 ms, and the mirror run at -10 mA (an override of the input step).
    pos = run("fig06_ehsv")
    neg = run("fig06_ehsv", {"inputs": [{"to": "valve.i", "signal": "step", "time": 0.005, "after": -0.01}]},
              out="neg")
    t = pos["time"]
    P1, P2, x = pos["valve.P1"], pos["valve.P2"], pos["valve.x"]
    before = t < 0.005
    # null: P1 = P2 to rounding (1e-9 relative of about 105 bar) and the spool centred
    assert np.abs(P1[before] - P2[before]).max() < 1e-9 * P1[0]
    assert np.abs(x[before]).max() < 1e-12
    # with current the pressures split (by more than 0.1 bar while the spool travels), P2 > P1 drives x > 0
    assert np.abs(P1 - P2).max() > 0.1 * BAR
    assert P2[-1] > P1[-1] and x[-1] > 0
    # steady stroke K_i i / (K_S L_S) = 0.206 mm to 2 % (the flapper's small residual angle takes the rest)
    assert abs(x[-1] / (0.556 * 0.01 / (900 * 0.03)) - 1) < 0.02
    # odd symmetry in the current: the -10 mA run mirrors the +10 mA run (1e-6 relative: same arithmetic up to
    # the rounding of the opposite flows)
    assert np.allclose(neg["valve.x"], -x, atol=1e-6 * abs(x[-1]))
    assert np.allclose(neg["valve.P1"] - neg["valve.P2"], P2 - P1, atol=1e-6 * BAR)
    # the port flows: into A what leaves B (zero load pressure), about 16 L/min at the 200 bar valve drop
    qa, qb = pos["valve.A_q"][-1], pos["valve.B_q"][-1]
    assert abs(qa + qb) < 1e-3 * qa
    assert 14e-3 / 60 < qa < 18e-3 / 60


def test_fig09_motor_speed_rises_to_the_throttle_flow_over_displacement(run):
    # Shortened to 0.1 s (60 ms after the throttle step; the speed is within 1 % of its final value by then).
    res = run("fig09_motor", {"experiment.stop": 0.1})
    t, w = res["time"], res["motor.omega"]
    q, q_leak = res["thr.q"], res["motor.Q_leak"]
    D_m = 9 * math.pi / 4 * 6e-3 ** 2 * 28e-3 * math.sin(math.radians(25.0))
    assert np.all(w[t < 0.04] == 0.0)
    # flow continuity at the end: omega = 2 pi (Q - Q_leak) / D_m to 1 % (the speed still creeps up by about 0.5 %
    # over the last 20 ms, and the chambers' compressibility takes a little of the flow while it does)
    assert abs(w[-1] / (2 * math.pi * (q[-1] - q_leak[-1]) / D_m) - 1) < 0.01
    # the speed rises monotonically after the step (allowing 0.1 rad/s of ripple from the nine pistons)
    after = t > 0.045
    assert np.all(np.diff(w[after]) > -0.1)
