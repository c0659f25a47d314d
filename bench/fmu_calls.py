"""What one communication step of each FMU costs in a C host and in a Python host, beside a C FMU and the physics
alone (issue 34).

    .venv/bin/python bench/fmu_calls.py [--fmus DIR] [--baseline DIR] [--repeats 5] [--json] [--update-doc]

Per FMU (its test boundary conditions, tests/fmu/fmu_testing.py BOUNDARY, at its default step):

- ``C host``: tests/fmu/chost.c (compiled here) calling fmi2DoStep then fmi2GetReal of one output per step;
- ``Python host``: tests/fmu/pyhost.py, the same calls through ctypes from this interpreter (it formats and prints
  the output after every step, as chost does: its own cost per step is the C FMU's row);
- ``physics``: the subsystem's own ``step`` called in a Python loop (the Python path's physics: the kernel and the
  subsystem's bookkeeping, no FMI);
- ``kernel``: the kind's compiled step on its frame (``frame_step``, :mod:`ehsm_physics.frame`) called from a
  compiled loop: what the FMU's compiled call path runs per step, with no FMI and no Python; the FMU's figure less this
  one is the cost of the FMI call path itself;
- the C FMU: the validator corpus' Feedthrough (tests/validate/corpus, compiled here), the physical limit of an
  FMI call in these hosts;
- ``--baseline DIR``: the same FMUs of another build (an older worktree's ``ehsm build --out DIR``), measured in the
  same rounds, so that the ratio is side by side on this shared machine.

Each figure is the difference of two runs (``N_LONG`` and ``N_SHORT`` steps, each host in a fresh process) divided
by the difference of steps, so start-up, loading and initialisation cancel; the median of ``--repeats`` rounds and
the spread (min - max) are printed, with the issue's targets: PID in the C host within 3 x the C FMU, every FMU in
the C host within 2 us of its kernel. ``--update-doc`` writes the table into docs/performance.md.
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
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "fmu"))
sys.path.insert(0, str(ROOT / "tests" / "validate"))

N_SHORT, N_LONG = 2_000, 202_000
"""Steps of the short and the long run: 200,000 steps between them, so that a step of 1 us is 0.2 s, well above the
spread of a process's start-up (tens of ms)."""
C_FMU = "Feedthrough"
DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- bench/fmu_calls.py: begin -->", "<!-- bench/fmu_calls.py: end -->"
TARGET_PID_VS_C_FMU = 3.0
TARGET_OVER_KERNEL_US = 2.0


def _wall(args: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(args, capture_output=True, text=True, env=env, timeout=1800)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(args[:3])} ... failed (exit {proc.returncode}): {proc.stderr[-1500:]}")
    return wall


def _host_args(host: list[str], unpacked, steps: int, values: dict, output: str) -> list[str]:
    folder, ident, guid, h, vr = unpacked
    return [*host, str(folder), ident, guid, repr(h), str(steps), *[f"set:{vr[k]}={v!r}" for k, v in values.items()],
            f"get:{vr[output]}"]


def _per_step(host: list[str], unpacked, values: dict, output: str, env: dict) -> float:
    """Seconds per step: the long run's wall time less the short run's, over the steps between."""
    short = _wall(_host_args(host, unpacked, N_SHORT, values, output), env)
    long = _wall(_host_args(host, unpacked, N_LONG, values, output), env)
    return (long - short) / (N_LONG - N_SHORT)


def _at_boundary(cls, boundary: dict):
    """A fresh instance of the subsystem with the FMU tests' boundary parameters and inputs, outputs computed."""
    model = cls(**boundary["params"])
    model.u[:] = [boundary["inputs"].get(v.name, v.start) for v in cls.inputs]
    model.update_outputs()
    return model


def _physics_per_step(name: str, boundary: dict, h: float) -> float:
    """Seconds per step of the subsystem's Python step in a Python loop, the difference of a long and a short run
    from fresh instances at the boundary (as the hosts' figures)."""
    from ehsm_fmi.catalog import subsystem_class

    cls = subsystem_class(name)

    def run(n):
        model = _at_boundary(cls, boundary)
        t = model.t
        t0 = time.perf_counter()
        for _ in range(n):
            model.step(t, h)
            t += h
        return time.perf_counter() - t0

    run(100)
    return (run(N_LONG) - run(N_SHORT)) / (N_LONG - N_SHORT)


def _kernel_per_step(name: str, boundary: dict, h: float) -> float | None:
    """Seconds per step of the kind's compiled step on its frame, in a compiled loop (None: the kind has none); like
    the hosts' figures, the difference of a long and a short run, each from a fresh instance at the boundary (the
    cost of a step depends on where the state is), the least of three."""
    from numba import njit

    from ehsm_fmi.catalog import subsystem_class

    cls = subsystem_class(name)
    if cls.frame_step is None:
        return None

    @njit
    def loop(step, n, t, h, f, i):
        failed = 0
        for _ in range(n):
            failed += step(t, h, f, i) != 1
            t += h
        return failed

    def run(n):
        model = _at_boundary(cls, boundary)
        t0 = time.perf_counter()
        failed = loop(cls.frame_step, n, model.t, h, model.frame, model.frame_ints)
        if failed:
            raise SystemExit(f"{name}: {failed} of {n} compiled steps failed at the test boundary")
        return time.perf_counter() - t0

    run(100)
    return min((run(N_LONG) - run(N_SHORT)) / (N_LONG - N_SHORT) for _ in range(3))


def _first_output(fmu: Path) -> str:
    from fmpy import read_model_description

    return next(v.name for v in read_model_description(str(fmu)).modelVariables if v.causality == "output")


def measure(fmus: dict[str, Path], baseline: dict[str, Path], repeats: int, work: Path, log=print) -> dict:
    from conftest import build_corpus_fmu  # tests/validate/conftest.py: the corpus' C FMUs
    from fmu_testing import BOUNDARY, CLEAN_ENVIRONMENT, unpack

    chost = work / "chost"
    subprocess.run(["gcc", "-O1", "-o", str(chost), str(ROOT / "tests" / "fmu" / "chost.c"), "-ldl"], check=True)
    hosts = {"C host": ([str(chost)], dict(CLEAN_ENVIRONMENT)),
             "Python host": ([sys.executable, str(ROOT / "tests" / "fmu" / "pyhost.py")],
                             {k: v for k, v in os.environ.items() if k != "PYTHONPATH"})}
    c_fmu = build_corpus_fmu(work / "corpus", C_FMU)
    cases = {C_FMU: (unpack(c_fmu, work / "c" / C_FMU), {}, _first_output(c_fmu), None)}
    for name, fmu in fmus.items():
        b = BOUNDARY.get(name, {"inputs": {}, "params": {}})
        cases[name] = (unpack(fmu, work / "new" / name), {**b["params"], **b["inputs"]}, _first_output(fmu), b)
        if name in baseline:
            cases[f"{name} (baseline)"] = (unpack(baseline[name], work / "old" / name), {**b["params"], **b["inputs"]},
                                           _first_output(fmu), None)
    samples: dict[str, dict[str, list[float]]] = {c: {h: [] for h in hosts} for c in cases}
    for r in range(repeats):
        log(f"round {r + 1}/{repeats}", flush=True)
        for case, (unpacked, values, output, _) in cases.items():
            for host, (cmd, env) in hosts.items():
                samples[case][host].append(_per_step(cmd, unpacked, values, output, env))
    out = {"n_short": N_SHORT, "n_long": N_LONG, "repeats": repeats, "cpus": os.cpu_count(),
           "load_average": os.getloadavg()[0], "cases": {}}
    for case, (unpacked, _, _, boundary) in cases.items():
        entry = {host: {"median_us": 1e6 * statistics.median(v), "min_us": 1e6 * min(v), "max_us": 1e6 * max(v)}
                 for host, v in samples[case].items()}
        if boundary is not None:
            entry["physics_us"] = 1e6 * _physics_per_step(case, boundary, unpacked[3])
            kernel = _kernel_per_step(case, boundary, unpacked[3])
            if kernel is not None:
                entry["kernel_us"] = 1e6 * kernel
        out["cases"][case] = entry
    return out


def table(m: dict) -> str:
    c = m["cases"][C_FMU]
    rows = ["| FMU | C host, us/step | x C FMU | Python host, us/step | x C FMU | physics (Python step), us/step | "
            "kernel (compiled step), us/step | C host less kernel, us |",
            "|---|---|---|---|---|---|---|---|"]
    for case, e in m["cases"].items():
        cells = [case]
        for host in ("C host", "Python host"):
            x = e[host]
            cells += [f"{x['median_us']:.2f} ({x['min_us']:.2f} - {x['max_us']:.2f})",
                      f"{x['median_us'] / c[host]['median_us']:.1f}"]
        cells.append(f"{e['physics_us']:.2f}" if "physics_us" in e else "")
        cells.append(f"{e['kernel_us']:.2f}" if "kernel_us" in e else "")
        cells.append(f"{e['C host']['median_us'] - e['kernel_us']:.2f}" if "kernel_us" in e else "")
        rows.append("| " + " | ".join(cells) + " |")
    head = (f"{m['repeats']} rounds of {m['n_long']} - {m['n_short']} steps per host and FMU, {m['cpus']} CPUs, load "
            f"average {m['load_average']:.1f}; median (min - max)")
    return head + "\n\n" + "\n".join(rows) + "\n\n" + "\n".join(targets(m))


def targets(m: dict) -> list[str]:
    """The issue's targets, each with its figure and whether it is met."""
    c, lines = m["cases"][C_FMU]["C host"]["median_us"], []
    if "PID" in m["cases"]:
        x = m["cases"]["PID"]["C host"]["median_us"] / c
        lines.append(f"- PID in the C host: {x:.1f} x the C FMU (target <= {TARGET_PID_VS_C_FMU:g}): "
                     f"{'met' if x <= TARGET_PID_VS_C_FMU else 'NOT met'}")
    for case, e in m["cases"].items():
        if "kernel_us" in e:
            over = e["C host"]["median_us"] - e["kernel_us"]
            lines.append(f"- {case}: {over:.2f} us per step over its kernel in the C host (target <= "
                         f"{TARGET_OVER_KERNEL_US:g}): {'met' if over <= TARGET_OVER_KERNEL_US else 'NOT met'}")
        elif case != C_FMU and "physics_us" in e:
            lines.append(f"- {case}: no compiled step (the Python path only)")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmus", type=Path, help="folder of the FMUs to measure (default: built from fmu_src/ here)")
    ap.add_argument("--baseline", type=Path, help="folder of the same FMUs from another build, measured beside")
    ap.add_argument("--only", nargs="*", help="FMU names (default: all of the catalogue)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--update-doc", action="store_true", help="write the table into docs/performance.md")
    args = ap.parse_args(argv)
    from ehsm_fmi.catalog import catalogue

    names = args.only or list(catalogue())
    with tempfile.TemporaryDirectory(prefix="ehsm-fmu-calls-") as tmp:
        work = Path(tmp)
        if args.fmus:
            fmus = {n: args.fmus / f"{n}.fmu" for n in names}
        else:
            from ehsm_build.build import FMU_SRC, build_fmu

            fmus = {n: build_fmu(FMU_SRC / f"{n}.py", work / "dist") for n in names}
        baseline = {n: args.baseline / f"{n}.fmu" for n in names if args.baseline} if args.baseline else {}
        m = measure(fmus, baseline, args.repeats, work, log=lambda *a, **k: print(*a, file=sys.stderr, **k))
    print(json.dumps(m, indent=1) if args.json else table(m))
    if args.update_doc:
        from doc_block import replace_block

        replace_block(DOC, BEGIN, END, f"{BEGIN}\n`.venv/bin/python bench/fmu_calls.py --update-doc`: "
                                       f"{table(m)}\n{END}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
