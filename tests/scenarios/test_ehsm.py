"""Figs 13-17 and the default scenario: the EHSM through the FMUs and the master, shortened where needed.

Horizons and tolerances are those the physics allows on a short run. The paper's PID (K_fb = 0.1) settles into
a 3 % band of the 1 rad step within 100 ms, and what is left of the error (the leakage asymmetry of the
chambers, about 2 %) decays at the integral time Kp / Ki = 4.2 s, far beyond a CI run (docs/validation.md shows
the 12 s reference run). The tuned PD-PI's larger integral gain removes it within 0.1 s.

Bounds are about twice the measured error or departure (half the measured margin for a one-sided bound), each
stated beside it; ``pytest -s tests/scenarios/test_ehsm.py`` prints the measured values.
"""
import math

import numpy as np

T_STEP = 0.02   # set-point step of the closed-loop scenarios
MA = 1e-3


def test_fig13_open_loop_angle_grows_while_the_current_is_held(run):
    # Shortened to 50 ms (40 ms of 10 mA). At rest before the current step (measured |theta| 4.8e-16 rad: round-off);
    # after the first 5 ms of run-up the angle rises at every point and the speed keeps growing toward the no-load
    # speed (553.0 rad/s, settled in a 0.6 s run): measured 473.6 rad/s at 50 ms (bounded to +-5 %), the smallest
    # speed change per 0.1 ms +0.48 rad/s.
    res = run("fig13_open_loop", {"experiment.stop": 0.05})
    t, th, w = res["time"], res["motor.theta"], res["motor.omega"]
    after = t > 0.015
    print(f"fig13: |theta| before {np.abs(th[t < 0.01]).max():.3g}, omega end {w[-1]:.5g}, "
          f"min d omega {np.diff(w[after]).min():.3g}")
    assert np.abs(th[t < 0.01]).max() < 1e-15
    assert np.all(np.diff(th[after]) > 0.0)
    assert 450.0 < w[-1] < 497.0 and np.all(np.diff(w[after]) > 0.2)


def test_fig14_pid_settles_on_the_set_point_open_loop_runs_away(run):
    # Shortened to 140 ms (120 ms after the step). PID axis: inside 2.5 % of the step over the last 40 ms (measured
    # 1.26 %: the leakage error), no limit cycle (the current varies by 7.2e-3 mA over the last 20 ms), the current
    # never saturated (measured peak 2.1 mA of 10). Open-loop axis: still turning at full speed (measured 552.6 rad/s),
    # far past the set point (measured 54.1 rad).
    res = run("fig14_pid", {"experiment.stop": 0.14})
    t, th, i = res["time"], res["motor2.theta"], res["valve2.i"]
    late = t > 0.10
    w1, th1 = res["motor1.omega"][-1], res["motor1.theta"][-1]
    print(f"fig14: late error {np.abs(th[late] - 1.0).max():.3g} rad, current ptp {np.ptp(i[t > 0.12]):.3g} A, "
          f"peak {np.abs(i).max():.3g} A; open loop {th1:.4g} rad, {w1:.4g} rad/s")
    assert np.abs(th[late] - 1.0).max() < 0.025
    assert np.ptp(i[t > 0.12]) < 0.015 * MA
    assert np.abs(i).max() < 4.2 * MA
    assert th1 > 50.0 and w1 > 530.0


def test_fig14_literal_gains_limit_cycle(run):
    # Shortened to 45 ms: the first swing. With K_fb = 1 the current saturates at +10 mA, then at -10 mA, the angle
    # overshoots the 1 rad set point by more than 100 % (measured peak 2.099 rad) and a line falls to the vapour
    # limit (measured -1.0132e5 Pa gauge: absolute zero pressure).
    res = run("fig14_pid_literal", {"experiment.stop": 0.045})
    i, th = res["pid.i"], res["motor.theta"]
    p_min = min(res["motor.p_A"].min(), res["motor.p_B"].min())
    print(f"fig14 literal: peak {th.max():.4g} rad, lowest line pressure {p_min:.5g} Pa")
    assert i.max() == 10 * MA and i.min() == -10 * MA
    assert th.max() > 2.05
    assert p_min < -1.0e5


def test_fig15_pdpi_beats_pid(run):
    # Shortened to 120 ms (100 ms after the step). PD-PI: error below 1e-3 rad over the last 20 ms (measured
    # 3.3e-4: its integral gain removes the leakage error) and overshoot within the 2 % its tuning allows (measured
    # 1.36 %); PID: overshoot of 16 % (measured 16.2 %, bounded below at 8 %), so the PD-PI's is smaller, and a
    # larger error at the end (measured 6.0e-3 against 1.2e-5 rad).
    res = run("fig15_pdpi", {"experiment.stop": 0.12})
    t = res["time"]
    pid, pdpi = res["motor1.theta"], res["motor2.theta"]
    late = t > 0.10
    print(f"fig15: PD-PI late error {np.abs(pdpi[late] - 1.0).max():.3g}, overshoot PD-PI {pdpi.max() - 1:.3g} "
          f"PID {pid.max() - 1:.3g}, end error PD-PI {pdpi[-1] - 1:.3g} PID {pid[-1] - 1:.3g}")
    assert np.abs(pdpi[late] - 1.0).max() < 1e-3
    assert pdpi.max() - 1.0 < 0.02
    assert pid.max() - 1.0 > 0.08
    assert 20 * abs(pdpi[-1] - 1.0) < abs(pid[-1] - 1.0)


def test_fig17_speed_rises_with_current_and_supply_pressure(run):
    # Four points of the Fig. 17 grid, 100 ms each, the speed the mean over the last 10 ms. The no-load flow is
    # Cd w x sqrt((p_s - p_load) / rho) with x proportional to i: the speed doubles with the current, less the fixed
    # share the leakage and friction take, and grows as sqrt(p_s). At 100 ms the slowest point (100 bar, 10 mA) is
    # still 2.4 % below its settled speed (0.6 s run), which adds to its departure from the doubling. Measured
    # departures (pytest -s prints them): current ratio - 2 = -0.0887 at 100 bar, -0.0388 at 200 bar; ratio to
    # sqrt(2) - 1 = +0.0099 at 5 mA, +0.0363 at 10 mA. Bounds: the measured sign, twice the measured size.
    w = {}
    for ps in (100e5, 200e5):
        for i in (5 * MA, 10 * MA):
            res = run("fig17_supply", {"experiment.stop": 0.1, "components.valve.ports.P.pressure": ps,
                                       "components.valve.parameters.i": i,
                                       "components.motor.parameters.p_c0": 0.3377 * ps}, out=f"p{ps:g}_i{i:g}")
            t = res["time"]
            w[ps, i] = float(np.mean(res["motor.omega"][t > 0.09]))
    doubling = {ps: w[ps, 10 * MA] / w[ps, 5 * MA] - 2.0 for ps in (100e5, 200e5)}
    root = {i: w[200e5, i] / w[100e5, i] / math.sqrt(2.0) - 1 for i in (5 * MA, 10 * MA)}
    print(f"fig17: speeds {w}, doubling departures {doubling}, sqrt(p_s) departures {root}")
    assert all(v > 0 for v in w.values())
    assert -0.18 < doubling[100e5] < 0 and -0.08 < doubling[200e5] < 0
    assert 0 < root[5 * MA] < 0.02 and 0 < root[10 * MA] < 0.073


def test_default_scenario_runs_both_axes(run):
    # Shortened: the motors start at the settled line pressure (p_c0, the brief's advice for fast start-up), the
    # HPS still charges from rest in the first 50 ms; stop at 90 ms (40 ms after the 1 rad step). Both axes within
    # 9 % of the step (measured +4.4 % and -0.15 %: axis 1 still swinging), the supply has reached the relief
    # setting (measured peak 4.3 % above 195 bar, bounded at 8.5 %: it sags while the valves draw).
    res = run("default", {"experiment.stop": 0.09, "components.motor1.parameters.p_c0": 67.54e5,
                          "components.motor2.parameters.p_c0": 67.54e5})
    ends = [res[f"{axis}.theta"][-1] for axis in ("motor1", "motor2")]
    peak = res["hps1.p"].max() / 195e5 - 1
    print(f"default: final angles {ends}, supply peak {peak:+.4f} of 195 bar")
    assert all(abs(th - 1.0) < 0.09 for th in ends)
    assert 0 < peak < 0.085
