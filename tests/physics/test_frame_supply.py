"""The compiled steps of the HPS family (hps_frame_step, shared_supply_frame_step) against their Python steps, bit
for bit (frame_testing): a valve-like demand that takes the supply across its relief pressure, every line setting,
the steps from rest, zero steps, slivers, changed steps, failing steps and the exported C entry."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ehsm_physics import frame
from ehsm_physics.supply import HydraulicPowerSupply, SharedSupply2, SharedSupply4

from frame_testing import assert_same, c_step, run_both, step_both, step_sequence
from test_frame_motor import orifice_into_line

KINDS = [HydraulicPowerSupply, SharedSupply2, SharedSupply4]
K_MAX = 2e-7
"""Largest coefficient of the valves' orifices to tank, q = K sqrt(p) in all (m3/(s.Pa^0.5)): it draws more than
the pump delivers (7.25e-4 m3/s) at the relief pressure, 195 bar, so the node falls below it; closed, the relief
opens."""


def valve_demand(period: int, seen: list | None = None):
    """The inputs of valve-like Q-type sides at every port, drawing to tank through orifices that open and close
    with the given period (points), K / n each; ``seen`` collects (node pressure, relief flow, p_cr) at every
    point."""
    def inputs(k, supply):
        n = supply.u.size // 2
        K = K_MAX / n * 0.5 * (1.0 - math.cos(2.0 * math.pi * k / period))
        if seen is not None:
            seen.append((supply.y[2 * n], supply.y[2 * n + 2], supply.values["p_cr"]))
        u = []
        for j in range(n):
            c, Zc = supply.y[2 * j], supply.y[2 * j + 1]
            q = orifice_into_line(0.0, c, Zc, K)
            u += [q, c + Zc * q]
        return u
    return inputs


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("wave", [0.0, 1.0], ids=["held", "linear"])
def test_the_compiled_steps_of_a_demand_across_the_relief_pressure_equal_the_python_steps(kind, wave):
    seen = []
    run_both(lambda: kind(wave_interpolation=wave), valve_demand(1000, seen), step_sequence(3000, 1e-4))
    p, q_relief, p_cr = np.array(seen).T
    assert np.any((p > p_cr) & (q_relief > 0.0)) and np.any(p < 0.9 * p_cr), \
        "the demand did not take the supply across its relief pressure both ways"


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("wave", [0.0, 1.0], ids=["held", "linear"])
@pytest.mark.parametrize("delay_steps, T_line", [(0.0, 1e-4), (0.5, 1e-5), (1.0, 1e-5), (2.0, 1e-5)],
                         ids=["fixed", "half", "one", "two"])
def test_every_line_setting_gives_the_same_steps(kind, wave, delay_steps, T_line):
    """The supply always has its line (T_line > 0); two steps of delay hold the wave like a fixed delay."""
    run_both(lambda: kind(wave_interpolation=wave, line_delay_steps=delay_steps, T_line=T_line, P_p0=1.8e7),
             valve_demand(100), step_sequence(300, 1e-4))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("wave", [0.0, 1.0], ids=["held", "linear"])
def test_the_first_steps_from_rest_zero_steps_and_slivers(kind, wave):
    """A host's inputs at t = 0 are not the rest inputs (P_p0): the first steps must use the rest inputs alike."""
    H = 1e-4
    points = [(0.0, 0.0), (0.0, H), (H, 0.0), (H, H * 1e-9), (H + H * 1e-9, H), (2 * H + H * 1e-9, 3 * H)]
    points += [(points[-1][0] + 3 * H + k * H, H) for k in range(20)]
    reference, _ = run_both(lambda: kind(wave_interpolation=wave, P_p0=1.5e7), valve_demand(4), points)
    assert reference._steps == 2.0


@pytest.mark.parametrize("kind", KINDS)
def test_a_failing_step_leaves_the_frame_as_it_was_and_both_go_on_alike(kind):
    reference, compiled = run_both(kind, valve_demand(100), step_sequence(40, 1e-4))
    inputs = valve_demand(100)
    n = compiled.u.size // 2
    for absurd in ([0.0, 1e300] * n,            # the integrator fails (its step size underflows)
                   [-1e300, 0.0] * n):          # the published wave overflows (the HPS) or the integrator fails
        for model in (reference, compiled):
            model.u[:] = absurd                 # past the range checks
        with np.errstate(all="ignore"):
            assert not step_both(reference, compiled, compiled.t, 2 * 1e-4)     # a step of another length
        assert_same(reference, compiled, f"after the failed step with inputs {absurd}")
        for k in range(5):
            u = inputs(40 + k, reference)
            reference.set_inputs(u)
            compiled.set_inputs(u)
            assert step_both(reference, compiled, compiled.t, 1e-4)
            assert_same(reference, compiled, f"step {k} after the failed step")


@pytest.mark.parametrize("kind", KINDS)
def test_the_exported_c_entry_takes_the_same_step(kind):
    reference, compiled = run_both(lambda: kind(wave_interpolation=1.0), valve_demand(50), step_sequence(30, 1e-4))
    for k in range(30):
        t = compiled.t
        reference.step(t, 1e-4)
        assert c_step(compiled, t, 1e-4) == frame.STEP_OK
        assert_same(reference, compiled, f"C step {k}")
    assert c_step(compiled, math.nan, 1e-4) == frame.STEP_REFUSED


@pytest.mark.parametrize("kind", [HydraulicPowerSupply, SharedSupply4])
def test_tunable_parameters_changed_between_steps_are_seen_by_both(kind):
    reference, compiled = run_both(lambda: kind(wave_interpolation=1.0), valve_demand(100), step_sequence(300, 1e-4))
    for model in (reference, compiled):
        model.set_parameter("p_cr", 150e5)
        model.set_parameter("n_p", 2000.0)
    assert_same(reference, compiled, "after the parameters changed")
    for k in range(100):
        assert step_both(reference, compiled, compiled.t, 1e-4)
        assert_same(reference, compiled, f"step {k} after the parameters changed")
    assert compiled.y[-1] > 0.0, "the relief did not open at the lowered cracking pressure"
