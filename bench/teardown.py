"""Aborts at process exit: each FMU run RUNS times, each run a fresh process of the minimal C host
(``tests/fmu/chost.c``: dlopen, FMI 2.0 CS calling sequence, fmi2FreeInstance, exit) started with no environment
(``PATH=/usr/bin:/bin`` only) for an FMU with ehsm's binary, through the environment of ``ehsm host-env`` for one
with pythonfmu's stock binary, alternately leaving the library loaded at exit and unloading it (dlclose) first.

Prints one line per FMU (runs, clean exits, aborts, hangs past --timeout, other failures, median seconds per run)
and the totals as JSON.
Runs at low priority (nice 10) and one process at a time: the machine is shared.

    python bench/teardown.py [--fmu-dir dist] [--runs 200] [--steps 100] [--only PDPI ...] [--keep-loaded]
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from ehsm.host_env import exit_status, host_environment

ROOT = Path(__file__).resolve().parents[1]
CHOST_SOURCE = ROOT / "tests" / "fmu" / "chost.c"


def host_env(unpacked: Path) -> dict:
    """None but PATH for ehsm's binary (it carries ``resources/ehsm_fmu_site.json``), ``ehsm host-env``'s for the
    stock one."""
    if (Path(unpacked) / "resources" / "ehsm_fmu_site.json").is_file():
        return {"PATH": "/usr/bin:/bin"}
    return {**os.environ, **host_environment()}


def build_host(folder: Path) -> Path:
    exe = folder / "chost"
    subprocess.run(["gcc", "-O1", "-o", str(exe), str(CHOST_SOURCE), "-ldl"], check=True)
    return exe


def unpack(fmu: Path, folder: Path) -> tuple[Path, str, str, float]:
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    return folder, md.coSimulation.modelIdentifier, md.guid, float(md.defaultExperiment.stepSize)


def one_run(exe: Path, unpacked, steps: int, unload: bool, timeout: float) -> tuple[int | None, bool, float, str]:
    """Exit status (None: killed after ``timeout``), whether the work was done, seconds, the end of stderr."""
    folder, ident, guid, step = unpacked
    args = [str(exe), str(folder), ident, guid, repr(step), str(steps)] + (["dlclose"] if unload else [])
    tic = time.perf_counter()
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=folder,
                            env=host_env(folder))
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        return None, f"{steps} steps of" in out, time.perf_counter() - tic, err.strip()[-200:]
    return exit_status(proc.returncode), f"{steps} steps of" in out, time.perf_counter() - tic, err.strip()[-200:]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fmu-dir", default=str(ROOT / "dist"))
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--only", action="append", default=[])
    p.add_argument("--keep-loaded", action="store_true", help="never dlclose (every run exits with the library loaded)")
    p.add_argument("--timeout", type=float, default=120.0, help="seconds before a run counts as hanging")
    args = p.parse_args()
    fmus = sorted(Path(args.fmu_dir).glob("*.fmu"))
    if args.only:
        fmus = [f for f in fmus if f.stem in args.only]
    totals = {"runs": 0, "clean": 0, "aborts": 0, "hangs": 0, "other": 0}
    os.nice(10)
    with tempfile.TemporaryDirectory(prefix="ehsm-teardown-") as tmp:
        exe = build_host(Path(tmp))
        for fmu in fmus:
            unpacked = unpack(fmu, Path(tmp) / fmu.stem)
            clean = aborts = hangs = other = 0
            times, last = [], ""
            for k in range(args.runs):
                rc, done, seconds, tail = one_run(exe, unpacked, args.steps, not args.keep_loaded and k % 2 == 1,
                                                  args.timeout)
                times.append(seconds)
                if rc == 0 and done:
                    clean += 1
                elif rc is None:
                    hangs += 1
                    last = f"killed after {args.timeout:g} s (work done: {done})"
                elif rc == 128 + signal.SIGABRT:
                    aborts += 1
                    last = tail
                else:
                    other += 1
                    last = f"exit {rc}: {tail}"
            print(f"{fmu.stem:14s} runs {args.runs:4d}  clean {clean:4d}  aborts {aborts:4d}  hangs {hangs:4d}  "
                  f"other {other:4d}  "
                  f"median {statistics.median(times):.2f} s/run" + (f"  last: {last}" if last else ""), flush=True)
            for key, value in (("runs", args.runs), ("clean", clean), ("aborts", aborts), ("hangs", hangs),
                               ("other", other)):
                totals[key] += value
    host = "chost (tests/fmu/chost.c): no environment for ehsm's binary, ehsm host-env's for the stock one"
    print(json.dumps({"host": host, "steps": args.steps, "fmu_dir": args.fmu_dir, "keep_loaded": args.keep_loaded,
                      **totals}))


if __name__ == "__main__":
    main()
