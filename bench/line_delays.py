"""The master owns the TLM line delay: ``--step H`` alone on the default scenario against the monolithic reference.

For H = 2e-5, 1e-5, 5e-6 s (Jacobi, the default scenario's algorithm) and the same under Gauss-Seidel, prints the
largest angle error of both axes against the reference (ehsm_physics.reference with the HPS supply, Radau rtol
1e-8) in % of the 1 rad step and the ratio per halving (first order: 2). Before the master owned the delay the
same command gave 6.7 % / 8.3 % at 2e-5 s (issue 14). Uses the FMUs in dist/ (``ehsm build`` first).

    .venv/bin/python bench/line_delays.py [--stop 0.35] [--json]
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from ehsm.scenario.reader import read_document

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "default.toml"
STEP_TIME = 0.05
AXES = {"motor1.theta": ("PID", "pid"), "motor2.theta": ("PDPI", "pdpi")}


def references(stop: float) -> dict:
    from ehsm_physics.reference import ReferenceModel

    data = read_document(SCENARIO).data["components"]
    out = {}
    for var, (controller, comp) in AXES.items():
        m = ReferenceModel(controller=controller, supply="hps", hps_params=data["hps1"]["parameters"],
                           controller_params=data[comp]["parameters"])
        out[var] = m.simulate_scipy(stop, 1e-4, lambda t: (0.0, 1.0 if t >= STEP_TIME else 0.0, 0.0),
                                    method="Radau", rtol=1e-8, breakpoints=(STEP_TIME,))
    return out


def errors(stop: float, step: float, algorithm: str, refs: dict, work: Path) -> dict:
    from ehsm.runner import run_scenario

    res = run_scenario(SCENARIO, work / f"{algorithm}-{step:g}", progress=False,
                       overrides={"experiment.stop": stop, "experiment.step": step,
                                  "experiment.algorithm": algorithm,
                                  "recording.decimation": max(1, int(round(1e-4 / step)))})
    if res.status != "completed":
        raise RuntimeError(f"{algorithm} at {step:g} s: {res.reason}")
    t = res["time"]
    return {var: float(np.abs(np.interp(ref.t, t, res[var]) - ref["theta"]).max())
            for var, ref in refs.items()}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--stop", type=float, default=0.35)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    refs = references(args.stop)
    table = {}
    with tempfile.TemporaryDirectory() as tmp:
        for algorithm in ("jacobi", "gauss-seidel"):
            for step in (2e-5, 1e-5, 5e-6):
                table[f"{algorithm} {step:g}"] = errors(args.stop, step, algorithm, refs, Path(tmp))
    if args.json:
        print(json.dumps(table, indent=1))
        return 0
    print(f"max angle error against the reference, % of the 1 rad step (default.toml, stop {args.stop} s)")
    for algorithm in ("jacobi", "gauss-seidel"):
        for var in AXES:
            e = [table[f"{algorithm} {s:g}"][var] for s in (2e-5, 1e-5, 5e-6)]
            print(f"  {algorithm:12s} {AXES[var][0]:5s} " + "  ".join(f"{100 * x:.3f}" for x in e)
                  + "   ratios " + "  ".join(f"{e[k] / e[k + 1]:.2f}" for k in range(2)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
