"""The shared foundation: parameter declarations, orifice laws, the implicit integrator."""
import math

import numpy as np
import pytest
from numba import njit

from ehsm_physics import fluid, integrator
from ehsm_physics.params import Param, ParameterError, ParameterSet, positive


# --- parameters -----------------------------------------------------------------------------------------------
SET = ParameterSet("Demo", [
    positive("V", 1e-6, "m3", "a volume", "chosen"),
    Param("x_i", 30e-6, "m", "a gap", "paper", lo=0.0, hi=1e-3),
])


def test_resolve_overrides_by_name():
    values = SET.resolve({"V": 2e-6})
    assert values["V"] == 2e-6 and values["x_i"] == 30e-6


@pytest.mark.parametrize("override, words", [
    ({"V": -1.0}, ["V = -1", "(0, inf] m3"]),
    ({"V": 0.0}, ["V = 0", "(0, inf]"]),
    ({"V": float("nan")}, ["V = nan", "not finite"]),
    ({"V": "abc"}, ["not a number"]),
    ({"W": 1.0}, ["W: unknown parameter"]),
])
def test_bad_values_name_parameter_and_range(override, words):
    with pytest.raises(ParameterError) as err:
        SET.resolve(override)
    for w in words:
        assert w in str(err.value)


def test_every_problem_reported_at_once():
    with pytest.raises(ParameterError) as err:
        SET.resolve({"V": -1.0, "x_i": 1.0, "W": 0})
    msg = str(err.value)
    assert "V = -1" in msg and "x_i = 1" in msg and "W: unknown" in msg


def test_provenance_must_be_declared():
    with pytest.raises(ValueError):
        Param("a", 1.0, "m", "x", "guessed")


# --- orifice laws ---------------------------------------------------------------------------------------------
K = fluid.orifice_coefficient(0.61, 1e-6, 867.0)
DPT = fluid.transition_pressure_dh(0.61, fluid.round_hydraulic_diameter(1e-6), 867.0, 32e-6, 12.0)


def test_orifice_is_turbulent_far_from_zero_and_odd():
    # (dp^2 + dp_t^2)^(1/4) differs from sqrt(dp) by a relative 0.25 (dp_t/dp)^2 = 2.5e-9 at dp = 1e4 dp_t.
    for dp in (1e4 * DPT, 1e6):
        q = fluid.orifice_flow(K, dp, DPT)
        assert q == pytest.approx(K * math.sqrt(dp), rel=0.25 * (DPT / dp) ** 2 + 1e-12)
        assert fluid.orifice_flow(K, -dp, DPT) == -q


def test_orifice_slope_finite_at_zero_and_matches_finite_difference():
    assert fluid.orifice_flow_dp(K, 0.0, DPT) == pytest.approx(K / math.sqrt(DPT), rel=1e-12)
    for dp in (-3e5, -DPT, 0.3 * DPT, 2e6):
        h = 1e-6 * max(abs(dp), DPT)
        fd = (fluid.orifice_flow(K, dp + h, DPT) - fluid.orifice_flow(K, dp - h, DPT)) / (2 * h)
        assert fluid.orifice_flow_dp(K, dp, DPT) == pytest.approx(fd, rel=1e-6)


def test_hydraulic_diameter_is_4A_over_P():
    # Round hole of diameter d: A = pi d^2 / 4, P = pi d. Annular slot of height h around the circumference w:
    # A = w h, P = 2 w. Closed orifices have none.
    d = 0.245e-3
    assert fluid.round_hydraulic_diameter(math.pi * d * d / 4.0) == pytest.approx(d, rel=1e-15)
    w, h = 14.45e-3, 3e-6
    assert fluid.slot_hydraulic_diameter(h) == pytest.approx(4.0 * (w * h) / (2.0 * w), rel=1e-15)
    assert fluid.round_hydraulic_diameter(0.0) == 0.0 and fluid.slot_hydraulic_diameter(-1e-9) == 0.0


def test_transition_is_the_critical_reynolds_number_on_the_hydraulic_diameter():
    # At dp_t the turbulent law's velocity Cd sqrt(2 dp_t / rho) is Re_cr nu / D_h (to round-off).
    for d_h in (6e-6, 60e-6, 0.6e-3):
        dpt = fluid.transition_pressure_dh(0.61, d_h, 867.0, 32e-6, 12.0)
        assert 0.61 * math.sqrt(2.0 * dpt / 867.0) * d_h / 32e-6 == pytest.approx(12.0, rel=1e-13)
    # a closed land (3 um clearance over w = 14.45 mm): 48 bar on its own D_h = 2c, 3 kPa on the round hole of
    # its area (issue 22)
    w, c = 14.45e-3, 3e-6
    assert fluid.transition_pressure_dh(0.61, 2 * c, 867.0, 32e-6, 12.0) == pytest.approx(47.7e5, rel=1e-3)
    assert fluid.transition_pressure_dh(0.61, fluid.round_hydraulic_diameter(w * c), 867.0, 32e-6,
                                        12.0) == pytest.approx(3.1e3, rel=0.02)


def test_laminar_limit_is_linear_in_area_and_hydraulic_diameter():
    # For dp << dp_t: q = K dp / sqrt(dp_t) = 2 Cd^2 A D_h dp / (Re_cr mu), mu = rho nu (docs/model.md); the
    # relative correction is (dp/dp_t)^2 / 4 = 2.5e-7 at dp = 1e-3 dp_t: tolerance 1e-6.
    mu = 867.0 * 32e-6
    for area, d_h in ((4.335e-8, 6e-6), (4.7e-8, 60e-6), (1e-6, fluid.round_hydraulic_diameter(1e-6))):
        dp = 1e-3 * fluid.transition_pressure_dh(0.61, d_h, 867.0, 32e-6, 12.0)
        q = fluid.area_orifice_flow(0.61, area, d_h, 867.0, 32e-6, 12.0, dp)
        assert q == pytest.approx(2.0 * 0.61 ** 2 * area * d_h * dp / (12.0 * mu), rel=1e-6)


def test_zero_area_gives_zero_flow():
    assert fluid.area_orifice_flow(0.61, 0.0, 0.0, 867.0, 32e-6, 12.0, 1e7) == 0.0


@pytest.mark.parametrize("c1, c2, Z1, Z2", [(90e5, 0.0, 1.5e7, 0.0), (0.0, 90e5, 3e9, 3e9), (1e5, 0.9e5, 1e10, 0.0),
                                            (50e5, 49.99e5, 0.0, 0.0)])
def test_tlm_orifice_solves_node_equations(c1, c2, Z1, Z2):
    q = fluid.tlm_orifice_flow(K, c1, Z1, c2, Z2, DPT)
    p1, p2 = c1 - Z1 * q, c2 + Z2 * q
    # the flow is the orifice flow at the node pressures it produces, to round-off of the scalar solve
    assert q == pytest.approx(fluid.orifice_flow(K, p1 - p2, DPT), rel=1e-12, abs=1e-20)


def test_tlm_orifice_matches_hopsan_closed_form_when_turbulent():
    c1, c2, Z = 90e5, 0.0, 1.5e7
    q = fluid.tlm_orifice_flow(K, c1, Z, c2, 0.0, DPT)
    hopsan = K * (math.sqrt(c1 - c2 + Z * Z * K * K / 4) - Z * K / 2)
    # the regularisation changes the law by a relative (dp_t/dp)^2/4 ~ 1e-10 here
    assert q == pytest.approx(hopsan, rel=1e-8)


def test_clearance_channel_is_merritts_concentric_annulus():
    # Merritt ch. 4: laminar leakage of a concentric annular clearance of diameter d, radial gap c, length L:
    # q = pi d c^3 dp / (12 mu L) (c << d); the channel resistance is its inverse with w = pi d.
    mu, d, c, L, dp = 867.0 * 32e-6, 5e-3, 3e-6, 2e-4, 35e5
    R = fluid.clearance_channel_resistance(mu, math.pi * d, c, L)
    assert dp / R == pytest.approx(math.pi * d * c ** 3 * dp / (12.0 * mu * L), rel=1e-14)
    assert fluid.clearance_channel_resistance(mu, math.pi * d, c, 0.0) == 0.0
    assert fluid.clearance_channel_resistance(mu, math.pi * d, 0.0, L) == math.inf


@pytest.mark.parametrize("R_ratio", [0.0, 0.1, 1.0, 10.0, 1e3])
@pytest.mark.parametrize("dp_ratio", [-1e5, -10.0, 1e-3, 10.0, 1e5])
def test_series_orifice_and_resistance(R_ratio, dp_ratio):
    # q = f(dp - R q): the orifice sees what the resistance leaves. dp in units of the orifice's transition
    # pressure and R in units of its laminar resistance sqrt(dp_t)/K, so that every regime is met. Reference: the
    # same equation bracketed by scipy's brentq (the kernel uses safeguarded Newton), to 1e-12.
    from scipy.optimize import brentq
    dp, R = dp_ratio * DPT, R_ratio * math.sqrt(DPT) / K
    q = fluid.series_orifice_flow(K, dp, DPT, R)
    q_open = fluid.orifice_flow(K, dp, DPT)
    reference = brentq(lambda v: v - fluid.orifice_flow(K, dp - R * v, DPT), min(0.0, q_open), max(0.0, q_open),
                       xtol=1e-30, rtol=1e-14)
    assert q == pytest.approx(reference, rel=1e-12)
    # both laminar (|dp| << dp_t): resistances add, q = dp / (sqrt(dp_t)/K + R), to (dp/dp_t)^2/4 = 2.5e-7
    if abs(dp_ratio) <= 1e-3:
        assert q == pytest.approx(dp / (math.sqrt(DPT) / K + R), rel=1e-6)
    # slope g / (1 + R g) at the orifice's own drop, against a central difference (the law is smooth)
    h = 1e-5 * abs(dp)
    fd = (fluid.series_orifice_flow(K, dp + h, DPT, R) - fluid.series_orifice_flow(K, dp - h, DPT, R)) / (2 * h)
    assert fluid.series_orifice_flow_dp(K, dp, DPT, R, q) == pytest.approx(fd, rel=1e-6)


def test_series_with_closed_channel_is_closed():
    assert fluid.series_orifice_flow(K, 90e5, DPT, math.inf) == 0.0
    assert fluid.series_orifice_flow_dp(K, 90e5, DPT, math.inf, 0.0) == 0.0


def test_bulk_modulus_falls_towards_vacuum_only():
    B = 1.5e9
    assert fluid.effective_bulk_modulus(B, 0.0) == B
    assert fluid.effective_bulk_modulus(B, -fluid.P_ATM) == pytest.approx(B * fluid.BULK_FLOOR)
    assert fluid.effective_bulk_modulus(B, -2 * fluid.P_ATM) == pytest.approx(B * fluid.BULK_FLOOR)
    assert fluid.cavitation_clamp(-5e5) == fluid.P_VAPOUR_GAUGE


# --- integrator -----------------------------------------------------------------------------------------------
@njit(cache=True)
def prothero_robinson(t, x, u, p, dxdt):
    """x' = -lam (x - cos t) - sin t: exact solution cos t for x(0) = 1, stiffness lam = p[0]."""
    dxdt[0] = -p[0] * (x[0] - math.cos(t)) - math.sin(t)
    dxdt[1] = x[0] - u[0] * x[1]


def _run(stepper, lam, rtol, H=1e-3, n=200):
    x = np.array([1.0, 0.0])
    hw, st = np.zeros(1), np.zeros(4, np.int64)
    u, p, atol = np.array([0.5]), np.array([lam]), np.array([1e-10, 1e-10])
    for k in range(n):
        assert stepper(prothero_robinson, x, k * H, H, u, p, atol, rtol, hw, st) == integrator.OK
    return x, st


def _exact_x1(t):
    # x1' = cos t - 0.5 x1, x1(0) = 0
    return (0.5 * math.cos(t) + math.sin(t) - 0.5 * math.exp(-0.5 * t)) / 1.25


# Error control is per step: the global error is bounded by the number of steps times the local tolerance
# (200 x 1e-7 x |x| <= 2e-5). SDIRK2 (second order) does far better than that bound; backward Euler (first
# order, step-doubling control) uses most of it.
@pytest.mark.parametrize("stepper, bound", [(integrator.advance_sdirk2, 1e-6), (integrator.advance_euler, 2e-5)])
@pytest.mark.parametrize("lam", [1.0, 1e8])
def test_integrators_meet_tolerance_on_stiff_problem(stepper, bound, lam):
    x, stats = _run(stepper, lam, rtol=1e-7)
    t = 0.2
    assert abs(x[0] - math.cos(t)) < bound
    assert abs(x[1] - _exact_x1(t)) < bound


def test_sdirk2_error_falls_with_tolerance():
    errs = [abs(_run(integrator.advance_sdirk2, 10.0, rtol)[0][1] - _exact_x1(0.2)) for rtol in (1e-4, 1e-6, 1e-8)]
    assert errs[0] > errs[1] > errs[2]


def test_failure_leaves_state_unchanged():
    @njit
    def bad(t, x, u, p, dxdt):
        dxdt[0] = math.nan if t > 0.5e-3 else -x[0]

    x = np.array([1.0])
    code = integrator.advance_sdirk2(bad, x, 0.0, 1e-3, np.zeros(1), np.zeros(1), np.array([1e-9]), 1e-6,
                                     np.zeros(1), np.zeros(4, np.int64))
    assert code != integrator.OK and x[0] == 1.0


def test_restart_from_saved_substep_is_bit_identical():
    x, hw, st = np.array([1.0, 0.0]), np.zeros(1), np.zeros(4, np.int64)
    args = (np.array([0.5]), np.array([1e6]), np.array([1e-10, 1e-10]), 1e-6)
    integrator.advance_sdirk2(prothero_robinson, x, 0.0, 1e-3, args[0], args[1], args[2], args[3], hw, st)
    saved_x, saved_h = x.copy(), hw.copy()
    runs = []
    for _ in range(2):
        xr, hr = saved_x.copy(), saved_h.copy()
        for k in range(1, 5):
            integrator.advance_sdirk2(prothero_robinson, xr, k * 1e-3, 1e-3, *args, hr, st)
        runs.append(xr)
    assert np.array_equal(runs[0], runs[1])
