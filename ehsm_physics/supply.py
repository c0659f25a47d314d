"""Hydraulic power supply (HPS): gear pump, pilot-operated relief valve and outlet volume; C-type at port P.

Paper section 2.1 (the equations are those of its reference [14], not printed): a fixed-displacement gear pump
feeds the outlet volume, a pilot-operated relief valve spills the excess to tank. The outlet volume V_hps IS the
transmission line of port P (tlm.py): Zc = B T_line / V_hps. The internal end of the line is the pump/relief
node, which holds no volume of its own, so its pressure is algebraic given the incoming wave and the relief
opening:

    p2 = c2 + Zc (Q_pump(p2) - Q_relief(p2, y)),     c2 = P_p + Zc P_q held over the step

solved by a safeguarded Newton iteration inside the compiled right-hand side (the left side rises and the right
side falls in p2, so the root is unique). The one state is the relief main-stage opening y.

Equations
---------
Pump:      Q_pump = D_p n_p / 60 - G_leak max(p, 0)                     (leakage: volumetric efficiency)
Relief:    static characteristic Q_rv = K_rv (p - p_cr) for p > p_cr (physics notes, section 1), reached through
           a first-order main-stage lag on the opening, expressed as the pressure override it passes:
               tau_rv dy/dt = max(p - p_cr, 0) - y
           and the flow through that opening is a turbulent orifice to tank (fluid.py regularised law),
               Q_rv = K_y sgn(p) sqrt(|p|),   K_y = K_rv y / sqrt(p_cr + y),
           so that at steady state (y = p - p_cr) Q_rv = K_rv (p - p_cr) exactly, while the flow follows the
           node pressure instantly as a real opening does, and vanishes with the tank pressure. The opening
           has no declared geometry: its laminar transition is that of the round hole of its area,
           D_h = sqrt(4 A / pi), A = K_y / (Cd sqrt(2 / rho)).
Calibration (physics notes, section 1 and defect 12): K_rv and p_cr are derived from the paper's figure 2,
91.4 bar at A_th = 0 and 90.5 bar at A_th = 1e-6 m2 through a Cd = 0.61 throttle to tank:
    K_rv = Q_th(90.5 bar) / (91.4 bar - 90.5 bar),   p_cr = 91.4 bar - Q_pump / K_rv.

Relief lag time constant tau_rv = 0.3 ms (chosen): a main-stage corner near 500 Hz. With the outlet volume the
relief closes a second-order loop tau s^2 + s + B K_rv / V = 0, damping ratio 1 / (2 sqrt(B K_rv tau / V));
0.3 ms gives about 0.75 for the default V_hps and K_rv, i.e. a pressure rise with a few per cent overshoot of the
relief override at most, in the spirit of the paper's figure 2.

Below tank pressure: the node can fall below 0 only if the Q-type side draws more than the pump delivers; the
pump leakage then stops (max(p, 0)) and the open relief passes reverse flow from tank, as a real opening would.
No cavitation model is added: the HPS is a supply, not a load.

Transmission-line delay: the line represents the capacitance V_hps when T_line is half the exchange round trip:
T_line = H under a Jacobi master, H / 2 under Gauss-Seidel (tlm.py). See tests/physics/test_supply.py.

Packed parameters (``p`` array, indices below, also the layout :func:`hps_flows` reads):
    0 B, 1 rho, 2 nu, 3 Cd, 4 Re_cr, 5 Q_disp = D_p n_p / 60 (m3/s), 6 G_leak (m3/(s.Pa)), 7 K_rv (m3/(s.Pa)),
    8 p_cr (Pa), 9 tau_rv (s), 10 Zc (Pa.s/m3), 11 V_hps (m3), 12 T_line (s), 13 line_delay_steps,
    14 wave_interpolation, 15 P_p0 (Pa) (the last three for the compiled step, :func:`hps_frame_step`).
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np
from numba import njit

from . import frame, integrator
from .component import Subsystem, Variable
from .fluid import fluid_params, orifice_flow, orifice_flow_dp, round_hydraulic_diameter, transition_pressure_dh
from .params import ParameterSet, nonnegative, positive
from .tlm import (E_H_LAST, E_H_LINE, E_STEPS, E_U_LAST, LINE_DELAY_STEPS, WAVE_CONSTRAINTS, WAVE_INTERPOLATION,
                  LinesFollowingTheStep, Port, compiled_line_delay, compiled_line_step, compiled_rest_inputs,
                  compiled_uses_rest_inputs, compiled_wave_reference, line_delay, line_impedance, rest_pressure,
                  wave_reference_time)

# --- packed-parameter layout ------------------------------------------------------------------------------------
I_B, I_RHO, I_NU, I_CD, I_RECR = 0, 1, 2, 3, 4
I_QDISP, I_GLEAK, I_KRV, I_PCR, I_TAU, I_ZC, I_V, I_TLINE = 5, 6, 7, 8, 9, 10, 11, 12
I_KDELAY, I_WAVE, I_REST = 13, 14, 15
N_PACKED = 16


def relief_calibration(q_pump: float, p_closed: float, p_open: float, q_open: float) -> tuple[float, float]:
    """(K_rv, p_cr) of a linear relief characteristic that gives p_closed with no draw and p_open with q_open drawn.

    At steady state q_pump - q_draw = K_rv (p - p_cr) at both operating points.
    """
    k_rv = q_open / (p_closed - p_open)
    return k_rv, p_closed - q_pump / k_rv


# Paper figure 2 calibration (physics notes, section 1; defect 12: Cd = 0.61, not the 1.15 the "10 L/min" implies).
D_P_PAPER, _N_P = 5.33e-6, 2900.0
_D_P = D_P_PAPER
_P_CLOSED, _P_OPEN, _A_OPEN, _CD_TH, _RHO = 91.4e5, 90.5e5, 1e-6, 0.61, 867.0
_Q_OPEN = _CD_TH * _A_OPEN * math.sqrt(2.0 * _P_OPEN / _RHO)
K_RV_CAL, P_CR_CAL = relief_calibration(_D_P * _N_P / 60.0, _P_CLOSED, _P_OPEN, _Q_OPEN)
"""The relief of the paper's figure 2 (scenarios/fig02_hps.toml sets it with the paper's pump)."""

D_P_WORKING, P_CR_WORKING = 1.5e-5, 195e5
"""The working system's pump and relief (the defaults): the paper's 5.33 cm3/rev pump cannot feed the servo valve at
200 bar (physics notes section 1), so the EHSM runs use a 15 cm3/rev pump with the relief cracking at 195 bar."""

HPS_PARAMETERS = ParameterSet("HPS", fluid_params((
    positive("D_p", D_P_WORKING, "m3/rev", "pump displacement", "chosen", hi=1e-2,
             note="the working system's 15 cm3/rev; the paper's garbled '533/rev' read as 5.33 cm3/rev cannot feed "
                  "the valve at 200 bar (fig02_hps.toml sets it)"),
    positive("n_p", _N_P, "rev/min", "pump shaft speed", "chosen", tunable=True, hi=1e5,
             note="2-pole motor; 15.5 L/min"),
    nonnegative("G_leak", 0.0, "m3/(s.Pa)", "pump internal leakage conductance (volumetric efficiency)", "chosen",
                hi=1e-6, note="0 reproduces the paper's figure-2 calibration"),
    positive("K_rv", K_RV_CAL, "m3/(s.Pa)", "relief valve static gain, Q_rv = K_rv (p - p_cr)", "derived",
             hi=1e-3, note="91.4 bar at A_th = 0, 90.5 bar at A_th = 1e-6 m2, Cd 0.61"),
    nonnegative("p_cr", P_CR_WORKING, "Pa", "relief valve cracking pressure", "chosen", tunable=True, hi=1e9,
                note="about 200 bar at the valve; the paper's figure-2 calibration is 88.77 bar (fig02_hps.toml)"),
    positive("tau_rv", 0.3e-3, "s", "relief main-stage opening time constant", "chosen", hi=10.0,
             note="damping ratio about 0.75 of the pressure/relief mode with the default V_hps"),
    positive("V_hps", 1e-3, "m3", "pump outlet and hose volume (carried by the TLM line of port P)", "chosen",
             hi=10.0),
    positive("T_line", 1e-5, "s", "fixed delay of the TLM line that carries V_hps: before the first step, and always "
             "when line_delay_steps = 0 (then H under Jacobi, H/2 under Gauss-Seidel)",
             "chosen", hi=1.0),
    LINE_DELAY_STEPS,
    WAVE_INTERPOLATION,
    rest_pressure("P_p0", "P"),
)))


# --- equations ---------------------------------------------------------------------------------------------------
@njit(cache=True)
def pump_flow(p, prm):
    """Gear pump delivery (m3/s) at outlet pressure p: displacement flow less leakage."""
    return prm[I_QDISP] - prm[I_GLEAK] * (p if p > 0.0 else 0.0)


@njit(cache=True)
def relief_coefficient(y, prm):
    """Orifice coefficient K_y (m3/(s.Pa^0.5)) of the relief main stage at opening y (Pa of override)."""
    if y <= 0.0:
        return 0.0
    return prm[I_KRV] * y / math.sqrt(prm[I_PCR] + y)


@njit(cache=True)
def relief_flow_and_slope(p, y, prm):
    """Relief flow to tank (m3/s) and its derivative with respect to p, at node pressure p and opening y."""
    K = relief_coefficient(y, prm)
    if K <= 0.0:
        return 0.0, 0.0
    cd, rho = prm[I_CD], prm[I_RHO]
    area = K / (cd * math.sqrt(2.0 / rho))
    dp_t = transition_pressure_dh(cd, round_hydraulic_diameter(area), rho, prm[I_NU], prm[I_RECR])
    return orifice_flow(K, p, dp_t), orifice_flow_dp(K, p, dp_t)


@njit(cache=True)
def relief_lag_rate(p, y, prm):
    """dy/dt of the relief main stage: first-order lag of the opening towards max(p - p_cr, 0)."""
    target = p - prm[I_PCR]
    if target < 0.0:
        target = 0.0
    return (target - y) / prm[I_TAU]


@njit(cache=True)
def hps_flows(p, y, prm, out):
    """Monolithic-model kernel: out[0] = Q_pump, out[1] = Q_relief (m3/s), out[2] = dy/dt (Pa/s).

    ``p`` is the supply-node pressure (Pa), ``y`` the relief state (Pa), ``prm`` the packed parameters of
    :class:`HydraulicPowerSupply`. A lumped model then integrates (V_hps / B) dp/dt = Q_pump - Q_relief - Q_load.
    """
    out[0] = pump_flow(p, prm)
    out[1] = relief_flow_and_slope(p, y, prm)[0]
    out[2] = relief_lag_rate(p, y, prm)


@njit(cache=True)
def node_pressure(c2, y, prm):
    """Internal-node pressure p2 solving p2 = c2 + Zc (Q_pump(p2) - Q_relief(p2, y)).

    g(p) = p - c2 - Zc F(p) rises with slope >= 1 (F falls in p), and the root lies between c2 and
    c2 + Zc F(c2); safeguarded Newton to round-off.
    """
    Zc = prm[I_ZC]
    f0 = pump_flow(c2, prm) - relief_flow_and_slope(c2, y, prm)[0]
    if Zc <= 0.0 or f0 == 0.0:
        return c2
    b = c2 + Zc * f0
    lo = c2 if c2 < b else b
    hi = b if c2 < b else c2
    p = b
    for _ in range(80):
        q_rv, dq_rv = relief_flow_and_slope(p, y, prm)
        g = p - c2 - Zc * (pump_flow(p, prm) - q_rv)
        if g > 0.0:
            hi = p
        elif g < 0.0:
            lo = p
        else:
            return p
        leak_slope = prm[I_GLEAK] if p > 0.0 else 0.0
        p_new = p - g / (1.0 + Zc * (leak_slope + dq_rv))
        if not (lo < p_new < hi):
            p_new = 0.5 * (lo + hi)
        if abs(p_new - p) <= 4e-16 * abs(p) + 1e-12 or p_new == lo or p_new == hi:
            return p_new
        p = p_new
    return p


@njit(cache=True)
def hps_rhs(t, x, u, p, dxdt):
    """State x = [y]; inputs u = [P_q, P_p]: relief lag driven by the internal-node pressure."""
    c2 = u[1] + p[I_ZC] * u[0]
    p2 = node_pressure(c2, x[0], p)
    dxdt[0] = relief_lag_rate(p2, x[0], p)



hps_advance = integrator.sdirk2_stepper(hps_rhs)
"""SDIRK2 specialised on :func:`hps_rhs` (the subsystem's ``kernel``), cached like every kernel."""


@njit(cache=True)
def hps_wave_rhs(t, x, u, p, dxdt):
    """The relief lag with the linear wave (``wave_interpolation = 1``, every supply): u = [c2, dc2/dt, t_ref],
    the wave reaching the pump node c2(t) = c2 + (t - t_ref) dc2/dt (Pa; for n branches the mean of theirs), c2
    that of the held inputs."""
    p2 = node_pressure(u[0] + (t - u[2]) * u[1], x[0], p)
    dxdt[0] = relief_lag_rate(p2, x[0], p)


hps_wave_advance = integrator.sdirk2_stepper(hps_wave_rhs)
"""SDIRK2 specialised on :func:`hps_wave_rhs`."""


@njit(cache=True)
def hps_port(u, x, p, y):
    """Outputs [P_c, P_Zc, p, Q_pump, Q_relief] from the held inputs and the state."""
    Zc = p[I_ZC]
    c2 = u[1] + Zc * u[0]
    p2 = node_pressure(c2, x[0], p)
    q_pump = pump_flow(p2, p)
    q_rv = relief_flow_and_slope(p2, x[0], p)[0]
    y[0] = p2 + Zc * (q_pump - q_rv)
    y[1] = Zc
    y[2] = p2
    y[3] = q_pump
    y[4] = q_rv


# --- one supply for several valves ---------------------------------------------------------------------------------
@njit(cache=True)
def shared_incoming_wave(u, Zc_port):
    """Mean of the waves c2_k = P_k_p + Zc_port P_k_q arriving at the pump node from the n = len(u) / 2 lines."""
    n = u.shape[0] // 2
    s = 0.0
    for k in range(n):
        s += u[2 * k + 1] + Zc_port * u[2 * k]
    return s / n


@njit(cache=True)
def shared_hps_rhs(t, x, u, p, dxdt):
    """State x = [y]; inputs u = [P1_q, P1_p, ..., Pn_q, Pn_p]: relief lag at the common node pressure."""
    n = u.shape[0] // 2
    c2 = shared_incoming_wave(u, n * p[I_ZC])
    dxdt[0] = relief_lag_rate(node_pressure(c2, x[0], p), x[0], p)


shared_hps_advance = integrator.sdirk2_stepper(shared_hps_rhs)
"""SDIRK2 specialised on :func:`shared_hps_rhs` (the subsystem's ``kernel``), cached like every kernel."""


@njit(cache=True)
def shared_hps_ports(u, x, p, y):
    """Outputs [P1_c, P1_Zc, ..., Pn_c, Pn_Zc, p, Q_pump, Q_relief] from the held inputs and the state."""
    n = u.shape[0] // 2
    Zc_port = n * p[I_ZC]
    p2 = node_pressure(shared_incoming_wave(u, Zc_port), x[0], p)
    for k in range(n):
        y[2 * k] = 2.0 * p2 - (u[2 * k + 1] + Zc_port * u[2 * k])
        y[2 * k + 1] = Zc_port
    y[2 * n] = p2
    y[2 * n + 1] = pump_flow(p2, p)
    y[2 * n + 2] = relief_flow_and_slope(p2, x[0], p)[0]


RTOL = 1e-6
"""The supply's relative tolerance (:attr:`HydraulicPowerSupply.rtol`, the default of every subsystem)."""


# --- the compiled step on the frame (ehsm_physics.frame) -----------------------------------------------------------
@njit(cache=True)
def _node_wave(u, p, shared):
    """``HydraulicPowerSupply._node_wave`` (``shared``: ``SharedSupply._node_wave``, n = len(u) / 2 branches): the
    wave reaching the pump node for the port inputs u."""
    if shared:
        return shared_incoming_wave(u, (u.shape[0] // 2) * p[I_ZC])
    return u[1] + p[I_ZC] * u[0]


@njit(cache=True)
def _frame_ode_inputs(t, H, u, u_prev, have_prev, p, shared, out):
    """``_ode_inputs`` on the frame: ``u`` the host's inputs, ``u_prev`` those of the previous point
    (``have_prev`` False: the first step, the rest wave held)."""
    if not have_prev:
        rest = np.empty(u.shape[0])
        compiled_rest_inputs(u, u.shape[0] // 2, p[I_REST], rest)
        out[0], out[1], out[2] = _node_wave(rest, p, shared), 0.0, t + H
        return
    linear, t_ref, _ = compiled_wave_reference(p[I_KDELAY], p[I_TLINE], t, H)
    c2 = _node_wave(u, p, shared)
    out[0] = c2
    out[1] = (c2 - _node_wave(u_prev, p, shared)) / H if linear else 0.0
    out[2] = t_ref


@njit(cache=True)
def _supply_frame_step(t, H, f, i, shared):
    """``HydraulicPowerSupply.step`` (``shared``: ``SharedSupply.step``, n_ports = len(u) / 2) on its frame
    (tlm.StartsAtRest, LinesFollowingTheStep, ``_advance`` with its kernel, the outputs and their finite check), bit
    for bit; on failure the frame restored and the impedance that of the restored last full step, as
    ``set_extra_state`` leaves it."""
    if not frame.legal_step(t, H):
        return frame.STEP_REFUSED
    hwork, u, y, x, p, atol, extra, _, work, stats, iwork = frame.views(f, i)
    frame.save(f, i)
    nu = u.shape[0]
    u_last = extra[E_U_LAST:E_U_LAST + nu]
    ode = extra[E_U_LAST + nu:E_U_LAST + nu + 3]
    extra[E_STEPS] = min(extra[E_STEPS] + 1.0, 2.0)
    held = np.empty(nu)                     # StartsAtRest.step_inputs
    if compiled_uses_rest_inputs(extra[E_STEPS], p[I_TLINE]):
        compiled_rest_inputs(u, nu // 2, p[I_REST], held)
    else:
        held[:] = u
    code = integrator.OK
    if H > 0.0:
        h_lines, extra[E_H_LINE] = compiled_line_step(H, extra[E_H_LINE])
        p[I_ZC] = p[I_B] * compiled_line_delay(p[I_KDELAY], p[I_TLINE], h_lines) / p[I_V]
        if p[I_WAVE] == 1.0:                # LinesFollowingTheStep._wave_inputs
            _frame_ode_inputs(t, H, u, u_last, extra[E_H_LAST] > 0.0, p, shared, ode)
            u_last[:] = held
            extra[E_H_LAST] = H
            code = hps_wave_advance(x, t, H, ode, p, atol, RTOL, hwork, stats, work, iwork)
        else:
            extra[E_H_LAST] = H
            if shared:
                code = shared_hps_advance(x, t, H, held, p, atol, RTOL, hwork, stats, work, iwork)
            else:
                code = hps_advance(x, t, H, held, p, atol, RTOL, hwork, stats, work, iwork)
    if code == integrator.OK:
        f[0] = t + H
        if shared:
            shared_hps_ports(held, x, p, y)
        else:
            hps_port(held, x, p, y)
        if frame.first_nonfinite(y) < 0:
            i[frame.H_DIRTY] = 0
            return frame.STEP_OK
    frame.restore(f, i)
    p[I_ZC] = p[I_B] * compiled_line_delay(p[I_KDELAY], p[I_TLINE], extra[E_H_LINE]) / p[I_V]
    return frame.STEP_FAILED


@njit(cache=True)
def hps_frame_step(t, H, f, i):
    return _supply_frame_step(t, H, f, i, False)


@njit(cache=True)
def shared_supply_frame_step(t, H, f, i):
    return _supply_frame_step(t, H, f, i, True)


# --- the subsystems ------------------------------------------------------------------------------------------------
class HydraulicPowerSupply(LinesFollowingTheStep, Subsystem):
    """Gear pump + pilot-operated relief valve + outlet volume, C-type at port P (see the module docstring)."""

    name = "HPS"
    parameters = HPS_PARAMETERS
    inputs = (
        Variable("P_q", "m3/s", "flow from the Q-type side into the supply node"),
        Variable("P_p", "Pa", "port pressure the Q-type side used"),
    )
    outputs = (
        Variable("P_c", "Pa", "TLM wave variable published at port P"),
        Variable("P_Zc", "Pa.s/m3", "TLM characteristic impedance of port P, B T_line / V_hps"),
        Variable("p", "Pa", "pump/relief node pressure"),
        Variable("Q_pump", "m3/s", "pump delivery"),
        Variable("Q_relief", "m3/s", "relief valve flow to tank"),
    )
    states = (
        Variable("y_rv", "Pa", "relief main-stage opening, as the pressure override it passes at steady state",
                 start=0.0, lo=0.0, atol=1.0),
    )
    ports = (Port("P", "C", "supply line (V_hps) from the pump/relief node", rest="P_p0"),)
    constraints = WAVE_CONSTRAINTS
    rhs = staticmethod(hps_rhs)
    kernel = staticmethod(hps_advance)
    frame_step = staticmethod(hps_frame_step)
    rtol = RTOL
    n_ode = 3

    def pack(self, values: Mapping[str, float]) -> np.ndarray:
        prm = np.zeros(N_PACKED)
        prm[I_B], prm[I_RHO], prm[I_NU] = values["B"], values["rho"], values["nu"]
        prm[I_CD], prm[I_RECR] = values["Cd"], values["Re_cr"]
        prm[I_QDISP] = values["D_p"] * values["n_p"] / 60.0
        prm[I_GLEAK], prm[I_KRV], prm[I_PCR] = values["G_leak"], values["K_rv"], values["p_cr"]
        prm[I_TAU] = values["tau_rv"]
        prm[I_ZC] = line_impedance(values["B"], values["T_line"], values["V_hps"])
        prm[I_V], prm[I_TLINE] = values["V_hps"], values["T_line"]
        prm[I_KDELAY], prm[I_WAVE], prm[I_REST] = values["line_delay_steps"], values["wave_interpolation"], \
            values["P_p0"]
        return prm

    def compute_outputs(self) -> None:
        hps_port(self.step_inputs(), self.x, self.p, self.y)     # until the second step the line at rest

    def _set_line_delay(self, H: float) -> None:
        """Impedance of the line that carries V_hps for a step of H (tlm.line_delay)."""
        self.p[I_ZC] = line_impedance(self.values["B"], line_delay(self.values, H), self.values["V_hps"])

    def _node_wave(self, u) -> float:
        """The wave c2 reaching the pump node for port inputs u (Pa)."""
        return float(u[1] + self.p[I_ZC] * u[0])

    def _ode_inputs(self, t: float, H: float, u_prev, out) -> None:
        c2 = self._node_wave(self.u)
        ref = wave_reference_time(self.values, t, H)
        if u_prev is None:                      # the first step: the rest wave held
            out[0], out[1], out[2] = self._node_wave(self.rest_inputs()), 0.0, t + H
            return
        out[0] = c2
        out[1] = (c2 - self._node_wave(u_prev)) / H if ref is not None else 0.0
        out[2] = ref[0] if ref is not None else t + H

    def _advance(self, t: float, H: float) -> None:
        if H > 0.0:
            self._set_line_delay(self._line_step(H))
            if self.interpolating:
                ode = self._wave_inputs(t, H)
                self._h_last = H
                self._integrate(t, H, ode, hps_wave_rhs, hps_wave_advance)
                return
            self._h_last = H
        super()._advance(t, H)


class SharedSupply(HydraulicPowerSupply):
    """The HPS feeding ``n_ports`` valves: the pump node branches into n TLM lines, C-type at ports P1..Pn.

    The outlet volume V_hps is shared equally: each branch carries V_hps / n, so its impedance is n B T_line / V_hps
    and the branches in parallel present the single-port impedance B T_line / V_hps to the node. With equal branch
    impedances the node sees the mean of the incoming waves, so the node equation of the single-port HPS holds with
    c2 = mean_k(P_k_p + Zc_k P_k_q); each branch then sends back c_k = 2 p2 - c2_k (the TLM node scattering
    relation, which for n = 1 is the single-port HPS's c = p2 + Zc (Q_pump - Q_relief)). Same parameters, same
    relief state, same equations as :class:`HydraulicPowerSupply`; a subclass fixes ``n_ports``.
    """

    n_ports: int = 0
    rhs = staticmethod(shared_hps_rhs)
    kernel = staticmethod(shared_hps_advance)
    frame_step = staticmethod(shared_supply_frame_step)

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        n = cls.n_ports
        if n < 1:
            raise TypeError(f"{cls.__name__}: n_ports must be at least 1")
        ports = range(1, n + 1)
        cls.inputs = tuple(v for k in ports for v in (
            Variable(f"P{k}_q", "m3/s", f"flow from the Q-type side into port P{k}"),
            Variable(f"P{k}_p", "Pa", f"port pressure the Q-type side used at port P{k}")))
        cls.outputs = tuple(v for k in ports for v in (
            Variable(f"P{k}_c", "Pa", f"TLM wave variable published at port P{k}"),
            Variable(f"P{k}_Zc", "Pa.s/m3", f"TLM characteristic impedance of port P{k}, n B T_line / V_hps"),
        )) + HydraulicPowerSupply.outputs[2:]
        cls.ports = tuple(Port(f"P{k}", "C", f"supply branch {k} (V_hps / {n}) from the pump/relief node",
                               rest="P_p0") for k in ports)

    def compute_outputs(self) -> None:
        shared_hps_ports(self.step_inputs(), self.x, self.p, self.y)

    def _node_wave(self, u) -> float:
        return float(shared_incoming_wave(u, self.n_ports * self.p[I_ZC]))


class SharedSupply2(SharedSupply):
    """The HPS feeding two servo valves (one launcher's two planes), C-type at ports P1 and P2."""

    name = "HPS2"
    n_ports = 2


class SharedSupply4(SharedSupply):
    """The HPS feeding four servo valves, C-type at ports P1 to P4."""

    name = "HPS4"
    n_ports = 4
