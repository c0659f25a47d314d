"""No abort at exit: each FMU run in fresh processes of a minimal C host (``chost.c``: dlopen, the FMI 2.0 CS calling
sequence, fmi2FreeInstance, exit; with no environment at all for ehsm's FMU binary, with only the environment
``ehsm host-env`` prints for pythonfmu's stock one), one run leaving the library loaded at exit, one unloading it
first (dlclose).

Before the fix (item 3 of ``ehsm_fmi.bundle``'s docstring; at its source in ``ehsm.wrapper``) runs that exit with
the library loaded aborted
("free(): corrupted unsorted chunks", exit 134) or hung in the interpreter's finalisation (``docs/fmus.md``); any
abort or hang now fails the test. Two runs per FMU keep it within a minute or
two in CI; ``bench/teardown.py`` repeats the runs as often as asked.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
RUNS_PER_FMU = 2
STEPS = 100

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or not sys.platform.startswith("linux"),
                                reason="gcc on Linux is needed to compile the C host")


def unpack(fmu: Path, folder: Path) -> tuple[Path, str, str, float]:
    """Extract ``fmu``; return the folder, model identifier, GUID and default step size."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    return folder, md.coSimulation.modelIdentifier, md.guid, float(md.defaultExperiment.stepSize)


def run_c_host(chost: Path, unpacked: tuple[Path, str, str, float], steps: int, unload: bool,
               timeout: float = 120.0) -> tuple[int | None, str, str]:
    """Exit status as a shell reports it (None: still running after ``timeout``, killed), stdout, stderr."""
    from ehsm.host_env import exit_status
    from fmu_testing import c_host_environment

    folder, ident, guid, step = unpacked
    args = [str(chost), str(folder), ident, guid, repr(step), str(steps)] + (["dlclose"] if unload else [])
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=folder,
                            env=c_host_environment(folder))
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        return None, out, err
    return exit_status(proc.returncode), out, err


def test_every_fmu_exits_cleanly_from_a_c_host(built, chost, tmp_path):
    fmus = {n: p for n, p in built.items() if not isinstance(p, str)}
    assert fmus, "no FMU was built"
    failures = []
    for name, path in fmus.items():
        unpacked = unpack(Path(path), tmp_path / name)
        for k in range(RUNS_PER_FMU):
            status, out, err = run_c_host(chost, unpacked, STEPS, unload=k % 2 == 1)
            done = f"{STEPS} steps of" in out
            if status != 0 or not done:
                what = "hung at exit (killed)" if status is None else f"exit {status}"
                failures.append(f"{name} run {k + 1} ({'unloaded' if k % 2 else 'loaded'} at exit): {what}, "
                                f"work done: {done}: {err.strip()[-300:]}")
    assert not failures, f"{len(failures)} of {len(fmus) * RUNS_PER_FMU} runs failed:\n" + "\n".join(failures)
