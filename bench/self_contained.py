"""What ``ehsm build --self-contained`` costs: FMU size, build time and time to the first step, side by side with
the default build of the same FMU, in one run (the machine is shared: compare figures of one run only).

Both FMUs are built here (into a temporary folder) from ``fmu_src/``, each with ehsm's FMU binary. The first step is
timed in the minimal C host (``tests/fmu/chost.c``, compiled here) started with no environment (``env -i
PATH=/usr/bin:/bin``; the self-contained one also with ``EHSM_FMU_SITE_PACKAGES`` empty, so that it can use only
its own packages), from the spawn of the host to its exit after one step, each repeat in a fresh extraction of the
FMU (what a host does with a new FMU; the kernel cache ``~/.cache/ehsm`` is warm, as after ``ehsm build``).
Repeats alternate between the two FMUs; median, min and max are printed.

    .venv/bin/python bench/self_contained.py [--fmu NAME] [--repeat N] [--json]
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
CLEAN = {"PATH": "/usr/bin:/bin"}


def first_step_s(chost: Path, fmu: Path, work: Path, env: dict) -> float:
    """Seconds from spawning the C host on a fresh extraction of ``fmu`` to its exit after one step."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    folder = Path(tempfile.mkdtemp(dir=work))
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    args = [str(chost), str(folder), md.coSimulation.modelIdentifier, md.guid, md.defaultExperiment.stepSize, "1"]
    t0 = time.perf_counter()
    proc = subprocess.run(args, capture_output=True, text=True, env=env, cwd=folder, timeout=600)
    elapsed = time.perf_counter() - t0
    shutil.rmtree(folder, ignore_errors=True)
    if proc.returncode != 0:
        raise SystemExit(f"{fmu.name}: the C host failed (exit {proc.returncode}): {proc.stderr[-2000:]}")
    return elapsed


def summary(values: list[float]) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "n": len(values)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu", default="PID", help="which FMU of fmu_src/ (default PID)")
    parser.add_argument("--repeat", type=int, default=3, help="first-step runs per FMU (default 3)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    args = parser.parse_args(argv)

    from ehsm_build.build import FMU_SRC, build_fmu, fmu_binary

    fmu_binary(required=True)
    with tempfile.TemporaryDirectory(prefix="ehsm_bench_sc_") as tmp:
        tmp = Path(tmp)
        chost = tmp / "chost"
        subprocess.run(["gcc", "-O1", "-o", str(chost), str(ROOT / "tests" / "fmu" / "chost.c"), "-ldl"], check=True)
        kinds = {"default": (False, CLEAN), "self-contained": (True, {**CLEAN, "EHSM_FMU_SITE_PACKAGES": ""})}
        built, results = {}, {}
        for kind, (self_contained, _) in kinds.items():
            out = tmp / kind
            t0 = time.perf_counter()
            built[kind] = build_fmu(FMU_SRC / f"{args.fmu}.py", out, self_contained=self_contained)
            results[kind] = {"build_s": time.perf_counter() - t0, "size_MB": built[kind].stat().st_size / 1e6,
                             "first_step_s": []}
            with zipfile.ZipFile(built[kind]) as zf:
                results[kind]["unpacked_MB"] = sum(i.file_size for i in zf.infolist()) / 1e6
        for _ in range(args.repeat):
            for kind, (_, env) in kinds.items():
                results[kind]["first_step_s"].append(first_step_s(chost, built[kind], tmp, env))
    for r in results.values():
        r["first_step_s"] = summary(r["first_step_s"])
    report = {"fmu": args.fmu, "python": sys.version.split()[0], "cpus": os.cpu_count(), "kinds": results}
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    print(f"{args.fmu}: default build vs --self-contained (Python {report['python']}, {report['cpus']} CPUs; "
          f"first step: C host from env -i, fresh extraction, {args.repeat} runs each)")
    print(f"{'build':16s} {'FMU MB':>8s} {'unpacked MB':>12s} {'build s':>8s} {'first step s (median, min-max)':>32s}")
    for kind, r in results.items():
        fs = r["first_step_s"]
        print(f"{kind:16s} {r['size_MB']:8.1f} {r['unpacked_MB']:12.1f} {r['build_s']:8.1f} "
              f"{fs['median']:14.2f} ({fs['min']:.2f}-{fs['max']:.2f})")
    d, s = results["default"], results["self-contained"]
    print(f"ratio self-contained / default: size {s['size_MB'] / d['size_MB']:.0f}x, first step "
          f"{s['first_step_s']['median'] / d['first_step_s']['median']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
