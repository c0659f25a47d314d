"""Fresh-process runs of one FMU in third-party hosts, for counting aborts at exit (``test_teardown.py`` runs a few,
``bench/teardown.py`` as many as asked). One run is one new process that does the work and exits:

- ``chost``: the minimal C host ``chost.c`` (dlopen, the FMI 2.0 CS calling sequence, fmi2FreeInstance, exit) with
  no environment for ehsm's FMU binary, only the one ``ehsm host-env`` prints for pythonfmu's stock binary;
  ``unload`` makes it dlclose the library before exit.
- ``container``: the same C host running a container FMU of fmu-manipulation-toolbox that embeds the FMU (the
  container's C code loads, steps and frees it), so the whole chain is C, again with only ``ehsm host-env``.
- ``libcosim``: a Python process (the host then provides the interpreter: ``ehsm host-env`` is for C hosts only, so
  no variable is added and ``PYTHONPATH`` is removed) running the FMU in libcosim through libcosimpy;
  ``unload`` destroys the execution (libcosim frees the instance and unloads the library) before the process exits,
  else the execution is still alive at interpreter exit.

Each run returns an :class:`Outcome`; :func:`verdict` names it: clean, abort (SIGABRT), hang (killed after the
timeout) or other.

    python teardown_hosts.py libcosim FMU STEP_SECONDS N_STEPS [unload]   (the libcosim child process)
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
CHOST_SOURCE = HERE / "chost.c"
HOSTS = ("chost", "container", "libcosim")


@dataclass(frozen=True)
class Unpacked:
    """An extracted FMU as the C host needs it."""
    folder: Path
    identifier: str
    guid: str
    step: float


@dataclass(frozen=True)
class Outcome:
    """One fresh-process run: exit status as a shell reports it (128 + N for signal N; None: killed after the
    timeout), whether the host reported the work done, wall seconds, the end of stderr."""
    status: int | None
    done: bool
    seconds: float
    tail: str


def verdict(outcome: Outcome) -> str:
    if outcome.status == 0 and outcome.done:
        return "clean"
    if outcome.status is None:
        return "hang"
    if outcome.status == 128 + signal.SIGABRT:
        return "abort"
    return "other"


def build_chost(folder: Path) -> Path:
    """Compile ``chost.c`` into ``folder`` (warnings are errors)."""
    exe = folder / "chost"
    proc = subprocess.run(["gcc", "-O1", "-Wall", "-Wextra", "-Werror", "-o", str(exe), str(CHOST_SOURCE), "-ldl"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"gcc failed on {CHOST_SOURCE}:\n{proc.stderr}")
    return exe


def unpack(fmu: Path, folder: Path) -> Unpacked:
    """Extract ``fmu`` into ``folder``."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    return Unpacked(folder, md.coSimulation.modelIdentifier, md.guid, float(md.defaultExperiment.stepSize))


def build_container(fmu: Path, folder: Path) -> Unpacked:
    """A container FMU (fmu-manipulation-toolbox's ``fmucontainer``, at the FMU's default step, its inputs and
    outputs exposed) embedding ``fmu`` alone, extracted into ``folder / "unpacked"``."""
    from fmpy import read_model_description

    folder.mkdir(parents=True, exist_ok=True)
    (folder / fmu.name).write_bytes(fmu.read_bytes())
    step = float(read_model_description(str(fmu)).defaultExperiment.stepSize)
    name = f"c_{fmu.stem}"
    (folder / f"{name}.csv").write_text(f"rule;from_fmu;from_port;to_fmu;to_port\nFMU;{fmu.name};;;\n")
    tool = Path(sys.executable).with_name("fmucontainer")
    proc = subprocess.run([str(tool), "-container", f"{name}.csv:{step!r}", "-fmu-directory", str(folder)],
                          capture_output=True, text=True, cwd=folder)
    if not (folder / f"{name}.fmu").exists():
        raise RuntimeError(f"fmucontainer did not build {name}.fmu:\n{proc.stdout}\n{proc.stderr}")
    return unpack(folder / f"{name}.fmu", folder / "unpacked")


def _communicate(args: list[str], env: dict[str, str], cwd: Path, timeout: float, done_mark: str) -> Outcome:
    from ehsm_build.host_env import exit_status

    tic = time.perf_counter()
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd, env=env)
    try:
        out, err = proc.communicate(timeout=timeout)
        status = exit_status(proc.returncode)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        status = None
    return Outcome(status, done_mark in out, time.perf_counter() - tic, err.strip()[-300:])


def c_host_environment(folder: Path) -> dict[str, str]:
    """What a C host gets: no environment at all (``env -i PATH=/usr/bin:/bin``) for an FMU with ehsm's binary
    (it carries ``resources/ehsm_fmu_site.json``), the ``ehsm host-env`` environment for any other (pythonfmu's
    stock binary, a container)."""
    from ehsm_build.host_env import host_environment

    if (Path(folder) / "resources" / "ehsm_fmu_site.json").is_file():
        return {"PATH": "/usr/bin:/bin"}
    return {**os.environ, **host_environment()}


def run_c_host(chost: Path, unpacked: Unpacked, steps: int, unload: bool, timeout: float = 120.0) -> Outcome:
    """One run of ``chost`` on an extracted FMU (ours or a container) in :func:`c_host_environment`."""
    args = [str(chost), str(unpacked.folder), unpacked.identifier, unpacked.guid, repr(unpacked.step), str(steps)]
    return _communicate(args + (["dlclose"] if unload else []), c_host_environment(unpacked.folder),
                        unpacked.folder, timeout, f"{steps} steps of")


def run_libcosim(fmu: Path, step: float, steps: int, unload: bool, cwd: Path, timeout: float = 120.0) -> Outcome:
    """One run of ``fmu`` in libcosim, in a fresh Python process without ``PYTHONPATH``."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_PRELOAD", "PYTHONHOME")}
    args = [sys.executable, str(Path(__file__).resolve()), "libcosim", str(fmu), repr(step), str(steps)]
    return _communicate(args + (["unload"] if unload else []), env, cwd, timeout, f"{steps} steps of")


def _libcosim_child(fmu: str, step: float, steps: int, unload: bool) -> None:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    step_ns = int(round(step * 1e9))
    execution = CosimExecution.from_step_size(step_size=step_ns)
    execution.add_local_slave(CosimLocalSlave(fmu_path=fmu, instance_name=Path(fmu).stem))
    if not execution.simulate_until(target_time=steps * step_ns):
        print("libcosim: simulate_until failed", file=sys.stderr)
        sys.exit(1)
    print(f"libcosim: {steps} steps of {step:g} s done", flush=True)
    if unload:
        del execution


if __name__ == "__main__":
    if len(sys.argv) < 5 or sys.argv[1] != "libcosim":
        sys.exit(__doc__.rsplit("\n\n", 1)[-1])
    _libcosim_child(sys.argv[2], float(sys.argv[3]), int(sys.argv[4]), sys.argv[5:] == ["unload"])
