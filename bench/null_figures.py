"""Figures of the servo axis near null that depend on the orifices' laminar transition (issue 22).

Prints, for the physics as it stands in the checkout it is run from:

1. the spool's null leakage with the load blocked (A = B = p_s / 2, the four lands closed to the clearance c) at
   several supply pressures, its local exponent n = d ln Q / d ln p_s, and Merritt's laminar critical-centre
   leakage Q_M = pi c^2 w p_s / (32 mu) at the same clearance and supply;
2. the blocked-load pressure sensitivity: the largest slope d p_L / dx of p_L(x) = p_A - p_B with Q_A = Q_B = 0,
   against the all-laminar prediction with the overlap channel (docs/model.md: L = |x| blended over the edge
   radius r_e) and Merritt's
   K_p0 = 32 mu Cd sqrt(p_s/rho) / (pi c^2);
3. the settled null line pressure at 200 bar (spool centred, the line's valve leakage in balance with the leakage
   of the four chambers a line feeds at theta_m = 0) and the valve's total draw at null (spool and pilot);
4. closed-loop step metrics of both controllers on the monolithic reference model (scipy Radau), in three set-ups:
   "validation" (docs/validation.md: constant 200 bar supply, chambers and lines at the settled null pressure,
   1 rad set-point step at 20 ms, 0.3 s horizon), "report" (the same, chambers and lines at ehsm_report.paper.P_C0,
   the start the validation report uses) and "default" (scenarios/default.toml: the HPS with its
   parameters charging from rest, step at 50 ms, stop 0.35 s).

Gains and supply parameters are read from scenarios/default.toml, nothing is typed here. To compare two versions of
the physics, run it from each (issue 22: the figures before and after are in the issue's closing note). Run from
the checkout:
``PYTHONPATH=. python bench/null_figures.py [--rtol 1e-8] [--skip-closed-loop]``.
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from ehsm.results.metrics import step_metrics
from ehsm.scenario.reader import read_document
from ehsm_physics import motor as mot
from ehsm_physics import servo_valve as sv
from ehsm_physics.reference import ReferenceModel

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ROOT / "scenarios" / "default.toml"
SUPPLIES = (5e5, 10e5, 20e5, 50e5, 100e5, 200e5)


def spool_null_leakage(valve: sv.ServoValve, p_s: float) -> float:
    """Supply flow through the spool's lands (m3/s) at x = 0 with A and B blocked at p_s / 2."""
    return sv.main_stage_flows(0.0, p_s, 0.0, 0.5 * p_s, 0.5 * p_s, valve.p)[2]


def merritt_leakage(v: dict, p_s: float) -> float:
    return math.pi * v["c"] ** 2 * v["w"] * p_s / (32.0 * v["rho"] * v["nu"])


def blocked_line_pressures(valve: sv.ServoValve, x: float, p_s: float) -> tuple[float, float]:
    """(p_A, p_B) with no flow into either line at spool position x."""
    def qa(pa):
        return sv.main_stage_flows(x, p_s, 0.0, pa, 0.5 * p_s, valve.p)[0]

    def qb(pb):
        return sv.main_stage_flows(x, p_s, 0.0, 0.5 * p_s, pb, valve.p)[1]

    return (brentq(qa, 0.0, p_s, xtol=1e-9, rtol=1e-15), brentq(qb, 0.0, p_s, xtol=1e-9, rtol=1e-15))


def pressure_sensitivity(valve: sv.ServoValve, p_s: float) -> tuple[float, float]:
    """(largest d p_L/dx in Pa/m, the x in m where it occurs) over 0 < x < 10 c on a fine grid."""
    c = valve.values["c"]
    xs = np.linspace(0.0, 10.0 * c, 2001)
    pl = np.array([np.subtract(*blocked_line_pressures(valve, x, p_s)) for x in xs])
    slope = np.gradient(pl, xs)
    k = int(np.argmax(slope))
    return float(slope[k]), float(xs[k])


def laminar_sensitivity(v: dict) -> float:
    """Largest slope of the all-laminar blocked-load curve p_L/p_s = (1 + u^2 - g)/(1 + u^2 + g), u = x/c,
    g = 1/(1 + beta L/c), L = sv.overlap_length(x, r_e), beta = 48 Cd^2/Re_cr (docs/model.md, the overlapped
    land), in 1/c."""
    beta = 48.0 * v["Cd"] ** 2 / v["Re_cr"]
    u = np.linspace(0.0, 10.0, 200001)
    L = np.array([sv.overlap_length(x, v["r_e"] / v["c"]) for x in u])
    g = 1.0 / (1.0 + beta * L)
    return float(np.gradient((1.0 + u * u - g) / (1.0 + u * u + g), u).max())


def settled_null_line_pressure(valve: sv.ServoValve, motor: mot.BentAxisMotor, p_s: float) -> float:
    """Line pressure at null: valve leakage into the line = leakage of the chambers the line feeds (4 at theta_m
    = 0: pistons at 40, 80, 120, 160 deg on A; the one at 0 deg is at dead centre)."""
    g = 4.0 / motor.values["R_i"]
    return brentq(lambda pa: sv.main_stage_flows(0.0, p_s, 0.0, pa, pa, valve.p)[0] - g * pa, 0.0, p_s,
                  xtol=1e-6, rtol=1e-15)


def closed_loop(controller: str, gains: dict, setup: str, scenario: dict, p_c0: float, rtol: float) -> dict:
    if setup in ("validation", "report"):
        model = ReferenceModel(controller=controller, supply="constant", p_supply=200e5,
                               controller_params=gains, motor={"p_c0": p_c0})
        t_step, t_end = 0.02, 0.32
    else:
        comp = scenario["components"]
        hps_names = set(ReferenceModel().supply.values)
        hps = {k: v for k, v in comp["hps1"]["parameters"].items() if k in hps_names}
        model = ReferenceModel(controller=controller, supply="hps", hps_params=hps, controller_params=gains)
        t_step = next(i["time"] for i in scenario["inputs"] if i["to"].startswith("pid."))
        t_end = scenario["experiment"]["stop"]
    t0 = time.perf_counter()
    tr = model.simulate_scipy(t_end, 1e-4, lambda t: (0.0, 1.0 if t >= t_step else 0.0, 0.0),
                              breakpoints=(t_step,), rtol=rtol)
    m = step_metrics(tr.t, tr["theta"], 1.0, t_step, y0=float(np.interp(t_step, tr.t, tr["theta"])),
                     window=0.02).as_dict()
    after = tr.t >= t_step
    m["p_min"] = float(min(tr["p_A"][after].min(), tr["p_B"][after].min()))
    m["p_line_at_step"] = float(np.interp(t_step, tr.t, tr["p_A"]))
    m["wall"] = time.perf_counter() - t0
    return m


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rtol", type=float, default=1e-8, help="Radau tolerance of the closed-loop runs")
    ap.add_argument("--skip-closed-loop", action="store_true")
    args = ap.parse_args(argv)
    valve = sv.ServoValve()
    motor = mot.BentAxisMotor()
    v = valve.values
    L = 6e4

    print("1. spool null leakage, load blocked at p_s/2 (L/min); exponent n between neighbouring supplies")
    print(f"{'p_s [bar]':>10s} {'Q model':>12s} {'Q Merritt':>12s} {'ratio':>8s} {'n':>6s}")
    prev = None
    for p_s in SUPPLIES:
        q = spool_null_leakage(valve, p_s)
        qm = merritt_leakage(v, p_s)
        n = "" if prev is None else f"{math.log(q / prev[1]) / math.log(p_s / prev[0]):6.3f}"
        print(f"{p_s / 1e5:10g} {q * L:12.5f} {qm * L:12.5f} {q / qm:8.3f} {n:>6s}")
        prev = (p_s, q)

    print("2. blocked-load pressure sensitivity, max d p_L/dx")
    lam = laminar_sensitivity(v)
    for p_s in (20e5, 200e5):
        s, x_at = pressure_sensitivity(valve, p_s)
        kp0 = 32.0 * v["rho"] * v["nu"] * v["Cd"] * math.sqrt(p_s / v["rho"]) / (math.pi * v["c"] ** 2)
        print(f"   p_s = {p_s / 1e5:5g} bar: model {s:.4e} Pa/m at x = {x_at * 1e6:.3f} um; "
              f"all-laminar lands {lam:.3f} p_s/c = {lam * p_s / v['c']:.4e}; Merritt K_p0 = {kp0:.4e} Pa/m")

    p0 = settled_null_line_pressure(valve, motor, 200e5)
    valve.set_inputs({"P_c": 200e5, "T_c": 0.0, "A_c": p0, "B_c": p0})
    valve.reset_state()
    pilot = sum(sv.pilot_flows(valve.x, 200e5, 0.0, valve.p)[:2])
    spool = sv.main_stage_flows(0.0, 200e5, 0.0, p0, p0, valve.p)[2]
    print(f"3. settled null line pressure at 200 bar: {p0 / 1e5:.3f} bar; valve draw at null: spool "
          f"{spool * L:.4f} L/min + pilot {pilot * L:.4f} L/min = {(spool + pilot) * L:.4f} L/min")

    if args.skip_closed_loop:
        return 0
    scen = read_document(DEFAULT).data
    comp = scen["components"]
    gains = {"PID": dict(comp["pid"]["parameters"]), "PDPI": dict(comp["pdpi"]["parameters"])}
    print(f"4. closed loop, reference model (Radau rtol {args.rtol:g}); gains from {DEFAULT.name}: {gains}")
    print(f"{'set-up':>11s} {'ctrl':>5s} {'rise ms':>8s} {'M_p %':>7s} {'t_s ms':>8s} {'e_end rad':>10s} "
          f"{'ITAE':>10s} {'p_min bar':>9s} {'p_A(step)':>9s} {'wall s':>7s}")
    from ehsm_report.paper import P_C0

    for setup in ("validation", "report", "default"):
        for ctrl in ("PID", "PDPI"):
            m = closed_loop(ctrl, gains[ctrl], setup, scen, P_C0 if setup == "report" else p0, args.rtol)
            print(f"{setup:>11s} {ctrl:>5s} {m['rise_time'] * 1e3:8.2f} {m['overshoot'] * 100:7.2f} "
                  f"{m['settling_time'] * 1e3:8.2f} {m['steady_state_error']:10.2e} {m['itae']:10.3e} "
                  f"{m['p_min'] / 1e5:9.2f} {m['p_line_at_step'] / 1e5:9.2f} {m['wall']:7.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
