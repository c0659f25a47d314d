"""Co-simulation against the monolithic reference: the closed-loop angle converges as the step is halved and is
within 1 % of the step at the default communication step 1e-5 s (the acceptance of the validation issue), with the
first order of the exchange's one-step delay.

Measured (this test's loop over H = 4e-5 ... 5e-6 s; ``pytest -s`` prints the two errors of the test): max error
3.74e-3, 1.857e-3, 9.25e-4, 4.62e-4 rad; the ratio of consecutive errors is 2.016, 2.008, 2.004 (order 1.012, 1.006,
1.003). The bounds below are about twice the measured error of 9.25e-4 rad and twice the measured departure of the
order from 1 (0.006).
"""
import math

import numpy as np

from ehsm_report.paper import PID_GAINS, P_C0, reference_model

T_STEP, T_END = 0.02, 0.08


def test_closed_loop_angle_converges_to_the_reference(run):
    # The single-axis loop of fig14_pid_literal.toml with the scaled gains (K_fb = 0.1): the PID of Fig. 14. The
    # T_line of the motor follows the step (it must equal it). 60 ms after the step covers the whole transient.
    ref = reference_model("PID", 200e5, PID_GAINS, P_C0).simulate_scipy(
        T_END, 1e-4, lambda t: (0.0, 1.0 if t >= T_STEP else 0.0, 0.0), breakpoints=(T_STEP,))
    errors = {}
    for H in (2e-5, 1e-5):
        res = run("fig14_pid_literal", {"experiment.stop": T_END, "experiment.step": H,
                                        "components.motor.parameters.T_line": H,
                                        "recording.decimation": int(round(1e-4 / H)),
                                        "components.pid.parameters.K_fb": 0.1}, out=f"H{H:g}")
        th = np.interp(ref.t, res["time"], res["motor.theta"])
        errors[H] = np.abs(th - ref["theta"]).max()
    print(f"step halving: max |theta - reference| {errors}")
    assert errors[1e-5] < 2e-3                                    # measured 9.25e-4 rad (1 % would be 1e-2)
    assert abs(math.log2(errors[2e-5] / errors[1e-5]) - 1.0) < 0.012  # first order: measured 1.006
