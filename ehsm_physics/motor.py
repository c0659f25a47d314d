"""Nine-piston bent-axis hydraulic motor, C-type at its ports A and B (paper eqs 19-29; physics notes defects 8-10).

Equations (i = 1..z, z = 9):

- piston angle (defect 10): theta_i = theta_m + 2 pi (i - 1) / z; the cylinder block turns with the shaft;
- stroke, eq 26 corrected (defect 9): X_i = (d_7 / 2)(1 - cos theta_i) sin(alpha), 0 <= X_i <= d_7 sin(alpha);
  chamber volume V_i = V_ci + A_S X_i (eqs 24-25: A_S = pi d_p^2 / 4, V_ci = A_S L_C), so
  dV_i/dtheta = A_S (d_7 / 2) sin(alpha) sin(theta_i): the chambers grow over 0 < theta_i < pi;
- kidney ports: the A-kidney serves 0 < theta_i < pi (growing chambers, so flow into A turns the shaft forward),
  the B-kidney pi < theta_i < 2 pi; full area A_port with linear ramps of theta_ramp at both ends of each kidney;
  areas are never negative, and at theta_i = 0 and pi a chamber is connected to neither;
- port flows, eqs 19-20 in the form of defect 8 (reversible, regularised orifice of :mod:`ehsm_physics.fluid`,
  pressures cavitation-clamped): Q_in,i = f(A_A,i, p_A - P_ci), Q_dr,i = f(A_B,i, P_ci - p_B);
- leakage to the case (tank, 0 Pa): P_ci / R_i;
- chamber continuity, eq 23: ((V_ci + A_S X_i) / B_eff) dP_ci/dt = Q_in,i - Q_dr,i - A_S dX_i/dt - P_ci / R_i,
  with the cavitation bulk modulus and vapour barrier of :func:`ehsm_physics.lines.volume_pressure_rate`;
- torque, eqs 27-28: T_m = sum_i (d_7 / 2) P_ci A_S sin(alpha) sin(theta_i) = sum_i P_ci dV_i/dtheta
  (virtual work: the shaft power T_m omega equals the power sum_i P_ci dV_i/dt the oil delivers);
- shaft, eq 29 (defect 10): J_m domega/dt = T_m - f_m omega - T_load.

Ports (:mod:`ehsm_physics.tlm`): the line volumes V_A, V_B are the TLM lines, Zc = B T_line / V. Over a step the
internal node pressure p_A2 solves p_A2 = c_A2 + Zc q_A2 with c_A2 = A_p + Zc A_q held and q_A2 = -sum_i Q_in,i:
a scalar monotone equation, solved inside the right-hand side (:func:`node_pressure`). B likewise with
q_B2 = +sum_i Q_dr,i. At the end of the step the motor publishes A_c = p_A2 + Zc q_A2 and A_Zc (and B), with q_A2
the mean over the step (two accumulator states integrate the port flows): the chambers settle on the new c within
a microsecond, and the end-of-step flow would miss the volume they took, which the line must account for. With
T_line = 0 the ports are plain pressure inputs (p_A2 = A_p). Outputs depend on the state and the inputs held
over the step just taken, never on inputs set afterwards: no direct feedthrough.

Kernels for reuse (the monolithic reference keeps lumped line pressures as states, see :mod:`ehsm_physics.lines`):
:func:`motor_core` gives chamber derivatives, summed port flows, torque and shaft acceleration for given line
pressures. Packed parameter layout: the ``P_*`` constants; state layout ``S_*``; input ``U_*``; output ``Y_*``;
``motor_core`` results ``C_*``.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np
from numba import njit

from . import frame, integrator
from .component import Subsystem, Variable
from .fluid import P_ATM, P_VAPOUR_GAUGE, cavitation_clamp, fluid_params, transition_pressure_dh
from .lines import LINE_PARAMETERS, line_impedance, volume_pressure_rate, volume_pressure_rate_partials
from .params import Param, ParameterSet, nonnegative, positive
from .tlm import (E_H_LAST, E_H_LINE, E_STEPS, E_U_LAST, LINE_DELAY_STEPS, WAVE_CONSTRAINTS, WAVE_INTERPOLATION,
                  LinesFollowingTheStep, Port, compiled_line_delay, compiled_line_step, compiled_rest_inputs,
                  compiled_uses_rest_inputs, compiled_wave_reference, line_delay, wave_reference_time)

__all__ = ["BentAxisMotor", "MOTOR_PARAMETERS", "motor_core", "motor_tlm_rhs", "motor_tlm_jacobian",
           "motor_tlm_outputs", "node_pressure", "kidney_areas", "piston_stroke", "displacement", "Z"]

Z = 9
"""Number of pistons (paper); fixes the number of chamber states."""
PITCH = 2.0 * math.pi / Z
TWO_PI = 2.0 * math.pi

# --- packed parameter layout (BentAxisMotor.pack) ----------------------------------------------------------------
P_B = 0        # bulk modulus, Pa
P_RHO = 1      # density, kg/m3
P_NU = 2       # kinematic viscosity, m2/s
P_CD = 3       # discharge coefficient
P_RECR = 4     # critical Reynolds number of the orifice law
P_AS = 5       # piston area A_S, m2 (eq 24)
P_VC = 6       # dead volume per chamber V_ci = A_S L_C, m3 (eq 25)
P_XR = 7       # stroke half-amplitude r = (d_7 / 2) sin(alpha), m (eq 26, defect 9)
P_RI = 8       # leakage resistance per chamber, Pa.s/m3
P_APORT = 9    # full kidney area, m2
P_RAMP = 10    # kidney ramp angle, rad
P_J = 11       # shaft + load inertia, kg.m2
P_F = 12       # viscous friction, N.m.s/rad
P_ZCA = 13     # line A impedance B T_line / V_A, Pa.s/m3
P_ZCB = 14     # line B impedance B T_line / V_B, Pa.s/m3
P_DM = 15      # displacement D_m = z A_S d_7 sin(alpha), m3/rev
P_KC = 16      # Cd sqrt(2 / rho): orifice coefficient per unit area, m/(s.Pa^0.5)
P_CT = 17      # (rho / 2)(Re_cr nu / Cd)^2 pi / 4: transition pressure times area, Pa.m2 (dp_t = P_CT / A)
P_TLINE = 18   # fixed line delay T_line, s (P_TLINE to P_REST: what the line logic reads, for motor_frame_step)
P_KDELAY = 19  # line_delay_steps
P_WAVE = 20    # wave_interpolation (0 held, 1 linear)
P_VA = 21      # line A volume V_A, m3
P_VB = 22      # line B volume V_B, m3
P_REST = 23    # rest pressure p_c0 of lines A and B, Pa
N_PACKED = 24

# --- state, input, output layouts --------------------------------------------------------------------------------
S_THETA = Z    # chamber pressures are x[0:Z]
S_OMEGA = Z + 1
S_VA = Z + 2   # volume taken from line A since the start of the current communication step, m3
S_VB = Z + 3   # volume returned to line B since the start of the current communication step, m3
N_STATES = Z + 4
U_AQ, U_AP, U_BQ, U_BP, U_TLOAD = 0, 1, 2, 3, 4
U_DCA, U_DCB, U_TREF, U_TEND, U_POINT, U_CAEND, U_CBEND, U_QAPREV, U_QBPREV, U_QFAC = range(5, 15)
"""With the linear wave (``wave_interpolation = 1``) the ODE inputs carry ten more entries: the slopes dc_A2/dt,
dc_B2/dt (Pa/s) of the incoming waves over the step, the time t_ref (s) at which they equal c2 = p1 + Zc q1 of the
first five entries (c2(t) = p1 + Zc q1 + (t - t_ref) dc2/dt), the end of the step t_end (s), 1 where the published
wave is the end-of-step value (else the step mean's), the waves c_A2, c_B2 at t_end (Pa) it is made of, the mean
port flows Q_A, Q_B of the previous step (m3/s) and the factor H / (H_prev + H) that extrapolates the means to the
end of the step (0 for the first step). A five-entry u holds the waves."""
N_ODE = 15
(Y_AC, Y_AZC, Y_BC, Y_BZC, Y_THETA, Y_OMEGA, Y_TORQUE, Y_PA, Y_PB, Y_QA, Y_QB, Y_QLEAK, Y_PCMIN, Y_EA,
 Y_EB) = range(15)

# --- motor_core results ------------------------------------------------------------------------------------------
C_QIN = 0      # sum_i Q_in,i: flow taken from line A, m3/s
C_QDR = 1      # sum_i Q_dr,i: flow returned to line B, m3/s
C_TORQUE = 2   # T_m, N.m (eq 28)
C_DOMEGA = 3   # shaft acceleration, rad/s2 (eq 29)
C_QLEAK = 4    # sum_i P_ci / R_i: internal leakage to the case, m3/s
N_CORE = 5

MOTOR_PARAMETERS = (
    Param("z", float(Z), "1", "number of pistons", "paper", lo=Z, hi=Z,
          note="structural: fixes the nine chamber states"),
    positive("d_p", 6e-3, "m", "piston diameter (d_g of eq 24)", "chosen", hi=0.2),
    positive("d_7", 28e-3, "m", "drive-flange pitch diameter", "chosen", hi=1.0),
    Param("alpha", math.radians(25.0), "rad", "bent-axis angle", "chosen", lo=0.0, lo_open=True,
          hi=math.radians(45.0), note="25 deg, a typical fixed-angle unit"),
    positive("L_C", 5e-3, "m", "dead length per chamber (eq 25: V_ci = A_S L_C)", "chosen", hi=1.0),
    positive("R_i", 1.8e13, "Pa.s/m3", "internal leakage resistance per chamber, to the case", "chosen", hi=1e25,
             note="about 3 % volumetric loss at 200 bar"),
    positive("A_port", 2e-5, "m2", "full kidney port area seen by one chamber", "chosen", hi=1e-2),
    Param("theta_ramp", math.radians(10.0), "rad", "angle of the linear opening and closing ramps of a kidney",
          "chosen", lo=0.0, lo_open=True, hi=math.pi / 2, note="10 deg"),
    positive("J_m", 5e-4, "kg.m2", "shaft + load inertia", "chosen", hi=1e3),
    nonnegative("f_m", 1e-3, "N.m.s/rad", "viscous friction of the shaft", "chosen", hi=1e3),
    *LINE_PARAMETERS,
    nonnegative("T_line", 1e-5, "s", "fixed TLM delay of lines A and B (Zc = B T_line / V): before the first step, "
                "and always when line_delay_steps = 0", "chosen", hi=1.0,
                note="equal to the communication step; 0 makes the ports plain pressure inputs"),
    LINE_DELAY_STEPS,
    WAVE_INTERPOLATION,
    Param("theta_0", 0.0, "rad", "initial shaft angle", "chosen", lo=-1e6, hi=1e6),
    Param("omega_0", 0.0, "rad/s", "initial shaft speed", "chosen", lo=-1e4, hi=1e4),
    Param("p_c0", 0.0, "Pa", "initial pressure of every chamber and of lines A and B (their rest pressure before "
          "t = 0)", "chosen", lo=-P_ATM, hi=1e9),
)
"""The motor's own parameters (physics notes, motor table); the fluid parameters come first in the full set."""


def displacement(values: Mapping[str, float]) -> float:
    """D_m = z A_S d_7 sin(alpha), m3/rev (derived)."""
    return Z * math.pi / 4.0 * values["d_p"] ** 2 * values["d_7"] * math.sin(values["alpha"])


# --- geometry ------------------------------------------------------------------------------------------------------
@njit(cache=True)
def _kidneys(phi, A_port, ramp):
    """kidney_areas for phi already in [0, 2 pi)."""
    if phi < math.pi:
        s = min(phi, math.pi - phi) / ramp
        return A_port * max(0.0, min(s, 1.0)), 0.0
    s = min(phi - math.pi, TWO_PI - phi) / ramp
    return 0.0, A_port * max(0.0, min(s, 1.0))


@njit(cache=True)
def kidney_areas(theta_i, A_port, ramp):
    """(A-kidney, B-kidney) areas in m2 seen by a chamber at angle theta_i (any real value, rad).

    A: 0 < phi < pi, B: pi < phi < 2 pi (phi = theta_i mod 2 pi), each the full A_port except linear ramps of
    ``ramp`` rad at its two ends. Never negative; both zero at phi = 0 and pi.
    """
    return _kidneys(theta_i % TWO_PI, A_port, ramp)


@njit(cache=True)
def piston_stroke(theta_i, r):
    """Eq 26 corrected (defect 9): X_i = r (1 - cos theta_i), r = (d_7 / 2) sin(alpha); m."""
    return r * (1.0 - math.cos(theta_i))


@njit(cache=True)
def _orifice(K, dp, dp_t):
    """fluid.orifice_flow and its dp-derivative in one evaluation (same law, K > 0): (q m3/s, dq/dp m3/(s.Pa))."""
    s = dp * dp + dp_t * dp_t
    r = 1.0 / math.sqrt(math.sqrt(s))
    return K * dp * r, K * (0.5 * dp * dp + dp_t * dp_t) * r / s


_SIN_OFFSET = np.array([math.sin(i * PITCH) for i in range(Z)])
_COS_OFFSET = np.array([math.cos(i * PITCH) for i in range(Z)])


W_KA, W_DPTA, W_KB, W_DPTB, W_SIN, W_COS = 0, 1, 2, 3, 4, 5
N_WORK = 6


@njit(cache=True)
def port_coefficients(theta, p, w):
    """Fill the work array w[N_WORK, z] for shaft angle theta: per chamber the orifice coefficients K
    (m3/(s.Pa^0.5); 0 marks a closed kidney) and transition pressures dp_t (Pa) of both kidneys (rows ``W_*``),
    and sin, cos of the piston angles theta + 2 pi (i - 1) / z (defect 10).

    K = Cd A sqrt(2 / rho) and dp_t = P_CT / A are :func:`ehsm_physics.fluid.transition_pressure_dh`'s law for
    the round hole of the kidney area A (D_h^2 = 4 A / pi: the kidney's shape is not declared), written with the
    constant factored out of the loop.
    """
    s0 = math.sin(theta)
    c0 = math.cos(theta)
    phi0 = theta % TWO_PI
    kc = p[P_KC]
    ct = p[P_CT]
    for i in range(Z):
        phi = phi0 + i * PITCH
        if phi >= TWO_PI:
            phi -= TWO_PI
        aA, aB = _kidneys(phi, p[P_APORT], p[P_RAMP])
        w[W_KA, i] = kc * aA
        w[W_KB, i] = kc * aB
        w[W_DPTA, i] = ct / aA if aA > 0.0 else 1.0
        w[W_DPTB, i] = ct / aB if aB > 0.0 else 1.0
        w[W_SIN, i] = s0 * _COS_OFFSET[i] + c0 * _SIN_OFFSET[i]
        w[W_COS, i] = c0 * _COS_OFFSET[i] - s0 * _SIN_OFFSET[i]


@njit(cache=True)
def node_pressure(c, Zc, Pc, K, dp_t):
    """Internal TLM node pressure p (Pa) solving p = c - Zc sum_i f_i(p - P_ci), f_i the orifice from the node
    into chamber i (K[i] = 0: closed), pressures cavitation-clamped. The residual rises strictly in p and the root
    lies between c and the open chambers' pressures. First guess: Hopsan's closed form for one orifice of the
    summed coefficient to the K-weighted mean chamber pressure; then Newton, with a bisection whenever Newton
    leaves the bracket or fails to halve the residual. Zc = 0 returns c.
    """
    if Zc <= 0.0:
        return c
    lo = c
    hi = c
    k_sum = 0.0
    kp_sum = 0.0
    for i in range(Z):
        if K[i] > 0.0:
            pc = cavitation_clamp(Pc[i])
            lo = min(lo, pc)
            hi = max(hi, pc)
            k_sum += K[i]
            kp_sum += K[i] * pc
    if k_sum == 0.0:
        return c
    d = c - kp_sum / k_sum
    zk = 0.5 * Zc * k_sum
    q = k_sum * (math.sqrt(abs(d) + zk * zk) - zk)
    p = c - Zc * q if d > 0.0 else c + Zc * q
    p = min(max(p, lo), hi)
    tol = 1e-10 * (abs(c) + abs(hi - lo) + P_ATM)   # Newton is quadratic there: its next step is at rounding level
    g_prev = math.inf
    for _ in range(200):
        p_cl = cavitation_clamp(p)
        g = p - c
        dg = 1.0
        for i in range(Z):
            if K[i] > 0.0:
                qi, dqi = _orifice(K[i], p_cl - cavitation_clamp(Pc[i]), dp_t[i])
                g += Zc * qi
                dg += Zc * dqi
        if p < P_VAPOUR_GAUGE:
            dg = 1.0
        if g == 0.0:
            return p
        if g > 0.0:
            hi = p
        else:
            lo = p
        step = g / dg
        p_new = p - step
        if abs(step) <= tol:
            return p_new if lo <= p_new <= hi else p
        if not (lo < p_new < hi) or abs(g) > 0.5 * g_prev:
            p_new = 0.5 * (lo + hi)     # Newton left the bracket or stalls (it can cycle across the laminar knee)
        g_prev = abs(g)
        p = p_new
    return p


# --- the motor equations -----------------------------------------------------------------------------------------
@njit(cache=True)
def _core(omega, Pc, p_A, p_B, T_load, p, w, dPc, out):
    As = p[P_AS]
    Vc = p[P_VC]
    r = p[P_XR]
    B = p[P_B]
    inv_R = 1.0 / p[P_RI]
    pA = cavitation_clamp(p_A)
    pB = cavitation_clamp(p_B)
    q_in_sum = 0.0
    q_dr_sum = 0.0
    q_leak = 0.0
    torque = 0.0
    for i in range(Z):
        P = Pc[i]
        Pcl = cavitation_clamp(P)
        q_in = 0.0
        if w[W_KA, i] > 0.0:
            q_in = _orifice(w[W_KA, i], pA - Pcl, w[W_DPTA, i])[0]     # eq 19 (defect 8)
        q_dr = 0.0
        if w[W_KB, i] > 0.0:
            q_dr = _orifice(w[W_KB, i], Pcl - pB, w[W_DPTB, i])[0]     # eq 20 (defect 8)
        sin_t = w[W_SIN, i]
        X = r * (1.0 - w[W_COS, i])                                     # eq 26 (defect 9)
        dXdt = r * sin_t * omega
        ql = Pcl * inv_R
        net = q_in - q_dr - As * dXdt - ql                              # eq 23
        dPc[i] = volume_pressure_rate(B, Vc + As * X, P, net)
        torque += r * As * P * sin_t                                    # eq 27
        q_in_sum += q_in                                                # eq 21
        q_dr_sum += q_dr                                                # eq 22
        q_leak += ql
    out[C_QIN] = q_in_sum
    out[C_QDR] = q_dr_sum
    out[C_TORQUE] = torque                                              # eq 28
    out[C_DOMEGA] = (torque - p[P_F] * omega - T_load) / p[P_J]         # eq 29
    out[C_QLEAK] = q_leak


@njit(cache=True)
def motor_core(theta, omega, Pc, p_A, p_B, T_load, p, dPc, out):
    """The motor for given pressures p_A, p_B (Pa) at its kidney ports.

    theta (rad), omega (rad/s): shaft; Pc: the z chamber pressures (Pa); T_load (N.m); p: packed parameters
    (``P_*``). Writes dP_ci/dt (Pa/s) into dPc[0:z] and into out[0:N_CORE]: C_QIN (m3/s taken from line A),
    C_QDR (m3/s returned to line B), C_TORQUE (N.m), C_DOMEGA (rad/s2), C_QLEAK (m3/s to the case).
    dtheta/dt = omega is left to the caller.
    """
    w = np.empty((N_WORK, Z))
    port_coefficients(theta, p, w)
    _core(omega, Pc, p_A, p_B, T_load, p, w, dPc, out)


@njit(cache=True)
def incoming_waves(t, u, p):
    """(c_A2, c_B2), Pa, reaching the internal nodes at time t: c2 = p1 + Zc q1 (tlm.py) of the held inputs, moved
    along the step's slope when u carries one (the linear wave, ``U_DCA`` ...)."""
    c_A = u[U_AP] + p[P_ZCA] * u[U_AQ]
    c_B = u[U_BP] + p[P_ZCB] * u[U_BQ]
    if u.shape[0] > U_TREF:
        c_A += (t - u[U_TREF]) * u[U_DCA]
        c_B += (t - u[U_TREF]) * u[U_DCB]
    return c_A, c_B


@njit(cache=True)
def _tlm_eval(t, x, u, p, dPc, out):
    """Solve both internal TLM nodes for state x and the inputs u at time t, evaluate the motor; returns
    (p_A2, p_B2)."""
    w = np.empty((N_WORK, Z))
    port_coefficients(x[S_THETA], p, w)
    Pc = x[0:Z]
    c_A, c_B = incoming_waves(t, u, p)
    # node A: q_A2 = -sum Q_in(p_A2); node B: q_B2 = +sum Q_dr(p_B2) = -sum f(p_B2 - P_ci): the same equation.
    p_A = node_pressure(c_A, p[P_ZCA], Pc, w[W_KA], w[W_DPTA])
    p_B = node_pressure(c_B, p[P_ZCB], Pc, w[W_KB], w[W_DPTB])
    _core(x[S_OMEGA], Pc, p_A, p_B, u[U_TLOAD], p, w, dPc, out)
    return p_A, p_B


@njit(cache=True)
def motor_tlm_rhs(t, x, u, p, dxdt):
    """Right-hand side of the C-type motor (integrator contract): states ``S_*``, inputs ``U_*``."""
    out = np.empty(N_CORE)
    _tlm_eval(t, x, u, p, dxdt[0:Z], out)
    dxdt[S_THETA] = x[S_OMEGA]
    dxdt[S_OMEGA] = out[C_DOMEGA]
    dxdt[S_VA] = out[C_QIN]
    dxdt[S_VB] = out[C_QDR]



@njit(cache=True)
def _open_above(p):
    """d cavitation_clamp / dp (from above at the vapour pressure)."""
    return 1.0 if p >= P_VAPOUR_GAUGE else 0.0


@njit(cache=True)
def _node_sensitivity(Zc, p_node, Pc, K, dp_t, sign, dq, dnode):
    """Orifice conductances dq[i] = df_i/d(dp) at the node pressure p_node (0 for a closed kidney) and dnode[j] =
    d p_node / d P_cj from the implicit node equation p = c - Zc sum_i f_i(sign (p - P_ci)) (:func:`node_pressure`):
    dp/dP_j = Zc dq_j clamp'(P_j) / (1 + Zc clamp'(p) sum_i dq_i); zero for Zc = 0 or no open kidney (p = c)."""
    pn = cavitation_clamp(p_node)
    total = 0.0
    for i in range(Z):
        dq[i] = 0.0
        if K[i] > 0.0:
            dq[i] = _orifice(K[i], sign * (pn - cavitation_clamp(Pc[i])), dp_t[i])[1]
            total += dq[i]
    for j in range(Z):
        dnode[j] = 0.0
    if Zc <= 0.0 or total == 0.0:
        return
    den = 1.0 + Zc * _open_above(p_node) * total
    for j in range(Z):
        dnode[j] = Zc * dq[j] * _open_above(Pc[j]) / den


@njit(cache=True)
def motor_tlm_jacobian(t, x, u, p, f0, atol, jac, xp, fp):
    """d motor_tlm_rhs / dx at (t, x), the integrators' Jacobian contract (:func:`integrator.specialise`).

    Analytical in the chamber pressures and the speed, exploiting the structure: each chamber couples to the others
    only through the two node pressures p_A2, p_B2 of the port plate, so the 9 x 9 chamber block is a diagonal plus
    two rank-one terms (the nodes' sensitivities d p_node / d P_cj from the implicit node equation). The angle
    column (kidney areas, strokes and torque arms: piecewise smooth in theta) is the forward difference of
    :func:`integrator.fd_jacobian`, one rhs call; the columns of the step-volume accumulators are zero. At the
    law's kinks (closing kidneys, the cavitation clamp, the vapour band) the derivative is the one-sided one."""
    n = x.shape[0]
    for i in range(n):
        for j in range(n):
            jac[i, j] = 0.0
    w = np.empty((N_WORK, Z))
    port_coefficients(x[S_THETA], p, w)
    Pc = x[0:Z]
    c_A, c_B = incoming_waves(t, u, p)
    p_A = node_pressure(c_A, p[P_ZCA], Pc, w[W_KA], w[W_DPTA])
    p_B = node_pressure(c_B, p[P_ZCB], Pc, w[W_KB], w[W_DPTB])
    dqa = np.empty(Z)
    dqb = np.empty(Z)
    dpa = np.empty(Z)
    dpb = np.empty(Z)
    _node_sensitivity(p[P_ZCA], p_A, Pc, w[W_KA], w[W_DPTA], 1.0, dqa, dpa)
    _node_sensitivity(p[P_ZCB], p_B, Pc, w[W_KB], w[W_DPTB], -1.0, dqb, dpb)
    gA = _open_above(p_A)
    gB = _open_above(p_B)
    As = p[P_AS]
    r = p[P_XR]
    inv_R = 1.0 / p[P_RI]
    pA = cavitation_clamp(p_A)
    pB = cavitation_clamp(p_B)
    for i in range(Z):
        P = Pc[i]
        Pcl = cavitation_clamp(P)
        gi = _open_above(P)
        q_in = 0.0
        if w[W_KA, i] > 0.0:
            q_in = _orifice(w[W_KA, i], pA - Pcl, w[W_DPTA, i])[0]
        q_dr = 0.0
        if w[W_KB, i] > 0.0:
            q_dr = _orifice(w[W_KB, i], Pcl - pB, w[W_DPTB, i])[0]
        sin_t = w[W_SIN, i]
        net = q_in - q_dr - As * r * sin_t * x[S_OMEGA] - Pcl * inv_R
        d_p, d_q = volume_pressure_rate_partials(p[P_B], p[P_VC] + As * r * (1.0 - w[W_COS, i]), P, net)
        # d net_i / d P_cj = dqa_i (gA dpa_j - d_ij gi) - dqb_i (d_ij gi - gB dpb_j) - d_ij gi / R
        for j in range(Z):
            dnet = dqa[i] * gA * dpa[j] + dqb[i] * gB * dpb[j]
            jac[i, j] = d_q * dnet
            jac[S_VA, j] += dqa[i] * gA * dpa[j]
            jac[S_VB, j] -= dqb[i] * gB * dpb[j]
        jac[i, i] += d_p - d_q * gi * (dqa[i] + dqb[i] + inv_R)
        jac[S_VA, i] -= dqa[i] * gi
        jac[S_VB, i] += dqb[i] * gi
        jac[i, S_OMEGA] = -d_q * As * r * sin_t
        jac[S_OMEGA, i] = r * As * sin_t / p[P_J]
    jac[S_THETA, S_OMEGA] = 1.0
    jac[S_OMEGA, S_OMEGA] = -p[P_F] / p[P_J]
    # the angle column: forward difference, the perturbation of integrator._fd_jacobian
    for j in range(n):
        xp[j] = x[j]
    scale = abs(x[S_THETA])
    floor = atol[S_THETA] * 1e3
    if scale < floor:
        scale = floor
    d = 1.5e-8 * scale
    xp[S_THETA] = x[S_THETA] + d
    d = xp[S_THETA] - x[S_THETA]
    motor_tlm_rhs(t, xp, u, p, fp)
    for i in range(n):
        jac[i, S_THETA] = (fp[i] - f0[i]) / d


motor_advance = integrator.sdirk2_stepper(motor_tlm_rhs, motor_tlm_jacobian)
"""SDIRK2 specialised on :func:`motor_tlm_rhs` with the structured Jacobian :func:`motor_tlm_jacobian` (the
subsystem's ``kernel``), cached like every kernel."""


@njit(cache=True)
def motor_tlm_outputs(x, u, p, h, y):
    """Outputs ``Y_*`` from state x at the end of a step of length h (s) over which the inputs u were held (or,
    with the linear wave, the ODE inputs u of that step: ``U_DCA`` ...).

    The port quantities are means over the step: Q_A = x[S_VA] / h, p_A = mean(c_A2) - Zc Q_A, so that the volume
    the chambers took within the step, in however many substeps, is exactly the volume the line delivered. The
    published wave is c1 = p2 + Zc q2: with the held wave from the step-mean q2 (A_c = c_A2 - 2 Zc Q_A). With the
    linear wave under Jacobi (tlm.WAVE_INTERPOLATION) it is the end-of-step value c1 = c2(t_end) + 2 Zc q2(t_end),
    its flow extrapolated linearly from the means of this step and the last (midpoint values: second order; the
    instantaneous node flow would carry the chamber pressures' integration tolerance into the wave), and the port
    outputs are that node's end-of-step pressure and flow, the values the wave is made of: sampled at the points
    like the Q-type side's, they close the bond's energy account (quality.json) as the step means close it for
    the held wave. With h = 0 (before the first
    step) the values at the current instant are used. Torque, leakage and p_c_min are instantaneous.
    """
    out = np.empty(N_CORE)
    dPc = np.empty(Z)
    linear = u.shape[0] > U_POINT
    t_end = u[U_TEND] if linear else 0.0
    p_A, p_B = _tlm_eval(t_end, x, u, p, dPc, out)
    q_A = out[C_QIN]
    q_B = out[C_QDR]
    c_A1 = p_A - p[P_ZCA] * q_A                 # c1 = p2 + Zc q2 at the end of the step, q_A2 = -sum Q_in
    c_B1 = p_B + p[P_ZCB] * q_B                 # q_B2 = +sum Q_dr
    if h > 0.0:
        q_A = x[S_VA] / h
        q_B = x[S_VB] / h
        c_A, c_B = incoming_waves(t_end, u, p)
        if linear:                              # the mean of the linear wave over the step
            c_A -= 0.5 * h * u[U_DCA]
            c_B -= 0.5 * h * u[U_DCB]
        p_A = c_A - p[P_ZCA] * q_A
        p_B = c_B + p[P_ZCB] * q_B
        if not linear or u[U_POINT] == 0.0:
            c_A1 = p_A - p[P_ZCA] * q_A
            c_B1 = p_B + p[P_ZCB] * q_B
        else:
            # the end-of-step flows from the step means (the midpoints of this step and the last, extrapolated):
            # the instantaneous chamber flows carry the chambers' integration tolerance, the means do not
            q_A1 = q_A + (q_A - u[U_QAPREV]) * u[U_QFAC]
            q_B1 = q_B + (q_B - u[U_QBPREV]) * u[U_QFAC]
            c_A1 = u[U_CAEND] - 2.0 * p[P_ZCA] * q_A1
            c_B1 = u[U_CBEND] + 2.0 * p[P_ZCB] * q_B1
            # the node's pressure and flow at the end of the step, the values the published wave is made of
            q_A, q_B = q_A1, q_B1
            p_A = u[U_CAEND] - p[P_ZCA] * q_A1
            p_B = u[U_CBEND] + p[P_ZCB] * q_B1
    y[Y_AC] = c_A1
    y[Y_AZC] = p[P_ZCA]
    y[Y_BC] = c_B1
    y[Y_BZC] = p[P_ZCB]
    y[Y_THETA] = x[S_THETA]
    y[Y_OMEGA] = x[S_OMEGA]
    y[Y_TORQUE] = out[C_TORQUE]
    y[Y_PA] = p_A
    y[Y_PB] = p_B
    y[Y_QA] = q_A
    y[Y_QB] = q_B
    y[Y_QLEAK] = out[C_QLEAK]
    pmin = x[0]
    for i in range(1, Z):
        pmin = min(pmin, x[i])
    y[Y_PCMIN] = pmin


@njit(cache=True)
def line_energy(p_gauge, volume, bulk_modulus):
    """Energy (J) of compression of the oil volume (m3) of a line at gauge pressure p_gauge (Pa), p^2 V / (2 B)."""
    return p_gauge * p_gauge * volume / (2.0 * bulk_modulus)


# --- the subsystem -------------------------------------------------------------------------------------------------
Q_ATOL = 1e-8
"""Absolute tolerance of the mean port flows Q_A = V_A_step / H and Q_B, m3/s (about 2.5e-4 of the largest flow of
the axis of scenarios/bench_axis.toml, 4e-5 m3/s). The step volumes restart at zero at every communication step, so
their own relative tolerance gives nothing at the start of a step: their absolute tolerance is this flow tolerance
times the step, Q_ATOL H (set for every step; 1e-13 m3 at H = 1e-5 s, the value the volumes had for every step
before). A fixed 1e-13 m3 asked for a mean flow accurate to 1e-13 m3 / H (6e-12 m3/s at H = 16 ms) and made the
volumes, not the chambers, choose the substeps at long steps (docs/performance.md, "The motor's substeps")."""

RTOL = 1e-4
"""The motor's relative tolerance (:attr:`BentAxisMotor.rtol`)."""


# --- the compiled step on the frame (ehsm_physics.frame) -----------------------------------------------------------
@njit(cache=True)
def _set_line_impedances(p, H):
    """``BentAxisMotor._set_line_delay`` on the packed parameters: the impedances of lines A and B for a step of H."""
    T = compiled_line_delay(p[P_KDELAY], p[P_TLINE], H)
    p[P_ZCA] = p[P_B] * T / p[P_VA]
    p[P_ZCB] = p[P_B] * T / p[P_VB]


@njit(cache=True)
def _frame_ode_inputs(t, H, u, u_prev, have_prev, x, p, h_last, out):
    """``BentAxisMotor._ode_inputs`` on the frame: ``u`` the inputs held over the step, ``u_prev`` those of the
    previous point (``have_prev`` False: the first step, the rest wave held), ``h_last`` the previous step."""
    linear, t_ref, point = compiled_wave_reference(p[P_KDELAY], p[P_TLINE], t, H)
    c_A, c_B = incoming_waves(t, u, p)
    out[U_CAEND], out[U_CBEND] = c_A, c_B
    out[:U_DCA] = u
    c_A0, c_B0 = incoming_waves(t, u_prev, p) if linear and have_prev else (c_A, c_B)
    out[U_DCA] = (c_A - c_A0) / H
    out[U_DCB] = (c_B - c_B0) / H
    out[U_TREF] = t_ref
    out[U_TEND] = t + H
    out[U_POINT] = 1.0 if point else 0.0
    if have_prev:
        out[U_QAPREV], out[U_QBPREV] = x[S_VA] / h_last, x[S_VB] / h_last
        out[U_QFAC] = H / (h_last + H)
    else:
        out[U_QAPREV] = out[U_QBPREV] = out[U_QFAC] = 0.0
    if linear and not point:
        out[U_CAEND] += (t + H - out[U_TREF]) * out[U_DCA]
        out[U_CBEND] += (t + H - out[U_TREF]) * out[U_DCB]


@njit(cache=True)
def motor_frame_step(t, H, f, i):
    """``BentAxisMotor.step`` on its frame (tlm.StartsAtRest, LinesFollowingTheStep, ``_advance`` with
    :data:`motor_advance`, the outputs and their finite check), bit for bit; on failure the frame restored and the
    impedances those of the restored last full step, as ``set_extra_state`` leaves them."""
    if not frame.legal_step(t, H):
        return frame.STEP_REFUSED
    hwork, u, y, x, p, atol, extra, _, work, stats, iwork = frame.views(f, i)
    frame.save(f, i)
    nu = u.shape[0]
    u_last = extra[E_U_LAST:E_U_LAST + nu]
    ode = extra[E_U_LAST + nu:E_U_LAST + nu + N_ODE]
    extra[E_STEPS] = min(extra[E_STEPS] + 1.0, 2.0)
    held = np.empty(nu)                     # StartsAtRest.step_inputs
    if compiled_uses_rest_inputs(extra[E_STEPS], p[P_TLINE]):
        compiled_rest_inputs(u, 2, p[P_REST], held)
    else:
        held[:] = u
    h_lines, extra[E_H_LINE] = compiled_line_step(H, extra[E_H_LINE])
    _set_line_impedances(p, h_lines)
    interpolating = p[P_WAVE] == 1.0
    if interpolating and H > 0.0:           # LinesFollowingTheStep._wave_inputs
        _frame_ode_inputs(t, H, held, u_last, extra[E_H_LAST] > 0.0, x, p, extra[E_H_LAST], ode)
        u_last[:] = held
    x[S_VA] = x[S_VB] = 0.0
    atol[S_VA] = atol[S_VB] = Q_ATOL * H
    code = integrator.OK
    if interpolating and H > 0.0:
        code = motor_advance(x, t, H, ode, p, atol, RTOL, hwork, stats, work, iwork)
    elif H != 0.0:
        code = motor_advance(x, t, H, held, p, atol, RTOL, hwork, stats, work, iwork)
    if code == integrator.OK:
        extra[E_H_LAST] = H
        f[0] = t + H
        motor_tlm_outputs(x, ode if interpolating and H > 0.0 else held, p, H, y)
        y[Y_EA] = line_energy(y[Y_PA], p[P_VA], p[P_B])
        y[Y_EB] = line_energy(y[Y_PB], p[P_VB], p[P_B])
        if frame.first_nonfinite(y) < 0:
            i[frame.H_DIRTY] = 0
            return frame.STEP_OK
    frame.restore(f, i)
    _set_line_impedances(p, extra[E_H_LINE])
    return frame.STEP_FAILED


_P_RANGE = dict(lo=-1e7, hi=1e10)
_Q_RANGE = dict(lo=-1.0, hi=1.0)


class BentAxisMotor(LinesFollowingTheStep, Subsystem):
    """Nine-piston bent-axis motor with its lines A and B as TLM lines (C-type at A and B); input load torque."""

    name = "motor"
    parameters = ParameterSet("motor", fluid_params(MOTOR_PARAMETERS))
    inputs = (
        Variable("A_q", "m3/s", "flow from the Q-type side into port A", **_Q_RANGE),
        Variable("A_p", "Pa", "pressure the Q-type side used at port A", **_P_RANGE),
        Variable("B_q", "m3/s", "flow from the Q-type side into port B", **_Q_RANGE),
        Variable("B_p", "Pa", "pressure the Q-type side used at port B", **_P_RANGE),
        Variable("T_load", "N.m", "load torque opposing the shaft", lo=-1e5, hi=1e5),
    )
    outputs = (
        Variable("A_c", "Pa", "TLM wave variable published at port A"),
        Variable("A_Zc", "Pa.s/m3", "characteristic impedance of line A"),
        Variable("B_c", "Pa", "TLM wave variable published at port B"),
        Variable("B_Zc", "Pa.s/m3", "characteristic impedance of line B"),
        Variable("theta", "rad", "shaft angle (not wrapped)"),
        Variable("omega", "rad/s", "shaft speed"),
        Variable("torque", "N.m", "hydraulic torque T_m (eq 28)"),
        Variable("p_A", "Pa", "pressure at the motor end of line A (mean over the last step; with the linear wave "
                 "under Jacobi its end-of-step value)"),
        Variable("p_B", "Pa", "pressure at the motor end of line B (mean over the last step; with the linear wave "
                 "under Jacobi its end-of-step value)"),
        Variable("Q_A", "m3/s", "flow taken from line A by the chambers (mean over the last step; with the linear "
                 "wave under Jacobi its end-of-step value)"),
        Variable("Q_B", "m3/s", "flow returned to line B by the chambers (mean over the last step; with the linear "
                 "wave under Jacobi its end-of-step value)"),
        Variable("Q_leak", "m3/s", "internal leakage of all chambers to the case"),
        Variable("p_c_min", "Pa", "lowest chamber pressure"),
        Variable("E_A", "J", "energy stored in the compressed oil of line A, p_A^2 V_A / (2 B)"),
        Variable("E_B", "J", "energy stored in the compressed oil of line B, p_B^2 V_B / (2 B)"),
    )
    states = tuple(
        Variable(f"p_c{i + 1}", "Pa", f"pressure in piston chamber {i + 1}", lo=-P_ATM, atol=1e3) for i in range(Z)
    ) + (
        Variable("theta_m", "rad", "shaft angle", atol=1e-6),
        Variable("omega_m", "rad/s", "shaft speed", atol=1e-4),
        Variable("V_A_step", "m3", "volume taken from line A since the start of the step", atol=Q_ATOL * 1e-5),
        Variable("V_B_step", "m3", "volume returned to line B since the start of the step", atol=Q_ATOL * 1e-5),
    )
    ports = (
        Port("A", "C", "line A (V_A) from the servo valve's port A to the A-kidney", "p_A", "Q_A", 1.0, "E_A",
             rest="p_c0"),
        Port("B", "C", "line B (V_B) from the B-kidney to the servo valve's port B", "p_B", "Q_B", -1.0, "E_B",
             rest="p_c0"),
    )
    constraints = WAVE_CONSTRAINTS
    rhs = staticmethod(motor_tlm_rhs)
    kernel = staticmethod(motor_advance)
    frame_step = staticmethod(motor_frame_step)
    n_ode = N_ODE
    restart_at_first_substep = True
    """Every communication step brings new waves, hence a transient in the chambers (docs/performance.md)."""
    rtol = RTOL
    """With chamber-pressure atol 1e3 Pa: at 3000 rpm, H = 1e-5 s, speed error about 1e-5 relative and line pressure
    error about 2e-4 relative against rtol 1e-9, at a third of the cost of rtol 1e-6 (bench/integrators_motor.py)."""

    def pack(self, values: Mapping[str, float]) -> np.ndarray:
        p = np.zeros(N_PACKED)
        p[P_B] = values["B"]
        p[P_RHO] = values["rho"]
        p[P_NU] = values["nu"]
        p[P_CD] = values["Cd"]
        p[P_RECR] = values["Re_cr"]
        A_S = math.pi / 4.0 * values["d_p"] ** 2                                   # eq 24
        p[P_AS] = A_S
        p[P_VC] = A_S * values["L_C"]                                              # eq 25
        p[P_XR] = 0.5 * values["d_7"] * math.sin(values["alpha"])                  # eq 26 (defect 9)
        p[P_RI] = values["R_i"]
        p[P_APORT] = values["A_port"]
        p[P_RAMP] = values["theta_ramp"]
        p[P_J] = values["J_m"]
        p[P_F] = values["f_m"]
        p[P_ZCA] = line_impedance(values["B"], values["T_line"], values["V_A"])
        p[P_ZCB] = line_impedance(values["B"], values["T_line"], values["V_B"])
        p[P_DM] = displacement(values)
        p[P_KC] = values["Cd"] * math.sqrt(2.0 / values["rho"])
        # dp_t = dp_t(D_h = 1 m) / D_h^2 with D_h^2 = 4 A / pi (round hole of the kidney area)
        p[P_CT] = transition_pressure_dh(values["Cd"], 1.0, values["rho"], values["nu"], values["Re_cr"]) * math.pi / 4
        p[P_TLINE] = values["T_line"]
        p[P_KDELAY] = values["line_delay_steps"]
        p[P_WAVE] = values["wave_interpolation"]
        p[P_VA] = values["V_A"]
        p[P_VB] = values["V_B"]
        p[P_REST] = values["p_c0"]
        return p

    def initial_state(self) -> np.ndarray:
        x = np.full(N_STATES, self.values["p_c0"])
        x[S_THETA] = self.values["theta_0"]
        x[S_OMEGA] = self.values["omega_0"]
        x[S_VA] = x[S_VB] = 0.0
        return x

    def _set_line_delay(self, H: float) -> None:
        """Impedances of lines A and B for a step of H (tlm.line_delay: fixed T_line or line_delay_steps H)."""
        T = line_delay(self.values, H)
        self.p[P_ZCA] = line_impedance(self.values["B"], T, self.values["V_A"])
        self.p[P_ZCB] = line_impedance(self.values["B"], T, self.values["V_B"])

    def _ode_inputs(self, t: float, H: float, u_prev, out) -> None:
        """The held inputs, the slopes of the linear waves from those of ``u_prev`` to those of u, the time they
        reach those of u (tlm.wave_reference_time), the end of the step and where the published wave is taken."""
        ref = wave_reference_time(self.values, t, H)
        u = self.step_inputs()                  # the first step: lines at rest (tlm.StartsAtRest)
        c_A, c_B = incoming_waves(t, u, self.p)
        out[U_CAEND], out[U_CBEND] = c_A, c_B
        out[:U_DCA] = u
        c_A0, c_B0 = incoming_waves(t, u_prev, self.p) if ref is not None and u_prev is not None else (c_A, c_B)
        out[U_DCA] = (c_A - c_A0) / H
        out[U_DCB] = (c_B - c_B0) / H
        out[U_TREF], point = ref if ref is not None else (t + H, False)
        out[U_TEND] = t + H
        out[U_POINT] = 1.0 if point else 0.0
        if u_prev is not None:                  # the means of the last step (its volumes are still in x)
            out[U_QAPREV], out[U_QBPREV] = self.x[S_VA] / self._h_last, self.x[S_VB] / self._h_last
            out[U_QFAC] = H / (self._h_last + H)
        else:
            out[U_QAPREV] = out[U_QBPREV] = out[U_QFAC] = 0.0
        if ref is not None and not point:       # k = 1/2: the end value on the line
            out[U_CAEND] += (t + H - out[U_TREF]) * out[U_DCA]
            out[U_CBEND] += (t + H - out[U_TREF]) * out[U_DCB]

    def _advance(self, t: float, H: float) -> None:
        self._set_line_delay(self._line_step(H))
        ode = self._wave_inputs(t, H) if self.interpolating and H > 0.0 else None
        self.x[S_VA] = self.x[S_VB] = 0.0       # the step-volume accumulators start each step at zero
        self.atol[S_VA] = self.atol[S_VB] = Q_ATOL * H
        if ode is not None:
            self._integrate(t, H, ode)
        else:
            super()._advance(t, H)
        self._h_last = H

    def compute_outputs(self) -> None:
        if self.interpolating and self._h_last > 0.0:
            motor_tlm_outputs(self.x, self._history()[1], self.p, self._h_last, self.y)
        else:   # until the second step from lines at rest at p_c0, whatever a host set (tlm.StartsAtRest)
            motor_tlm_outputs(self.x, self.step_inputs(), self.p, self._h_last, self.y)
        self.y[Y_EA] = line_energy(self.y[Y_PA], self.values["V_A"], self.values["B"])
        self.y[Y_EB] = line_energy(self.y[Y_PB], self.values["V_B"], self.values["B"])

    @property
    def displacement(self) -> float:
        """D_m, m3/rev."""
        return float(self.p[P_DM])
