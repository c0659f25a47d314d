"""Co-simulation cost, measured side by side in one process: monolithic solve, plain fmpy loop, the project's master.

One closed-loop axis (``scenarios/bench_axis.toml``: HPS, EHSV, BentAxisMotor, PID; axis 1 of
``scenarios/default.toml``) following a 1 rad set-point step at 0.05 s, simulated for ``--stop`` seconds, run as

(a) ``reference``: the monolithic model as a user would write it instead of a co-simulation: one stiff
    ``solve_ivp`` (Radau, rtol 1e-6) of :class:`ehsm_physics.reference.ReferenceModel` with the same supply
    (``supply="hps"``, D_p = 1.5e-5 m3/rev, p_cr = 195e5 Pa) and the same PID (K_fb = 0.1);
(b) ``plain``: a fixed-step loop over the same FMUs in the shape of ``fmpy.ssp.simulation.simulate_ssp`` (per FMU:
    set each input, doStep, get each output, one fmpy call per variable as fmpy's ``set_value`` / ``get_value``
    do), outputs read once after initialisation, on the same schedule and step as (c) but every FMU every step;
(c) ``master``: ``ehsm`` (``ehsm.simulate`` on the scenario, the angle recorded every 1 ms).

Schedule of (b) and (c) (``--step``, default 1e-4 s): Gauss-Seidel in the order motor, controller, valve, supply,
so the controller reads the angle of the same step and every TLM line has T_line = H / 2 (half the exchange round
trip, docs/model.md); the master steps the supply every ``--supply-multiple`` steps (multirate; its line then has
T_line = multiple H / 2). (d) ``default_settings``: the master on the default scenario's own schedule (Jacobi,
H = T_line = 1e-5 s, every FMU every step), for comparison.

Before the timed runs a short master run loads every kernel of the FMUs into this process (from the kernel cache, or
compiled on a machine that has none yet), so (b), (c) and (d) start warm; the reference does the same for its own
kernels in a short untimed solve.

Accuracy: ``max_angle_error_pct`` = max over the 1 ms grid of |theta - theta_ref| / |theta_ref(stop)| * 100, with
theta_ref from Radau at rtol 1e-8 (the ground truth). ``master_overhead_share`` = 1 - (time inside FMU calls) /
(master wall time), the FMU calls timed at the slave layer's single call point (:func:`ehsm.slave.timed_calls`).

Scaling (each configuration run three times, the fastest kept: the machine is shared): 1, 2 and 4 axes sharing one
supply (HPS, HPS2, HPS4: the pump node branches into one TLM line per valve; pump displacement, relief gain and
outlet volume scaled with the number of axes, so each axis sees the supply of the single-axis run), on the fixed
step: cost per macro step against the number of FMUs, and the spread of the axes' angles (identical axes on a
symmetric supply must move identically).

    .venv/bin/python bench/cosim.py                  # 1 s simulated, table
    .venv/bin/python bench/cosim.py --json           # the same, one JSON object on stdout
"""
from __future__ import annotations

import argparse
import json
import os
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
ORDER = ("motor", "pid", "valve", "hps")
"""Gauss-Seidel order by component prefix: the controller reads the angle of the same step."""


def inputs(t: float) -> tuple[float, float, float]:
    return 0.0, (1.0 if t >= STEP_TIME else 0.0), 0.0


def gauss_seidel_order(names) -> list[str]:
    return sorted(names, key=lambda n: (next(i for i, p in enumerate(ORDER) if n.startswith(p)), n))


# --- (a) monolithic reference -------------------------------------------------------------------------------------
def reference(stop: float, rtol: float) -> tuple[float, np.ndarray, np.ndarray, int]:
    from ehsm_physics.reference import ReferenceModel

    m = ReferenceModel(controller="PID", supply="hps", hps_params=HPS, controller_params=PID)
    t0 = time.perf_counter()
    tr = m.simulate_scipy(stop, DT_OUT, inputs, method="Radau", rtol=rtol, breakpoints=(STEP_TIME,))
    return time.perf_counter() - t0, tr.t, tr["theta"], m.scipy_nfev


# --- (c) the project's master ---------------------------------------------------------------------------------------
def fixed_schedule(scenario: Path, step: float, supply_multiple: int = 1, jacobi: bool = False) -> dict:
    """Overrides that put a scenario of axes on a fixed step: Gauss-Seidel (motor, controller, valve, supply) with
    T_line = H / 2 and the supply every ``supply_multiple`` steps, or the default scenario's Jacobi with T_line = H."""
    import tomllib

    names = list(tomllib.loads(scenario.read_text())["components"])
    ov = {"experiment.step": step}
    if jacobi:
        ov["experiment.algorithm"] = "jacobi"
        ov["experiment.options"] = {}
    else:
        ov["experiment.algorithm"] = "gauss-seidel"
        ov["experiment.options"] = {"order": gauss_seidel_order(names)}
    for n in names:
        if n.startswith("motor"):
            ov[f"components.{n}.parameters.T_line"] = step if jacobi else step / 2
            ov[f"components.{n}.parameters.line_delay_steps"] = 0.0
        elif n.startswith("hps"):
            m = 1 if jacobi else supply_multiple
            ov[f"components.{n}.step_multiple"] = m
            ov[f"components.{n}.parameters.T_line"] = step if jacobi else m * step / 2
            ov[f"components.{n}.parameters.line_delay_steps"] = 0.0
    return ov


def master(scenario: Path, stop: float, overrides: dict, record: list[str]):
    """The master on a scenario (``ehsm.simulate``, kept in memory); the recorded angle is interpolated onto the
    1 ms grid of the reference."""
    import tomllib

    from ehsm import simulate
    from ehsm.algorithms import REGISTRY
    from ehsm.slave import timed_calls

    exp = tomllib.loads(scenario.read_text())["experiment"]
    algorithm = REGISTRY[overrides.get("experiment.algorithm", exp.get("algorithm", "jacobi"))]
    step = overrides.get("experiment.step", exp["step"])
    decimation = 1 if algorithm.variable_step else max(1, round(DT_OUT / step))
    with timed_calls() as timer:
        res = simulate(scenario, overrides={**overrides, "recording.decimation": decimation}, stop=stop,
                       record=record)
    if res.status != "completed":
        raise RuntimeError(f"master run failed: {res.reason}")
    grid = np.linspace(0.0, stop, int(round(stop / DT_OUT)) + 1)
    t = res["time"]
    series = {v: np.interp(grid, t, res[v]) for v in record}
    return res, timer, series, len(res.manifest["components"]), res.quality["counters"]


# --- (b) plain fmpy loop (the shape of fmpy.ssp.simulation.simulate_ssp) -------------------------------------------
def plain_loop(stop: float, step: float):
    """Gauss-Seidel over the scenario's FMUs in the benchmark's order: per component set every input from the
    latest values (one fmpy setReal per variable), doStep, get every connected output (one getReal per variable)."""
    import tomllib

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    scen = tomllib.loads(SCENARIO.read_text())
    params = {n: dict(c.get("parameters", {})) for n, c in scen["components"].items()}
    for n in params:
        if n.startswith(("motor", "hps")):
            params[n]["T_line"] = step / 2
    comps, vrs = {}, {}
    t_wall = time.perf_counter()
    for name in gauss_seidel_order(scen["components"]):
        path = (SCENARIO.parent / scen["components"][name]["fmu"]).resolve()
        md = read_model_description(str(path))
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        vrs[name] = {v.name: v.valueReference for v in md.modelVariables}
        for k, v in params[name].items():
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
        for n, fmu in comps.items():
            for vb, src in inputs_of[n]:
                fmu.setReal([vrs[n][vb]], [float(value[src])])
            if n == "pid":
                fmu.setReal([vrs[n]["theta_ref"]], [ref])
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
            for v in outputs[n]:
                value[(n, v)] = fmu.getReal([vrs[n][v]])[0]
        if (k + 1) % rec_every == 0:
            theta.append(value[("motor1", "theta")])
    loop = time.perf_counter() - t_loop
    for fmu in comps.values():
        fmu.terminate()
        fmu.freeInstance()
    return time.perf_counter() - t_wall, loop, np.array(theta)


# --- scaling ---------------------------------------------------------------------------------------------------------
SUPPLY_FMU = {1: "HPS", 2: "HPS2", 4: "HPS4"}


def axes_scenario(n: int, directory: Path) -> Path:
    """n copies of the bench axis (valve<k>, motor<k>, pid<k>) fed by one supply ``hps`` with a port per axis.

    Pump displacement, relief gain and outlet volume scale with n, so that with the axes drawing alike each one
    sees the single-axis supply (tests/scenarios/test_adaptive_axis.py checks this for two axes)."""
    import tomllib

    base = tomllib.loads(SCENARIO.read_text())
    comps = base["components"]
    lines = ["connections = ["]
    for k in range(1, n + 1):
        port = "P" if n == 1 else f"P{k}"

        def ren(s, port=port, k=k):
            return s.replace("hps1.P_", f"hps.{port}_").replace("valve1.", f"valve{k}.").replace(
                "motor1.", f"motor{k}.").replace("pid.", f"pid{k}.")

        for c in base["connections"]:
            a, b = (s.strip() for s in c.split("->"))
            lines.append(f'  "{ren(a)} -> {ren(b)}",')
    lines += ["]", "[experiment]", "stop = 0.01", "step = 1e-4", 'algorithm = "jacobi"']
    hps = dict(comps["hps1"]["parameters"])
    from ehsm_physics.supply import HPS_PARAMETERS

    defaults = HPS_PARAMETERS.resolve({})
    hps["D_p"] = hps["D_p"] * n
    hps["V_hps"] = defaults["V_hps"] * n
    hps["K_rv"] = defaults["K_rv"] * n
    fmu = (SCENARIO.parent / comps["hps1"]["fmu"]).resolve().with_name(f"{SUPPLY_FMU[n]}.fmu")
    lines += ["[components.hps]", f'fmu = "{fmu}"',
              "parameters = { " + ", ".join(f"{p} = {v!r}" for p, v in hps.items()) + " }"]
    for k in range(1, n + 1):
        for name in ("valve1", "motor1", "pid"):
            c = comps[name]
            new = {"valve1": f"valve{k}", "motor1": f"motor{k}", "pid": f"pid{k}"}[name]
            fmu = (SCENARIO.parent / c["fmu"]).resolve()
            params = ", ".join(f"{p} = {v!r}" for p, v in c.get("parameters", {}).items())
            lines += [f"[components.{new}]", f'fmu = "{fmu}"', f"parameters = {{ {params} }}"]
        lines += ["[[inputs]]", f'to = "pid{k}.theta_ref"', 'signal = "step"', f"time = {STEP_TIME}", "after = 1.0"]
    path = directory / f"axes{n}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def scaling(stop: float, step: float, repeats: int = 3) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for n in (1, 2, 4):
            scen = axes_scenario(n, Path(d))
            record = [f"motor{k}.theta" for k in range(1, n + 1)]
            ov = fixed_schedule(scen, step)
            master(scen, 20 * step, ov, record)          # compiles the kernels of a supply not run before
            runs = [master(scen, stop, ov, record) for _ in range(repeats)]
            res, timer, series, n_fmus, _ = min(runs, key=lambda r: r[0].wall_time)   # least disturbed run
            th = np.array([series[v] for v in record])
            rows.append({"axes": n, "fmus": n_fmus, "steps": res.steps, "wall_s": res.wall_time,
                         "us_per_macro_step": res.wall_time / res.steps * 1e6,
                         "us_per_macro_step_per_fmu": res.wall_time / res.steps * 1e6 / n_fmus,
                         "us_per_macro_step_per_axis": res.wall_time / res.steps * 1e6 / n,
                         "fmu_share": timer.total / res.wall_time, "repeats": repeats,
                         "final_angle_rad": float(th[0, -1]),
                         "axis_spread_rad": float(np.max(th.max(axis=0) - th.min(axis=0)))})
    return rows


def angle_error_pct(theta: np.ndarray, theta_ref: np.ndarray) -> float:
    n = min(len(theta), len(theta_ref))
    return float(np.max(np.abs(theta[:n] - theta_ref[:n])) / abs(theta_ref[n - 1]) * 100.0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stop", type=float, default=1.0, help="simulated time, s (default 1)")
    ap.add_argument("--step", type=float, default=1e-4,
                    help="fixed step of (b) and (c'), smallest step of (c), s (default 1e-4)")
    ap.add_argument("--supply-multiple", type=int, default=4,
                    help="(c') steps the supply every N communication steps (default 4)")
    ap.add_argument("--plain-stop", type=float, default=None,
                    help="simulate the plain loop only this long and extrapolate its wall time (default: --stop)")
    ap.add_argument("--scaling-stop", type=float, default=0.2, help="simulated time of each scaling run, s")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    args = ap.parse_args(argv)
    stop, step = args.stop, args.step
    log = (lambda *a: print(*a, file=sys.stderr, flush=True)) if args.json else (lambda *a: print(*a, flush=True))
    adaptive = {"experiment.step": step, "components.hps1.parameters.T_line": step / 2,
                "components.motor1.parameters.T_line": step / 2}
    fixed = fixed_schedule(SCENARIO, step, args.supply_multiple)
    angle = ["motor1.theta"]

    t_all = time.perf_counter()
    log("warming up (loading the FMU kernels; compiled only where the kernel cache has none) ...")
    t0 = time.perf_counter()
    master(SCENARIO, 2e-3, adaptive, angle)
    warm_master = time.perf_counter() - t0
    t0 = time.perf_counter()
    reference(1e-3, 1e-6)
    warm_ref = time.perf_counter() - t0

    log("(a) reference: Radau rtol 1e-6 ...")
    wall_ref, t_ref, th_ref6, nfev6 = reference(stop, 1e-6)
    log("    ground truth: Radau rtol 1e-8 ...")
    wall_truth, _, th_truth, nfev8 = reference(stop, 1e-8)

    log(f"(c) master, scenarios/bench_axis.toml: adaptive step from {step:g} s, Gauss-Seidel ...")
    res, timer, series, n_fmus, stats = master(SCENARIO, stop, adaptive, angle)
    th_master = series["motor1.theta"]

    log(f"(c') master, fixed step {step:g} s, Gauss-Seidel, supply every {args.supply_multiple} steps ...")
    res_f, timer_f, series_f, _, _ = master(SCENARIO, stop, fixed, angle)

    plain_stop = args.plain_stop or stop
    log(f"(b) plain fmpy loop, fixed step {step:g} s, Gauss-Seidel, over {plain_stop:g} s ...")
    wall_plain_run, loop_plain, th_plain = plain_loop(plain_stop, step)
    wall_plain = wall_plain_run * stop / plain_stop
    extrapolated = plain_stop < stop

    log("(d) master on the default scenario's schedule (Jacobi, H = T_line = 1e-5 s) ...")
    res_d, timer_d, series_d, _, _ = master(SCENARIO, stop, fixed_schedule(SCENARIO, 1e-5, jacobi=True), angle)

    log("scaling (1, 2, 4 axes on one supply) ...")
    scale = scaling(args.scaling_stop, step)

    def row(r, tm, th):
        return {"wall_s": r.wall_time, "rtf": stop / r.wall_time, "macro_steps": r.steps,
                "us_per_macro_step": r.wall_time / r.steps * 1e6,
                "master_overhead_share": 1.0 - tm.total / r.wall_time,
                "max_angle_error_pct": angle_error_pct(th, th_truth)}

    per_fmu = {k: {"s": v[0], "calls": v[1]} for k, v in timer.by_slave.items()}
    out = {
        "stop_s": stop, "smallest_step_s": step, "macro_steps": res.steps, "fmus": n_fmus,
        "step_stats": {k: stats[k] for k in ("smallest_step", "largest_step", "step_changes")},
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
        "fixed_step": {"step_s": step, "supply_multiple": args.supply_multiple,
                       **row(res_f, timer_f, series_f["motor1.theta"])},
        "default_settings": {"algorithm": "jacobi", "step_s": 1e-5, **row(res_d, timer_d, series_d["motor1.theta"])},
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
    w, f, d = out["wall_s"], out["fixed_step"], out["default_settings"]
    print(f"\nOne axis (4 FMUs), {stop:g} s simulated; Gauss-Seidel motor, controller, valve, supply\n")
    print("| run | macro steps | wall s | rtf | max angle error % |")
    print("|---|---|---|---|---|")
    print(f"| (a) reference, Radau rtol 1e-6 ({nfev6} rhs calls) | | {w['reference']:.2f} | "
          f"{stop / w['reference']:.3g} | {out['max_angle_error_pct_reference_rtol1e-6']:.2g} |")
    print(f"| (b) plain fmpy loop, H = {step:g} s{' (extrapolated from %g s)' % plain_stop if extrapolated else ''} | "
          f"{int(round(stop / step))} | {w['plain_loop']:.2f} | {stop / w['plain_loop']:.3g} | "
          f"{out['max_angle_error_pct_plain_loop']:.3g} |")
    print(f"| (c) master, adaptive step {stats['smallest_step']:g}-{stats['largest_step']:g} s | {res.steps} | "
          f"{w['master']:.2f} | {out['rtf']:.3g} | {out['max_angle_error_pct']:.3g} |")
    print(f"| (c') master, H = {step:g} s, supply every {args.supply_multiple} steps | {f['macro_steps']} | "
          f"{f['wall_s']:.2f} | {f['rtf']:.3g} | {f['max_angle_error_pct']:.3g} |")
    print(f"| (d) master, default scenario's schedule (Jacobi, H = 1e-5 s) | {d['macro_steps']} | {d['wall_s']:.2f} | "
          f"{d['rtf']:.3g} | {d['max_angle_error_pct']:.3g} |")
    print(f"\n(c): {out['us_per_macro_step']:.1f} us per macro step; master_overhead_share "
          f"{out['master_overhead_share']:.3f} ((c') {f['master_overhead_share']:.3f}, (d) {d['master_overhead_share']:.3f})")
    print(f"speedup_vs_plain_loop {out['speedup_vs_plain_loop']:.2f}   ratio_vs_reference "
          f"{out['ratio_vs_reference']:.2f}   max_angle_error_pct {out['max_angle_error_pct']:.3g}   rtf {out['rtf']:.2f}")
    print("(c) time inside FMU calls by component: " + ", ".join(
        f"{k} {v['s']:.3f} s ({v['s'] / v['calls'] * 1e6:.1f} us/call)" for k, v in per_fmu.items()))
    print(f"\nScaling ({args.scaling_stop:g} s each, fixed step {step:g} s, Gauss-Seidel, axes on one supply: "
          "HPS, HPS2, HPS4)\n")
    print("| axes | FMUs | us per macro step | per FMU | per axis | share in FMU calls | axis spread rad |")
    print("|---|---|---|---|---|---|---|")
    for r in scale:
        print(f"| {r['axes']} | {r['fmus']} | {r['us_per_macro_step']:.1f} | {r['us_per_macro_step_per_fmu']:.1f} | "
              f"{r['us_per_macro_step_per_axis']:.1f} | {r['fmu_share']:.3f} | {r['axis_spread_rad']:.1e} |")
    print(f"\nwarm-up (compile) {warm_master:.1f} s; whole benchmark {out['bench_wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    # Leave without interpreter teardown once the output is flushed: pythonfmu 0.7.0 sometimes corrupts the heap
    # while the interpreter finalises (ehsm.cli.console).
    status = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
