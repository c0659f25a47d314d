"""Scenario texts shared by the master tests."""
from __future__ import annotations

MOCK_AXIS = """\
connections = ["motor.y -> valve.u", "valve.y -> motor.u"]
[experiment]
stop = 0.3
step = 0.1
[components.motor]
model = "ehsm.slaves.mock:linear"
options = { A = [[0.0]], B = [[1.0]], C = [[1.0]], D = [[0.0]], x0 = [1.0], inputs = ["u"], outputs = ["y"] }
[components.valve]
model = "ehsm.slaves.mock:linear"
options = { A = [[0.0]], B = [[-1.0]], C = [[1.0]], D = [[0.0]], x0 = [0.0], inputs = ["u"], outputs = ["y"] }
"""
"""A two-mock loop (an integrator and a negative-gain integrator), every line of it a place a problem can point at."""


def oscillator(algorithm: str, step: float, stop: float = 1.0, extra: str = "") -> str:
    """Two integrators coupled into x1' = x2, x2' = -x1: x1 = cos t, x2 = -sin t (x1(0) = 1, x2(0) = 0).
    Each mock integrates its own state exactly over a step, so the error measured is the coupling error."""
    return f"""
    connections = ["a.y -> b.u", "b.y -> a.u"]
    [experiment]
    stop = {stop}
    step = {step}
    algorithm = "{algorithm}"
    {extra}
    [components.a]
    model = "ehsm.slaves.mock:linear"
    options = {{ A = [[0.0]], B = [[1.0]], C = [[1.0]], D = [[0.0]], x0 = [1.0], inputs = ["u"], outputs = ["y"] }}
    [components.b]
    model = "ehsm.slaves.mock:linear"
    options = {{ A = [[0.0]], B = [[-1.0]], C = [[1.0]], D = [[0.0]], x0 = [0.0], inputs = ["u"], outputs = ["y"] }}
    """
