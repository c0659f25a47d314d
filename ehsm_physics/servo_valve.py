"""Two-stage flapper-nozzle electro-hydraulic servo valve (EHSV): paper eqs 1-18 with physics-notes defects 1-7.

Role: Q-type at ports P (supply), T (return), A and B (to the motor lines), see :mod:`ehsm_physics.tlm`. Input:
the torque-motor current ``i``. The pilot stage and spool are integrated internally; the main-stage port flows are
solved algebraically at every output evaluation.

Equation groups (compiled kernels below, one per group):

- Torque motor (eq 1): T = K_i i + K_theta theta.
- Armature (eq 2): J theta'' + f_theta theta' + K_T theta + T_L + T_P + T_F = T, with the feedback-spring torque
  T_F = K_S (L_S theta + x) L_S (eqs 4-6), the jet torque T_P = +(pi/4) d_f^2 (P2 - P1) L_f (eq 3 with the sign
  of defect 1, which makes the jet stiffness restoring), and the flapper limiter (eq 7 in the form of defect 3)
  T_L = [K_L (|x_f| - x_fL) sign(x_f) + R_f L_f theta'] L_f for |x_f| > x_fL, else 0; x_f = L_f theta (eq 13).
- Pilot stage (eqs 8-12, defect 5): inlet orifices A_0 = pi d_0^2/4, nozzle curtains pi d_f (x_i +- x_f)
  (clamped at >= 0), return orifice A_5 = pi d_5^2/4; every orifice is the regularised law of :mod:`fluid`
  and sees cavitation-clamped pressures. Laminar transition at each orifice's hydraulic diameter 4A/P: d_0, d_5
  for the round inlet and return orifices, 2 max(x_i +- x_f, 0) for the curtains (annular slots).
- Pilot chambers (eqs 16-18 in the standard form of defect 6) with the pressure-dependent bulk modulus of
  :func:`~ehsm_physics.fluid.effective_bulk_modulus`, so that no chamber is driven below vacuum:
  ((V_0 -+ A_s x)/B) dP1,2/dt = Q1,2 - Q3,4 +- A_s x',  (V_3/B) dP3/dt = Q3 + Q4 - Q5.
- Spool (defect 2): M_s x'' + F_s x' + K_S (L_S theta + x) = A_s (P2 - P1) + F_stop. The end stops at +-x_max
  are a stiff, push-only spring-damper F_stop = -max(0, K_stop d + R_stop d') on the penetration d = |x| - x_max
  (K_stop = 1e10 N/m, R_stop = 2.8e4 N s/m: critically damped with M_s, contact pole near -7e5 1/s, like the
  flapper seat). Penetration bound: the largest hydraulic force A_s p_s gives 0.035 um at 210 bar, and an impact
  at speed v adds at most v/(e omega), omega = sqrt(K_stop/M_s) = 7.1e5 rad/s: 0.26 um at 0.5 m/s (the pilot
  flow limits the spool to about 0.45 m/s). |x| therefore stays below x_max + 0.3 um.
- Main stage (eqs 14-15, defect 7): lands b: P->A, a: A->T, c: P->B, d: B->T; b and d open for x > 0. Open
  land area w sqrt(x^2 + c^2), an annular slot of that height (w = pi d_s, the full circumference) with
  hydraulic diameter 2 sqrt(x^2 + c^2). A closing land leaks through the radial clearance: its entry, a slot of
  height c (area w c, D_h = 2 c: laminar at null, Merritt's critical-centre leakage, fluid.py), in series with
  the laminar clearance channel along the true overlap L = |x| of this zero-lapped spool (resistance
  12 mu L / (w c^3), plane Poiseuille flow), so that the leak falls as the overlap grows (Merritt's leakage of
  an overlapped land). Over |x| < r_e, the metering edge's radius, the channel forms: L is blended to 0 with a
  continuous slope (:func:`overlap_length`), so each land's law is smooth where the two lands swap roles.
  An eccentric spool (e_c) scales the laminar conductances by the mean square and mean cube of its gap.
  Q_A = Q_b - Q_a into line A, Q_B = Q_d - Q_c out of line B.

Port solve (TLM, Q-type): with the spool position and the pilot pressures given, the four port pressures solve
p_k = c_k + Zc_k q_k(p), where q_k is the flow from the valve into the node at port k (P and T include the pilot
draw Q1 + Q2 and the pilot return Q5). The residuals are scaled gradients of a strictly convex potential
Phi(p) = sum (p_k - c_k)^2/(2 Zc_k) + sum_orifices (2/3) K (dp^2 + dp_t^2)^(3/4), so Newton's method with a line
search along which Phi decreases converges from any start (:func:`port_solve`). A port with Zc = 0 is a plain
pressure p = c. A port whose solution would lie below the vapour pressure is held at the vapour pressure
(cavitation, as Hopsan does; then p differs from c + Zc q at that port).

Time stepping: over one communication step the pilot/spool ODE (states theta, omega, x, v, P1, P2, P3) is advanced
by the project's stepper with the current and with the supply and return pressures p_P, p_T of the latest port
solve held (a zero-order hold of the P and T port pressures over the step; these are published outputs, so the
held values are part of the saved state).

Kernels for a monolithic model (all ``@njit(cache=True)``, packed parameters ``p`` laid out by the ``I_*``
constants, states by the ``S_*`` constants): :func:`ehsv_rhs_core`, :func:`pilot_flows`,
:func:`land_coefficients`, :func:`main_stage_flows`, :func:`port_solve`, :func:`pilot_null_pressures`.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np
from numba import njit

from . import frame, integrator
from .component import StepError, Subsystem, Variable
from .fluid import (P_VAPOUR_GAUGE, area_orifice_flow, cavitation_clamp, clearance_channel_resistance,
                    effective_bulk_modulus, fluid_params, orifice_flow, orifice_flow_dp, series_orifice_flow,
                    series_orifice_flow_dp, slot_hydraulic_diameter, transition_pressure_dh)
from .params import Constraint, ParameterSet, nonnegative, positive
from .tlm import Port, StartsAtRest, q_rest_inputs, rest_pressure

# --- parameters ------------------------------------------------------------------------------------------------
EHSV_PARAMETERS = ParameterSet("EHSV", fluid_params((
    positive("K_i", 0.556, "N.m/A", "torque-motor current gain (eq 1)", "paper", hi=100.0,
             note="unit missing in the paper"),
    nonnegative("K_theta", 9.45e-4, "N.m/rad", "torque-motor magnetic spring, a negative stiffness (eq 1)", "paper",
                hi=1e3),
    positive("J", 5e-7, "kg.m2", "armature and flapper moment of inertia (eq 2)", "paper", hi=1.0),
    nonnegative("f_theta", 0.002, "N.m.s/rad", "armature damping (eq 2)", "paper", hi=1e3),
    positive("K_T", 10.0, "N.m/rad", "flexure-tube rotational stiffness (eq 2)", "paper", hi=1e6),
    positive("L_f", 9e-3, "m", "flapper length, pivot to nozzle axis (eqs 3, 7, 13)", "paper", hi=0.1),
    positive("K_S", 900.0, "N/m", "feedback-spring stiffness (eqs 5-6)", "paper", hi=1e7),
    positive("L_S", 0.03, "m", "feedback-spring length, pivot to spool (eqs 4-6)", "paper", hi=0.5),
    positive("d_f", 0.5e-3, "m", "nozzle diameter d_f = d_fn (eqs 3, 10-11)", "paper", hi=0.01),
    positive("x_i", 30e-6, "m", "null flapper-nozzle gap (eqs 10-11)", "paper", hi=1e-3),
    positive("x_fL", 27e-6, "m", "flapper-limiter threshold at the nozzle (eq 7, defect 4)", "chosen", hi=1e-3,
             note="below x_i so that the curtain never closes"),
    positive("d_0", 0.245e-3, "m", "inlet orifice diameter, A_0 = pi d_0^2/4 (eqs 8-9, defect 5)", "derived",
             hi=0.01, note="Merritt's optimum A_0 = pi d_f x_i"),
    positive("d_5", 0.6e-3, "m", "return orifice diameter, A_5 = pi d_5^2/4 (eq 12, defect 5)", "paper", hi=0.01),
    positive("K_L", 5e6, "N/m", "flapper-seat stiffness at the flapper tip (eq 7, defect 3)", "paper", hi=1e10),
    nonnegative("R_f", 5000.0, "N.s/m", "flapper-seat damping at the flapper tip (eq 7, defect 3)", "paper",
                hi=1e8),
    positive("d_s", 4.6e-3, "m", "spool diameter, A_s = pi d_s^2/4 (eqs 16-17, defect 2)", "paper", hi=0.1),
    positive("M_s", 0.02, "kg", "spool mass (defect 2)", "paper", hi=1e6),
    nonnegative("F_s", 2.0, "N.s/m", "spool viscous damping (defect 2)", "paper", hi=1e12),
    positive("w", 14.45e-3, "m", "metering port width (eqs 14-15)", "chosen", hi=1.0,
             note="= pi d_s; about 9.8 L/min at 70 bar valve drop and 10 mA"),
    nonnegative("c", 3e-6, "m", "spool-sleeve radial clearance (eqs 14-15)", "chosen", hi=1e-4,
                note="Merritt: 2.5-5 um"),
    nonnegative("r_e", 1e-6, "m", "metering-edge radius: the width over which a closing land's clearance channel "
                "forms (eqs 14-15)", "chosen", hi=1e-4,
                note="ground servo-valve edges, sharp to about a micrometre; swept 0.25-2 um in docs/validation.md"),
    nonnegative("e_c", 0.0, "1", "spool eccentricity in the bore, as a fraction of the radial clearance (eqs 14-15)",
                "chosen", hi=1.0, note="0: centred; 1: touching the bore on one side (Merritt ch. 4)"),
    positive("x_max", 0.4e-3, "m", "spool stroke limit (end stops at +-x_max)", "chosen", hi=0.01),
    positive("V_0", 2e-6, "m3", "spool end-chamber volume at centre (eqs 16-17)", "paper", hi=1.0),
    positive("V_3", 5e-6, "m3", "drain (return) chamber volume (eq 18)", "paper", hi=1.0,
             note="the paper's '50.6 m3' row is a typo"),
    positive("K_stop", 1e10, "N/m", "spool end-stop contact stiffness", "chosen", hi=1e13,
             note="0.035 um static penetration under A_s x 210 bar"),
    nonnegative("R_stop", 2.8e4, "N.s/m", "spool end-stop contact damping (push only)", "chosen", hi=1e9,
                note="critical, 2 sqrt(K_stop M_s)"),
    *(rest_pressure(f"{port}_p0", port) for port in "PTAB"),
)))

# --- packed parameter layout: primaries in declaration order, then derived quantities -----------------------------
I_B, I_RHO, I_NU, I_CD, I_RECR = 0, 1, 2, 3, 4
I_KI, I_KTHETA, I_J, I_FTHETA, I_KT, I_LF, I_KS, I_LS = 5, 6, 7, 8, 9, 10, 11, 12
I_DF, I_XI, I_XFL, I_D0, I_D5, I_KL, I_RF = 13, 14, 15, 16, 17, 18, 19
I_DS, I_MS, I_FS, I_W, I_C, I_RE, I_EC = 20, 21, 22, 23, 24, 25, 26
I_XMAX, I_V0, I_V3, I_KSTOP, I_RSTOP = 27, 28, 29, 30, 31
I_AN = 32     # nozzle area pi d_f^2/4, m2
I_AS = 33     # spool end area pi d_s^2/4, m2
I_K0 = 34     # inlet orifice coefficient Cd A_0 sqrt(2/rho), m3/(s.Pa^0.5)
I_DPT0 = 35   # inlet orifice transition pressure, Pa
I_K5 = 36     # return orifice coefficient Cd A_5 sqrt(2/rho)
I_DPT5 = 37   # return orifice transition pressure, Pa
I_REST = 38   # rest pressures of ports P, T, A, B (P_p0 .. B_p0), Pa: the compiled step's lines at rest
N_PACK = 42
N_PRIMARY = I_AN
"""The primaries packed in declaration order (all but the rest pressures, which follow the derived quantities)."""

# --- state, port and output layout ----------------------------------------------------------------------------
S_THETA, S_OMEGA, S_X, S_V, S_P1, S_P2, S_P3 = 0, 1, 2, 3, 4, 5, 6
N_STATES = 7
PORT_P, PORT_T, PORT_A, PORT_B = 0, 1, 2, 3
LAND_B, LAND_A, LAND_C, LAND_D = 0, 1, 2, 3
Y_P_Q, Y_P_P, Y_T_Q, Y_T_P, Y_A_Q, Y_A_P, Y_B_Q, Y_B_P = 0, 1, 2, 3, 4, 5, 6, 7
Y_X, Y_THETA, Y_XF, Y_P1, Y_P2, Y_P3 = 8, 9, 10, 11, 12, 13

PORT_SOLVE_MAX_ITER = 60
PORT_SOLVE_FAILED = -1
RTOL = 1e-6
"""The integrator's relative tolerance (``ServoValve.rtol``; the compiled step is compiled with it)."""


def pack_parameters(values: Mapping[str, float]) -> np.ndarray:
    """The float64 array the kernels read (layout: the ``I_*`` constants)."""
    p = np.zeros(N_PACK)
    for k, name in enumerate(EHSV_PARAMETERS.names()[:N_PRIMARY]):
        p[k] = values[name]
    Cd, rho, nu, Re_cr = values["Cd"], values["rho"], values["nu"], values["Re_cr"]
    A_0 = math.pi * values["d_0"] ** 2 / 4.0
    A_5 = math.pi * values["d_5"] ** 2 / 4.0
    p[I_AN] = math.pi * values["d_f"] ** 2 / 4.0
    p[I_AS] = math.pi * values["d_s"] ** 2 / 4.0
    p[I_K0] = Cd * A_0 * math.sqrt(2.0 / rho)
    p[I_DPT0] = transition_pressure_dh(Cd, values["d_0"], rho, nu, Re_cr)      # round: D_h = d_0
    p[I_K5] = Cd * A_5 * math.sqrt(2.0 / rho)
    p[I_DPT5] = transition_pressure_dh(Cd, values["d_5"], rho, nu, Re_cr)      # round: D_h = d_5
    for k, port in enumerate("PTAB"):
        p[I_REST + k] = values[f"{port}_p0"]
    return p


# --- pilot stage: eqs 8-13 (defect 5) -------------------------------------------------------------------------
@njit(cache=True)
def pilot_flows(xs, p_P, p_T, p):
    """Pilot-stage flows (Q1, Q2, Q3, Q4, Q5) in m3/s for state ``xs`` and port pressures p_P, p_T (Pa).

    Q1, Q2: supply -> chambers 1, 2 through the inlet orifices (eqs 8-9); Q3, Q4: chambers 1, 2 -> drain chamber
    through the nozzle curtains pi d_f (x_i +- x_f), clamped at >= 0 (eqs 10-11), annular slots of hydraulic
    diameter 2 (x_i +- x_f); Q5: drain chamber -> return (eq 12). All orifices see cavitation-clamped pressures;
    each flow reverses with its pressure drop.
    """
    x_f = p[I_LF] * xs[S_THETA]                                            # eq 13
    P1 = cavitation_clamp(xs[S_P1])
    P2 = cavitation_clamp(xs[S_P2])
    P3 = cavitation_clamp(xs[S_P3])
    pP = cavitation_clamp(p_P)
    pT = cavitation_clamp(p_T)
    Q1 = orifice_flow(p[I_K0], pP - P1, p[I_DPT0])                         # eq 8
    Q2 = orifice_flow(p[I_K0], pP - P2, p[I_DPT0])                         # eq 9
    h3 = p[I_XI] + x_f
    h4 = p[I_XI] - x_f
    h3 = h3 if h3 > 0.0 else 0.0
    h4 = h4 if h4 > 0.0 else 0.0
    Q3 = area_orifice_flow(p[I_CD], math.pi * p[I_DF] * h3, slot_hydraulic_diameter(h3), p[I_RHO], p[I_NU],
                           p[I_RECR], P1 - P3)                                    # eq 10
    Q4 = area_orifice_flow(p[I_CD], math.pi * p[I_DF] * h4, slot_hydraulic_diameter(h4), p[I_RHO], p[I_NU],
                           p[I_RECR], P2 - P3)                                    # eq 11
    Q5 = orifice_flow(p[I_K5], P3 - pT, p[I_DPT5])                         # eq 12
    return Q1, Q2, Q3, Q4, Q5


# --- pilot/spool right-hand side: eqs 1-7, 16-18 (defects 1, 2, 3, 6) ------------------------------------------
@njit(cache=True)
def ehsv_rhs_core(xs, i, p_P, p_T, p, dxdt):
    """dx/dt of the EHSV state ``xs`` = [theta, omega, x, v, P1, P2, P3] (layout ``S_*``) into ``dxdt``.

    Inputs: current ``i`` (A), supply and return port pressures ``p_P``, ``p_T`` (Pa gauge); ``p`` packed
    parameters (``I_*``). Pure function of its arguments; the main stage does not act back on the spool.
    """
    theta = xs[S_THETA]
    omega = xs[S_OMEGA]
    x = xs[S_X]
    v = xs[S_V]
    P1 = xs[S_P1]
    P2 = xs[S_P2]
    P3 = xs[S_P3]
    L_f = p[I_LF]
    x_f = L_f * theta                                                      # eq 13

    # torque motor, eq 1
    T_m = p[I_KI] * i + p[I_KTHETA] * theta
    # feedback spring, eqs 4-6
    F_S = p[I_KS] * (p[I_LS] * theta + x)
    T_F = F_S * p[I_LS]
    # jet torque, eq 3 with the sign of defect 1 (restoring)
    T_P = p[I_AN] * (P2 - P1) * L_f
    # flapper limiter, eq 7 in the form of defect 3
    T_L = 0.0
    pen_f = abs(x_f) - p[I_XFL]
    if pen_f > 0.0:
        sgn = 1.0 if x_f > 0.0 else -1.0
        T_L = (p[I_KL] * pen_f * sgn + p[I_RF] * L_f * omega) * L_f
    # armature, eq 2
    dxdt[S_THETA] = omega
    dxdt[S_OMEGA] = (T_m - p[I_FTHETA] * omega - p[I_KT] * theta - T_L - T_P - T_F) / p[I_J]

    # spool with end stops, defect 2
    A_s = p[I_AS]
    x_max = p[I_XMAX]
    F_stop = 0.0
    if x > x_max:
        f = p[I_KSTOP] * (x - x_max) + p[I_RSTOP] * v
        F_stop = -f if f > 0.0 else 0.0
    elif x < -x_max:
        f = p[I_KSTOP] * (-x - x_max) - p[I_RSTOP] * v
        F_stop = f if f > 0.0 else 0.0
    dxdt[S_X] = v
    dxdt[S_V] = (A_s * (P2 - P1) - p[I_FS] * v - F_S + F_stop) / p[I_MS]

    # pilot chambers, eqs 16-18 in the form of defect 6
    Q1, Q2, Q3, Q4, Q5 = pilot_flows(xs, p_P, p_T, p)
    B = p[I_B]
    dxdt[S_P1] = effective_bulk_modulus(B, P1) / (p[I_V0] - A_s * x) * (Q1 - Q3 + A_s * v)
    dxdt[S_P2] = effective_bulk_modulus(B, P2) / (p[I_V0] + A_s * x) * (Q2 - Q4 - A_s * v)
    dxdt[S_P3] = effective_bulk_modulus(B, P3) / p[I_V3] * (Q3 + Q4 - Q5)


@njit(cache=True)
def ehsv_rhs(t, x, u, p, dxdt):
    """Integrator right-hand side: ``u`` = [i, p_P, p_T] held over the communication step."""
    ehsv_rhs_core(x, u[0], u[1], u[2], p, dxdt)


ehsv_advance = integrator.sdirk2_stepper(ehsv_rhs)
"""SDIRK2 specialised on :func:`ehsv_rhs` (the subsystem's ``kernel``), cached like every kernel."""


# --- main stage: eqs 14-15, defect 7 --------------------------------------------------------------------------
@njit(cache=True)
def overlap_length(x, r_e):
    """Length (m) of the laminar clearance channel of a land the spool overlaps by |x| (m): |x| for a sharp edge
    (the clearance is parallel from the sleeve's port edge to the land's edge), blended over the edge radius r_e
    (m), within which the land's rounded edge has not yet formed a parallel channel. The blend
    2 x^2/r_e - |x|^3/r_e^2 equals |x| with slope 1 at |x| = r_e and is 0 with slope 0 at null, so the closing
    land's law joins the open land's with a continuous slope; it lies below |x| by at most 4 r_e / 27."""
    a = abs(x)
    if a >= r_e:
        return a
    u = a / r_e
    return a * u * (2.0 - u)


@njit(cache=True)
def land_coefficients(x, p, K, dpt, R):
    """Orifice coefficients K (m3/(s.Pa^0.5)), transition pressures dpt (Pa) and series channel resistances R
    (Pa.s/m3) of lands [b, a, c, d].

    b: P->A, a: A->T, c: P->B, d: B->T; this zero-lapped spool's lands b, d open for x > 0, a, c for x < 0. An
    open land is an annular slot between the land's corner and the port's edge, of height sqrt(x^2 + c^2) (area
    w sqrt(x^2 + c^2)), R = 0. A closing land is overlapped by |x|: its leak enters the radial clearance, a slot of
    height c (area w c) (eq 14), and then flows along it, a laminar channel of resistance 12 mu L / (w c^3) over
    the overlap L = :func:`overlap_length` (|x| for |x| >= r_e) (mirrored for x < 0, eq 15). Hydraulic
    diameter of a slot: twice its height (fluid.slot_hydraulic_diameter). A spool eccentric by e_c c leaves
    the local gap c (1 + e_c cos phi) around the circumference; each element of it conducting on its own, the
    laminar conductances go with the mean of the gap's square (the slots: D_h scaled so that A D_h is) and the
    channel's with the mean of its cube (1 + 1.5 e_c^2, Merritt's eccentric annulus); the turbulent areas keep
    the mean gap.
    """
    w = p[I_W]
    c = p[I_C]
    e = p[I_EC]
    lam_entry = 1.0 + 0.5 * e * e                  # mean (h / c)^2 of the eccentric gap
    lam_channel = 1.0 + 1.5 * e * e                # mean (h / c)^3
    h_open = math.sqrt(x * x + c * c)
    dh_open = 2.0 * (x * x + lam_entry * c * c) / h_open if h_open > 0.0 else 0.0
    dh_closed = 2.0 * lam_entry * c
    if x > 0.0:
        h_bd, h_ac, dh_bd, dh_ac = h_open, c, dh_open, dh_closed
    else:
        h_bd, h_ac, dh_bd, dh_ac = c, h_open, dh_closed, dh_open
    Cd, rho, nu, Re_cr = p[I_CD], p[I_RHO], p[I_NU], p[I_RECR]
    s = Cd * math.sqrt(2.0 / rho)
    K[LAND_B] = s * w * h_bd
    K[LAND_D] = s * w * h_bd
    K[LAND_A] = s * w * h_ac
    K[LAND_C] = s * w * h_ac
    t_bd = transition_pressure_dh(Cd, dh_bd, rho, nu, Re_cr)
    t_ac = transition_pressure_dh(Cd, dh_ac, rho, nu, Re_cr)
    dpt[LAND_B] = t_bd
    dpt[LAND_D] = t_bd
    dpt[LAND_A] = t_ac
    dpt[LAND_C] = t_ac
    L = overlap_length(x, p[I_RE])
    r_closed = clearance_channel_resistance(rho * nu, w, c, L) / lam_channel if c > 0.0 else 0.0
    if x > 0.0:
        r_bd, r_ac = 0.0, r_closed
    else:
        r_bd, r_ac = r_closed, 0.0
    R[LAND_B] = r_bd
    R[LAND_D] = r_bd
    R[LAND_A] = r_ac
    R[LAND_C] = r_ac


@njit(cache=True)
def main_stage_flows(x, p_P, p_T, p_A, p_B, p):
    """Main-stage flows (Q_A, Q_B, Q_Pm, Q_Tm) in m3/s at spool position x (m) and port pressures (Pa).

    Q_A = Q_b - Q_a: into line A; Q_B = Q_d - Q_c: out of line B; Q_Pm = Q_b + Q_c: drawn from the supply by the
    main stage; Q_Tm = Q_a + Q_d: returned to tank by the main stage (the pilot adds Q1 + Q2 and Q5, see
    :func:`pilot_flows`). Pressures are cavitation-clamped here.
    """
    K = np.empty(4)
    dpt = np.empty(4)
    R = np.empty(4)
    land_coefficients(x, p, K, dpt, R)
    pP = cavitation_clamp(p_P)
    pT = cavitation_clamp(p_T)
    pA = cavitation_clamp(p_A)
    pB = cavitation_clamp(p_B)
    Qb = series_orifice_flow(K[LAND_B], pP - pA, dpt[LAND_B], R[LAND_B])
    Qa = series_orifice_flow(K[LAND_A], pA - pT, dpt[LAND_A], R[LAND_A])
    Qc = series_orifice_flow(K[LAND_C], pP - pB, dpt[LAND_C], R[LAND_C])
    Qd = series_orifice_flow(K[LAND_D], pB - pT, dpt[LAND_D], R[LAND_D])
    return Qb - Qa, Qd - Qc, Qb + Qc, Qa + Qd


# --- TLM port solve ---------------------------------------------------------------------------------------------
@njit(cache=True)
def _port_eval(pr, K, dpt, R, K0, dpt0, K5, dpt5, P1, P2, P3, q, jac):
    """Port flows q (from the valve into the C-side nodes) at port pressures pr, and dq/dp into ``jac``."""
    for k in range(4):
        q[k] = 0.0
        for j in range(4):
            jac[k, j] = 0.0
    for land in range(4):
        if land == LAND_B:
            n_from, n_to = PORT_P, PORT_A
        elif land == LAND_A:
            n_from, n_to = PORT_A, PORT_T
        elif land == LAND_C:
            n_from, n_to = PORT_P, PORT_B
        else:
            n_from, n_to = PORT_B, PORT_T
        dp = pr[n_from] - pr[n_to]
        f = series_orifice_flow(K[land], dp, dpt[land], R[land])
        g = series_orifice_flow_dp(K[land], dp, dpt[land], R[land], f)
        q[n_from] -= f
        q[n_to] += f
        jac[n_from, n_from] -= g
        jac[n_from, n_to] += g
        jac[n_to, n_from] += g
        jac[n_to, n_to] -= g
    # pilot draw Q1 + Q2 from P, pilot return Q5 into T (chamber pressures held)
    for Pk in (P1, P2):
        dp = pr[PORT_P] - Pk
        q[PORT_P] -= orifice_flow(K0, dp, dpt0)
        jac[PORT_P, PORT_P] -= orifice_flow_dp(K0, dp, dpt0)
    dp = P3 - pr[PORT_T]
    q[PORT_T] += orifice_flow(K5, dp, dpt5)
    jac[PORT_T, PORT_T] -= orifice_flow_dp(K5, dp, dpt5)


@njit(cache=True)
def _directional_gradient(pr, c, Z, free, q, d):
    """dPhi/dlambda along d: sum over free ports of F_k d_k / Z_k, with F_k = p_k - c_k - Z_k q_k."""
    s = 0.0
    for k in range(4):
        if free[k]:
            s += (pr[k] - c[k] - Z[k] * q[k]) / Z[k] * d[k]
    return s


@njit(cache=True)
def port_solve(xs, c, Z, p, guess, p_out, q_out):
    """Solve the four port pressures p_k = c_k + Z_k q_k(p) at ports [P, T, A, B] (layout ``PORT_*``).

    ``xs``: EHSV state (spool position and pilot pressures are used); ``c`` (Pa), ``Z`` (Pa.s/m3, >= 0): the
    C-side waves and impedances; ``guess``: starting pressures for ports with Z > 0 (ignored if not finite).
    Writes the port pressures into ``p_out`` and the flows from the valve into each node into ``q_out`` (P and T
    include the pilot flows). Z_k = 0 gives p_k = c_k. A port whose pressure would be below the vapour pressure is
    held at it (cavitation). Returns the Newton iteration count, or ``PORT_SOLVE_FAILED``.

    Method: F(p) = p - c - Z q(p) is Z times the gradient of the strictly convex potential
    Phi = sum (p_k - c_k)^2/(2 Z_k) + sum over orifices of the integral of their flow law, so the Newton direction
    descends Phi. Along it, Phi is convex in the step length lambda; lambda = 1 is taken unless the directional
    derivative has turned positive beyond half its initial magnitude, in which case regula falsi on the
    directional derivative finds a step with |dPhi/dlambda| <= |dPhi/dlambda(0)|/2 (this stops the oscillation
    of plain Newton across the square-root orifice law). Converged when every correction is below
    1e-12 |p| + 1e-6 Pa.
    """
    K = np.empty(4)
    dpt = np.empty(4)
    R = np.empty(4)
    land_coefficients(xs[S_X], p, K, dpt, R)
    K0, dpt0, K5, dpt5 = p[I_K0], p[I_DPT0], p[I_K5], p[I_DPT5]
    P1 = cavitation_clamp(xs[S_P1])
    P2 = cavitation_clamp(xs[S_P2])
    P3 = cavitation_clamp(xs[S_P3])
    free = np.zeros(4, dtype=np.bool_)
    pr = np.empty(4)
    for k in range(4):
        if Z[k] > 0.0:
            free[k] = True
            pr[k] = guess[k] if math.isfinite(guess[k]) else c[k]
        else:
            pr[k] = c[k]
        if pr[k] < P_VAPOUR_GAUGE:
            pr[k] = P_VAPOUR_GAUGE
    q = np.empty(4)
    jac = np.empty((4, 4))
    a = np.empty((4, 4))
    piv = np.empty(4, dtype=np.int64)
    d = np.empty(4)
    pt = np.empty(4)
    qt = np.empty(4)
    jt = np.empty((4, 4))
    iterations = 0
    for _active in range(5):
        _port_eval(pr, K, dpt, R, K0, dpt0, K5, dpt5, P1, P2, P3, q, jac)
        converged = not (free[0] or free[1] or free[2] or free[3])
        while not converged:
            iterations += 1
            if iterations > PORT_SOLVE_MAX_ITER:
                return PORT_SOLVE_FAILED
            for k in range(4):
                if free[k]:
                    d[k] = -(pr[k] - c[k] - Z[k] * q[k])
                    for j in range(4):
                        a[k, j] = -Z[k] * jac[k, j]
                    a[k, k] += 1.0
                else:
                    d[k] = 0.0
                    for j in range(4):
                        a[k, j] = 0.0
                    a[k, k] = 1.0
            if not integrator.lu_factor(a, piv):
                return PORT_SOLVE_FAILED
            integrator.lu_solve(a, piv, d)
            small = True
            for k in range(4):
                if not free[k]:
                    d[k] = 0.0
                elif abs(d[k]) > 1e-12 * abs(pr[k]) + 1e-6:
                    small = False
            g0 = _directional_gradient(pr, c, Z, free, q, d)
            lam = 1.0
            for k in range(4):
                pt[k] = pr[k] + d[k]
            _port_eval(pt, K, dpt, R, K0, dpt0, K5, dpt5, P1, P2, P3, qt, jt)
            g1 = _directional_gradient(pt, c, Z, free, qt, d)
            if not small and g0 < 0.0 and g1 > -0.5 * g0:
                lo, g_lo, hi, g_hi = 0.0, g0, 1.0, g1
                side = 0
                for _ls in range(40):
                    lam = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
                    for k in range(4):
                        pt[k] = pr[k] + lam * d[k]
                    _port_eval(pt, K, dpt, R, K0, dpt0, K5, dpt5, P1, P2, P3, qt, jt)
                    g = _directional_gradient(pt, c, Z, free, qt, d)
                    if abs(g) <= -0.5 * g0:
                        break
                    if g < 0.0:                # Illinois modification of regula falsi
                        lo, g_lo = lam, g
                        if side == -1:
                            g_hi *= 0.5
                        side = -1
                    else:
                        hi, g_hi = lam, g
                        if side == 1:
                            g_lo *= 0.5
                        side = 1
            for k in range(4):
                pr[k] = pt[k]
                q[k] = qt[k]
                if not math.isfinite(pr[k]):
                    return PORT_SOLVE_FAILED
                for j in range(4):
                    jac[k, j] = jt[k, j]
            converged = small
        cavitating = False
        for k in range(4):
            if free[k] and pr[k] < P_VAPOUR_GAUGE:
                free[k] = False
                pr[k] = P_VAPOUR_GAUGE
                cavitating = True
        if not cavitating:
            break
    _port_eval(pr, K, dpt, R, K0, dpt0, K5, dpt5, P1, P2, P3, q, jac)
    for k in range(4):
        p_out[k] = pr[k]
        q_out[k] = q[k]
    return iterations


@njit(cache=True)
def ehsv_outputs(xs, u, p, y):
    """All outputs into ``y`` (layout ``Y_*``) from state ``xs``, inputs ``u`` (declaration order) and ``p``.

    The previous port pressures in ``y`` are the Newton starting point. Returns the port-solve status.
    """
    c = np.empty(4)
    Z = np.empty(4)
    guess = np.empty(4)
    for k in range(4):
        c[k] = u[1 + 2 * k]
        Z[k] = u[2 + 2 * k]
        guess[k] = y[1 + 2 * k]
    pp = np.empty(4)
    qq = np.empty(4)
    status = port_solve(xs, c, Z, p, guess, pp, qq)
    if status < 0:
        return status
    for k in range(4):
        y[2 * k] = qq[k]
        y[2 * k + 1] = pp[k]
    state_outputs(xs, p, y)
    return status


@njit(cache=True)
def state_outputs(xs, p, y):
    """The outputs that are states (spool, armature, flapper tip, pilot pressures) into ``y``."""
    y[Y_X] = xs[S_X]
    y[Y_THETA] = xs[S_THETA]
    y[Y_XF] = p[I_LF] * xs[S_THETA]
    y[Y_P1] = xs[S_P1]
    y[Y_P2] = xs[S_P2]
    y[Y_P3] = xs[S_P3]


@njit(cache=True)
def pilot_null_pressures(p_s, p_T, p):
    """Steady pilot pressures (P_n = P1 = P2, P3) at x_f = 0 for supply p_s and return p_T (nested bisection)."""
    pS = cavitation_clamp(p_s)
    pT = cavitation_clamp(p_T)
    if pS <= pT:
        return pS, pS
    K0, dpt0, K5, dpt5 = p[I_K0], p[I_DPT0], p[I_K5], p[I_DPT5]
    a_n = math.pi * p[I_DF] * p[I_XI]
    d_n = slot_hydraulic_diameter(p[I_XI])
    Cd, rho, nu, Re_cr = p[I_CD], p[I_RHO], p[I_NU], p[I_RECR]
    lo3, hi3 = pT, pS
    Pn = 0.5 * (pS + pT)
    P3 = pT
    for _ in range(200):
        P3 = 0.5 * (lo3 + hi3)
        lo, hi = P3, pS
        for _inner in range(200):
            Pn = 0.5 * (lo + hi)
            r = orifice_flow(K0, pS - Pn, dpt0) - area_orifice_flow(Cd, a_n, d_n, rho, nu, Re_cr, Pn - P3)
            if r > 0.0:
                lo = Pn
            else:
                hi = Pn
            if hi - lo <= 1e-13 * pS:
                break
        g = 2.0 * area_orifice_flow(Cd, a_n, d_n, rho, nu, Re_cr, Pn - P3) - orifice_flow(K5, P3 - pT, dpt5)
        if g > 0.0:
            lo3 = P3
        else:
            hi3 = P3
        if hi3 - lo3 <= 1e-13 * pS:
            break
    return Pn, P3


# --- the compiled step on the frame (ehsm_physics.frame) -----------------------------------------------------------
@njit(cache=True)
def ehsv_frame_step(t, H, f, i):
    """``ServoValve.step`` on its frame, bit for bit the Python step: tlm.StartsAtRest's count of steps, the
    pilot/spool ODE with the current and the latest p_P, p_T held (``ServoValve._advance``), the port solve from the
    inputs held over the step (the lines at rest over the first), the finite check; the frame restored on failure."""
    if not frame.legal_step(t, H):
        return frame.STEP_REFUSED
    hwork, u, y, x, p, atol, extra, _, work, stats, iwork = frame.views(f, i)
    frame.save(f, i)
    extra[STEPS_SLOT] = min(extra[STEPS_SLOT] + 1.0, 2.0)
    if H != 0.0:
        ode_u = np.empty(3)
        ode_u[0] = u[0]
        ode_u[1] = y[Y_P_P]
        ode_u[2] = y[Y_T_P]
        if ehsv_advance(x, t, H, ode_u, p, atol, RTOL, hwork, stats, work, iwork) != integrator.OK:
            frame.restore(f, i)
            return frame.STEP_FAILED
    f[0] = t + H
    held = q_rest_inputs(u, 1, p[I_REST:I_REST + 4]) if extra[STEPS_SLOT] == 1.0 else u
    return frame.finish(f, i, y, ehsv_outputs(x, held, p, y) >= 0)


# --- the subsystem ------------------------------------------------------------------------------------------------
_PORT_DOC = {"P": "supply", "T": "return", "A": "motor line A", "B": "motor line B"}


def _port_inputs() -> tuple[Variable, ...]:
    start = {"P": 200e5, "T": 0.0, "A": 100e5, "B": 100e5}
    out: list[Variable] = []
    for port in "PTAB":
        out.append(Variable(f"{port}_c", "Pa", f"wave variable c of the C-side node at port {port} "
                            f"({_PORT_DOC[port]})", start[port], -1e9, 1e9))
        out.append(Variable(f"{port}_Zc", "Pa.s/m3", f"characteristic impedance at port {port} "
                            "(0: plain pressure input)", 0.0, 0.0, math.inf))
    return tuple(out)


def _port_outputs() -> tuple[Variable, ...]:
    out: list[Variable] = []
    for port in "PTAB":
        out.append(Variable(f"{port}_q", "m3/s", f"flow from the valve into the node at port {port} "
                            f"({_PORT_DOC[port]})"))
        out.append(Variable(f"{port}_p", "Pa", f"pressure at port {port}, c + Zc q (never below the vapour "
                            "pressure)"))
    return tuple(out)


class ServoValve(StartsAtRest, Subsystem):
    """Two-stage flapper-nozzle servo valve with mechanical feedback (Q-type at P, T, A, B; see module doc).

    Start-up: the armature and the spool centred, the pilot chambers at their null pressures for the rest pressures
    of ports P and T (``P_p0``, ``T_p0``), the port outputs those of lines at rest: parameters alone, whatever
    inputs a host set before the first step (tlm.StartsAtRest)."""

    name = "EHSV"
    parameters = EHSV_PARAMETERS
    inputs = (Variable("i", "A", "torque-motor current", 0.0, -0.1, 0.1),) + _port_inputs()
    outputs = _port_outputs() + (
        Variable("x", "m", "spool position (> 0 opens P->A and B->T)"),
        Variable("theta", "rad", "armature and flapper angle"),
        Variable("x_f", "m", "flapper tip displacement at the nozzles, L_f theta"),
        Variable("P1", "Pa", "pilot pressure, spool end chamber 1 (nozzle 1 side)"),
        Variable("P2", "Pa", "pilot pressure, spool end chamber 2 (nozzle 2 side)"),
        Variable("P3", "Pa", "pilot drain-chamber pressure"),
    )
    states = (
        Variable("theta", "rad", "armature angle", atol=1e-10),
        Variable("omega", "rad/s", "armature angular velocity", atol=1e-6),
        Variable("x", "m", "spool position", atol=1e-10),
        Variable("v", "m/s", "spool velocity", atol=1e-7),
        Variable("P1", "Pa", "pilot pressure, chamber 1", atol=10.0),
        Variable("P2", "Pa", "pilot pressure, chamber 2", atol=10.0),
        Variable("P3", "Pa", "pilot drain-chamber pressure", atol=10.0),
    )
    ports = tuple(Port(port, "Q", _PORT_DOC[port], rest=f"{port}_p0") for port in "PTAB")
    constraints = (
        Constraint("x_fL <= x_i", "the limiter must stop the flapper before it closes a nozzle"),
        Constraint("V_0 > pi * d_s ** 2 / 4 * (x_max + 1e-5)",
                   "the end-chamber volume must exceed the volume the spool sweeps, pi d_s^2/4 (x_max + 10 um)"),
        Constraint("K_theta < K_T + K_S * L_S ** 2",
                   "the armature would be statically unstable (magnetic spring above the mechanical stiffness)"),
    )
    rhs = staticmethod(ehsv_rhs)
    kernel = staticmethod(ehsv_advance)
    rtol = RTOL
    frame_step = staticmethod(ehsv_frame_step)

    def __init__(self, **overrides: float):
        self._ode_u = np.zeros(3)
        super().__init__(**overrides)

    def pack(self, values: Mapping[str, float]) -> np.ndarray:
        return pack_parameters(values)

    def initial_state(self) -> np.ndarray:
        """Null state at the rest pressures: armature and spool centred, pilot pressures at their steady values."""
        P_n, P_3 = pilot_null_pressures(self.values["P_p0"], self.values["T_p0"], self.p)
        x = np.zeros(N_STATES)
        x[S_P1] = P_n
        x[S_P2] = P_n
        x[S_P3] = P_3
        return x

    def reset_state(self) -> None:
        """Null state at the present inputs (t unchanged; the analyses' start at a given boundary): armature and
        spool centred, pilot pressures at their steady values for the port pressures those inputs give. The port
        outputs are then those of the inputs (as after a step), not those of lines at rest."""
        self.x[:] = 0.0
        self.hwork[:] = 0.0
        self._steps = 2
        self._set_pilot_null(self.u[1], self.u[3])
        self._set_pilot_null(self.y[Y_P_P], self.y[Y_T_P])    # at the solved port pressures

    def _set_pilot_null(self, p_s: float, p_T: float) -> None:
        P_n, P_3 = pilot_null_pressures(p_s, p_T, self.p)
        self.x[S_P1] = P_n
        self.x[S_P2] = P_n
        self.x[S_P3] = P_3
        self.update_outputs()

    def compute_outputs(self) -> None:
        if self._steps == 0:
            state_outputs(self.x, self.p, self.y)
            self._rest_port_outputs()
            return
        status = ehsv_outputs(self.x, self.step_inputs(), self.p, self.y)
        if status < 0:
            raise StepError(f"{self.name}: main-stage port solve did not converge at t = {self.t:g} s "
                            f"(inputs {dict(zip((v.name for v in self.inputs), self.u.tolist()))})")

    def _advance(self, t: float, H: float) -> None:
        """Pilot/spool ODE over [t, t + H] with i and the latest port pressures p_P, p_T held."""
        if H == 0.0:
            return
        self._ode_u[0] = self.u[0]
        self._ode_u[1] = self.y[Y_P_P]
        self._ode_u[2] = self.y[Y_T_P]
        self._integrate(t, H, self._ode_u)


STEPS_SLOT = ServoValve.slots()[0]["_steps"][0]
"""Where tlm.StartsAtRest's count of steps is in the frame's slots (read by :func:`ehsv_frame_step`)."""
