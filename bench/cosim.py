"""Co-simulation cost, measured side by side in one process: monolithic solve, plain fmpy loop, the project's master.

One closed-loop axis (``scenarios/bench_axis.toml``: HPS, EHSV, BentAxisMotor, PID; axis 1 of
``scenarios/default.toml``) following a 1 rad set-point step at 0.05 s, simulated for ``--stop`` seconds, run as

(a) ``reference``: the monolithic model as a user would write it instead of a co-simulation: one stiff
    ``solve_ivp`` (Radau, rtol 1e-6) of :class:`ehsm_physics.reference.ReferenceModel` with the same supply
    (``supply="hps"``, D_p = 1.5e-5 m3/rev, p_cr = 195e5 Pa) and the same PID (K_fb = 0.1);
(b) ``plain``: a fixed-step Jacobi loop over the same FMUs in the shape of ``fmpy.ssp.simulation.simulate_ssp``
    (per FMU: set each input, doStep, get each output, one fmpy call per variable as fmpy's ``set_value`` /
    ``get_value`` do), outputs read once after initialisation;
(c) ``master``: ``ehsm`` (``Execution`` on the scenario, Jacobi, the angle recorded every 1 ms), with the
    controller every ``--controller-multiple`` communication steps (multirate; 1 = every step).

Before the timed runs a short master run compiles every kernel of the FMUs in this process (numba), so (b) and
(c) both start warm; the reference compiles its own kernels in a short untimed solve.

Accuracy: ``max_angle_error_pct`` = max over the 1 ms grid of |theta - theta_ref| / |theta_ref(stop)| * 100, with
theta_ref from Radau at rtol 1e-8 (the ground truth). ``master_overhead_share`` = 1 - (time inside FMU calls) /
(master wall time), the FMU calls timed at the slave layer's single call point (:func:`ehsm.slave.timed_calls`).

Scaling: 1, 2 and 4 axes side by side in one master run (each axis its own HPS: the HPS has one hydraulic port,
see docs/performance.md), cost per macro step against the number of FMUs.

    .venv/bin/python bench/cosim.py                  # 1 s simulated, table
    .venv/bin/python bench/cosim.py --json           # the same, one JSON object on stdout
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "bench_axis.toml"
STEP_TIME = 0.05
HPS = {"D_p": 1.5e-5, "p_cr": 195e5}
PID = {"K_fb": 0.1}
DT_OUT = 1e-3


def inputs(t: float) -> tuple[float, float, float]:
    return 0.0, (1.0 if t >= STEP_TIME else 0.0), 0.0


# --- (a) monolithic reference -------------------------------------------------------------------------------------
def reference(stop: float, rtol: float) -> tuple[float, np.ndarray, np.ndarray, int]:
    from ehsm_physics.reference import ReferenceModel

    m = ReferenceModel(controller="PID", supply="hps", hps_params=HPS, controller_params=PID)
    t0 = time.perf_counter()
    tr = m.simulate_scipy(stop, DT_OUT, inputs, method="Radau", rtol=rtol, breakpoints=(STEP_TIME,))
    return time.perf_counter() - t0, tr.t, tr["theta"], m.scipy_nfev


# --- (c) the project's master ---------------------------------------------------------------------------------------
def master(scenario: Path, stop: float, step: float, controller_multiple: int, record: list[str]):
    from ehsm.execution import Execution
    from ehsm.observers import Recorder
    from ehsm.slave import timed_calls
    from ehsm.system import load_system

    ov = {"experiment.stop": stop, "experiment.step": step}
    for name in ("pid", *[f"pid{k}" for k in range(1, 9)]):
        if f"[components.{name}]" in scenario.read_text():
            ov[f"components.{name}.step_multiple"] = controller_multiple
    system = load_system(scenario, ov)
    rec = Recorder(record, decimation=max(1, round(DT_OUT / step)))
    with timed_calls() as timer:
        ex = Execution(system, [rec])
        res = ex.run()
    if res.status != "completed":
        raise RuntimeError(f"master run failed: {res.reason}")
    return res, timer, rec, len(system.components)


# --- (b) plain fmpy loop (the shape of fmpy.ssp.simulation.simulate_ssp) -------------------------------------------
def plain_loop(stop: float, step: float):
    """Jacobi over the scenario's FMUs: per component set every input (one fmpy setReal per variable), doStep,
    get every connected output (one getReal per variable), then copy outputs to inputs."""
    import tomllib

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    scen = tomllib.loads(SCENARIO.read_text())
    comps, vrs = {}, {}
    t_wall = time.perf_counter()
    for name, c in scen["components"].items():
        path = (SCENARIO.parent / c["fmu"]).resolve()
        md = read_model_description(str(path))
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        vrs[name] = {v.name: v.valueReference for v in md.modelVariables}
        for k, v in c.get("parameters", {}).items():
            fmu.setReal([vrs[name][k]], [float(v)])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        comps[name] = fmu
    conns = []
    for text in scen["connections"]:
        a, b = (s.strip() for s in text.split("->"))
        ca, va = a.split(".", 1)
        cb, vb = b.split(".", 1)
        conns.append((ca, va, cb, vb))
    outputs = {n: sorted({va for ca, va, _, _ in conns if ca == n} | ({"theta"} if n == "motor1" else set()))
               for n in comps}
    inputs_of = {n: [(vb, (ca, va)) for ca, va, cb, vb in conns if cb == n] for n in comps}
    value = {}
    for n, fmu in comps.items():                     # outputs after initialisation
        for v in outputs[n]:
            value[(n, v)] = fmu.getReal([vrs[n][v]])[0]
    n_steps = int(round(stop / step))
    rec_every = max(1, round(DT_OUT / step))
    theta = [value[("motor1", "theta")]]
    t_loop = time.perf_counter()
    for k in range(n_steps):
        t = k * step
        ref = 1.0 if t >= STEP_TIME else 0.0
        new = {}
        for n, fmu in comps.items():
            for vb, src in inputs_of[n]:
                fmu.setReal([vrs[n][vb]], [float(value[src])])
            if n == "pid":
                fmu.setReal([vrs[n]["theta_ref"]], [ref])
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
            for v in outputs[n]:
                new[(n, v)] = fmu.getReal([vrs[n][v]])[0]
        value = new
        if (k + 1) % rec_every == 0:
            theta.append(value[("motor1", "theta")])
    loop = time.perf_counter() - t_loop
    for fmu in comps.values():
        fmu.terminate()
        fmu.freeInstance()
    return time.perf_counter() - t_wall, loop, np.array(theta)


# --- scaling ---------------------------------------------------------------------------------------------------------
def axes_scenario(n: int, directory: Path) -> Path:
    """n copies of the bench axis side by side (axis k: hps<k>, valve<k>, motor<k>, pid<k>)."""
    import tomllib

    base = tomllib.loads(SCENARIO.read_text())
    lines = ["connections = ["]
    for k in range(1, n + 1):
        for c in base["connections"]:
            a, b = (s.strip() for s in c.split("->"))
            ren = lambda s: s.replace("hps1.", f"hps{k}.").replace("valve1.", f"valve{k}.").replace(
                "motor1.", f"motor{k}.").replace("pid.", f"pid{k}.")
            lines.append(f'  "{ren(a)} -> {ren(b)}",')
    lines += ["]", "[experiment]", "stop = 0.01", "step = 1e-5", 'algorithm = "jacobi"']
    for k in range(1, n + 1):
        for name, c in base["components"].items():
            new = {"hps1": f"hps{k}", "valve1": f"valve{k}", "motor1": f"motor{k}", "pid": f"pid{k}"}[name]
            fmu = (SCENARIO.parent / c["fmu"]).resolve()
            params = ", ".join(f"{p} = {v!r}" for p, v in c.get("parameters", {}).items())
            lines += [f"[components.{new}]", f'fmu = "{fmu}"', f"parameters = {{ {params} }}"]
        lines += ["[[inputs]]", f'to = "pid{k}.theta_ref"', 'signal = "step"', f"time = {STEP_TIME}", "after = 1.0"]
    path = directory / f"axes{n}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def scaling(stop: float, step: float, controller_multiple: int) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for n in (1, 2, 4):
            scen = axes_scenario(n, Path(d))
            res, timer, _, n_fmus = master(scen, stop, step, controller_multiple, ["motor1.theta"])
            rows.append({"axes": n, "fmus": n_fmus, "steps": res.steps, "wall_s": res.wall_time,
                         "us_per_macro_step": res.wall_time / res.steps * 1e6,
                         "us_per_macro_step_per_fmu": res.wall_time / res.steps * 1e6 / n_fmus,
                         "fmu_share": timer.total / res.wall_time})
    return rows


def angle_error_pct(theta: np.ndarray, theta_ref: np.ndarray) -> float:
    n = min(len(theta), len(theta_ref))
    return float(np.max(np.abs(theta[:n] - theta_ref[:n])) / abs(theta_ref[n - 1]) * 100.0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stop", type=float, default=1.0, help="simulated time, s (default 1)")
    ap.add_argument("--step", type=float, default=1e-5, help="communication step, s (default 1e-5 = T_line)")
    ap.add_argument("--controller-multiple", type=int, default=1,
                    help="master: controller step multiple (100: 1 kHz at H = 1e-5; 1: every step)")
    ap.add_argument("--plain-stop", type=float, default=None,
                    help="simulate the plain loop only this long and extrapolate its wall time linearly to --stop "
                         "(default: the full --stop)")
    ap.add_argument("--scaling-stop", type=float, default=0.02, help="simulated time of each scaling run, s")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    args = ap.parse_args(argv)
    stop, step = args.stop, args.step
    log = (lambda *a: print(*a, file=sys.stderr, flush=True)) if args.json else (lambda *a: print(*a, flush=True))

    t_all = time.perf_counter()
    log("warming up (numba compiles the FMU kernels once per process) ...")
    t0 = time.perf_counter()
    master(SCENARIO, 2e-4, step, 1, ["motor1.theta"])
    warm_master = time.perf_counter() - t0
    t0 = time.perf_counter()
    reference(1e-3, 1e-6)
    warm_ref = time.perf_counter() - t0

    log("(a) reference: Radau rtol 1e-6 ...")
    wall_ref, t_ref, th_ref6, nfev6 = reference(stop, 1e-6)
    log("    ground truth: Radau rtol 1e-8 ...")
    wall_truth, _, th_truth, nfev8 = reference(stop, 1e-8)

    log("(c) master ...")
    res, timer, rec, n_fmus = master(SCENARIO, stop, step, args.controller_multiple, ["motor1.theta"])
    th_master = rec.column("motor1.theta")
    log("    master, controller every step (multirate off) ...")
    res1, timer1, rec1, _ = master(SCENARIO, stop, step, 1, ["motor1.theta"])
    th_master1 = rec1.column("motor1.theta")

    plain_stop = args.plain_stop or stop
    log(f"(b) plain fmpy loop over {plain_stop:g} s ...")
    wall_plain_run, loop_plain, th_plain = plain_loop(plain_stop, step)
    wall_plain = wall_plain_run * stop / plain_stop
    extrapolated = plain_stop < stop

    log("scaling (1, 2, 4 axes) ...")
    scale = scaling(args.scaling_stop, step, args.controller_multiple)

    per_fmu = {k: {"s": v[0], "calls": v[1]} for k, v in timer.by_slave.items()}
    out = {
        "stop_s": stop, "step_s": step, "macro_steps": res.steps, "fmus": n_fmus,
        "controller_multiple": args.controller_multiple,
        "wall_s": {"reference": wall_ref, "plain_loop": wall_plain, "master": res.wall_time},
        "plain_loop_extrapolated_from_s": plain_stop if extrapolated else None,
        "rtf": stop / res.wall_time,
        "us_per_macro_step": res.wall_time / res.steps * 1e6,
        "master_overhead_share": 1.0 - timer.total / res.wall_time,
        "fmu_call_s": timer.total, "fmu_calls": timer.calls, "fmu_call_s_by_component": per_fmu,
        "speedup_vs_plain_loop": wall_plain / res.wall_time,
        "ratio_vs_reference": res.wall_time / wall_ref,
        "max_angle_error_pct": angle_error_pct(th_master, th_truth),
        "max_angle_error_pct_plain_loop": angle_error_pct(th_plain, th_truth),
        "max_angle_error_pct_reference_rtol1e-6": angle_error_pct(th_ref6, th_truth),
        "multirate_off": {"wall_s": res1.wall_time, "rtf": stop / res1.wall_time,
                          "master_overhead_share": 1.0 - timer1.total / res1.wall_time,
                          "max_angle_error_pct": angle_error_pct(th_master1, th_truth)},
        "final_angle_rad": {"truth": float(th_truth[-1]), "master": float(th_master[-1]),
                            "plain_loop": float(th_plain[-1])},
        "reference_rhs_calls": {"rtol1e-6": nfev6, "rtol1e-8": nfev8}, "truth_wall_s": wall_truth,
        "warmup_s": {"master_compile": warm_master, "reference_compile": warm_ref},
        "scaling": scale,
        "bench_wall_s": time.perf_counter() - t_all,
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    w = out["wall_s"]
    print(f"\nOne axis (4 FMUs), {stop:g} s simulated, H = {step:g} s, {res.steps} macro steps\n")
    print(f"| run | wall s | rtf | max angle error % |")
    print(f"|---|---|---|---|")
    print(f"| (a) reference, Radau rtol 1e-6 ({nfev6} rhs calls) | {w['reference']:.2f} | {stop / w['reference']:.3g} "
          f"| {out['max_angle_error_pct_reference_rtol1e-6']:.2g} |")
    print(f"| (b) plain fmpy loop{' (extrapolated from %g s)' % plain_stop if extrapolated else ''} | "
          f"{w['plain_loop']:.1f} | {stop / w['plain_loop']:.3g} | {out['max_angle_error_pct_plain_loop']:.3g} |")
    print(f"| (c) master, controller x{args.controller_multiple} | {w['master']:.1f} | {out['rtf']:.3g} | "
          f"{out['max_angle_error_pct']:.3g} |")
    print(f"| (c') master, controller every step | {res1.wall_time:.1f} | {stop / res1.wall_time:.3g} | "
          f"{out['multirate_off']['max_angle_error_pct']:.3g} |")
    print(f"\nmaster: {out['us_per_macro_step']:.1f} us per macro step; master_overhead_share "
          f"{out['master_overhead_share']:.3f} (multirate off: {out['multirate_off']['master_overhead_share']:.3f})")
    print(f"speedup_vs_plain_loop {out['speedup_vs_plain_loop']:.2f}   ratio_vs_reference "
          f"{out['ratio_vs_reference']:.1f}   max_angle_error_pct {out['max_angle_error_pct']:.3g}")
    print("time inside FMU calls by component: " + ", ".join(
        f"{k} {v['s']:.2f} s ({v['s'] / v['calls'] * 1e6:.1f} us/call)" for k, v in per_fmu.items()))
    print(f"\nScaling ({args.scaling_stop:g} s each, axes side by side, one HPS per axis)\n")
    print("| axes | FMUs | us per macro step | us per macro step per FMU | share in FMU calls |")
    print("|---|---|---|---|---|")
    for r in scale:
        print(f"| {r['axes']} | {r['fmus']} | {r['us_per_macro_step']:.1f} | {r['us_per_macro_step_per_fmu']:.1f} | "
              f"{r['fmu_share']:.3f} |")
    print(f"\nwarm-up (compile) {warm_master:.1f} s; whole benchmark {out['bench_wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
