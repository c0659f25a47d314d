"""The master on the FMI 3.0 build: the closed loop of scenarios/default.toml (both axes, PID and PD-PI) run by
``ehsm run --fmu-dir`` on the FMI 3.0 and on the FMI 2.0 build, each in its own process, gives the same results;
FMU state save/restore and a bad input through the master's FMI 3.0 slave (tests/fmi3/fmi3_runs.py, a child)."""
from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
STOP = 0.02
SET_POINT_STEP = 0.002
OVERRIDES = [f"experiment.stop={STOP}", 'recording.formats=["csv"]',
             "inputs=[" + ", ".join(f'{{to = "{c}.theta_ref", signal = "step", time = {SET_POINT_STEP}, after = 1.0}}'
                                    for c in ("pid", "pdpi")) + "]"]


def _env() -> dict:
    return {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}


def _read_csv(path: Path) -> dict[str, list[float]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return {name: [float(r[k]) for r in rows[1:]] for k, name in enumerate(rows[0])}


@pytest.fixture(scope="module")
def closed_loop(fmi_builds, tmp_path_factory):
    """{2: (results, manifest), 3: (results, manifest)}: the two runs, started together (one process each)."""
    procs = {}
    for fmi in (2, 3):
        out = tmp_path_factory.mktemp(f"loop_fmi{fmi}")
        cmd = [sys.executable, "-m", "ehsm.commands.cli", "run", str(ROOT / "scenarios" / "default.toml"),
               "--fmu-dir", str(fmi_builds[fmi]), "--out", str(out)] + [a for o in OVERRIDES for a in ("--set", o)]
        procs[fmi] = (out, subprocess.Popen(cmd, cwd=out, env=_env(), stdout=subprocess.PIPE,
                                            stderr=subprocess.PIPE, text=True))
    runs = {}
    for fmi, (out, proc) in procs.items():
        stdout, stderr = proc.communicate(timeout=600)
        assert proc.returncode == 0, f"FMI {fmi} run failed (exit {proc.returncode}):\n{stdout}\n{stderr[-3000:]}"
        runs[fmi] = (_read_csv(out / "results.csv"), json.loads((out / "manifest.json").read_text()))
    return runs


def test_each_run_used_its_own_build(closed_loop, fmi_builds):
    for fmi in (2, 3):
        components = closed_loop[fmi][1]["components"]
        assert set(components) == {"hps1", "valve1", "motor1", "pid", "hps2", "valve2", "motor2", "pdpi"}
        for c in components.values():
            assert Path(c["source"]).parent == fmi_builds[fmi] and c["fmi_version"] == f"{fmi}.0"
            assert ("PythonFMU3" in c["generation_tool"]) == (fmi == 3), c["generation_tool"]


def test_fmi3_results_match_the_fmi2_build(closed_loop):
    """Same physics, same algorithm, same exchanged doubles: agreement to 1e-12 of each signal's range (the runs
    here agree bit for bit), on a run where both loops act (the shafts turn towards the set point)."""
    a, b = closed_loop[2][0], closed_loop[3][0]
    assert list(a) == list(b) and len(a["time"]) == len(b["time"]) > 10
    for name in a:
        scale = max(map(abs, a[name])) or 1.0
        worst = max(abs(x - y) for x, y in zip(a[name], b[name]))
        assert worst <= 1e-12 * scale, f"{name}: max difference {worst:g} (scale {scale:g})"
    for motor in ("motor1", "motor2"):
        assert b[f"{motor}.theta"][-1] > 0.0 and b[f"{motor}.omega"][-1] > 0.0, motor


@pytest.fixture(scope="module")
def slave_checks(fmi_builds, tmp_path_factory):
    out = tmp_path_factory.mktemp("fmi3_slave")
    proc = subprocess.run([sys.executable, str(HERE / "fmi3_runs.py"), "state", str(fmi_builds[3]), str(out)],
                          cwd=out, env=_env(), capture_output=True, text=True, timeout=600)
    result = out / "result.json"
    # the child writes the file atomically once all its work is done: a complete file is its result whatever the
    # interpreter's teardown does afterwards
    assert result.is_file(), f"the child failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}"
    return json.loads(result.read_text())


@pytest.mark.parametrize("name", ["PID", "EHSV"])
def test_state_save_and_restore_repeats_the_run(slave_checks, name):
    r = slave_checks[name]
    assert r["class"] == "Fmu3Slave" and r["moved"]
    assert r["same_after_restore"] and r["same_after_deserialize"]
    assert r["restored_time"] == r["saved_time"] and r["serialized_bytes"] > 0
    assert r["fmu_time"] == r["saved_time"]  # the FMU's independent variable comes back with its state


def test_bad_input_is_logged_and_refused_with_discard(slave_checks):
    bad = slave_checks["bad_input"]
    assert "theta" in bad["log_after_set"][0] and "[ERROR]" in bad["log_after_set"][0]
    assert (bad["step"], bad["status"], bad["function"]) == ("refused", "Discard", "fmi3DoStep")
    assert any("refused" in line and "theta = nan" in line for line in bad["log"]), bad["log"]
    assert bad["recovered_time"] > 0.0  # a valid value clears the refusal


def test_wrong_type_or_unknown_reference_is_logged_not_fatal(slave_checks):
    bad = slave_checks["bad_input"]
    assert bad["wrong_type_status"] == 0 and "Float64 variables only" in bad["wrong_type_log"][0]
    assert bad["unknown_vr_status"] == 0 and "no Float64 variable with value reference 10000" in \
        bad["unknown_vr_log"][0]
