"""The motor's structured Jacobian (ehsm_physics.motor.motor_tlm_jacobian) against a central difference of its rhs,
at many states: chambers at supply pressure, at tank, cavitating (the clamp, the vapour band, below vacuum), kidneys
closing and opening (the port plate's ramps and dead centres), both TLM nodes and plain pressure ports."""
import math

import numpy as np
import pytest

from ehsm_physics.fluid import P_ATM
from ehsm_physics.lines import VAPOUR_BAND
from ehsm_physics.motor import (N_STATES, P_RAMP, PITCH, S_OMEGA, S_THETA, S_VA, S_VB, Z, BentAxisMotor,
                                motor_tlm_jacobian, motor_tlm_rhs)

KINKS = (-P_ATM, -P_ATM + VAPOUR_BAND, -P_ATM + 0.5e5)
"""Chamber pressures where the rhs is not differentiable (vacuum, vapour band, cavitation knee)."""


def central(x, u, p, h):
    """Central difference of motor_tlm_rhs, column j with step h[j]."""
    n = x.shape[0]
    jac = np.empty((n, n))
    fp, fm = np.empty(n), np.empty(n)
    for j in range(n):
        xp, xm = x.copy(), x.copy()
        xp[j] += h[j]
        xm[j] -= h[j]
        motor_tlm_rhs(0.0, xp, u, p, fp)
        motor_tlm_rhs(0.0, xm, u, p, fm)
        jac[:, j] = (fp - fm) / (xp[j] - xm[j])
    return jac


def states(rng, n):
    """Random states and inputs covering the regimes; the pressures kept clear of the law's kinks by more than the
    difference step (there the derivative is one-sided by design)."""
    ramp = BentAxisMotor().p[P_RAMP]
    for k in range(n):
        regime = k % 4
        x = np.zeros(N_STATES)
        if regime == 0:          # working pressures
            x[:Z] = rng.uniform(0.0, 250e5, Z)
        elif regime == 1:        # some chambers cavitating, in the vapour band or below vacuum
            x[:Z] = rng.choice([rng.uniform(-P_ATM + 1.0, -P_ATM + VAPOUR_BAND - 1.0),
                                rng.uniform(-P_ATM + VAPOUR_BAND + 1.0, -P_ATM + 0.5e5 - 10.0),
                                rng.uniform(-P_ATM - 50.0, -P_ATM - 1.0), rng.uniform(0.0, 200e5)], Z)
        elif regime == 2:        # low pressures near tank, laminar orifices
            x[:Z] = rng.uniform(-2e3, 5e4, Z)
        else:
            x[:Z] = rng.uniform(-P_ATM + 1.0, 300e5, Z)
        # the angle: a piston on a ramp, at a ramp's end, or near a dead centre (kidney switching)
        where = rng.choice([0.5 * ramp, ramp + 1e-3, math.pi - 0.3 * ramp, math.pi + 1e-3, rng.uniform(0, PITCH)])
        x[S_THETA] = where + rng.integers(0, 50) * 2 * math.pi + 1e-4 * rng.standard_normal()
        x[S_OMEGA] = rng.uniform(-400.0, 400.0)
        x[S_VA], x[S_VB] = rng.uniform(-1e-7, 1e-7, 2)
        p_a, p_b = rng.uniform(-P_ATM + 200.0, 250e5, 2)
        u = np.array([rng.uniform(-5e-4, 5e-4), p_a, rng.uniform(-5e-4, 5e-4), p_b, rng.uniform(-20.0, 20.0)])
        yield regime, x, u


@pytest.mark.parametrize("T_line", [1e-4, 0.0])
def test_structured_jacobian_matches_central_difference(T_line):
    rng = np.random.default_rng(18)
    m = BentAxisMotor(T_line=T_line)
    p = m.p
    n = N_STATES
    checked = 0
    for regime, x, u in states(rng, 160):
        h = np.empty(n)
        h[:Z] = 1e-6 * np.maximum(np.abs(x[:Z]), 1e3)
        h[S_THETA], h[S_OMEGA], h[S_VA], h[S_VB] = 1e-7, 1e-5, 1e-12, 1e-12
        if any(abs(x[i] - k) < 3 * h[i] for i in range(Z) for k in KINKS):
            continue
        f0 = np.empty(n)
        motor_tlm_rhs(0.0, x, u, p, f0)
        jac = np.empty((n, n))
        motor_tlm_jacobian(0.0, x, u, p, f0, m.atol, jac, np.empty(n), np.empty(n))
        ref = central(x, u, p, h)
        # per column: entries within 1e-4 of the entry, or of 1e-6 of the column's largest entry
        scale = np.max(np.abs(ref), axis=0)
        bad = np.abs(jac - ref) > 1e-4 * np.abs(ref) + 1e-6 * scale + 1e-300
        # the angle column is a forward difference in the Jacobian too: first order in its step
        bad[:, S_THETA] = np.abs(jac[:, S_THETA] - ref[:, S_THETA]) > 1e-3 * np.abs(ref[:, S_THETA]) + \
            1e-4 * scale[S_THETA] + 1e-300
        assert not bad.any(), (f"regime {regime}, x = {x.tolist()}, u = {u.tolist()}: entries (row, column) "
                               f"{np.argwhere(bad)[:6].tolist()} analytical {jac[bad][:6]} central {ref[bad][:6]}")
        checked += 1
    assert checked >= 120

