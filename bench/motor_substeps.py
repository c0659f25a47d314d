"""The motor's substeps on the axis of bench/cosim.py: the integrator's work and accuracy, before and after issue 18's
change of its substep control, side by side in one process.

The motor's inputs (the waves of lines A and B as the valve publishes them, every communication step) are recorded
from one master run of ``scenarios/bench_axis.toml`` (in a child process, which loads the FMUs), then the motor
alone (:class:`ehsm_physics.motor.BentAxisMotor`, ``line_delay_steps = 1/2`` as the master sets it) is replayed on
them with:

- ``before``: the controller as it was: a communication step starts at the last substep of the previous one, and
  the step volumes V_A_step, V_B_step have the fixed absolute tolerance 1e-13 m3;
- ``now``: as shipped: a step starts at the first substep of the previous one (``hwork[1]``,
  ``Subsystem.restart_at_first_substep``), the step volumes' tolerance is ``Q_ATOL`` H;
- ``tight``: rtol 1e-8 and every atol / 1000 (the accuracy reference of the two).

Figures: substeps, rejected substeps, Newton iterations and Jacobians over the run; CPU time (process time, median
of interleaved repetitions with spread); the largest deviation from ``tight`` of the angle, the speed, the mean port
flow Q_A (relative to its largest value), the port pressure p_A and the published wave A_c. The closed-loop error
against the monolithic reference is bench/cosim.py's (docs/performance.md).

    PYTHONPATH=. .venv/bin/python bench/motor_substeps.py [--json] [--update-doc]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- bench/motor_substeps.py: begin -->", "<!-- bench/motor_substeps.py: end -->"
INPUTS = ["motor1.A_q", "motor1.A_p", "motor1.B_q", "motor1.B_p"]
OUTPUTS = ("theta", "omega", "Q_A", "p_A", "A_c")


def record(path: str) -> None:
    """Child process: one master run of bench_axis.toml, the motor's inputs at every communication point."""
    sys.path.insert(0, str(ROOT / "bench"))
    import cosim
    from ehsm.execution.loop import Execution
    from ehsm.observers import Recorder

    system = cosim.load(cosim.SCENARIO, {}, 1.0, ["motor1.theta"] + INPUTS)
    rec = Recorder(system.recording.variables, 1)
    result = Execution(system, [rec]).run()
    if result.status != "completed":
        raise SystemExit(f"master run failed: {result.reason}")
    np.save(path, rec.data)


def motors():
    from ehsm_physics.motor import S_VA, S_VB, BentAxisMotor

    class Before(BentAxisMotor):
        def _integrate(self, t, H, u):
            self.hwork[1] = 0.0
            self.atol[S_VA] = self.atol[S_VB] = 1e-13
            super()._integrate(t, H, u)

    class Tight(BentAxisMotor):
        rtol = 1e-8

        def _integrate(self, t, H, u):
            self.atol[:] = np.array([v.atol for v in self.states]) * 1e-3
            self.atol[S_VA] = self.atol[S_VB] = 1e-16
            super()._integrate(t, H, u)

    return {"before": Before, "now": BentAxisMotor, "tight": Tight}


def replay(cls, data: np.ndarray):
    m = cls(line_delay_steps=0.5)
    out = np.empty((len(data) - 1, len(OUTPUTS)))
    c0 = time.process_time()
    for k in range(1, len(data)):
        t, t1 = data[k - 1, 0], data[k, 0]
        m.set_inputs(list(data[k, 2:6]) + [0.0])
        m.step(t, t1 - t)
        out[k - 1] = [m.output(n) for n in OUTPUTS]
    return time.process_time() - c0, out, [int(v) for v in m.stats]


def spread(v) -> dict:
    return {"median": statistics.median(v), "min": min(v), "max": max(v), "n": len(v)}


def measure(repeats: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "inputs.npy")
        subprocess.run([sys.executable, __file__, "--record", path], check=True, cwd=ROOT,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
        data = np.load(path)
    classes = motors()
    _, ref, _ = replay(classes["tight"], data)
    cpu = {k: [] for k in ("before", "now")}
    result = {}
    for k in ("before", "now"):
        replay(classes[k], data)
    for _ in range(repeats):
        for k in ("before", "now"):
            s, out, stats = replay(classes[k], data)
            cpu[k].append(s)
            dev = np.max(np.abs(out - ref), axis=0)
            result[k] = {"substeps": stats[0], "rejected": stats[1], "newton": stats[2], "jacobians": stats[3],
                         "theta_rad": float(dev[0]), "omega_rad_s": float(dev[1]),
                         "Q_A_rel": float(dev[2] / np.max(np.abs(ref[:, 2]))), "p_A_Pa": float(dev[3]),
                         "A_c_Pa": float(dev[4])}
    for k in cpu:
        result[k]["cpu_s"] = spread(cpu[k])
    return {"communication_steps": len(data) - 1, "repeats": repeats, "runs": result,
            "load": [os.getloadavg()[0]]}


def table(out: dict) -> str:
    r = out["runs"]
    rows = [("substeps", "substeps", "d"), ("rejected substeps", "rejected", "d"), ("Newton iterations", "newton", "d"),
            ("Jacobians", "jacobians", "d"), ("max angle deviation from `tight`, rad", "theta_rad", ".2e"),
            ("max speed deviation, rad/s", "omega_rad_s", ".2e"),
            ("max mean-flow deviation Q_A, of its largest value", "Q_A_rel", ".2e"),
            ("max port pressure deviation p_A, Pa", "p_A_Pa", ".3g"), ("max wave deviation A_c, Pa", "A_c_Pa", ".3g")]
    lines = [f"Generated by `bench/motor_substeps.py --update-doc` on "
             f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC; the motor replayed on the inputs of one master run of "
             f"`scenarios/bench_axis.toml` ({out['communication_steps']} communication steps, 1 s); load average "
             f"{out['load'][0]:.2f} on {os.cpu_count()} CPUs.", "",
             "| motor alone, 1 s of the axis | before | now |", "|---|---|---|"]
    for label, key, f in rows:
        lines.append(f"| {label} | {r['before'][key]:{f}} | {r['now'][key]:{f}} |")
    c = {k: r[k]["cpu_s"] for k in ("before", "now")}
    lines.append("| CPU s, median (min-max) of %d interleaved runs | %.4f (%.4f-%.4f) | %.4f (%.4f-%.4f) |" % (
        out["repeats"], c["before"]["median"], c["before"]["min"], c["before"]["max"], c["now"]["median"],
        c["now"]["min"], c["now"]["max"]))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--update-doc", action="store_true")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--record", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.record:
        record(args.record)
        return 0
    sys.path.insert(0, str(ROOT))
    out = measure(args.repeats)
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        print(table(out))
    if args.update_doc:
        text = DOC.read_text()
        a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
        DOC.write_text(text[:a] + "\n\n" + table(out) + "\n" + text[b:])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
