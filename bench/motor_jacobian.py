"""The motor's stepper with its structured Jacobian against the same SDIRK2 on the forward-difference Jacobian
(14 rhs calls per refresh), side by side in one process (prints a table; no assertions).

The motor of bench/integrators_motor.py's ``valve`` scenario (servo valve fully open, emulated as two orifices,
200 bar supply, viscous load; about 3000 rpm), lines following the step as under Gauss-Seidel (T_line = H / 2),
stepped with communication steps H from 1e-4 s (the moving axis) to 6.4e-3 s (the adaptive step's longest).
Each repetition starts both steppers from the same settled state and runs the same window of communication steps;
cost = wall time of the window / its steps (the stepper called through the subsystem, as an FMU calls it), median
over ``--repeats`` interleaved repetitions with (min-max). Also: Jacobians and rhs-equivalents per step, and the
largest difference in speed and port pressure between the two over the window (Newton-tolerance level).

    .venv/bin/python bench/motor_jacobian.py [--repeats 5]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from integrators_motor import drive  # noqa: E402

from ehsm_physics import integrator  # noqa: E402
from ehsm_physics.motor import BentAxisMotor, motor_tlm_rhs  # noqa: E402

SETTLE = 0.06
WINDOW = 0.05
STEPS = (1e-4, 4e-4, 1.6e-3, 6.4e-3)
LOAD = 0.025


def settled(H: float) -> BentAxisMotor:
    m = BentAxisMotor(T_line=H / 2)
    t = 0.0
    h = 1e-4
    m0 = BentAxisMotor(T_line=h / 2)
    for _ in range(int(round(SETTLE / h))):
        drive(m0, "valve", LOAD)
        m0.step(t, h)
        t += h
    m.set_state(m0.get_state())
    return m


def window(m: BentAxisMotor, start, kernel, H: float):
    m.set_state(start)
    m.kernel = kernel
    m.stats[:] = 0
    t = m.t
    n = max(1, int(round(WINDOW / H)))
    rec = np.empty((n, 2))
    t0 = time.perf_counter()
    for k in range(n):
        drive(m, "valve", LOAD)
        m.step(t, H)
        t += H
        rec[k] = m.output("omega"), m.output("p_A")
    wall = time.perf_counter() - t0
    return wall / n * 1e6, m.stats[3] / n, m.stats[0] / n, rec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    new = BentAxisMotor.kernel
    old = integrator.sdirk2_stepper(motor_tlm_rhs)
    print(f"window {WINDOW:g} s per run, {args.repeats} interleaved repetitions; us per macro step: median (min-max)")
    print(f"{'H s':>8} {'old us/step':>22} {'new us/step':>22} {'old/new':>16} {'jac/step old':>12} "
          f"{'new':>6} {'substeps':>8} {'max|domega|':>12} {'max|dp_A| Pa':>12}")
    for H in STEPS:
        m = settled(H)
        start = m.get_state()
        window(m, start, old, H)                     # warm-up (compiled or loaded from the cache)
        window(m, start, new, H)
        costs = {"old": [], "new": []}
        for _ in range(args.repeats):
            us_o, jac_o, sub_o, rec_o = window(m, start, old, H)
            us_n, jac_n, sub_n, rec_n = window(m, start, new, H)
            costs["old"].append(us_o)
            costs["new"].append(us_n)
        ratio = [a / b for a, b in zip(costs["old"], costs["new"])]
        diff = np.max(np.abs(rec_o - rec_n), axis=0)

        def f(v):
            return f"{statistics.median(v):.1f} ({min(v):.1f}-{max(v):.1f})"

        print(f"{H:8.1e} {f(costs['old']):>22} {f(costs['new']):>22} "
              f"{statistics.median(ratio):.2f} ({min(ratio):.2f}-{max(ratio):.2f}) {jac_o:12.2f} {jac_n:6.2f} "
              f"{sub_n:8.2f} {diff[0]:12.2e} {diff[1]:12.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
