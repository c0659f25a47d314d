"""Third parties run the exported package: fmpy's ``simulate_ssp``, libcosim's SSP loader (libcosimpy) and Ecos
(ecospy in process, and its ``ecos`` command, a C++ host, through ``ehsm host-env``), each in a process of its own
(ssp_third_party.py), against the master running the same package.

The tools differ from the master's own schedule only in the initialisation and the time stamps (ssp_schedules.py,
read from their sources); with the master following the same call sequence the runs agree bit for bit, so the
stated tolerance is zero: any difference means a tool read a component, a connection or a parameter value of the
package differently. With its own (consistent) initialisation the master's start-up differs from every tool by far
more than any numerical effect (docs/ssp.md gives the figures); that is the initialisation, not the package.

Ecos reads every variable again after setting the inputs just transferred (``simulation.cpp``, end of a step), so
what it shows as ``pid.i``, an output that depends directly on the angle input, is the controller's answer to the
next angle; the value the valve received, Ecos's ``valve1.i``, is what the master records as ``pid.i`` after the
step, and that is compared. The ``ecos`` command prints six decimals (``std::to_string``, ``property.cpp``): its
results are compared within half a unit of the sixth decimal.
"""
from __future__ import annotations

import csv
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ssp_schedules import EcosScheduleExecution, FmpyScheduleExecution, LibcosimScheduleExecution, run_recorded

HERE = Path(__file__).resolve().parent
VARIABLES = ["motor1.theta", "motor1.omega", "motor1.p_A", "motor1.p_B", "hps.p", "pid.i", "valve1.x"]
STEP, STOP = 1e-5, 0.02
READ_AS = {"ecos": {"pid.i": "valve1.i"}}
"""What a tool is asked for in place of a variable of VARIABLES (Ecos: the module docstring)."""


class ThirdPartyRun:
    """The package run in ``tool`` in a child process, started at once (the runs of both tools and the master's
    overlap); :meth:`values` waits for it. The result file is written last and atomically: complete file,
    complete run (the exit status of a process running pythonfmu FMUs is not trusted once the file is there)."""

    def __init__(self, tool: str, package: Path, out: Path, step: float = STEP, stop: float = STOP,
                 variables=VARIABLES):
        self.tool, self.result, self.variables = tool, out / f"{tool}.npz", list(variables)
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        self.proc = subprocess.Popen([sys.executable, str(HERE / "ssp_third_party.py"), tool, str(package),
                                      str(self.result), repr(step), repr(stop), *variables], cwd=out, env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def values(self) -> np.ndarray:
        _, err = self.proc.communicate(timeout=600)
        assert self.result.is_file(), f"{self.tool} failed (exit {self.proc.returncode}):\n{err[-3000:]}"
        data = np.load(self.result)
        assert list(data["names"]) == self.variables
        return data["values"]


@pytest.fixture(scope="module")
def third_party(loop_package, tmp_path_factory):
    runs = {tool: ThirdPartyRun(tool, loop_package, tmp_path_factory.mktemp(tool),
                                variables=[READ_AS.get(tool, {}).get(v, v) for v in VARIABLES])
            for tool in ("fmpy", "libcosim", "ecos")}
    yield runs
    for run in runs.values():
        if run.proc.poll() is None:
            run.proc.kill()
            run.proc.wait()


def _check_sensible(values):
    theta, omega, p_a, p_b, p_hps = (values[-1, k] for k in range(5))
    # set point 0.5 rad: after 20 ms the shaft turns towards it, the pressures within the supply range (each
    # tool's start-up leaves its own waves in the lines, so no finer statement holds for all of them)
    assert 0.0 < theta < 0.5 and omega > 0.0
    assert 0.0 <= min(p_a, p_b) and max(p_a, p_b, p_hps) < 250e5


@pytest.mark.parametrize("tool, schedule", [("fmpy", FmpyScheduleExecution), ("libcosim", LibcosimScheduleExecution),
                                            ("ecos", EcosScheduleExecution)])
def test_third_party_run_of_the_package_equals_the_master(tool, schedule, third_party, loop_package, tmp_path):
    from ehsm.ssp.read import load_ssp

    ours = run_recorded(load_ssp(loop_package, tmp_path / "work"), schedule, VARIABLES)
    theirs = third_party[tool].values()
    assert theirs.shape == ours.shape == (round(STOP / STEP), len(VARIABLES))
    _check_sensible(theirs)
    for k, name in enumerate(VARIABLES):
        diff = np.flatnonzero(theirs[:, k] != ours[:, k])
        assert diff.size == 0, (f"{tool}: {name} differs from step {diff[0] + 1} on: {theirs[diff[0], k]!r} "
                                f"against the master's {ours[diff[0], k]!r}")


def test_the_comparison_sees_the_parameter_set(loop_package, tmp_path):
    """The same run with the FMUs' default parameters (the package's parameter set ignored) is far from the
    master's run with it: agreement above means the tools applied the set."""
    from ehsm.ssp.read import load_ssp

    with_set = run_recorded(load_ssp(loop_package, tmp_path / "a"), FmpyScheduleExecution, VARIABLES)
    defaults = load_ssp(loop_package, tmp_path / "b")
    for comp in defaults.components.values():
        comp.parameters = {k: v for k, v in comp.parameters.items() if k == "theta_ref"}
    without = run_recorded(defaults, FmpyScheduleExecution, VARIABLES)
    # the package's K_fb = 0.05 against the default 0.1 (its pump and relief are the defaults): the current and
    # the angle after 20 ms differ by far more than any agreement figure above
    theta, current = VARIABLES.index("motor1.theta"), VARIABLES.index("pid.i")
    assert abs(without[-1, theta] - with_set[-1, theta]) > 0.1 * abs(with_set[-1, theta])
    assert abs(without[:, current]).max() > 1.5 * abs(with_set[:, current]).max()


def _ecos_cli(exe: Path, package: Path, out: Path, stop: float, parameter_set: str | None) -> subprocess.Popen:
    from ehsm_build.host_env import host_environment

    out.mkdir(parents=True, exist_ok=True)
    args = [str(exe), "simulate", "--path", str(package), "--stepSize", repr(STEP), "--stopTime", repr(stop),
            "--logLevel", "warn"] + (["--parameterSet", parameter_set] if parameter_set else [])
    return subprocess.Popen(args, cwd=out, env={**os.environ, **host_environment()}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _ecos_csv(proc: subprocess.Popen, path: Path) -> dict[str, np.ndarray]:
    """Columns of the ``ecos`` command's CSV by ``component.variable`` (rows: after initialisation, then after
    each step)."""
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0 and path.is_file(), f"ecos failed (exit {proc.returncode}):\n{out[-2000:]}{err[-2000:]}"
    with open(path, newline="") as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    names = [h.rsplit("[", 1)[0].replace("::", ".", 1) for h in rows[0]]
    data = np.array(rows[1:], dtype=float)
    return {name: data[:, k] for k, name in enumerate(names)}


def test_the_ecos_command_applies_the_package_parameters_only_when_their_set_is_named(ecos_command, loop_package,
                                                                                        tmp_path):
    """Ecos (``simulation.cpp``, ``init``) applies the parameter sets of the one name given by ``--parameterSet``
    and nothing without it; our export names every set after the package. Named, the C++ host's run equals the
    master's under Ecos's schedule within the CSV's six decimals; unnamed, every parameter keeps the FMU's default."""
    from ehsm.ssp.read import load_ssp

    n = round(STOP / STEP)
    named = _ecos_cli(ecos_command, loop_package, tmp_path / "named", (n + 0.5) * STEP, loop_package.stem)
    unnamed = _ecos_cli(ecos_command, loop_package, tmp_path / "unnamed", 0.5 * STEP, None)
    ours = run_recorded(load_ssp(loop_package, tmp_path / "work"), EcosScheduleExecution, VARIABLES)
    theirs = _ecos_csv(named, tmp_path / "named" / f"{loop_package.stem}.csv")
    assert len(theirs["time"]) == n + 1
    for k, name in enumerate(VARIABLES):
        got, want = theirs[READ_AS["ecos"].get(name, name)][1:], ours[:, k]
        worst = int(np.argmax(np.abs(got - want)))
        assert np.all(np.abs(got - want) <= 5e-7 + 2 * np.spacing(np.abs(want))), \
            f"ecos: {name} at step {worst + 1}: {got[worst]!r} against the master's {want[worst]!r}"

    defaults = _ecos_csv(unnamed, tmp_path / "unnamed" / f"{loop_package.stem}.csv")
    package = {"pid.K_fb": 0.05, "pid.theta_ref": 0.5}
    system = load_ssp(loop_package, tmp_path / "work2")
    for ref, value in package.items():
        comp, var = ref.split(".")
        start = float(system.components[comp].info.variables[var].start)
        assert system.components[comp].parameters[var] == value != start  # the package sets it, off the default
        assert theirs[ref][0] == pytest.approx(value, rel=1e-6, abs=5e-7), f"--parameterSet: {ref}"
        assert defaults[ref][0] == pytest.approx(start, rel=1e-6, abs=5e-7), f"no --parameterSet: {ref}"



def _relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """The largest difference of the recorded variables over the run, each relative to its peak in ``b``."""
    return float((np.abs(a - b).max(axis=0) / np.abs(b).max(axis=0)).max())


def test_docs_ssp_quotes_the_masters_own_start_against_each_tool(third_party, loop_package, tmp_path):
    """docs/ssp.md's "Measured agreement" row for the master's own initialisation and time stamps (``ehsm run``):
    the largest difference of the seven variables relative to each one's peak, each tool's run against one
    master run, as quoted; below the 1e-6 of a peak every host must reach (the start-up is the system's, not the
    master's: docs/fmus.md, "Start-up")."""
    from ehsm.execution.loop import Execution
    from ehsm.ssp.read import load_ssp

    text = " ".join((HERE.parents[1] / "docs" / "ssp.md").read_text().split())
    row = re.search(r"\| the master's own initialisation and time stamps \(`ehsm run`\) \| largest difference "
                    r"(\S+) of the variable's peak \| (\S+) \| (\S+) \|", text)
    assert row, "docs/ssp.md: no row for the master's own initialisation in the agreement table"
    own = run_recorded(load_ssp(loop_package, tmp_path / "own"), Execution, VARIABLES)
    tools = ("fmpy", "libcosim", "ecos")
    rel = {tool: _relative_difference(third_party[tool].values(), own) for tool in tools}
    printed = tuple(f"{rel[t]:.0e}" for t in tools)
    assert printed == row.groups(), f"docs/ssp.md quotes {row.groups()} for {tools}; the runs give {printed}"
    assert rel["libcosim"] < 1e-6 and rel["ecos"] < 1e-6, f"{rel}: above 1e-6 of a peak from the master's own run"
    # fmpy sets 0.0 on every connected input at the first step (ssp_schedules.py): the hydraulic ports do not use
    # their inputs there (tests/system/test_startup.py), but the valve's current is the controller's answer to
    # the constant set point, which fmpy's first step does not pass on
    assert rel["fmpy"] > 1e-5


def _with_master_stamps(execution_class):
    """``execution_class`` (a tool's initialisation and call sequence) with the master's time stamps start + k H."""
    class WithMasterStamps(execution_class):
        def __init__(self, system, observers=()):
            super().__init__(system, observers)
            start, h = system.experiment.start, system.experiment.step
            self.algorithm.stamps = lambda tick: (start + tick * h, h)

    return WithMasterStamps


def test_docs_ssp_quotes_what_the_time_stamps_change(third_party, loop_package, tmp_path):
    """docs/ssp.md's time-stamp row: each tool's initialisation and call sequence with the master's time stamps,
    against the tool's run: the largest difference of the seven variables relative to each one's peak is below
    the bound quoted, and not zero (the time stamps do reach the results)."""
    from ehsm.ssp.read import load_ssp

    text = " ".join((HERE.parents[1] / "docs" / "ssp.md").read_text().split())
    row = re.search(r"\| same initialisation, the master's time stamps `start \+ k H` \| largest difference below "
                    r"(\S+) of the variable's peak \| below (\S+) \| below (\S+) \|", text)
    assert row, "docs/ssp.md: no time-stamp row in the agreement table"
    for tool, schedule, bound in (("fmpy", FmpyScheduleExecution, row[1]),
                                  ("libcosim", LibcosimScheduleExecution, row[2]),
                                  ("ecos", EcosScheduleExecution, row[3])):
        stamped = run_recorded(load_ssp(loop_package, tmp_path / tool), _with_master_stamps(schedule), VARIABLES)
        theirs = third_party[tool].values()
        rel = _relative_difference(stamped, theirs)
        assert 0.0 < rel < float(bound), f"{tool}: the time stamps change the run by {rel:.2g} of a peak " \
                                         f"(docs/ssp.md: below {bound})"


def test_docs_ssp_describes_the_package_compared(loop_scenario):
    """docs/ssp.md's description of the compared package against the scenario it is exported from."""
    import tomllib

    d = tomllib.loads(loop_scenario.read_text())
    hps, exp = d["components"]["hps"]["parameters"], d["experiment"]
    (ref,) = d["inputs"]
    text = " ".join((HERE.parents[1] / "docs" / "ssp.md").read_text().split())
    quoted = (f"constant set point of {ref['value']:g} rad (`K_fb = {d['components']['pid']['parameters']['K_fb']:g}`, "
              f"{hps['D_p'] * 1e6:g} cm3/rev pump, relief at {hps['p_cr'] / 1e5:g} bar), Jacobi, H = T_line = "
              f"{exp['step']:.0e} s, {exp['stop'] * 1e3:g} ms ({round(exp['stop'] / exp['step'])} steps), "
              f"{ {6: 'six', 7: 'seven', 8: 'eight'}[len(VARIABLES)]} variables compared").replace("e-05", "e-5")
    assert exp["algorithm"] == "jacobi" and (exp["step"], exp["stop"]) == (STEP, STOP)
    assert quoted in text, quoted
