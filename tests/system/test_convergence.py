"""The master owns the line delay: ``--step H`` alone converges to the monolithic reference at first order on
both axes of the default scenario with the held coupling (the interpolated coupling the scenario ships with is
second order: tests/scenarios/test_wave_order.py), and the step-halving estimate measures the same model.

Reference: ehsm_physics.reference.ReferenceModel with the HPS supply and the default scenario's parameters (the
TLM lines replaced by the volumes they stand for), Radau at rtol 1e-8. First order: halving the step must at least
divide the maximum angle error by 1.8 (2 for an exact first-order error; the margin covers the higher-order part)."""
from __future__ import annotations

import re
import tomllib

import numpy as np
import pytest

from conftest import HELD, SCENARIOS

STOP = 0.15
STEP_TIME = 0.05
STEPS = (2e-5, 1e-5, 5e-6)


def reference(controller: str, gains: dict):
    from ehsm_physics.reference import ReferenceModel

    data = tomllib.loads((SCENARIOS / "default.toml").read_text())
    hps = data["components"]["hps1"]["parameters"]
    m = ReferenceModel(controller=controller, supply="hps", hps_params=hps, controller_params=gains)
    return m.simulate_scipy(STOP, 1e-4, lambda t: (0.0, 1.0 if t >= STEP_TIME else 0.0, 0.0), method="Radau",
                            rtol=1e-8, breakpoints=(STEP_TIME,))


@pytest.fixture(scope="module")
def references():
    data = tomllib.loads((SCENARIOS / "default.toml").read_text())
    return {"motor1.theta": reference("PID", data["components"]["pid"]["parameters"]),
            "motor2.theta": reference("PDPI", data["components"]["pdpi"]["parameters"])}


def max_error(res, var, ref) -> float:
    return float(np.abs(np.interp(ref.t, res["time"], res[var]) - ref["theta"]).max())


def test_step_alone_converges_at_first_order_on_both_axes(run, references):
    errors = {v: [] for v in references}
    for H in STEPS:
        res = run("default", {**HELD, "experiment.stop": STOP, "experiment.step": H,
                              "recording.decimation": int(round(1e-4 / H))}, out=f"H{H:g}")
        assert any("line_delay_steps = 1," in line for line in res.manifest["line_delays"])
        for v, ref in references.items():
            errors[v].append(max_error(res, v, ref))
    for v, e in errors.items():
        ratios = [e[k] / e[k + 1] for k in range(len(e) - 1)]
        assert all(r >= 1.8 for r in ratios), f"{v}: errors {e}, ratios {ratios}"
        assert e[1] < 0.01, f"{v}: {e[1]:.3g} rad at 1e-5 s (1 % of the 1 rad step)"


def _halving_against_reference(res, var, ref) -> tuple[float, float]:
    estimate = res.quality["step_halving"]["variables"][var]["estimated_error"]
    return estimate, max_error(res, var, ref)


def test_step_halving_estimates_the_true_error_on_the_default_scenario(run, references):
    # --step-halving reruns at H/2 with the lines the master sets for H/2: the estimate measures the same model
    # (first order assumed; the shipped coupling is second order, for which 2 |y_H - y_H/2| is 1.5 times the error)
    res = run("default", {"experiment.stop": STOP}, step_halving=True)
    found = {}
    for var, ref in references.items():
        estimate, true = _halving_against_reference(res, var, ref)
        found[var] = estimate, true
        assert 0.5 <= estimate / true <= 2.0, f"{var}: estimate {estimate:.3g} rad, true error {true:.3g} rad"
    quoted = re.search(r"an upper\s+estimate of a second-order coupling's error: ([\d.e-]+) against a true ([\d.e-]+) "
                       r"rad on the default scenario's PID axis", (SCENARIOS / "README.md").read_text())
    estimate, true = found["motor1.theta"]
    assert quoted and [float(x) for x in quoted.groups()] == [float(f"{estimate:.1e}"), float(f"{true:.1e}")], (
        quoted and quoted.groups(), estimate, true)


def test_step_halving_estimates_the_true_error_under_gauss_seidel(run):
    # The single-axis PID loop of fig14_pid_literal.toml with K_fb = 0.1 under Gauss-Seidel: the master halves
    # the line delays (T_line = H / 2) at H and at H / 2.
    from ehsm_physics.reference import ReferenceModel

    data = tomllib.loads((SCENARIOS / "fig14_pid_literal.toml").read_text())
    motor = data["components"]["motor"]["parameters"]
    step_time = data["inputs"][0]["time"]
    stop = step_time + 0.06
    ref = ReferenceModel(controller="PID", supply="constant", p_supply=200e5, motor={"p_c0": motor["p_c0"]},
                         controller_params={"K_fb": 0.1}).simulate_scipy(
        stop, 1e-4, lambda t: (0.0, 1.0 if t >= step_time else 0.0, 0.0), method="Radau", rtol=1e-8,
        breakpoints=(step_time,))
    res = run("fig14_pid_literal", {"experiment.stop": stop, "experiment.algorithm": "gauss-seidel",
                                    "components.pid.parameters.K_fb": 0.1, "recording.decimation": 10},
              step_halving=True)
    assert "line_delay_steps = 0.5" in " ".join(res.manifest["line_delays"])
    estimate, true = _halving_against_reference(res, "motor.theta", ref)
    assert 0.5 <= estimate / true <= 2.0, f"estimate {estimate:.3g} rad, true error {true:.3g} rad"
