"""Lumped line chambers (ehsm_physics.lines) and their equivalence with the motor's TLM lines."""

import numpy as np
import pytest
from numba import njit

from ehsm_physics import integrator
from ehsm_physics.fluid import CAVITATION_KNEE, P_ATM
from ehsm_physics.lines import (LINE_PARAMETERS, VAPOUR_BAND, line_impedance, line_pressure_rates,
                                volume_pressure_rate)
from ehsm_physics.motor import C_DOMEGA, C_QIN, N_CORE, P_B, Z, BentAxisMotor, motor_core

B = 1.5e9
V = 5e-6


def test_line_impedance():
    # Zc = B T / V: 1.5e9 * 1e-5 / 5e-6 = 3e9 Pa.s/m3 (physics notes, section 3); exact up to rounding.
    assert line_impedance(B, 1e-5, V) == pytest.approx(3e9, rel=1e-15)
    assert BentAxisMotor().output("A_Zc") == pytest.approx(3e9, rel=1e-15)
    assert {p.name for p in LINE_PARAMETERS} == {"V_A", "V_B"}


def test_rates_are_eqs_30_31_away_from_cavitation():
    dA, dB = line_pressure_rates(B, V, 2 * V, 100e5, 5e5, 2e-4, 1.5e-4, 1.2e-4, 1e-4)
    # (V_A / B) dP_A/dt = Q_A - sum Q_in ; (V_B / B) dP_B/dt = sum Q_dr - Q_B (defect 11); exact arithmetic
    assert dA == pytest.approx(B * (2e-4 - 1.5e-4) / V, rel=1e-15)
    assert dB == pytest.approx(B * (1.2e-4 - 1e-4) / (2 * V), rel=1e-15)
    assert line_pressure_rates(B, V, V, 1e7, 0.0, 1e-4, 1e-4, 3e-5, 3e-5) == (0.0, 0.0)   # balanced: at rest


def test_vapour_barrier_is_continuous_and_one_sided():
    q = -1e-4
    p_vac = -P_ATM
    assert volume_pressure_rate(B, V, p_vac, q) == 0.0                     # emptying stops at vacuum
    assert volume_pressure_rate(B, V, p_vac, -q) > 0.0                     # filling recovers at once
    eps = 1e-9
    edge = p_vac + VAPOUR_BAND                                             # continuous at the band edge
    assert volume_pressure_rate(B, V, edge - eps, q) == pytest.approx(volume_pressure_rate(B, V, edge + eps, q),
                                                                      rel=1e-9)
    assert volume_pressure_rate(B, V, p_vac - 1.0, q) > 0.0                # below vacuum: pushed back
    # above the cavitation knee the plain law holds
    assert volume_pressure_rate(B, V, p_vac + CAVITATION_KNEE + 1.0, q) == pytest.approx(B * q / V, rel=1e-15)


@njit(cache=True)
def _suction_rhs(t, x, u, p, dxdt):
    dxdt[0] = volume_pressure_rate(p[0], p[1], x[0], u[0])


def test_constant_suction_stops_at_vacuum_and_recovers():
    p = np.array([B, V])
    x = np.array([10e5])
    atol, hwork, stats = np.array([10.0]), np.zeros(1), np.zeros(4, dtype=np.int64)
    u = np.array([-1e-4])                       # empties 10 bar in V B^-1 dp / q = 33 us
    t, H = 0.0, 1e-5
    trace = []
    for _ in range(2000):                       # 20 ms of suction
        assert integrator.advance_sdirk2(_suction_rhs, x, t, H, u, p, atol, 1e-6, hwork, stats) == integrator.OK
        t += H
        trace.append(x[0])
    # Tolerance 10 Pa: the integrator may step over the barrier by h (1 - gamma) |dp/dt| and the restoring term
    # (1e9 1/s) cuts that by 1 + h gamma 1e9 (see test_motor's hard transient); vacuum is reached and held.
    assert min(trace) >= -P_ATM - 10.0 and trace[-1] == pytest.approx(-P_ATM, abs=VAPOUR_BAND)
    u[0] = 1e-4
    for _ in range(20):
        integrator.advance_sdirk2(_suction_rhs, x, t, H, u, p, atol, 1e-6, hwork, stats)
        t += H
    assert x[0] > 0.0                           # refilled from vapour at B_eff, then at B


# --- TLM line = lumped volume for slow dynamics --------------------------------------------------------------------
@njit(cache=True)
def _lumped_rhs(t, x, u, p, dxdt):
    """Monolithic motor with lumped line A (state x[Z+2]) fed by flow u[0]; line B at tank; viscous load u[1]."""
    out = np.empty(N_CORE)
    motor_core(x[Z], x[Z + 1], x[0:Z], x[Z + 2], 0.0, u[1] * x[Z + 1], p, dxdt[0:Z], out)
    dxdt[Z] = x[Z + 1]
    dxdt[Z + 1] = out[C_DOMEGA]
    dxdt[Z + 2] = volume_pressure_rate(p[P_B], u[2], x[Z + 2], u[0] - out[C_QIN])   # eq 30 (defect 11)


def test_tlm_lines_match_lumped_lines_in_a_spin_up():
    """10 L/min switched on at rest against a viscous load: the TLM motor (flow source on line A, tank on line B)
    against the same kernels with line A as a lumped volume and line B at tank pressure."""
    Q, b, H = 10.0 / 60000.0, 0.025, 1e-5
    # The Q-sides (flow source at A, tank at B) follow the timing rule of tlm.py: each publishes at the end of its
    # step from the wave it held over that step, so the motor's step k sees what they computed from c(t_(k-1)).
    # The exchange round trip is 2 H and the line stands for V with T_line = H.
    m = BentAxisMotor(T_line=H, line_delay_steps=0.0)
    n = 3000                                    # 30 ms: the first two periods of the hydraulic mode (~60 Hz)
    w_tlm = np.empty(n)
    t = 0.0
    y = m.output_dict()
    published = [Q, y["A_c"] + y["A_Zc"] * Q, -y["B_c"] / y["B_Zc"], 0.0]
    for k in range(n):
        y = m.output_dict()
        m.set_inputs(published + [b * y["omega"]])
        published = [Q, y["A_c"] + y["A_Zc"] * Q, -y["B_c"] / y["B_Zc"], 0.0]
        m.step(t, H)
        t += H
        w_tlm[k] = m.output("omega")
    x = np.zeros(Z + 3)
    u = np.array([Q, b, m.values["V_A"]])
    atol = np.array([1e3] * Z + [1e-6, 1e-4, 1e3])
    hwork, stats = np.zeros(1), np.zeros(4, dtype=np.int64)
    w_lumped = np.empty(n)
    t = 0.0
    for k in range(n):
        assert integrator.advance_sdirk2(_lumped_rhs, x, t, H, u, m.p, atol, 1e-4, hwork, stats) == integrator.OK
        t += H
        w_lumped[k] = x[Z + 1]
    peak = w_lumped.max()
    k_peak = int(np.argmax(w_lumped))
    # The volume decides the lightly damped hydraulic mode (~370 rad/s): compare its first overshoot (height and
    # time) and the level of the last 10 ms. The TLM line differs from the lumped volume by its delay and its
    # parasitic inertance B T^2 / V, a relative frequency shift of order (omega_n T)^2 ~ 1e-5, and by the
    # exchange of its first step (a 2 Zc Q ~ 2.5 bar wave front). Bounds: about twice the measured
    # departure (pytest -s prints it).
    print(f"lines: peak {w_tlm.max() / peak - 1:+.2e}, peak index {int(np.argmax(w_tlm))} vs {k_peak}, level "
          f"{w_tlm[-1000:].mean() / w_lumped[-1000:].mean() - 1:+.2e}")
    assert w_tlm.max() == pytest.approx(peak, rel=3e-4)                                 # measured -1.5e-4
    assert abs(int(np.argmax(w_tlm)) - k_peak) <= 2                                     # measured 1 step
    assert w_tlm[-1000:].mean() == pytest.approx(w_lumped[-1000:].mean(), rel=6e-4)   # measured +2.8e-4
    assert peak > 300


# --- line delay that follows the communication step (tlm.LINE_DELAY_STEPS) ----------------------------------------
def _port_impedances(sub):
    return [sub.output(n) for n in ("A_Zc", "B_Zc", "P_Zc", "P1_Zc", "P2_Zc") if n in sub._out_index]


@pytest.mark.parametrize("name", ["BentAxisMotor", "HPS", "HPS2"])
def test_line_delay_steps_sets_the_impedance_from_each_step(name):
    from ehsm_fmi.catalog import subsystem_class

    cls = subsystem_class(name)
    fixed = cls(T_line=3e-5, line_delay_steps=0.0)
    auto = cls(T_line=3e-5, line_delay_steps=0.5)
    assert _port_impedances(auto) == _port_impedances(fixed)      # T_line holds until the first step
    for k, H in enumerate((1e-4, 2e-4, 5e-5)):
        auto.step(k * 1e-3, H)
        ref = cls(T_line=0.5 * H, line_delay_steps=0.0)
        # Zc = B (H / 2) / V: the capacitance V / B of every line stays that of its volume whatever the step.
        assert _port_impedances(auto) == pytest.approx(_port_impedances(ref), rel=1e-15)
        assert _port_impedances(auto) != _port_impedances(fixed)
    state = auto.get_state()
    other = cls(T_line=3e-5, line_delay_steps=0.5)
    other.set_state(state)                                          # a restored state restores the impedances
    assert _port_impedances(other) == _port_impedances(auto)
    auto.set_parameter("B", auto.values["B"])                       # a parameter change keeps them too
    assert _port_impedances(auto) == _port_impedances(other)


def test_fixed_t_line_ignores_the_step():
    from ehsm_physics.motor import BentAxisMotor

    m = BentAxisMotor(T_line=1e-5, line_delay_steps=0.0)
    z0 = _port_impedances(m)
    m.step(0.0, 4e-4)
    assert _port_impedances(m) == z0
