"""Convergence study of the hydraulic bonds (issue 35): held against interpolated waves, Jacobi against Gauss-Seidel.

Systems, against the monolithic reference (:class:`ehsm_physics.reference.ReferenceModel`, Radau at rtol 1e-8):

1. ``scenarios/default.toml``, both axes (PID and PD-PI, 0.35 s), on fixed steps H = 4e-4 ... 5e-6 s, under
   Jacobi (as shipped) and Gauss-Seidel (each axis in the order motor, controller, valve, supply). Error: the
   largest |theta - theta_ref| (rad) over the recorded points (every 1e-4 s, or every step above that).
2. ``scenarios/bench_axis.toml`` (the PID axis, 0.16 s: the largest error of its 1 s run falls there) on the same
   fixed steps under both algorithms, in % of the final angle; then the adaptive run of the scenario as shipped
   and with the interpolated bonds (macro steps, error over 1 s).

Configurations (``CONFIGS``): ``held``: inputs held, waves held (the FMUs' defaults, what any FMI host does);
``waves only``: the bonds' linear wave in a host that holds its inputs (default scenario only);
``linear inputs``: the signal connections' linear scheme of issue 18 (``experiment.options.inputs = "linear"``),
waves held; ``interpolated``: linear inputs plus the bonds' linear wave (``wave_interpolation = 1`` on every
C-type component) and the controllers' linear angle (``theta_interpolation = 1``). The fitted order is the least-
squares slope of log(error) against log(H) over 4e-5 ... 5e-6 s (three halvings) and over 4e-4 ... 1e-4 s.

    .venv/bin/python bench/wave_order.py [--json] [--update-doc]
    .venv/bin/python bench/wave_order.py --from RUN.json --update-doc

``--update-doc`` rewrites the generated block of docs/performance.md ("Second-order hydraulic bonds").
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from ehsm.scenario.reader import read_document

from doc_block import emit, stamp

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- bench/wave_order.py: begin -->", "<!-- bench/wave_order.py: end -->"
STEPS = (4e-4, 2e-4, 1e-4, 4e-5, 2e-5, 1e-5, 5e-6)
FITS = ((4e-5, 5e-6), (4e-4, 1e-4))
DT_REF = 1e-4
STEP_TIME = 0.05
AXIS_STOP = 0.16
CONFIGS = {
    "held": {"inputs": "hold", "wave": 0.0},
    "waves only": {"inputs": "hold", "wave": 1.0, "angle": 0.0},
    "linear inputs": {"inputs": "linear", "wave": 0.0},
    "interpolated": {"inputs": "linear", "wave": 1.0},
}
DEFAULT_AXES = {"axis 1 (PID)": ("motor1", "pid", "valve1", "hps1"), "axis 2 (PD-PI)": ("motor2", "pdpi", "valve2",
                                                                                       "hps2")}


def references(stop: float) -> dict:
    """theta_ref on the 1e-4 s grid for the PID and the PD-PI axes of the default scenario (the bench axis is the
    PID axis): parameters from the scenario file."""
    from ehsm_physics.reference import ReferenceModel

    comps = read_document(SCENARIOS / "default.toml").data["components"]
    out = {}
    for ctrl, name in (("PID", "pid"), ("PDPI", "pdpi")):
        m = ReferenceModel(controller=ctrl, supply="hps", hps_params=comps["hps1"]["parameters"],
                           controller_params=comps[name]["parameters"])
        tr = m.simulate_scipy(stop, DT_REF, lambda t: (0.0, 1.0 if t >= STEP_TIME else 0.0, 0.0), method="Radau",
                              rtol=1e-8, breakpoints=(STEP_TIME,))
        out[ctrl] = (np.asarray(tr.t), np.asarray(tr["theta"]))
    return out


def overrides(scenario: str, algorithm: str, config: dict, step: float | None = None) -> dict:
    """The scenario put on ``algorithm`` with ``config``'s coupling (and a fixed ``step``)."""
    data = read_document(SCENARIOS / f"{scenario}.toml").data
    comps = data["components"]
    ov = {}
    if step is not None:
        options = {"inputs": config["inputs"]}
        if algorithm == "gauss-seidel":
            axes = DEFAULT_AXES.values() if scenario == "default" else [("motor1", "pid", "valve1", "hps1")]
            options["order"] = [c for axis in axes for c in axis]
        ov.update({"experiment.algorithm": algorithm, "experiment.step": step, "experiment.options": options,
                   "recording.decimation": max(1, round(DT_REF / step))})
    else:
        ov["experiment.options.inputs"] = config["inputs"]
    for name, comp in comps.items():
        fmu = comp["fmu"]
        if any(k in fmu for k in ("BentAxisMotor", "HPS")):
            ov[f"components.{name}.parameters.wave_interpolation"] = config["wave"]
        if any(k in fmu for k in ("PID", "PDPI")):
            ov[f"components.{name}.parameters.theta_interpolation"] = config.get("angle", config["wave"])
    return ov


def error_of(res, variable: str, ref) -> float:
    """Largest |theta - theta_ref| at the recorded points that lie on the reference grid."""
    t_ref, th_ref = ref
    t = np.asarray(res["time"])
    k = np.rint(t / DT_REF).astype(int)
    on = (np.abs(t - k * DT_REF) < 1e-9) & (k < t_ref.size)
    return float(np.max(np.abs(np.asarray(res[variable])[on] - th_ref[k[on]])))


def run(scenario: str, ov: dict, stop: float, record: list[str]):
    from ehsm import simulate

    t0 = time.perf_counter()
    res = simulate(SCENARIOS / f"{scenario}.toml", overrides=ov, stop=stop, record=record)
    wall = time.perf_counter() - t0
    return res, wall


def fitted_order(steps, errors) -> float | None:
    pairs = [(h, e) for h, e in zip(steps, errors) if e is not None and e > 0]
    if len(pairs) < 2:
        return None
    return float(np.polyfit(np.log([p[0] for p in pairs]), np.log([p[1] for p in pairs]), 1)[0])


def fits(rows: list[dict], key: str) -> dict:
    out = {}
    for lo_hi in FITS:
        sel = [r for r in rows if min(lo_hi) - 1e-12 <= r["step"] <= max(lo_hi) + 1e-12]
        out[f"{lo_hi[0]:g}-{lo_hi[1]:g}"] = fitted_order([r["step"] for r in sel], [r.get(key) for r in sel])
    return out


def default_study(refs) -> dict:
    out = {}
    stop = read_document(SCENARIOS / "default.toml").data["experiment"]["stop"]
    for algorithm in ("jacobi", "gauss-seidel"):
        for cname, config in CONFIGS.items():
            rows = []
            for h in STEPS:
                if cname == "waves only" and h < 2e-5:
                    continue
                res, wall = run("default", overrides("default", algorithm, config, h), stop,
                                ["motor1.theta", "motor2.theta"])
                row = {"step": h, "steps": res.steps, "wall_s": wall, "status": res.status}
                if res.status == "completed":
                    row["axis 1 (PID)"] = error_of(res, "motor1.theta", refs["PID"])
                    row["axis 2 (PD-PI)"] = error_of(res, "motor2.theta", refs["PDPI"])
                rows.append(row)
                print(algorithm, cname, row, file=sys.stderr, flush=True)
            out[f"{algorithm}/{cname}"] = {"rows": rows, "fits": {ax: fits(rows, ax) for ax in DEFAULT_AXES}}
    return out


def axis_study(refs) -> dict:
    out = {}
    final = abs(refs["PID"][1][-1])
    for algorithm in ("gauss-seidel", "jacobi"):
        for cname in ("linear inputs", "interpolated"):
            rows = []
            for h in STEPS:
                res, wall = run("bench_axis", overrides("bench_axis", algorithm, CONFIGS[cname], h), AXIS_STOP,
                                ["motor1.theta"])
                row = {"step": h, "steps": res.steps, "wall_s": wall, "status": res.status}
                if res.status == "completed":
                    row["error_pct"] = 100 * error_of(res, "motor1.theta", refs["PID"]) / final
                rows.append(row)
                print("bench axis", algorithm, cname, row, file=sys.stderr, flush=True)
            out[f"{algorithm}/{cname}"] = {"rows": rows, "fits": fits(rows, "error_pct")}
    return out


def adaptive_study(refs) -> dict:
    final = abs(refs["PID"][1][-1])
    out = {}
    for cname in ("linear inputs", "interpolated"):
        ov = overrides("bench_axis", "adaptive", CONFIGS[cname])
        res, wall = run("bench_axis", ov, 1.0, ["motor1.theta"])
        out[cname] = {"steps": res.steps, "wall_s": wall, "status": res.status,
                      "error_pct": 100 * error_of(res, "motor1.theta", refs["PID"]) / final}
        print("adaptive", cname, out[cname], file=sys.stderr, flush=True)
    return out


def _e(x) -> str:
    return "" if x is None else f"{x:.3g}"


def _cell(row: dict | None, key: str) -> str:
    if row is None:
        return ""
    return _e(row.get(key)) if row["status"] == "completed" else row["status"]


def doc_block(r: dict) -> str:
    lines = [BEGIN, "", f"Generated by `bench/wave_order.py --update-doc` on {r['date']} at {r['commit']}; the "
             f"whole study took {r['bench_s'] / 60:.1f} min, load average {r['load']:.1f} on {os.cpu_count()} CPUs "
             "at the end.", "",
             "Default scenario (0.35 s, both axes): largest angle error, rad, against the monolithic reference.", "",
             "| algorithm, coupling, axis | " + " | ".join(f"{h:g}" for h in STEPS)
             + " | order 4e-5 to 5e-6 s | order 4e-4 to 1e-4 s |", "|---|" + "---|" * (len(STEPS) + 2)]
    for key, block in r["default"].items():
        by_step = {row["step"]: row for row in block["rows"]}
        for ax in DEFAULT_AXES:
            f = block["fits"][ax]
            lines.append(f"| {key.replace('/', ', ')}, {ax} | " + " | ".join(
                _cell(by_step.get(h), ax) for h in STEPS)
                + f" | {_e(f['4e-05-5e-06'])} | {_e(f['0.0004-0.0001'])} |")
    lines += ["", f"Benchmark axis (`scenarios/bench_axis.toml` on fixed steps, {AXIS_STOP:g} s): largest angle "
              "error, % of the final angle.", "",
              "| algorithm, coupling | " + " | ".join(f"{h:g}" for h in STEPS)
              + " | order 4e-5 to 5e-6 s | order 4e-4 to 1e-4 s |", "|---|" + "---|" * (len(STEPS) + 2)]
    for key, block in r["axis"].items():
        f = block["fits"]
        lines.append(f"| {key.replace('/', ', ')} | " + " | ".join(_cell(row, "error_pct") for row in block["rows"])
                     + f" | {_e(f['4e-05-5e-06'])} | {_e(f['0.0004-0.0001'])} |")
    lines += ["", "Benchmark axis as shipped (adaptive step, Gauss-Seidel, 1 s):", "",
              "| coupling | macro steps | max angle error, % | wall s (one run) |", "|---|---|---|---|"]
    for k, x in r["adaptive"].items():
        lines.append(f"| {k} | {x['steps']} | {x['error_pct']:.3f} | {x['wall_s']:.2f} |")
    lines += ["", END]
    return "\n".join(lines)


def main(argv=None) -> int:
    import subprocess

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--update-doc", action="store_true")
    p.add_argument("--from", dest="saved", metavar="JSON")
    a = p.parse_args(argv)
    if a.saved:
        r = json.loads(Path(a.saved).read_text())
    else:
        t0 = time.perf_counter()
        refs = references(read_document(SCENARIOS / "default.toml").data["experiment"]["stop"])
        r = {"default": default_study(refs), "axis": axis_study(refs), "adaptive": adaptive_study(refs)}
        stamp(r, t0)
        r["commit"] = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=ROOT, capture_output=True,
                                     text=True).stdout.strip()
    emit(r, doc_block, DOC, BEGIN, END, a.json, a.update_doc)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
