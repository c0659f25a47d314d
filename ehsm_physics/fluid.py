"""Fluid properties and the orifice laws every subsystem shares.

Pressures are gauge pressures in Pa (tank = 0); the absolute pressure is ``p + P_ATM``.

Orifice (resolved form of paper eqs 8-12, 19-20; physics notes, defect 8): turbulent flow with reversible
sign, regularised near zero pressure drop in the form Simscape uses,

    q = K dp / (dp^2 + dp_t^2)^(1/4),     K = Cd A sqrt(2 / rho),

which tends to K sgn(dp) sqrt(|dp|) for |dp| >> dp_t and is linear (laminar) with a finite slope for
|dp| << dp_t. The transition pressure follows from a critical Reynolds number Re = v D_h / nu on the orifice's own
hydraulic diameter D_h = 4 A / P (A the flow area, P its wetted perimeter):

    dp_t = (rho / 2) (Re_cr nu / (Cd D_h))^2,
    round hole of diameter d:                   D_h = d = sqrt(4 A / pi)     (:func:`round_hydraulic_diameter`)
    annular slot of height h (A = w h, P = 2 w): D_h = 2 h                    (:func:`slot_hydraulic_diameter`)

The slot form is the one for the flapper-nozzle curtain (h = x_i +- x_f) and the spool's metering lands
(h = sqrt(x^2 + c^2)). Below dp_t the law is q = K dp / sqrt(dp_t) = 2 Cd^2 A D_h dp / (Re_cr mu), mu = rho nu;
for a slot that is 4 Cd^2 w h^2 dp / (Re_cr mu), Merritt's laminar leakage of a clearance, pi w h^2 dp / (32 mu),
times 128 Cd^2 / (pi Re_cr) = 1.26 (Cd = 0.61, Re_cr = 12). The diameter of the round hole of the same area,
sqrt(4 w h / pi), would be 39 times 2 h for a closed land and put its transition at 3 kPa instead of 48 bar
(docs/model.md).

Cavitation (no negative absolute pressures): the pressure seen by an orifice is clamped at the vapour
pressure, and a volume's effective bulk modulus falls linearly to a small floor as the absolute pressure
approaches zero, so that no flow balance can drive a chamber below vacuum.
"""
from __future__ import annotations

import math

from numba import njit

from .params import Param, positive

P_ATM = 1.01325e5
"""Atmospheric pressure, Pa; gauge pressure + P_ATM = absolute pressure."""

P_VAPOUR_GAUGE = -P_ATM
"""Gauge pressure at which the oil cavitates (vapour pressure taken as 0 Pa absolute)."""

CAVITATION_KNEE = 0.5e5
"""Absolute pressure, Pa, below which the effective bulk modulus falls towards its floor."""

BULK_FLOOR = 1e-4
"""Floor of the effective bulk modulus, as a fraction of B, reached at zero absolute pressure."""

FLUID_PARAMETERS = (
    positive("B", 1.5e9, "Pa", "effective bulk modulus of the oil", "paper", hi=1e11),
    positive("rho", 867.0, "kg/m3", "oil density", "paper", hi=2e3),
    positive("nu", 32e-6, "m2/s", "kinematic viscosity (ISO VG 32 at 40 C)", "chosen", hi=1e-2),
    positive("Cd", 0.61, "1", "orifice discharge coefficient (Merritt)", "chosen", hi=1.5),
    positive("Re_cr", 12.0, "1", "critical Reynolds number v D_h/nu of the orifice laminar/turbulent transition "
             "(D_h = 4A/P, the orifice's own hydraulic diameter)", "chosen",
             hi=1e4),
)
"""Fluid parameters every hydraulic subsystem declares (each FMU carries its own copy)."""


def fluid_params(extra: tuple[Param, ...]) -> tuple[Param, ...]:
    """The fluid parameters followed by a subsystem's own."""
    return FLUID_PARAMETERS + tuple(extra)


def orifice_coefficient(Cd: float, area: float, rho: float) -> float:
    """K = Cd A sqrt(2 / rho), in m3/(s Pa^0.5)."""
    return Cd * area * math.sqrt(2.0 / rho)


@njit(cache=True)
def round_hydraulic_diameter(area):
    """Hydraulic diameter 4A/P of a round hole of area ``area`` (m2): its diameter sqrt(4 A / pi), m."""
    return math.sqrt(4.0 * area / math.pi) if area > 0.0 else 0.0


@njit(cache=True)
def slot_hydraulic_diameter(height):
    """Hydraulic diameter 4A/P of an annular slot of height ``height`` (m) around a full circumference w
    (A = w h, P = 2 w, no side edges): 2 h, m."""
    return 2.0 * height if height > 0.0 else 0.0


@njit(cache=True)
def transition_pressure_dh(Cd, d_h, rho, nu, Re_cr):
    """dp_t (Pa) of the regularised orifice of hydraulic diameter ``d_h`` (m): the pressure drop at which the
    turbulent law's velocity Cd sqrt(2 dp / rho) reaches Re_cr nu / d_h. 1 Pa for a closed orifice (its flow is
    zero whatever dp_t; the value only keeps the law's denominator positive)."""
    if d_h <= 0.0:
        return 1.0
    v = Re_cr * nu / (Cd * d_h)
    return 0.5 * rho * v * v


@njit(cache=True)
def orifice_flow(K, dp, dp_t):
    """Regularised turbulent orifice flow (m3/s) for coefficient K and pressure drop dp (Pa)."""
    if K <= 0.0:
        return 0.0
    return K * dp / (dp * dp + dp_t * dp_t) ** 0.25


@njit(cache=True)
def orifice_flow_dp(K, dp, dp_t):
    """Derivative of :func:`orifice_flow` with respect to dp, m3/(s Pa); always >= 0."""
    if K <= 0.0:
        return 0.0
    s = dp * dp + dp_t * dp_t
    return K * (0.5 * dp * dp + dp_t * dp_t) / s ** 1.25


@njit(cache=True)
def area_orifice_flow(Cd, area, d_h, rho, nu, Re_cr, dp):
    """Orifice flow (m3/s) for a geometric area (m2) and hydraulic diameter (m): K and dp_t computed here."""
    if area <= 0.0:
        return 0.0
    K = Cd * area * math.sqrt(2.0 / rho)
    return orifice_flow(K, dp, transition_pressure_dh(Cd, d_h, rho, nu, Re_cr))


@njit(cache=True)
def cavitation_clamp(p):
    """Pressure an orifice sees: never below the vapour pressure (gauge, Pa)."""
    return p if p > P_VAPOUR_GAUGE else P_VAPOUR_GAUGE


@njit(cache=True)
def effective_bulk_modulus(B, p):
    """Bulk modulus of a volume at gauge pressure p: B, falling linearly to B*BULK_FLOOR at vacuum."""
    p_abs = p + P_ATM
    if p_abs >= CAVITATION_KNEE:
        return B
    frac = p_abs / CAVITATION_KNEE
    if frac < 0.0:
        frac = 0.0
    return B * (BULK_FLOOR + (1.0 - BULK_FLOOR) * frac)


@njit(cache=True)
def tlm_orifice_flow(K, c1, Z1, c2, Z2, dp_t):
    """Flow from TLM node 1 to TLM node 2 through an orifice, with p_i = c_i + Z_i q_i (q_i into node i).

    With q the flow 1 -> 2: p1 = c1 - Z1 q, p2 = c2 + Z2 q, so q solves q = f(c1 - c2 - (Z1 + Z2) q) with f
    the regularised orifice law. The left side rises and the right side falls in q, so the root is unique;
    it is the orifice in series with the resistance Z1 + Z2 (:func:`series_orifice_flow`). For the unregularised
    law this is Hopsan's closed form q = K (sqrt(dc + Z^2 K^2 / 4) - Z K / 2).
    """
    return series_orifice_flow(K, c1 - c2, dp_t, Z1 + Z2)


@njit(cache=True)
def clearance_channel_resistance(mu, width, gap, length):
    """Laminar resistance (Pa.s/m3) of a clearance channel of gap ``gap``, width ``width`` (the circumference of an
    annulus whose gap is much smaller than its radius) and flow length ``length``: plane Poiseuille flow,
    q = width gap^3 dp / (12 mu length) (Merritt, Hydraulic Control Systems, ch. 4: leakage of a concentric annular
    clearance). 0 for a channel of no length; infinite (returned as inf) for a closed gap."""
    if length <= 0.0:
        return 0.0
    if gap <= 0.0:
        return math.inf
    return 12.0 * mu * length / (width * gap * gap * gap)


@njit(cache=True)
def series_orifice_flow(K, dp, dp_t, R):
    """Flow (m3/s) through the regularised orifice (K, dp_t) in series with a linear resistance R (Pa.s/m3):
    q = f(dp - R q), solved by safeguarded Newton from the tightest of three upper bounds (2-4 iterations). The one
    solver of the orifice between TLM nodes too (:func:`tlm_orifice_flow`)."""
    if R <= 0.0:
        return orifice_flow(K, dp, dp_t)
    if not R < math.inf or K <= 0.0 or dp == 0.0:
        return 0.0
    q_hi = orifice_flow(K, dp, dp_t)
    lo = 0.0 if q_hi > 0.0 else q_hi
    hi = q_hi if q_hi > 0.0 else 0.0
    # Start on the far side of the root, where Newton on the convex q - f(dp - R q) (f concave, odd) converges
    # monotonically. Each of these bounds |q| from above: the laminar series flow dp / (R + sqrt(dp_t)/K)
    # (f(d) <= f'(0) d), Hopsan's closed form of the square-root law (f(d) <= K sqrt(d)), the flow without R.
    q_lam = dp / (R + math.sqrt(dp_t) / K)
    q_sqrt = math.copysign(K * (math.sqrt(abs(dp) + R * R * K * K / 4.0) - R * K / 2.0), dp)
    q = q_lam if abs(q_lam) < abs(q_hi) else q_hi
    if abs(q_sqrt) < abs(q):
        q = q_sqrt
    t2 = dp_t * dp_t
    for _ in range(60):
        d = dp - R * q
        s = d * d + t2
        r4 = math.sqrt(math.sqrt(s))               # s^(1/4): the law and its slope from one root
        g = q - K * d / r4
        if g > 0.0:
            hi = q
        else:
            lo = q
        q_new = q - g / (1.0 + R * K * (0.5 * d * d + t2) / (s * r4))
        if abs(q_new - q) <= 1e-14 * (abs(q) + 1e-18) + 1e-22:
            return q_new
        if not (lo < q_new < hi):
            q_new = 0.5 * (lo + hi)
        q = q_new
    return q


@njit(cache=True)
def series_orifice_flow_dp(K, dp, dp_t, R, q):
    """dq/d(dp) of :func:`series_orifice_flow` at its solution q: g / (1 + R g), g the orifice's slope at its own
    pressure drop dp - R q."""
    if R <= 0.0:
        return orifice_flow_dp(K, dp, dp_t)
    if not R < math.inf:
        return 0.0
    g = orifice_flow_dp(K, dp - R * q, dp_t)
    return g / (1.0 + R * g)
