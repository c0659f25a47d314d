"""The shipped scenarios, exported as they are, run alike in every host: fmpy's ``simulate_ssp`` (with the package's
parameter set), libcosim (libcosimpy), Ecos (ecospy, with the package's set) and the master running the package
under its own initialisation and time stamps (``ehsm run``) agree to 1e-6 of each variable's peak over the whole
run at the package's step (issue 28: the start-up is the system's, docs/fmus.md "Start-up"; the signals travel as
SignalSource components). The master holds its inputs here as those tools do: the default scenario's linear inputs
are the master's own scheme, which the package carries in its annotation and no other tool has (docs/ssp.md). A
parameter changed in the package changes each tool's run as it changes the master's.

Each tool runs in a process of its own (ssp_third_party.py), all three at once, while the master runs here.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from ssp_schedules import run_recorded
from test_ssp_interop import READ_AS, ThirdPartyRun

ROOT = Path(__file__).resolve().parents[2]
TOOLS = ("fmpy", "libcosim", "ecos")
AGREEMENT = 1e-6
CASES = {
    # angle, speed, line and supply pressures, current, spool position of both axes
    "default": ["motor1.theta", "motor1.omega", "motor1.p_A", "motor1.p_B", "hps1.p", "pid.i", "valve1.x",
                "motor2.theta", "motor2.omega", "motor2.p_A", "motor2.p_B", "hps2.p", "pdpi.i", "valve2.x"],
    # the supply is held (a parameter): angle, speed, line pressures, spool position, the current step's source
    "fig13_open_loop": ["motor.theta", "motor.omega", "motor.p_A", "motor.p_B", "valve.x", "signal_valve_i.y"],
}
READ = {"ecos": {**READ_AS["ecos"], "pdpi.i": "valve2.i"}}
"""Ecos reads a controller's feedthrough output again after setting the next inputs (test_ssp_interop.py): the
value the valve received is compared."""


def _export(name: str, ssp_fmus, out: Path, overrides: dict | None = None) -> Path:
    from ehsm.ssp.export import export_ssp

    path = ROOT / "scenarios" / f"{name}.toml"
    data = tomllib.loads(path.read_text())
    fmus = {f"components.{c}.fmu": str(ssp_fmus[Path(spec["fmu"]).stem]) for c, spec in data["components"].items()}
    return export_ssp(path, out / f"{name}.ssp", {**fmus, **(overrides or {})}).path


HELD_INPUTS = {"experiment.options.inputs": "hold"}
"""What every other tool does with the signal connections: the value of the last communication point over the step."""


def _runs(package: Path, variables, tmp_path: Path, stop: float, step: float) -> dict[str, np.ndarray]:
    from ehsm.execution.loop import Execution
    from ehsm.ssp.read import load_ssp

    tools = {tool: ThirdPartyRun(tool, package, tmp_path, step=step, stop=stop,
                                 variables=[READ.get(tool, {}).get(v, v) for v in variables]) for tool in TOOLS}
    try:
        runs = {"ehsm": run_recorded(load_ssp(package, tmp_path / "master", HELD_INPUTS), Execution, variables)}
        runs.update({tool: run.values() for tool, run in tools.items()})
    finally:
        for run in tools.values():
            if run.proc.poll() is None:
                run.proc.kill()
                run.proc.wait()
    return runs


def _worst(a: np.ndarray, b: np.ndarray, variables) -> tuple[float, str]:
    rel = np.abs(a - b).max(axis=0) / np.abs(b).max(axis=0)
    k = int(np.argmax(rel))
    return float(rel[k]), variables[k]


@pytest.mark.parametrize("name", list(CASES))
def test_every_host_runs_the_exported_shipped_scenario_alike(name, ssp_fmus, tmp_path):
    variables = CASES[name]
    experiment = tomllib.loads((ROOT / "scenarios" / f"{name}.toml").read_text())["experiment"]
    stop, step = experiment["stop"], experiment["step"]
    runs = _runs(_export(name, ssp_fmus, tmp_path), variables, tmp_path, stop, step)
    master = runs.pop("ehsm")
    assert master.shape == (round(stop / step), len(variables))
    assert np.abs(master[:, 0]).max() > 0.5                 # the motors move: the signals reached them
    for tool, values in runs.items():
        assert values.shape == master.shape, tool
        worst, var = _worst(values, master, variables)
        assert worst < AGREEMENT, f"{tool}: {var} differs by {worst:.2g} of its peak from ehsm run of the package"


def test_a_parameter_changed_in_the_package_changes_every_host_alike(ssp_fmus, tmp_path):
    """fig13_open_loop with a load torque on the motor: every tool follows the changed package as the master does,
    and the change is far above the agreement (a tool that ignored the parameter set would fail)."""
    from ehsm.execution.loop import Execution
    from ehsm.ssp.read import load_ssp

    variables = CASES["fig13_open_loop"]
    plain_package = _export("fig13_open_loop", ssp_fmus, tmp_path / "plain")
    plain = run_recorded(load_ssp(plain_package, tmp_path / "plain_run"), Execution, variables)
    changed = _export("fig13_open_loop", ssp_fmus, tmp_path, {"components.motor.parameters.T_load": 1.0})
    runs = _runs(changed, variables, tmp_path, 0.1, 1e-5)
    master = runs.pop("ehsm")
    assert _worst(master, plain, variables)[0] > 1e-3
    for tool, values in runs.items():
        worst, var = _worst(values, master, variables)
        assert worst < AGREEMENT, f"{tool}: {var} differs by {worst:.2g} of its peak with the changed parameter"
