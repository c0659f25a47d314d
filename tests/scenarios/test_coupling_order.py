"""The coupling order on the benchmark axis (scenarios/bench_axis.toml on a fixed Gauss-Seidel step, T_line = H / 2)
against the monolithic reference, for held and linear inputs (ehsm/execution/algorithms/extrapolation.py); the full
sweep is bench/coupling_order.py (docs/performance.md, "Higher-order coupling")."""
import numpy as np
import pytest

from ehsm_physics.reference import ReferenceModel

STEP_TIME, STOP = 0.05, 0.15
"""The set-point step and the motion after it: the largest error of the 1 s run falls in this window (the
errors of bench/coupling_order.py at 1 s and of this test at 0.15 s agree to 3 digits)."""


@pytest.fixture(scope="module")
def theta_ref():
    tr = ReferenceModel(controller="PID", supply="hps", hps_params={"D_p": 1.5e-5, "p_cr": 195e5},
                        controller_params={"K_fb": 0.1}).simulate_scipy(
        STOP, 1e-3, lambda t: (0.0, 1.0 if t >= STEP_TIME else 0.0, 0.0), method="Radau", rtol=1e-8,
        breakpoints=(STEP_TIME,))
    return tr.t, tr["theta"]


def error_pct(run, theta_ref, H, inputs):
    res = run("bench_axis", {"experiment.algorithm": "gauss-seidel", "experiment.step": H, "experiment.stop": STOP,
                             "experiment.options": {"order": ["motor1", "pid", "valve1", "hps1"], "inputs": inputs}},
              out=f"{inputs}-{H:g}")
    t_ref, th_ref = theta_ref
    theta = np.interp(t_ref, res["time"], res["motor1.theta"])
    return float(np.max(np.abs(theta - th_ref)) / abs(th_ref[-1]) * 100), res


def test_linear_inputs_raise_the_order_on_the_axis(run, theta_ref):
    """Measured (H = 2e-4, 4e-4 s): held 0.851 %, 1.683 % (order 0.98); linear 0.058 %, 0.244 % (order 2.07).
    Bounds: the orders within 0.15 of those, the errors at twice the measured ones; linear at 4e-4 s more
    accurate than held at 1e-4 s (0.43 %), which is what lets the adaptive axis take 5e-4 s steps in motion."""
    e = {inputs: [error_pct(run, theta_ref, H, inputs)[0] for H in (2e-4, 4e-4)] for inputs in ("hold", "linear")}
    order = {k: np.log2(v[1] / v[0]) for k, v in e.items()}
    assert abs(order["hold"] - 1.0) < 0.15, (e, order)
    assert order["linear"] > 1.8, (e, order)
    assert e["linear"][0] < 2 * 0.058 and e["linear"][1] < 0.43
    assert e["hold"][0] < 2 * 0.851


def test_the_manifest_reports_the_choice_per_connection(run, theta_ref):
    """What ``ehsm run`` prints and the manifest stores: two signal connections moved, every TLM member held."""
    from ehsm.execution.algorithms.extrapolation import summary

    _, res = error_pct(run, theta_ref, 4e-4, "linear")
    assert summary(res.manifest["master"]["coupling"]) == (
        "inputs: linear on 2 of 14 connections (pid.i -> valve1.i: middle of step; motor1.theta -> pid.theta: end "
        "of step), the rest held (manifest.json: master.coupling)")
    conns = res.manifest["master"]["coupling"]["connections"]
    assert conns["motor1.theta -> pid.theta"] == "linear, end of step: the consumer has direct feedthrough"
    assert conns["pid.i -> valve1.i"] == "linear, middle of step: no direct feedthrough"
    assert {why for name, why in conns.items() if name not in ("motor1.theta -> pid.theta", "pid.i -> valve1.i")} \
        == {"held: a TLM port member, delayed by the line"}
