"""Algorithms on mock slaves against analytic solutions.

The mocks integrate their own linear dynamics exactly over a step with the input held (ehsm.slaves.mock), so every
error measured here is the coupling error of the algorithm.
"""
from __future__ import annotations


import numpy as np
import pytest

from ehsm.execution.algorithms import Jacobi
from ehsm.execution.loop import Execution
from ehsm.observers import Recorder
from ehsm.scenario.system import load_system

from master_helpers import oscillator


def run(path, overrides=None, decimation=1):
    system = load_system(path, overrides)
    rec = Recorder(system.recording.variables, decimation)
    ex = Execution(system, [rec])
    result = ex.run()
    assert result.status == "completed", result.message
    return system, ex, rec


def oscillator_error(rec):
    t = rec.column("time")
    return max(np.max(np.abs(rec.column("a.y") - np.cos(t))), np.max(np.abs(rec.column("b.y") + np.sin(t))))


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_fixed_step_schemes_are_first_order(scenario, algorithm):
    """Inputs held over a step (zero-order hold) make both schemes first order in H: the observed order
    log2(e(H)/e(H/2)) must be 1 within 0.05 (measured asymptotic values differ from 1 by < 0.003 at these H;
    0.05 leaves room for the pre-asymptotic term without admitting order 0 or 2)."""
    errors = []
    for H in (0.02, 0.01, 0.005):
        _, _, rec = run(scenario(oscillator(algorithm, H)))
        errors.append(oscillator_error(rec))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 1.0) < 0.05), (errors, orders)
    assert errors[-1] < 0.01


def test_gauss_seidel_uses_the_new_outputs(scenario):
    """One step of H from x = (1, 0): Jacobi gives b its input at t = 0 (a.y = 1) so b.y = -H; Gauss-Seidel
    steps a first (its input b.y(0) = 0 keeps a.y = 1) and then b sees a.y(H) = 1 as well: b.y = -H for both,
    but a second step tells them apart: a.y(2H) = 1 - H^2 for both, b.y(2H) = -2H (Jacobi, uses a.y(H) = 1)
    versus -H - H(1 - H^2) (Gauss-Seidel, uses a.y(2H)). Exact to rounding (1e-14)."""
    H = 0.1
    ov = {"experiment.stop": 2 * H}
    _, _, j = run(scenario(oscillator("jacobi", H)), ov)
    _, exg, g = run(scenario(oscillator("gauss-seidel", H)), ov)
    assert [exg.exchange.names[i] for i in exg.plan.order] == ["a", "b"]
    assert j.column("b.y")[2] == pytest.approx(-2 * H, abs=1e-14)
    assert g.column("b.y")[2] == pytest.approx(-H - H * (1 - H ** 2), abs=1e-14)


ALGEBRAIC = """
connections = ["s1.y -> s2.u", "s2.y -> s1.u"]
[experiment]
stop = 1.0
step = 0.1
algorithm = "{alg}"
options = {options}
[components.s1]
model = "ehsm.slaves.mock:linear"
options = {{ D = [[{a}]], inputs = ["u"], outputs = ["y"], bias = {{ y = {b} }} }}
[components.s2]
model = "ehsm.slaves.mock:linear"
options = {{ D = [[{c}]], inputs = ["u"], outputs = ["y"], bias = {{ y = {d} }} }}
[[events]]
time = 0.5
set = {{ "s1.bias_y" = {b2} }}
"""


def test_iterative_solves_an_algebraic_loop(scenario):
    """y1 = a u1 + b, y2 = c u2 + d, u1 = y2, u2 = y1 with |ac| = 0.4 < 1: fixed point y1 = (a d + b)/(1 - a c).
    The iterative scheme must hit it at every communication point, also right after b changes at t = 0.5.
    Tolerance 1e-7: the scheme stops when the change is below rtol = 1e-9 relative; the fixed-point error is
    then below |ac|/(1-|ac|) of the last change, far inside 1e-7."""
    a, b, c, d, b2 = 0.8, 1.0, 0.5, 2.0, 3.0
    p = scenario(ALGEBRAIC.format(alg="iterative", options="{ rtol = 1e-9, atol = 1e-12, max_iterations = 60 }",
                                  a=a, b=b, c=c, d=d, b2=b2))
    system, ex, rec = run(p)
    assert system.loops == [["s1.u", "s1.y", "s2.u", "s2.y"]]
    t, y1, y2 = rec.column("time"), rec.column("s1.y"), rec.column("s2.y")
    bb = np.where(t > 0.5 + 1e-9, b2, b)
    exact1 = (a * d + bb) / (1 - a * c)
    assert np.max(np.abs(y1 - exact1)) < 1e-7
    assert np.max(np.abs(y2 - (c * exact1 + d))) < 1e-7
    assert ex.algorithm.stats["iterations"] > ex.algorithm.stats["steps"]
    assert ex.algorithm.stats["rollbacks"] > 0


def test_jacobi_refuses_the_loop_and_would_be_inaccurate(scenario):
    """Validation refuses the loop for Jacobi, naming the variables; forced through the API (the algorithm
    object directly), Jacobi's delayed exchange leaves an error of order (ac)^n after the change of b, more
    than 1e-2 on the first step after it, where the iterative scheme is exact."""
    from ehsm.errors import ScenarioError
    a, b, c, d, b2 = 0.8, 1.0, 0.5, 2.0, 3.0
    text = ALGEBRAIC.format(alg="jacobi", options="{}", a=a, b=b, c=c, d=d, b2=b2)
    with pytest.raises(ScenarioError) as err:
        load_system(scenario(text))
    assert "algebraic loop" in str(err.value) and "s1.y" in str(err.value) and "s2.u" in str(err.value)
    system = load_system(scenario(text.replace('"jacobi"', '"iterative"')))
    rec = Recorder(system.recording.variables)
    assert Execution(system, [rec], algorithm=Jacobi()).run().status == "completed"
    t, y1 = rec.column("time"), rec.column("s1.y")
    exact = (a * d + np.where(t > 0.5 + 1e-9, b2, b)) / (1 - a * c)
    k = int(np.argmax(t > 0.5 + 1e-9))
    assert abs(y1[k] - exact[k]) > 1e-2


@pytest.mark.parametrize("coupling", ["jacobi", "gauss-seidel"])
def test_variable_step_meets_its_tolerance(scenario, coupling):
    """Local control of the step-doubling estimate (err <= rtol |y| + atol per step). Bound checked against the
    exact solution: global error <= (accepted steps) x (rtol max|y| + atol), the accumulation bound for a
    system that does not amplify errors (the oscillator is neutrally stable). Also the error must fall when the
    tolerance is tightened 100x: local error ~ h^2 gives h ~ tol^(1/2) and a global error ~ tol^(1/2), i.e.
    about 10x; accepted between 4x and 40x."""
    errors = []
    for tol in (1e-4, 1e-6):
        extra = (f'options = {{ rtol = {tol}, atol = {tol}, min_step = {0.1 / 2 ** 12}, max_step = 0.2, '
                 f'coupling = "{coupling}" }}')
        system, ex, rec = run(scenario(oscillator("variable", 0.1, stop=2.0, extra=extra)))
        e = oscillator_error(rec)
        steps = ex.algorithm.stats["steps"]
        assert e <= steps * (tol * 1.0 + tol), (e, steps)
        assert ex.algorithm.stats["accepted_at_min_step"] == 0
        errors.append(e)
    assert 4 < errors[0] / errors[1] < 40, errors


def test_variable_step_falls_back_with_a_stated_reason(scenario):
    """A slave without canGetAndSetFMUstate: fixed step of experiment.step (same result as Jacobi, exact to
    rounding) and the reason in the notes."""
    text = oscillator("variable", 0.01).replace('outputs = ["y"] }\n    [components.b]',
                                                 'outputs = ["y"], can_get_set_state = false }\n    [components.b]')
    system, ex, rec = run(scenario(text))
    assert "canGetAndSetFMUstate = false" in ex.algorithm.notes[0] and "'a'" in ex.algorithm.notes[0]
    _, _, j = run(scenario(oscillator("jacobi", 0.01), "j.toml"))
    assert np.allclose(rec.data, j.data, rtol=0, atol=1e-14)


def test_multirate_sample_and_hold(scenario):
    """A fast integrator (y = t, step multiple 1) feeds a slow pass-through (y = u, multiple 4) that feeds a
    fast pass-through. The slow slave samples u at t = 4kH and publishes it at 4(k+1)H; in between every
    reader sees the held value: slow.y(t_n) = 4H floor(n/4) - 4H for n >= 4, 0 before. The fast pass-through
    (Jacobi) publishes at t_(n+1) what it sampled at t_n: fast.y(t_(n+1)) = slow.y(t_n). Exact to 1e-12."""
    H = 0.01
    p = scenario(f"""
    connections = ["ramp.y -> slow.u", "slow.y -> fast.u"]
    [experiment]
    stop = 0.4
    step = {H}
    [components.ramp]
    model = "ehsm.slaves.mock:linear"
    options = {{ A = [[0.0]], C = [[1.0]], x0 = [0.0], bias = {{ x0 = 1.0 }}, outputs = ["y"] }}
    [components.slow]
    model = "ehsm.slaves.mock:linear"
    step_multiple = 4
    options = {{ D = [[1.0]], inputs = ["u"], outputs = ["y"] }}
    [components.fast]
    model = "ehsm.slaves.mock:linear"
    options = {{ D = [[1.0]], inputs = ["u"], outputs = ["y"] }}
    """)
    system, ex, rec = run(p)
    n = np.arange(len(rec.column("time")))
    assert np.allclose(rec.column("ramp.y"), n * H, atol=1e-12)
    expected = np.where(n >= 4, 4 * H * (n // 4) - 4 * H, 0.0)
    assert np.allclose(rec.column("slow.y"), expected, atol=1e-12)
    fast = rec.column("fast.y")
    assert np.allclose(fast[1:], rec.column("slow.y")[:-1], atol=1e-12)
    slaves = dict(zip(ex.exchange.names, ex.slaves))
    assert slaves["slow"].steps * 4 == slaves["ramp"].steps == 40


def test_inputs_events_and_stop_condition(scenario, tmp_path):
    """Signals drive an integrator x' = u: a step 0 -> 2 at t = 0.2 gives x = 2 (t - 0.2) after it, exact
    (the step time is a communication point); a table input read with 'previous' interpolation; the run
    ends at the first point where x > 0.5, i.e. t = 0.46 (2 (0.46 - 0.2) = 0.52 > 0.5 >= 0.48)."""
    (tmp_path / "tab.csv").write_text("time,v\n0,1\n0.1,5\n")
    p = scenario("""
    [experiment]
    stop = 1.0
    step = 0.02
    stop_when = ["i.y > 0.5"]
    [components.i]
    model = "ehsm.slaves.mock:linear"
    options = { A = [[0.0]], B = [[1.0]], C = [[1.0]], x0 = [0.0], inputs = ["u"], outputs = ["y"] }
    [components.g]
    model = "ehsm.slaves.mock:linear"
    options = { D = [[1.0]], inputs = ["u"], outputs = ["y"] }
    [[inputs]]
    to = "i.u"
    signal = "step"
    time = 0.2
    after = 2.0
    [[inputs]]
    to = "g.u"
    signal = "table"
    file = "tab.csv"
    interpolation = "previous"
    """)
    system = load_system(p)
    rec = Recorder(system.recording.variables)
    res = Execution(system, [rec]).run()
    assert res.status == "stopped" and "i.y > 0.5" in res.reason
    t = rec.column("time")
    assert t[-1] == pytest.approx(0.46, abs=1e-12)
    assert np.allclose(rec.column("i.y"), 2 * np.clip(t - 0.2, 0, None), atol=1e-12)
    table = np.where(t >= 0.1 - 1e-12, 5.0, 1.0)
    g = rec.column("g.y")
    assert g[0] == 1.0 and np.array_equal(g[1:], table[:-1])
