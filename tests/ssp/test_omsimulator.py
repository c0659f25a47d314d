"""The shipped scenarios, exported as they are, in OMSimulator built from its sources (its command-line tool,
``OMSimulator package.ssp``), against the master running the same package.

OMSimulator is found through the environment variable ``OMSIMULATOR`` (the executable) or on ``PATH``; without it
the test is skipped (docs/ssp.md). Measured with OMSimulator v3.0.0.post111-gb3cd458 (the last OMSimulator commit
whose 3rdParty submodule pin, 1168b8e, matches the available OMSimulator-3rdParty snapshot):

- OMSimulator's SSP importer gives a system a type only from its own vendor annotation (``org.openmodelica``,
  ``oms:SimulationInformation``); a standard SSP 1.0 package without it fails to import ("[NewSystem] internal
  error", "Unable to add System"). :func:`_with_oms_annotation` adds that annotation (a fixed-step weakly coupled
  system, ``oms:FixedStepMaster`` at the scenario's step), changing nothing else in the package.
- Its fixed-step master is Jacobi for the bonds (every FMU steps from the same communication point), but its input
  update after a step transfers the connections in dependency order and reads an output with direct feedthrough
  after its inputs are set: the controller's command at t is computed from the angle and set point of t and reaches
  the valve at t, one step earlier than under the master's Jacobi ("one step late under Jacobi",
  docs/performance.md). Its time is a running sum of steps (``t += H``, the step passed is the difference of two
  such sums) and a run whose sum ends short of the stop time closes with a sliver (6.1e-15 s for fig13_open_loop).
- The master made to follow that call sequence (:class:`OmsScheduleExecution`, its inputs held as OMSimulator
  holds them) reproduces OMSimulator's run to the last bit on both packages (0), at every communication point
  before the sliver: :data:`SCHEDULE_AGREEMENT` = 1e-12 leaves room for nothing but rounding.
- Against the master's own Jacobi (``ehsm run`` of the package, inputs held): fig13_open_loop (no controller)
  agrees to 9.0e-9 of a peak (valve.x; the running-sum time stamps: with a binary step, 2**-17 s, the two runs are
  identical), held to the other hosts' 1e-6 (test_ssp_shipped_hosts.py). default (at its step, 1e-4 s) differs by
  up to 0.131 of a peak (valve2.x at 51 ms; 4.95e-2 motor2.omega, 1.48e-2 motor2.theta), the controllers'
  one-step lead right after the set-point step: a spool rising to its peak in about a millisecond moves about a
  tenth of its peak in one 100 us step. :data:`JACOBI_AGREEMENT` for default is 0.3, a little above twice the
  measured figure; the schedule test above is the tight one.
- The sliver moves the hydraulic exchange one more round: OMSimulator's last row (after it) differs from the
  master's final values by 5.5e-5 of a peak in fig13_open_loop's line pressures (angle and speed 2e-12); the
  comparisons use OMSimulator's first row at each communication point and check the last row separately.

The results are read from OMSimulator's MAT file (full double precision; its CSV has 12 significant digits).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ehsm.execution.loop import Execution
from ssp_schedules import _ToolJacobi, run_recorded
from test_ssp_shipped_hosts import CASES, HELD_INPUTS, ROOT, _export, _worst

SCHEDULE_AGREEMENT = 1e-12
"""OMSimulator against the master following OMSimulator's call sequence (measured: 0 on both)."""
JACOBI_AGREEMENT = {"fig13_open_loop": 1e-6, "default": 0.3}
"""OMSimulator against the master's Jacobi (measured: 9.0e-9 and 0.131; see the module doc)."""
RUNS = {name: (name, None) for name in CASES} | {
    "fig13_loaded": ("fig13_open_loop", {"components.motor.parameters.T_load": 1.0})}
"""The packages run in OMSimulator: both shipped scenarios, and fig13 with a parameter changed in its package."""
FINAL_ROW_AGREEMENT = 1e-3
"""OMSimulator's last row (after its closing sliver, if any) against the master's final values (measured 5.5e-5)."""


def _omsimulator() -> Path | None:
    exe = os.environ.get("OMSIMULATOR") or shutil.which("OMSimulator")
    return Path(exe) if exe and Path(exe).is_file() else None


pytestmark = pytest.mark.skipif(_omsimulator() is None,
                                reason="OMSimulator not found: build it from its sources, docs/ssp.md")


def _with_oms_annotation(package: Path, out: Path, step: float) -> Path:
    """A copy of ``package`` whose root system carries OMSimulator's vendor annotation (a fixed-step weakly coupled
    system at ``step``), without which OMSimulator's importer cannot type the system; nothing else changes."""
    ann = ('    <ssd:Annotations>\n      <ssc:Annotation type="org.openmodelica">\n        <oms:Annotations>\n'
           '          <oms:SimulationInformation>\n'
           f'            <oms:FixedStepMaster description="oms-ma" stepSize="{step!r}" relativeTolerance="1e-4"/>\n'
           '          </oms:SimulationInformation>\n        </oms:Annotations>\n      </ssc:Annotation>\n'
           '    </ssd:Annotations>\n')
    with zipfile.ZipFile(package) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                text = data.decode()
                assert text.count("</ssd:System>") == 1 and "org.openmodelica" not in text
                text = text.replace("<ssd:SystemStructureDescription ", '<ssd:SystemStructureDescription xmlns:oms='
                                    '"https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/'
                                    'oms.xsd" ', 1)
                data = text.replace("  </ssd:System>", ann + "  </ssd:System>", 1).encode()
            zout.writestr(item, data)
    return out


def _read_mat(path: Path) -> dict[str, np.ndarray]:
    """OMSimulator's MAT v4 result (the dsres layout, names stored transposed): trajectories by name."""
    import scipy.io

    m = scipy.io.loadmat(str(path))
    width = max(len(s) for s in m["name"])
    chars = np.array([list(s.ljust(width)) for s in m["name"]])
    names = ["".join(chars[:, j]).rstrip() for j in range(chars.shape[1])]
    n = m["data_2"].shape[1]
    cols = {}
    for j, name in enumerate(names):
        table, idx = int(m["dataInfo"][0, j]), int(m["dataInfo"][1, j])
        row = (m["data_1"] if table == 1 else m["data_2"])[abs(idx) - 1] * np.sign(idx)
        cols[name] = np.full(n, row[0]) if table == 1 else row
    return cols


class _OmsJacobi(_ToolJacobi):
    """OMSimulator's fixed-step master (SystemWC::doStep, updateInputs): before each step the inputs are set and a
    feedthrough output is read again after its inputs were set (one round covers signal -> controller -> valve),
    then every FMU steps from the same point and the outputs are read."""

    input_rounds = 1


class OmsScheduleExecution(Execution):
    """The master following OMSimulator's call sequence: :class:`_OmsJacobi` with OMSimulator's running-sum time
    (``t += H``, the step passed is the difference of two such times); the master's own initialisation."""

    def __init__(self, system, observers=()):
        h = system.experiment.step
        times = [system.experiment.start]

        def stamps(tick):
            while len(times) <= tick + 1:
                times.append(times[-1] + h)
            return times[tick], times[tick + 1] - times[tick]

        super().__init__(system, observers, algorithm=_OmsJacobi(stamps))


@pytest.fixture(scope="module")
def oms_runs(ssp_fmus, tmp_path_factory):
    """Both shipped scenarios exported and run in OMSimulator at once, each in a process of its own."""
    exe = _omsimulator()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    runs = {}
    for name, (scenario, overrides) in RUNS.items():
        out = tmp_path_factory.mktemp(f"oms-{name}")
        package = _export(scenario, ssp_fmus, out, overrides)
        experiment = tomllib.loads((ROOT / "scenarios" / f"{scenario}.toml").read_text())["experiment"]
        stop, step = experiment["stop"], experiment["step"]
        oms_package = _with_oms_annotation(package, out / f"{name}_oms.ssp", step)
        proc = subprocess.Popen([str(exe), str(oms_package), f"--stopTime={stop!r}", "--resultFile=result.mat",
                                 "--suppressPath=true"], cwd=out, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        runs[name] = (package, out, stop, step, proc)
    results = {}
    try:
        for name, (package, out, stop, step, proc) in runs.items():
            log, _ = proc.communicate(timeout=1800)
            result = out / "result.mat"
            assert proc.returncode == 0 and result.is_file(), f"OMSimulator failed on {name} (exit " \
                                                              f"{proc.returncode}):\n{log[-3000:]}"
            results[name] = (package, stop, step, _read_mat(result), log)
    finally:
        for *_, proc in runs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    return results


def _oms_values(cols: dict[str, np.ndarray], variables, n: int, step: float):
    """OMSimulator's values at the communication points t_1 .. t_n (its first row at each: after the step to it,
    before a closing sliver), and its very last row."""
    t = cols["time"]
    first = {}
    for k, tk in enumerate(t):
        first.setdefault(round(tk / step), k)
    assert sorted(first) == list(range(n + 1)), "OMSimulator did not write every communication point"
    rows = [first[k] for k in range(1, n + 1)]

    def col(v):
        found = [c for c in cols if c.endswith("." + v)]
        assert len(found) == 1, f"{v}: {found}"
        return cols[found[0]]

    return (np.column_stack([col(v)[rows] for v in variables]),
            np.array([col(v)[-1] for v in variables]))


@pytest.mark.parametrize("name", list(CASES))
def test_omsimulator_runs_the_exported_shipped_scenario(name, oms_runs, tmp_path):
    from ehsm.ssp.read import load_ssp

    package, stop, step, cols, log = oms_runs[name]
    variables = CASES[name]
    n = round(stop / step)
    oms, last = _oms_values(cols, variables, n, step)
    assert np.abs(oms[:, 0]).max() > 0.5, "the motor did not move: the signals did not reach it"

    replica = run_recorded(load_ssp(package, tmp_path / "replica", HELD_INPUTS), OmsScheduleExecution, variables)
    assert replica.shape == oms.shape
    worst, var = _worst(oms, replica, variables)
    assert worst < SCHEDULE_AGREEMENT, \
        f"{var} differs by {worst:.2g} of its peak from the master under OMSimulator's call sequence"

    master = run_recorded(load_ssp(package, tmp_path / "master", HELD_INPUTS), Execution, variables)
    assert master.shape == oms.shape
    worst, var = _worst(oms, master, variables)
    assert worst < JACOBI_AGREEMENT[name], f"{var} differs by {worst:.2g} of its peak from ehsm run of the package"

    final = np.abs(last - master[-1]) / np.abs(master).max(axis=0)
    k = int(np.argmax(final))
    assert final[k] < FINAL_ROW_AGREEMENT, f"OMSimulator's last row: {variables[k]} off by {final[k]:.2g} of its peak"


def test_a_parameter_changed_in_the_package_changes_omsimulators_run_as_the_masters(oms_runs, tmp_path):
    """fig13_open_loop with a load torque set in its package: OMSimulator follows the changed package as the master
    does (within fig13's agreement), and the change is far above it."""
    from ehsm.ssp.read import load_ssp

    variables = CASES["fig13_open_loop"]
    (package, stop, step, cols, _), plain = oms_runs["fig13_loaded"], oms_runs["fig13_open_loop"]
    n = round(stop / step)
    oms, _ = _oms_values(cols, variables, n, step)
    oms_plain, _ = _oms_values(plain[3], variables, n, step)
    master = run_recorded(load_ssp(package, tmp_path / "master"), Execution, variables)
    assert _worst(oms, master, variables)[0] < JACOBI_AGREEMENT["fig13_open_loop"]
    assert _worst(oms, oms_plain, variables)[0] > 1e-3

