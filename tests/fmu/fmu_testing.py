"""Helpers of the FMU tests: fmpy instances with one shared logger, and the physics counterpart of every FMU.

fmpy's native logger proxy is process-wide: every instance in the process uses the one callbacks structure of
``ehsm.slaves.slave.LOGBOOK`` (fmi-notes), which keeps the messages per instance name.
"""
from __future__ import annotations

import collections
import math
import shutil
import subprocess
import sys
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from ehsm_fmi.catalog import catalogue, subsystem_class

FMU_SUBSYSTEMS = catalogue()
"""Every FMU of the catalogue (fmu_src/), by name."""

# Simple boundary conditions per FMU: constant inputs and one parameter override (applied at initialisation).
BOUNDARY = {
    "HPS": dict(inputs={"P_q": -1e-4, "P_p": 95e5}, params={"p_cr": 80e5}),  # relief open: its lag moves
    "HPS2": dict(inputs={"P1_q": -6e-5, "P1_p": 95e5, "P2_q": -4e-5, "P2_p": 94e5}, params={"p_cr": 80e5}),
    "HPS4": dict(inputs={f"P{k}_{v}": x for k in range(1, 5) for v, x in (("q", -2.5e-5), ("p", 95e5))},
                 params={"p_cr": 80e5}),
    "Throttle": dict(inputs={"A_th": 1e-6, "A_c": 90e5, "A_Zc": 1.5e9, "B_c": 0.0, "B_Zc": 0.0},
                     params={}),
    "EHSV": dict(inputs={"i": 5e-3, "P_c": 200e5, "T_c": 0.0, "A_c": 80e5, "B_c": 60e5}, params={}),
    "BentAxisMotor": dict(inputs={"A_q": 1e-4, "A_p": 100e5, "B_q": -1e-4, "B_p": 5e5, "T_load": 1.0},
                          params={}),
    "PID": dict(inputs={"theta_ref": 1.0, "theta": 0.2}, params={"Kp": 10.0}),
    "PDPI": dict(inputs={"theta_ref": 1.0, "theta": 0.2}, params={"K_dc": 0.01}),
    "SignalSource": dict(inputs={}, params={"kind": 3.0, "amplitude": 2.0, "frequency": 900.0, "phase": 0.3}),
}

def callbacks():
    """The process-wide callbacks structure of the master's slave layer (one for every instance in the process)."""
    from ehsm.slaves.slave import LOGBOOK

    return LOGBOOK.callbacks_structure()


def messages(instance: str) -> list[str]:
    """Messages the FMU logged for one instance, as ``[STATUS] category: text``."""
    from ehsm.slaves.slave import LOGBOOK

    return LOGBOOK.take(instance)


def fmi_status(exc: FMICallException) -> int:
    """The FMI status of a failed fmpy call (fmpy puts the label in the message)."""
    text = str(exc)
    for code, label in enumerate(("ok", "warning", "discard", "error", "fatal")):
        if f"({label})" in text:
            return code
    raise AssertionError(f"no status in {text!r}")


_COUNTER = [0]


@dataclass
class Instance:
    """One FMU instance driven through fmpy's FMU2Slave."""

    path: Path
    name: str = ""
    md: object = None
    fmu: FMU2Slave = None
    unzip: str = ""
    vr: dict = field(default_factory=dict)

    def __post_init__(self):
        _COUNTER[0] += 1
        self.name = self.name or f"{Path(self.path).stem}_{_COUNTER[0]}"
        self.md = read_model_description(str(self.path))
        self.unzip = extract(str(self.path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        self.fmu.instantiate(callbacks=callbacks(), loggingOn=True)
        self.h = float(self.md.defaultExperiment.stepSize)
        self.t = 0.0

    @property
    def outputs(self) -> list[str]:
        return [v.name for v in self.md.modelVariables if v.causality == "output"]

    def set(self, values: dict) -> None:
        if values:
            self.fmu.setReal([self.vr[k] for k in values], [float(v) for v in values.values()])

    def get(self, names) -> list[float]:
        return self.fmu.getReal([self.vr[k] for k in names])

    def init(self, params=None, inputs=None) -> None:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(params or {})
        self.set(inputs or {})
        self.fmu.exitInitializationMode()

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.fmu.doStep(self.t, self.h)
            self.t += self.h

    def close(self) -> None:
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
            shutil.rmtree(self.unzip, ignore_errors=True)


def physics_run(name: str, n: int, h: float, params: dict, inputs: dict):
    """The physics package stepped directly the way the FMU does: outputs at t = 0 and after each step."""
    cls = subsystem_class(name)
    model = cls(**params)
    model.u[:] = [inputs.get(v.name, v.start) for v in cls.inputs]
    model.x[:] = model.initial_state()
    model.update_outputs()
    rows = [model.y.tolist()]
    t = 0.0
    for _ in range(n):
        model.step(t, h)
        t += h
        rows.append(model.y.tolist())
    return rows


def finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


CLEAN_ENVIRONMENT = {"PATH": "/usr/bin:/bin"}
"""What ``env -i PATH=/usr/bin:/bin`` leaves a host: no LD_PRELOAD, PYTHONPATH, PYTHONHOME, HOME or anything else."""


def has_ehsm_binary(unpacked: Path) -> bool:
    """True for an FMU built with ehsm's binary (``ehsm_build.wrapper``: it carries the site record)."""
    return (Path(unpacked) / "resources" / "ehsm_fmu_site.json").is_file()


def unpack(fmu: Path, folder: Path):
    """Extract ``fmu`` into ``folder``: (folder, model identifier, GUID, default step, name -> value reference)."""
    md = read_model_description(str(fmu))
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return folder, md.coSimulation.modelIdentifier, md.guid, float(md.defaultExperiment.stepSize), vr


def run_chost(chost: Path, unpacked, steps: int, values: dict, outputs: list[str], env: dict | None = None,
              after: dict | None = None):
    """Run the C host (or, ``chost`` a list, that command: ``[python, pyhost.py]``) on an unpacked FMU: set
    ``values`` before initialisation (and ``after`` after it, chost only), print ``outputs`` after it and after
    every step; no environment unless ``env``. The completed process."""
    folder, ident, guid, h, vr = unpacked
    args = [*map(str, chost if isinstance(chost, list) else [chost]), str(folder), ident, guid, repr(h), str(steps)]
    args += [f"set:{vr[k]}={v!r}" for k, v in values.items()]
    args += [f"after:{vr[k]}={v!r}" for k, v in (after or {}).items()]
    args += [f"get:{','.join(str(vr[k]) for k in outputs)}"] if outputs else []
    return subprocess.run(args, capture_output=True, text=True, timeout=120, cwd=folder,
                          env=dict(CLEAN_ENVIRONMENT) if env is None else env)


def printed_rows(stdout: str) -> list[list[float]]:
    """The ``t v1 v2 ...`` lines a host run printed (chost.c, pyhost.py), as floats."""
    return [[float(x) for x in line.split()] for line in stdout.splitlines()
            if not line.startswith(("chost", "pyhost"))]


def master_run(fmu: Path, values: dict, outputs: list[str], steps: int, h: float,
               name: str = "slave") -> list[list[float]]:
    """The same calls through the master's slave (ehsm.slaves.slave.FmuSlave): values set before initialisation."""
    from ehsm.slaves.slave import FmuSlave

    slave = FmuSlave(name, fmu)
    slave.instantiate()
    try:
        slave.setup_experiment(0.0, None, None)
        slave.set_values(values)
        slave.enter_initialization()
        slave.exit_initialization()
        rows = [[0.0] + list(slave.get_values(outputs).values())]
        for k in range(steps):
            slave.do_step(k * h, h)
            rows.append([(k + 1) * h] + list(slave.get_values(outputs).values()))
        slave.terminate()
    finally:
        slave.free()
    return rows


PYTHON_CALLS = ("do_step", "_set_floats", "_get_floats")


class PythonCalls:
    """Counts the FMU model's Python calls per instance (``self`` of the method) while active: in an in-process
    host the FMU's Python methods run on the host's thread, so its profiler sees them (tests of the compiled call
    path, which must not enter Python)."""

    def __init__(self):
        self.counts: dict[int, collections.Counter] = collections.defaultdict(collections.Counter)

    def _profile(self, frame, event, arg):
        if event == "call" and frame.f_code.co_name in PYTHON_CALLS:
            self.counts[id(frame.f_locals.get("self"))][frame.f_code.co_name] += 1

    def __enter__(self):
        self.counts.clear()
        sys.setprofile(self._profile)
        return self

    def __exit__(self, *exc):
        sys.setprofile(None)
        return False

    def totals(self) -> list[collections.Counter]:
        return sorted(self.counts.values(), key=lambda c: sum(c.values()))
