"""Co-simulation cost, like for like, measured side by side in one process (issue 18).

One closed-loop axis (``scenarios/bench_axis.toml``: HPS, EHSV, BentAxisMotor, PID; axis 1 of
``scenarios/default.toml``) following a 1 rad set-point step at 0.05 s, simulated for ``--stop`` seconds. Runs:

(a) ``reference``: the monolithic model a user would write instead of a co-simulation,
    :class:`ehsm_physics.reference.ReferenceModel` with the same supply and PID, solved two ways through the same
    compiled right-hand side (:mod:`monolithic`): scipy's ``solve_ivp`` Radau, and SUNDIALS CVODE (scikit-sundae;
    BDF of order at most 2, the C integrator calling the numba right-hand side). Ground truth: Radau at rtol 1e-8.
    Matched accuracy, each solver on its own (:func:`monolithic.matched_rtol`): rtol searched both ways from
    ``START_RTOL`` (loosened by tenfold steps while too accurate, tightened while too inaccurate, then bisected in
    log rtol) until the max angle error is within ``MATCH_BAND`` (20 %) of the master's (c) error; at most
    ``MAX_TRIES`` tries, a try slower than ``BUDGET_FACTOR`` ground-truth solves abandoned (loose tolerances on
    this stiff, non-smooth model can take minutes, and CVODE's error is erratic in rtol). When no try gets within
    the band the tables say so and time the cheapest try (fewest rhs calls) at or below (c)'s error (else the most
    accurate): a reference more accurate than (c), never a pretended match. The chosen rtol is then timed in every
    repetition.
(b') ``plain_raw``: the leanest fixed-step loop a careful fmpy user writes: ``fmpy.fmi2.FMU2Slave`` objects, per
    FMU and step fmpy's entry points ``fmi2SetReal`` (its inputs), ``fmi2DoStep``, ``fmi2GetReal`` (its connected
    outputs) on ctypes arrays of value references and values allocated once, inputs copied by index from the
    source's output array, no list built per call; fmpy checks every status (an exception above fmi2Warning).
    Gauss-Seidel in the scenario's order (motor, controller, valve, supply) at ``--plain-step`` (default 1e-4 s:
    held inputs make the error first order in the step, and 1e-4 s is the largest step that keeps such a loop near
    the 0.4 % target; the table states the error it reaches); wiring, parameters and set-point signal from the same
    scenario (loaded with ehsm, untimed), initialised as the master initialises.
(b) ``plain``: the same loop through fmpy's ``setReal``/``getReal`` with lists (fmpy builds the ctypes arrays on
    every call): the same calls with the same values, so the same angles bit for bit (checked in every repetition).
(c0) ``master_plain_schedule``: the master (``ehsm.execution.loop.Execution`` with the observers ``ehsm run`` attaches:
    recorder and bond energy monitor) on exactly (b)'s schedule: Gauss-Seidel, same order and step, no multirate,
    no adaptivity. (b') and (c0) compute the same thing; their angle difference is reported.
(c) ``master``: the master on the scenario's own schedule (``experiment`` of bench_axis.toml, with ``--option``
    overrides of ``experiment.options``): the best schedule the master offers for this axis.

Timing: set-up (extraction, instantiation, initialisation) and the stepping loop are timed separately on both
sides; every headline figure uses the loop only. Each repetition runs a (both solvers), b', b, c0, c in that order
(interleaved, the machine being shared); headline figures are medians over ``--repeats`` repetitions (at least 3),
with the spread (min, max). Figures:

- ``per_step_ratio_vs_plain_loop`` = loop time per step of (c0) / of (b') (same steps);
  ``per_step_ratio_vs_plain_list_loop`` the same against (b); ``plain_raw_vs_list_loop`` = loop time of (b') / (b);
- ``master_overhead_share`` on (c0) = 1 - (time inside FMU calls during the loop) / (loop time), from an extra
  (c0) run per repetition with the FMU calls timed where they are made (:func:`ehsm.slaves.slave.timed_calls`): by the
  compiled call batch around each call (:mod:`ehsm.execution.call_batch`, the path (c0) takes: the JSON's ``calls`` says
  so), else at the slave layer's single call point;
- ``speedup_vs_plain_loop`` = loop time of (b') / of (c); valid when (c)'s error is not above (b')'s
  (``speedup_at_equal_or_better_error``); ``speedup_vs_plain_list_loop`` the same with (b);
- ``ratio_vs_matched_reference_radau`` and ``ratio_vs_matched_reference_cvode`` = loop time of (c) / solve time of
  (a) with that solver at its matched rtol (the JSON's ``ratio_vs_matched_reference`` holds both medians);
- ``rtf`` = simulated time / loop time of (c); ``max_angle_error_pct`` of (c) = max over the 1 ms grid of
  |theta - theta_truth| / |theta_truth(stop)| * 100.

Scaling: 1, 2 and 4 axes sharing one supply (HPS, HPS2, HPS4; pump displacement, relief gain and outlet volume
scaled with the number of axes), master on the (c0) schedule: loop cost per macro step and per FMU, median of
``--repeats``, and the spread of the axes' angles (identical axes on a symmetric supply move identically).

``--profile`` adds the cProfile of one (c) run (top functions by own time). ``--update-doc`` writes the tables
between the markers of docs/performance.md (with the machine load from ``os.getloadavg``).

    .venv/bin/python bench/cosim.py                       # tables
    .venv/bin/python bench/cosim.py --json                # one JSON object on stdout
    .venv/bin/python bench/cosim.py --update-doc          # tables and profile into docs/performance.md
    .venv/bin/python bench/cosim.py --option max_step=3.2e-3 --option rtol=5e-3   # another (c) schedule
"""
from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ehsm.scenario.reader import read_document

from doc_block import replace_block
from monolithic import (BUDGET_FACTOR, DT_OUT, LABELS, MATCH_BAND, SOLVERS, START_RTOL, STEP_TIME, angle_error_pct,
                        grid, radau, search)

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "bench_axis.toml"
DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- bench/cosim.py: begin -->", "<!-- bench/cosim.py: end -->"
ANGLE = "motor1.theta"
TRUTH_RTOL = 1e-8


def spread(values) -> dict:
    v = [float(x) for x in values]
    return {"median": statistics.median(v), "min": min(v), "max": max(v), "n": len(v)}


# --- schedules ----------------------------------------------------------------------------------------------------
def best_schedule(options: dict) -> dict:
    """Overrides of (c): the scenario's own experiment, its options changed by ``--option``."""
    return {f"experiment.options.{k}": v for k, v in options.items()}


def plain_schedule(scenario: Path, step: float) -> dict:
    """Overrides of (c0): Gauss-Seidel at ``step`` in the scenario's order, inputs held, every component every step
    (the lines follow the step as the scenario says: T_line = H / 2 under Gauss-Seidel)."""
    data = read_document(scenario).data
    exp = data["experiment"]
    ov = {"experiment.algorithm": "gauss-seidel", "experiment.step": step,
          "experiment.options": {"order": list(exp.get("options", {}).get("order") or data["components"])}}
    for n in data["components"]:
        ov[f"components.{n}.step_multiple"] = 1
    return ov


# --- (c), (c0): the master ----------------------------------------------------------------------------------------
def loop_clock(timer=None):
    """An observer (no per-step work, so the execution does not call it per step): the wall time between the
    start of stepping and its end (the master's loop; set-up excluded) and, with the call timer ``timer``, the time
    inside FMU calls over the same span (the set-up's calls excluded)."""
    from ehsm.observers.base import Observer

    class LoopClock(Observer):
        by_slave = None
        """Per slave: [seconds, calls] inside FMU calls during the loop."""

        def start(self, execution):
            self.by0 = {k: tuple(v) for k, v in timer.by_slave.items()} if timer is not None else None
            self.t0 = time.perf_counter()

        def finish(self, execution):
            self.loop = time.perf_counter() - self.t0
            if timer is not None:
                self.by_slave = {k: [v[0] - self.by0.get(k, (0.0, 0))[0], v[1] - self.by0.get(k, (0.0, 0))[1]]
                                 for k, v in timer.by_slave.items()}

    return LoopClock()


def load(scenario: Path, overrides: dict, stop: float, record: list[str]):
    from ehsm.execution.algorithms import algorithm_class
    from ehsm.scenario.system import load_system

    system = load_system(scenario, {**overrides, "experiment.stop": stop, "recording.variables": record})
    exp = system.experiment
    if not algorithm_class(exp).variable_step:
        system = load_system(scenario, {**overrides, "experiment.stop": stop, "recording.variables": record,
                                        "recording.decimation": max(1, round(DT_OUT / exp.step))})
    return system


def master(scenario: Path, overrides: dict, stop: float, record: list[str], timed: bool = False,
           profile: cProfile.Profile | None = None) -> dict:
    """The master as ``ehsm run`` runs it (recorder and bond monitor attached), results kept in memory; the
    recorded angles interpolated onto the 1 ms grid."""
    from ehsm.execution.loop import Execution
    from ehsm.observers import BondMonitor, Recorder
    from ehsm.slaves.slave import timed_calls

    system = load(scenario, overrides, stop, record)
    rec = Recorder(system.recording.variables, system.recording.decimation)
    with timed_calls() if timed else _null() as timer:
        clock = loop_clock(timer)
        observers = [rec] + ([BondMonitor(system.bonds)] if system.bonds else []) + [clock]
        ex = Execution(system, observers)
        if profile is not None:
            profile.enable()
        result = ex.run()
        if profile is not None:
            profile.disable()
    if result.status != "completed":
        raise RuntimeError(f"master run failed: {result.reason}")
    t = rec.column("time")
    return {"loop_s": clock.loop, "setup_s": result.wall_time - clock.loop, "steps": result.steps,
            "series": {v: np.interp(grid(stop), t, rec.column(v)) for v in record},
            "fmu_s": sum(v[0] for v in clock.by_slave.values()) if timed else None,
            "fmu_s_by_component": {k: v[0] for k, v in clock.by_slave.items()} if timed else None,
            "fmu_calls_by_component": {k: v[1] for k, v in clock.by_slave.items()} if timed else None,
            "fmus": len(system.components), "stats": dict(ex.algorithm.stats), "calls": ex.settings().get("calls"),
            "steps_made": ex.settings().get("steps")}


class _null:
    def __enter__(self): return None
    def __exit__(self, *exc): return False


# --- (b'), (b) plain fmpy loops ---------------------------------------------------------------------------------
def plain_start(scenario: Path, stop: float, step: float) -> dict:
    """The set-up (b') and (b) share, timed: FMUs extracted, instantiated and initialised as the master initialises
    them; per FMU, in the scenario's order, the value references of its inputs (connected ones, then the set-point
    signal) and of its outputs (connected ones and the angle), and the outputs' values after initialisation."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    system = load(scenario, plain_schedule(scenario, step), stop, [ANGLE])
    exp = system.experiment
    names = list(system.components)
    order = [names[i] for i in _order(system)]
    t_setup = time.perf_counter()
    fmus, vr = {}, {}
    for n in order:
        comp = system.components[n]
        md = read_model_description(str(comp.fmu))
        vr[n] = {v.name: v.valueReference for v in md.modelVariables}
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(comp.fmu)),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=n)
        fmu.instantiate()
        fmu.setupExperiment(startTime=exp.start, stopTime=exp.stop)
        if comp.parameters:
            fmu.setReal([vr[n][k] for k in comp.parameters], [float(v) for v in comp.parameters.values()])
        fmu.enterInitializationMode()
        fmus[n] = fmu
    value: dict[str, float] = {}
    outs = {n: [] for n in order}
    for c in system.connections:
        if str(c.src) not in outs[c.src.component]:
            outs[c.src.component].append(str(c.src))
    if ANGLE not in outs["motor1"]:
        outs["motor1"].append(ANGLE)
    ins = {n: [c for c in system.connections if c.dst.component == n] for n in order}
    sigs = {n: [i for i in system.inputs if i.target.component == n] for n in order}
    plan = []
    for n in order:
        in_vr = [vr[n][c.dst.variable] for c in ins[n]] + [vr[n][i.target.variable] for i in sigs[n]]
        plan.append((fmus[n], in_vr, [str(c.src) for c in ins[n]], [i.signal for i in sigs[n]],
                     [vr[n][o.split(".", 1)[1]] for o in outs[n]], outs[n]))

    def exchange(t):
        for fmu, in_vr, srcs, signals, out_vr, out_names in plan:
            if in_vr:
                fmu.setReal(in_vr, [value[s] for s in srcs] + [s(t) for s in signals])
            value.update(zip(out_names, fmu.getReal(out_vr)))

    for fmu, _, _, _, out_vr, out_names in plan:      # as the master: outputs, then inputs in order, three passes
        value.update(zip(out_names, fmu.getReal(out_vr)))
    for _ in range(3):
        exchange(exp.start)
    for fmu in fmus.values():
        fmu.exitInitializationMode()
    exchange(exp.start)
    return {"system": system, "fmus": fmus, "plan": plan, "value": value, "t_setup": t_setup}


def plain_finish(start: dict, loop_s: float, setup_s: float, n_steps: int, times: list, theta: list) -> dict:
    for fmu in start["fmus"].values():
        fmu.terminate()
        fmu.freeInstance()
    return {"loop_s": loop_s, "setup_s": setup_s, "steps": n_steps,
            "series": {ANGLE: np.interp(grid(start["system"].experiment.stop), times, theta)}}


def plain_loop(scenario: Path, stop: float, step: float) -> dict:
    """(b): per FMU and step one ``setReal`` of its inputs and one ``getReal`` of its outputs, with lists (fmpy
    builds the ctypes arrays on each call)."""
    start = plain_start(scenario, stop, step)
    exp, plan, value = start["system"].experiment, start["plan"], start["value"]
    setup = time.perf_counter() - start["t_setup"]
    h = exp.step
    n_steps = int(round((exp.stop - exp.start) / h))
    every = start["system"].recording.decimation
    theta = [value[ANGLE]]
    times = [exp.start]
    t0 = time.perf_counter()
    for k in range(n_steps):
        t = exp.start + k * h
        for fmu, in_vr, srcs, signals, out_vr, out_names in plan:
            if in_vr:
                fmu.setReal(in_vr, [value[s] for s in srcs] + [s(t) for s in signals])
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            value.update(zip(out_names, fmu.getReal(out_vr)))
        if (k + 1) % every == 0:
            theta.append(value[ANGLE])
            times.append(exp.start + (k + 1) * h)
    loop = time.perf_counter() - t0
    return plain_finish(start, loop, setup, n_steps, times, theta)


def plain_raw(scenario: Path, stop: float, step: float) -> dict:
    """(b'): the leanest loop on ``FMU2Slave`` objects: per FMU and step fmpy's entry points ``fmi2SetReal``,
    ``fmi2DoStep``, ``fmi2GetReal`` called with ctypes arrays of value references and values allocated once in
    the set-up; inputs copied by index from the source FMU's output array. fmpy checks each status (an exception
    above fmi2Warning), as in (b). Same schedule, same values in the same order as (b): the same angles."""
    from ctypes import c_double, c_uint
    from fmpy.fmi2 import fmi2True

    start = plain_start(scenario, stop, step)
    exp, plan, value = start["system"].experiment, start["plan"], start["value"]
    out_values = [(c_double * len(out_names))(*[value[o] for o in out_names]) for *_, out_names in plan]
    out_arrays = {o: (vals, j) for vals, (*_, out_names) in zip(out_values, plan) for j, o in enumerate(out_names)}
    raw = []
    for (fmu, in_vr, srcs, signals, out_vr, _), out_val in zip(plan, out_values):
        links = [(i,) + out_arrays[src] for i, src in enumerate(srcs)]
        sig = [(len(srcs) + i, s) for i, s in enumerate(signals)]
        raw.append((fmu.fmi2SetReal, fmu.fmi2DoStep, fmu.fmi2GetReal, fmu.component,
                    (c_uint * len(in_vr))(*in_vr), len(in_vr), (c_double * len(in_vr))(), links, sig,
                    (c_uint * len(out_vr))(*out_vr), len(out_vr), out_val))
    angle, j_angle = out_arrays[ANGLE]
    setup = time.perf_counter() - start["t_setup"]
    h = exp.step
    n_steps = int(round((exp.stop - exp.start) / h))
    every = start["system"].recording.decimation
    theta = [angle[j_angle]]
    times = [exp.start]
    t0 = time.perf_counter()
    for k in range(n_steps):
        t = exp.start + k * h
        for set_real, do_step, get_real, c, in_vr, n_in, in_val, links, sig, out_vr, n_out, out_val in raw:
            for i, src, j in links:
                in_val[i] = src[j]
            for i, s in sig:
                in_val[i] = s(t)
            if n_in:
                set_real(c, in_vr, n_in, in_val)
            do_step(c, t, h, fmi2True)
            get_real(c, out_vr, n_out, out_val)
        if (k + 1) % every == 0:
            theta.append(angle[j_angle])
            times.append(exp.start + (k + 1) * h)
    loop = time.perf_counter() - t0
    return plain_finish(start, loop, setup, n_steps, times, theta)


def _order(system) -> list[int]:
    names = list(system.components)
    return [names.index(n) for n in system.experiment.options["order"]]


# --- scaling ------------------------------------------------------------------------------------------------------
SUPPLY_FMU = {1: "HPS", 2: "HPS2", 4: "HPS4"}


def axes_scenario(n: int, directory: Path) -> Path:
    """n copies of the bench axis (valve<k>, motor<k>, pid<k>) fed by one supply ``hps`` with a port per axis,
    on the (c0) schedule. Pump displacement, relief gain and outlet volume scale with n, so that with the axes
    drawing alike each one sees the single-axis supply (tests/scenarios/test_adaptive_axis.py checks two axes)."""
    from ehsm_physics.supply import HPS_PARAMETERS

    base = read_document(SCENARIO).data
    comps = base["components"]
    rename = {"valve1": "valve{k}", "motor1": "motor{k}", "pid": "pid{k}"}
    order = []
    lines = ["connections = ["]
    for k in range(1, n + 1):
        port = "P" if n == 1 else f"P{k}"

        def ren(s, port=port, k=k):
            return s.replace("hps1.P", f"hps.{port}").replace("valve1.", f"valve{k}.").replace(
                "motor1.", f"motor{k}.").replace("pid.", f"pid{k}.")

        lines += [f'  "{ren(c)}",' for c in base["connections"]]
        order += [f"motor{k}", f"pid{k}", f"valve{k}"]
    lines += ["]", "bonds = ["]
    for k in range(1, n + 1):
        port = "P" if n == 1 else f"P{k}"
        for b in base["bonds"]:
            lines.append('  "' + b.replace("hps1.P", f"hps.{port}").replace("valve1.", f"valve{k}.").replace(
                "motor1.", f"motor{k}.") + '",')
    step = base["experiment"]["step"]
    lines += ["]", "[experiment]", "stop = 0.01", f"step = {step!r}", 'algorithm = "gauss-seidel"',
              "[experiment.options]", "order = [" + ", ".join(f'"{c}"' for c in order + ["hps"]) + "]"]
    hps = dict(comps["hps1"].get("parameters", {}))
    defaults = HPS_PARAMETERS.resolve({})
    hps["D_p"] = hps["D_p"] * n
    hps["V_hps"] = defaults["V_hps"] * n
    hps["K_rv"] = defaults["K_rv"] * n
    fmu = (SCENARIO.parent / comps["hps1"]["fmu"]).resolve().with_name(f"{SUPPLY_FMU[n]}.fmu")
    lines += ["[components.hps]", f'fmu = "{fmu}"',
              "parameters = { " + ", ".join(f"{p} = {v!r}" for p, v in hps.items()) + " }"]
    for k in range(1, n + 1):
        for name, new in rename.items():
            c = comps[name]
            lines += [f"[components.{new.format(k=k)}]", f'fmu = "{(SCENARIO.parent / c["fmu"]).resolve()}"']
            if c.get("parameters"):
                lines.append("parameters = { " + ", ".join(f"{p} = {v!r}" for p, v in c["parameters"].items()) + " }")
            if c.get("ports"):
                ports = ", ".join(f"{p} = {{ " + ", ".join(f"{a} = {b!r}" for a, b in v.items()) + " }"
                                  for p, v in c["ports"].items())
                lines.append(f"ports = {{ {ports} }}")
        lines += ["[[inputs]]", f'to = "pid{k}.theta_ref"', 'signal = "step"', f"time = {STEP_TIME}", "after = 1.0"]
    path = directory / f"axes{n}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def scaling(stop: float, repeats: int) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory() as d:
        scen = {n: axes_scenario(n, Path(d)) for n in (1, 2, 4)}
        record = {n: [f"motor{k}.theta" for k in range(1, n + 1)] for n in scen}
        for n in scen:                                  # loads the kernels of a supply not run before
            master(scen[n], {}, 0.002, record[n])
        runs = {n: [] for n in scen}
        for _ in range(repeats):                        # interleaved
            for n in scen:
                runs[n].append(master(scen[n], {}, stop, record[n]))
        for n, rs in runs.items():
            per_step = [r["loop_s"] / r["steps"] * 1e6 for r in rs]
            th = np.array([rs[0]["series"][v] for v in record[n]])
            fmus = rs[0]["fmus"]
            rows.append({"axes": n, "fmus": fmus, "steps": rs[0]["steps"],
                         "us_per_macro_step": spread(per_step),
                         "us_per_macro_step_per_fmu": spread([x / fmus for x in per_step]),
                         "us_per_macro_step_per_axis": spread([x / n for x in per_step]),
                         "final_angle_rad": float(th[0, -1]),
                         "axis_spread_rad": float(np.max(th.max(axis=0) - th.min(axis=0)))})
    return rows


# --- the measurement ----------------------------------------------------------------------------------------------
def parse_option(text: str):
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"--option wants key=value (a TOML value), not {text!r}")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key.strip(), value


def measure(args, log) -> dict:
    stop, repeats = args.stop, args.repeats
    best = best_schedule(dict(args.option))
    plain = plain_schedule(SCENARIO, args.plain_step)
    angle = [ANGLE]
    load_start = os.getloadavg()
    t_all = time.perf_counter()

    log("warming up (kernels loaded from the cache, FMUs extracted) ...")
    for ov in (best, plain):
        master(SCENARIO, ov, 2e-3, angle)
    plain_loop(SCENARIO, 2e-3, args.plain_step)
    plain_raw(SCENARIO, 2e-3, args.plain_step)
    for solve in SOLVERS.values():
        solve(1e-3, 1e-6)

    log(f"ground truth: Radau rtol {TRUTH_RTOL:g} ...")
    truth = radau(stop, TRUTH_RTOL)
    log("(c) once, for the error the references must match ...")
    c_err = angle_error_pct(master(SCENARIO, best, stop, angle)["series"][ANGLE], truth.theta)
    budget = BUDGET_FACTOR * truth.solve_s
    matches = {}
    for name in SOLVERS:
        log(f"(a) {LABELS[name]}: searching an rtol whose max angle error is within {MATCH_BAND:.0%} of {c_err:.4g} % "
            f"(from rtol {START_RTOL[name]:g}; a try over {budget:.3g} s is abandoned) ...")
        matches[name] = search(name, stop, c_err, truth.theta, START_RTOL[name], budget)
        log("    " + (f"matched at rtol {matches[name].rtol:g}" if matches[name].matched else matches[name].note))
    timed_refs = [n for n, m in matches.items() if m.rtol is not None]

    runs = {k: [] for k in ["a_" + n for n in timed_refs] + ["b_raw", "b", "c0", "c", "c0_timed"]}
    for r in range(repeats):
        log(f"repetition {r + 1}/{repeats}: (a) " + ", ".join(f"{n} rtol {matches[n].rtol:g}" for n in timed_refs)
            + ", (b') plain raw loop, (b) plain list loop, (c0) master on (b)'s schedule, (c) master, (c0) with FMU "
            "calls timed ...")
        for n in timed_refs:
            got = SOLVERS[n](stop, matches[n].rtol)
            runs["a_" + n].append({"loop_s": got.solve_s, "series": {ANGLE: got.theta}, "rhs_calls": got.rhs_calls})
        runs["b_raw"].append(plain_raw(SCENARIO, stop, args.plain_step))
        runs["b"].append(plain_loop(SCENARIO, stop, args.plain_step))
        runs["c0"].append(master(SCENARIO, plain, stop, angle))
        runs["c"].append(master(SCENARIO, best, stop, angle))
        runs["c0_timed"].append(master(SCENARIO, plain, stop, angle, timed=True))
    for raw_run, list_run in zip(runs["b_raw"], runs["b"]):
        if not np.array_equal(raw_run["series"][ANGLE], list_run["series"][ANGLE]):
            raise RuntimeError("bench: (b') and (b) should make the same FMU calls with the same values, but their "
                               "angles differ: the raw loop does not do what (b) does")

    def err(run):
        return angle_error_pct(run["series"][ANGLE], truth.theta)

    loop = {k: [r["loop_s"] for r in v] for k, v in runs.items()}
    b_raw, b, c0, c = (runs[k][0] for k in ("b_raw", "b", "c0", "c"))
    per_step = [x / c0["steps"] / (y / b_raw["steps"]) for x, y in zip(loop["c0"], loop["b_raw"])]
    per_step_list = [x / c0["steps"] / (y / b["steps"]) for x, y in zip(loop["c0"], loop["b"])]
    raw_vs_list = [x / y for x, y in zip(loop["b_raw"], loop["b"])]
    overhead = [1.0 - r["fmu_s"] / r["loop_s"] for r in runs["c0_timed"]]
    speedup = [y / x for x, y in zip(loop["c"], loop["b_raw"])]
    speedup_list = [y / x for x, y in zip(loop["c"], loop["b"])]
    vs_ref = {n: [x / y for x, y in zip(loop["c"], loop["a_" + n])] for n in timed_refs}
    rtf = [stop / x for x in loop["c"]]
    errors = {k: err(runs[k][0]) for k in ("b_raw", "b", "c0", "c")}
    timed = runs["c0_timed"]
    by_comp = {k: spread([r["fmu_s_by_component"][k] / r["steps"] * 1e6 for r in timed]) for k in
               timed[0]["fmu_s_by_component"]}
    figures = {"per_step_ratio_vs_plain_loop": per_step, "per_step_ratio_vs_plain_list_loop": per_step_list,
               "plain_raw_vs_list_loop": raw_vs_list, "master_overhead_share": overhead,
               "speedup_vs_plain_loop": speedup, "speedup_vs_plain_list_loop": speedup_list,
               **{f"ratio_vs_matched_reference_{n}": v for n, v in vs_ref.items()}, "rtf": rtf}

    def plain_row(run, key):
        return {"step_s": run["steps"] and (stop / run["steps"]), "steps": run["steps"], "loop_s": spread(loop[key]),
                "setup_s": spread([r["setup_s"] for r in runs[key]]),
                "us_per_step": spread([x / run["steps"] * 1e6 for x in loop[key]]),
                "max_angle_error_pct": errors[key], "final_angle_rad": float(run["series"][ANGLE][-1])}

    def reference_row(name):
        m = matches[name]
        row = {"label": LABELS[name], "rtol": m.rtol, "matched": m.matched, "note": m.note, "reason": m.reason,
               "target_pct": c_err, "search": m.tries}
        if m.rtol is not None:
            row.update({"solve_s": spread(loop["a_" + name]), "rhs_calls": runs["a_" + name][0]["rhs_calls"],
                        "max_angle_error_pct": err(runs["a_" + name][0])})
        return row

    out = {
        "stop_s": stop, "repeats": repeats, "scenario": str(SCENARIO.relative_to(ROOT)),
        "options": dict(args.option),
        **{k: statistics.median(v) for k, v in figures.items()},
        "ratio_vs_matched_reference": {n: statistics.median(v) for n, v in vs_ref.items()},
        "speedup_at_equal_or_better_error": errors["c"] <= errors["b_raw"],
        "max_angle_error_pct": errors["c"],
        "spread": {k: spread(v) for k, v in figures.items()},
        "runs": {
            **{f"a_matched_reference_{n}": reference_row(n) for n in SOLVERS},
            "truth": {"rtol": TRUTH_RTOL, "solve_s": truth.solve_s, "rhs_calls": truth.rhs_calls,
                      "final_angle_rad": float(truth.theta[-1])},
            "b_raw_plain_loop": plain_row(b_raw, "b_raw"),
            "b_plain_list_loop": plain_row(b, "b"),
            "c0_master_plain_schedule": {
                "steps": c0["steps"], "loop_s": spread(loop["c0"]),
                "setup_s": spread([r["setup_s"] for r in runs["c0"]]),
                "us_per_step": spread([x / c0["steps"] * 1e6 for x in loop["c0"]]),
                "max_angle_error_pct": errors["c0"],
                "max_angle_difference_vs_plain_loop_rad":
                    float(np.max(np.abs(c0["series"][ANGLE] - b_raw["series"][ANGLE]))),
                "timed_loop_s": spread(loop["c0_timed"]), "calls": c0["calls"], "steps_made": c0["steps_made"],
                "fmu_us_per_step_by_component": by_comp},
            "c_master": {"steps": c["steps"], "loop_s": spread(loop["c"]),
                         "setup_s": spread([r["setup_s"] for r in runs["c"]]),
                         "us_per_step": spread([x / c["steps"] * 1e6 for x in loop["c"]]),
                         "max_angle_error_pct": errors["c"], "final_angle_rad": float(c["series"][ANGLE][-1]),
                         "calls": c["calls"], "steps_made": c["steps_made"],
                         "step_stats": {k: c["stats"][k] for k in c["stats"] if k in
                                        ("steps", "smallest_step", "largest_step", "step_changes")}},
        },
    }
    if args.scaling_stop > 0:
        log("scaling (1, 2, 4 axes on one supply, (c0) schedule) ...")
        out["scaling"] = scaling(args.scaling_stop, repeats)
    if args.profile or args.update_doc:
        log("cProfile of one (c) run ...")
        out["profile_c"] = profile(best, stop)
    out["machine"] = {"cpus": os.cpu_count(), "loadavg_start": load_start, "loadavg_end": os.getloadavg()}
    out["bench_wall_s"] = time.perf_counter() - t_all
    return out


def profile(best: dict, stop: float, top: int = 14) -> dict:
    prof = cProfile.Profile()
    run = master(SCENARIO, best, stop, [ANGLE], profile=prof)
    st = pstats.Stats(prof, stream=io.StringIO())
    total = sum(v[2] for v in st.stats.values())
    rows = sorted(((v[2], v[3], v[1], k) for k, v in st.stats.items()), reverse=True)[:top]
    return {"loop_s_profiled": run["loop_s"], "total_own_s": total,
            "top": [{"function": f"{Path(k[0]).name}:{k[1]}({k[2]})", "own_s": own, "cumulative_s": cum,
                     "calls": calls, "own_share": own / total} for own, cum, calls, k in rows]}


# --- output -------------------------------------------------------------------------------------------------------
def fmt(s: dict, f: str = ".3g") -> str:
    return f"{s['median']:{f}} ({s['min']:{f}}-{s['max']:{f}})"


def reference_cells(a: dict) -> str:
    """The run cell and the time and error cells of a matched-reference row."""
    if a["rtol"] is None:
        return f"(a) monolithic reference, {a['label']}: no try completed ({a['reason']}) | | | | | |"
    if a["matched"]:
        how = f"matched: error within {MATCH_BAND:.0%} of (c)'s"
    else:
        at_or_below = a["max_angle_error_pct"] <= a["target_pct"] * (1 + MATCH_BAND)
        how = (f"NOT matched: no rtol tried came within {MATCH_BAND:.0%} of (c)'s error; timed: "
               + ("the cheapest try (fewest rhs calls) at or below it" if at_or_below else "the most accurate try"))
    return (f"(a) monolithic reference, {a['label']}, rtol {a['rtol']:g} ({how}; {a['rhs_calls']} rhs calls) | | "
            f"{fmt(a['solve_s'])} | | | {a['max_angle_error_pct']:.3g} |")


def search_text(a: dict) -> str:
    tries = "; ".join(f"{t['rtol']:.3g}: " + (t["failed"].rstrip(".") if "failed" in t else
                                                f"{t['max_angle_error_pct']:.3g} % in {t['solve_s']:.3g} s")
                      for t in a["search"])
    return f"{a['label']}: {tries}."


def tables(out: dict) -> str:
    r = out["runs"]
    refs = [r[k] for k in r if k.startswith("a_matched_reference_")]
    t, braw, b, c0, c = (r[k] for k in ("truth", "b_raw_plain_loop", "b_plain_list_loop", "c0_master_plain_schedule",
                                        "c_master"))
    n, stop = out["repeats"], out["stop_s"]
    L = [f"One axis (4 FMUs), {stop:g} s simulated. Loop and solve times in s: median (min-max) of {n} interleaved "
         "repetitions; set-up timed separately.", "",
         "| run | macro steps | loop s | us per step | set-up s | max angle error, % of final angle |",
         "|---|---|---|---|---|---|"]
    L += ["| " + reference_cells(a) for a in refs]
    L += [f"| ground truth, Radau rtol {t['rtol']:g} ({t['rhs_calls']} rhs calls) | | {t['solve_s']:.3g} | | | 0 |"]
    for row, label in ((braw, "(b') plain fmpy loop, raw `fmi2SetReal`/`fmi2DoStep`/`fmi2GetReal`, arrays allocated "
                              "once"),
                       (b, "(b) plain fmpy loop, `setReal`/`getReal` with lists")):
        L.append(f"| {label}, H = {row['step_s']:g} s, Gauss-Seidel | {row['steps']} | {fmt(row['loop_s'])} | "
                 f"{fmt(row['us_per_step'], '.0f')} | {fmt(row['setup_s'], '.2f')} | "
                 f"{row['max_angle_error_pct']:.3g} |")
    L += [f"| (c0) master on (b)'s schedule | {c0['steps']} | {fmt(c0['loop_s'])} | {fmt(c0['us_per_step'], '.0f')} | "
          f"{fmt(c0['setup_s'], '.2f')} | {c0['max_angle_error_pct']:.3g} |",
          f"| (c) master, `{out['scenario']}`{' with ' + str(out['options']) if out['options'] else ''} | "
          f"{c['steps']} | {fmt(c['loop_s'])} | {fmt(c['us_per_step'], '.0f')} | {fmt(c['setup_s'], '.2f')} | "
          f"{c['max_angle_error_pct']:.3g} |", "",
          f"Matched searches (target: (c)'s {out['max_angle_error_pct']:.3g} % within {MATCH_BAND:.0%}), rtol: max "
          "angle error and solve time of every try, in order. " + " ".join(search_text(a) for a in refs)
          + "".join(f" {a['label']} not matched: {a['reason']}." for a in refs if not a["matched"]), "",
          "(b') and (b) give the same angles bit for bit (checked in every repetition); (c0) and (b') differ in angle "
          f"by at most {c0['max_angle_difference_vs_plain_loop_rad']:.3g} rad. "
          f"FMU calls of the master: (c0) {c0['calls']}, steps {c0['steps_made']}; (c) {c['calls']}, steps "
          f"{c['steps_made']}. "
          "Time inside FMU calls on (c0), us per macro step: " + ", ".join(
              f"{k} {fmt(v, '.0f')}" for k, v in c0["fmu_us_per_step_by_component"].items()) + ".", "",
          "| figure | median (min-max) | target |", "|---|---|---|"]
    sp = out["spread"]
    targets = {"per_step_ratio_vs_plain_loop": "<= 1.0 ((c0) against (b'))",
               "per_step_ratio_vs_plain_list_loop": "(c0) against (b)",
               "plain_raw_vs_list_loop": "(b') against (b)",
               "master_overhead_share": "<= 0.05 (on (c0))",
               "speedup_vs_plain_loop": ">= 5 at equal or better error ((b') / (c))",
               "speedup_vs_plain_list_loop": "(b) / (c)"}
    for a, name in ((r[k], k.removeprefix("a_matched_reference_")) for k in r if k.startswith("a_matched_ref")):
        targets[f"ratio_vs_matched_reference_{name}"] = "<= 1.0" + ("" if a["matched"] else
                                                                    " (reference NOT matched: see above)")
    targets["rtf"] = ">= 5"
    for k, target in targets.items():
        L.append(f"| `{k}` | {fmt(sp[k]) if k in sp else 'n/a: no reference solve completed'} | {target} |")
    L.append(f"| `max_angle_error_pct` (c) | {out['max_angle_error_pct']:.3g} ((b'), (b): "
             f"{braw['max_angle_error_pct']:.3g}; speedup at equal or better error: "
             f"{'yes' if out['speedup_at_equal_or_better_error'] else 'no'}) | <= 0.4 |")
    if "scaling" in out:
        L += ["", "Scaling: axes sharing one supply, master on the (c0) schedule, loop time per macro step in us, "
              "median (min-max):", "",
              "| axes | FMUs | us per macro step | per FMU | per axis | spread of the axes' angles, rad |",
              "|---|---|---|---|---|---|"]
        for s in out["scaling"]:
            L.append(f"| {s['axes']} | {s['fmus']} | {fmt(s['us_per_macro_step'], '.0f')} | "
                     f"{fmt(s['us_per_macro_step_per_fmu'], '.1f')} | {fmt(s['us_per_macro_step_per_axis'], '.0f')} | "
                     f"{s['axis_spread_rad']:.2g} |")
    if "profile_c" in out:
        p = out["profile_c"]
        L += ["", f"cProfile of one (c) run (loop {p['loop_s_profiled']:.3g} s under the profiler), top functions by "
              "own time:", "", "| function | calls | own s | share of own time | cumulative s |",
              "|---|---|---|---|---|"]
        for row in p["top"]:
            L.append(f"| `{row['function']}` | {row['calls']} | {row['own_s']:.3f} | {row['own_share']:.1%} | "
                     f"{row['cumulative_s']:.3f} |")
    return "\n".join(L)


def update_doc(out: dict) -> None:
    commit = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True,
                            text=True).stdout.strip() or "unknown"
    m = out["machine"]
    stamp = (f"Generated by `bench/cosim.py --update-doc` on {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC at "
             f"{commit}; load average {m['loadavg_start'][0]:.2f} at the start, {m['loadavg_end'][0]:.2f} at the "
             f"end, on {m['cpus']} CPUs; the whole benchmark took {out['bench_wall_s']:.0f} s.")
    replace_block(DOC, BEGIN, END, BEGIN + "\n\n" + stamp + "\n\n" + tables(out) + "\n\n" + END)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stop", type=float, default=1.0, help="simulated time, s (default 1)")
    ap.add_argument("--plain-step", type=float, default=1e-4,
                    help="fixed step of (b) and (c0), s (default 1e-4)")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved repetitions (default 3, at least 1)")
    ap.add_argument("--option", type=parse_option, action="append", default=[], metavar="KEY=VALUE",
                    help="override experiment.options.KEY of (c) (a TOML value), e.g. max_step=3.2e-3; repeatable")
    ap.add_argument("--scaling-stop", type=float, default=0.2, help="simulated time of each scaling run, s (0: none)")
    ap.add_argument("--profile", action="store_true", help="add the cProfile of one (c) run")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the tables")
    ap.add_argument("--update-doc", action="store_true", help="write the tables into docs/performance.md")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be at least 1")
    log = (lambda *a: print(*a, file=sys.stderr, flush=True)) if args.json else (lambda *a: print(*a, flush=True))
    out = measure(args, log)
    if args.update_doc:
        update_doc(out)
        log(f"wrote the tables into {DOC}")
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print("\n" + tables(out))
    return 0


if __name__ == "__main__":
    # Leave without interpreter teardown once the output is flushed: pythonfmu 0.7.0 sometimes corrupts the heap
    # while the interpreter finalises (ehsm.commands.cli.console).
    status = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
