"""Lumped line chambers between the servo valve and the motor (paper eqs 30-31, physics notes defect 11).

The oil between the valve's ports A, B and the motor's kidney ports is two volumes V_A, V_B. Corrected form:

    (V_A / B) dP_A/dt = Q_A - sum_i Q_in,i        Q_A: from the valve into line A; Q_in,i: from line A into chamber i
    (V_B / B) dP_B/dt = sum_i Q_dr,i - Q_B        Q_dr,i: from chamber i into line B; Q_B: from line B back to the valve

In the co-simulation the same volumes are the motor's TLM lines (``Zc = B T / V``, :func:`line_impedance`); the
lumped form here serves the monolithic reference model, which keeps P_A and P_B as states.

Every volume of the project's hydraulic chambers (lines and motor pistons) uses :func:`volume_pressure_rate`:
the effective bulk modulus of :mod:`ehsm_physics.fluid` (cavitation knee) plus a vapour barrier: while oil is
being drawn out, the pressure rate fades to zero over the last ``VAPOUR_BAND`` above vacuum, so the continuous
model cannot fall below vacuum (the volume fills with vapour instead); it recovers at once when flow returns.
An integrator overshoot below vacuum is pulled back by a stiff restoring term (``VAPOUR_RELAX``).
"""
from __future__ import annotations

from numba import njit

from .fluid import BULK_FLOOR, CAVITATION_KNEE, P_ATM, effective_bulk_modulus
from .params import positive
from .tlm import line_impedance

__all__ = ["LINE_PARAMETERS", "VAPOUR_BAND", "volume_pressure_rate", "volume_pressure_rate_partials",
           "line_pressure_rates", "line_impedance"]

VAPOUR_BAND = 100.0
"""Absolute pressure, Pa, over which the rate of a volume being emptied fades to zero at vacuum."""

VAPOUR_RELAX = 1e9
"""Rate, 1/s, at which a pressure found below vacuum returns to it. The exact solution never gets there, but an
integrator stage can step over the barrier; this stiff restoring term (no volume to speak of: B_eff is 1e-4 B
there) keeps such an overshoot at the level of a few Pa for substeps up to 1e-5 s."""

LINE_PARAMETERS = (
    positive("V_A", 5e-6, "m3", "line volume between valve port A and the motor's A-kidney", "chosen", hi=1e-2,
             note="manifold-mounted valve; about 2e-5 m3 for a 0.5 m hose"),
    positive("V_B", 5e-6, "m3", "line volume between valve port B and the motor's B-kidney", "chosen", hi=1e-2,
             note="manifold-mounted valve; about 2e-5 m3 for a 0.5 m hose"),
)
"""The two line volumes (physics notes, motor table)."""


@njit(cache=True)
def volume_pressure_rate(B, V, p, q_net):
    """dp/dt (Pa/s) of a volume V (m3) at gauge pressure p (Pa) with net inflow q_net (m3/s).

    (V / B_eff(p)) dp/dt = q_net with the cavitation bulk modulus; for q_net < 0 the rate is further scaled by
    p_abs / VAPOUR_BAND below VAPOUR_BAND absolute, and is zero at or below vacuum; below vacuum (reachable only
    by an integrator overshoot) the pressure relaxes back at VAPOUR_RELAX.
    """
    rate = effective_bulk_modulus(B, p) * q_net / V
    p_abs = p + P_ATM
    if p_abs < VAPOUR_BAND:
        if q_net < 0.0:
            rate *= (p_abs if p_abs > 0.0 else 0.0) / VAPOUR_BAND
        if p_abs < 0.0:
            rate -= VAPOUR_RELAX * p_abs
    return rate


@njit(cache=True)
def volume_pressure_rate_partials(B, V, p, q_net):
    """(d rate / dp, d rate / dq_net) of :func:`volume_pressure_rate` at (p, q_net), V held; one-sided (from above
    in p, from above in q_net) at the law's kinks: the cavitation knee, the vapour band, vacuum and q_net = 0."""
    p_abs = p + P_ATM
    Be = effective_bulk_modulus(B, p)
    dBe = B * (1.0 - BULK_FLOOR) / CAVITATION_KNEE if 0.0 <= p_abs < CAVITATION_KNEE else 0.0
    d_p = dBe * q_net / V
    d_q = Be / V
    if p_abs < VAPOUR_BAND:
        if q_net < 0.0:
            s = (p_abs if p_abs > 0.0 else 0.0) / VAPOUR_BAND
            d_p = d_p * s + (Be * q_net / V) * (1.0 / VAPOUR_BAND if p_abs >= 0.0 else 0.0)
            d_q *= s
        if p_abs < 0.0:
            d_p -= VAPOUR_RELAX
    return d_p, d_q


@njit(cache=True)
def line_pressure_rates(B, V_A, V_B, p_A, p_B, Q_A, Q_in, Q_dr, Q_B):
    """(dP_A/dt, dP_B/dt) in Pa/s of the two lines; eqs 30-31 in the corrected form of defect 11.

    Q_A: valve -> line A; Q_in: line A -> all chambers (sum of eq 19); Q_dr: all chambers -> line B (sum of eq 20);
    Q_B: line B -> valve. All in m3/s.
    """
    return (volume_pressure_rate(B, V_A, p_A, Q_A - Q_in),   # eq 30 (defect 11)
            volume_pressure_rate(B, V_B, p_B, Q_dr - Q_B))   # eq 31 (defect 11)
