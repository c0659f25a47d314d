"""An SSP 1.0 package of FMI 3.0 FMUs (issue 32, item 6): scenarios/default.toml exported with the FMI 3.0 build
(``ehsm build --fmi 3``), its inputs held (what every other tool does), 0.1 s. Which SSP readers here run it
(docs/ssp.md, "FMI 3.0 FMUs in a package"):

- ``ehsm run`` of the package: valid SSP 1.0, every FMU inside FMI 3.0, the results of ``ehsm run`` of the scenario
  on the same FMUs, bit for bit; a checkpoint of that run resumes into it, byte for byte;
- Ecos (ecospy) runs it and agrees with ``ehsm run`` of the package as on FMI 2.0 packages (1e-6 of each variable's
  peak, test_ssp_shipped_hosts.py);
- fmpy's ``simulate_ssp`` and libcosim (libcosimpy) refuse it, each for the reason docs/ssp.md gives;
- OMSimulator (when ``OMSIMULATOR`` names it, as in test_omsimulator.py) runs it, started through ``ehsm host-env``
  so that it loads the FMUs whichever binary they carry, and gives its run of the FMI 2.0 package bit for bit.

Every run of an FMI 3.0 FMU is a child process (the FMUs' binary is not loaded into pytest's own process)."""
from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from test_ssp_interop import ThirdPartyRun
from test_ssp_shipped_hosts import AGREEMENT, CASES, HELD_INPUTS, READ, ROOT, _export, _worst

STOP, STEP = 0.1, 1e-4
"""50 ms of both axes following the set-point step at 0.05 s, at the scenario's step."""
CHECKPOINT_AT = 0.07
"""A checkpoint of ``ehsm run`` of the package while both axes move."""
VARIABLES = CASES["default"]
FMUS = sorted({Path(c["fmu"]).stem for c in tomllib.loads((ROOT / "scenarios" / "default.toml").read_text())
               ["components"].values()} | {"SignalSource"})
"""The default scenario's FMUs and the SignalSource, which carries its set-point steps in the package."""
EXPORT = {**HELD_INPUTS, "experiment.stop": STOP}
"""The package's changes to the scenario, which ``ehsm run`` of the scenario makes with ``--set``."""


def _child(args, cwd: Path) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.Popen(args, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _ehsm(*args: str, cwd: Path) -> subprocess.Popen:
    return _child([sys.executable, "-m", "ehsm.commands.cli", *args], cwd)


def _finish(proc: subprocess.Popen, what: str) -> str:
    out, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, f"{what}: exit {proc.returncode}:\n{out[-2000:]}\n{err[-3000:]}"
    return out + err


def _results(folder: Path) -> dict[str, np.ndarray]:
    with open(folder / "results.csv", newline="") as f:
        rows = list(csv.reader(f))
    return {name: np.array([float(r[k]) for r in rows[1:]]) for k, name in enumerate(rows[0])}


@pytest.fixture(scope="module")
def fmi3_fmus(catalogue_fmus) -> dict[str, Path]:
    return catalogue_fmus(FMUS, fmi=3)


@pytest.fixture(scope="module")
def package(fmi3_fmus, tmp_path_factory) -> Path:
    return _export("default", fmi3_fmus, tmp_path_factory.mktemp("ssp-fmi3"), EXPORT)


@pytest.fixture(scope="module")
def master(package, fmi3_fmus, tmp_path_factory) -> dict[str, dict]:
    """``ehsm run`` of the package and of the scenario on the same FMI 3.0 FMUs, each in a child process: their
    results by column and their output folder ("folder")."""
    root = tmp_path_factory.mktemp("ssp-fmi3-runs")
    folder = fmi3_fmus["PID"].parent
    procs = {"package": _ehsm("run", str(package), "--checkpoint-at", f"{CHECKPOINT_AT}",
                              "--out", str(root / "package"), cwd=root),
             "scenario": _ehsm("run", str(ROOT / "scenarios" / "default.toml"), "--fmu-dir", str(folder),
                               *(a for k, v in EXPORT.items() for a in ("--set", f"{k}={json.dumps(v)}")),
                               "--set", "recording.setpoints=false",   # the package's set point is a component
                               "--out", str(root / "scenario"), cwd=root)}
    for name, proc in procs.items():
        _finish(proc, f"ehsm run of the {name}")
    return {name: _results(root / name) | {"folder": root / name} for name in procs}


def test_the_package_is_valid_ssp_with_fmi3_fmus(package):
    from ehsm.ssp.schema import validate_package

    assert validate_package(package) == []
    with zipfile.ZipFile(package) as z:
        fmus = [n for n in z.namelist() if n.endswith(".fmu")]
        assert sorted(Path(n).stem for n in fmus) == FMUS
        for name in fmus:
            with zipfile.ZipFile(z.open(name)) as fmu:
                assert ET.fromstring(fmu.read("modelDescription.xml")).get("fmiVersion") == "3.0", name


def test_ehsm_runs_the_package_as_the_scenario(master):
    package, scenario = master["package"], master["scenario"]
    assert (package["folder"] / "results.csv").read_bytes() == (scenario["folder"] / "results.csv").read_bytes()
    components = json.loads((package["folder"] / "manifest.json").read_text())["components"]
    assert {c["fmi_version"] for c in components.values()} == {"3.0"} and len(components) == 10
    assert len(package["time"]) == round(STOP / STEP) + 1
    assert package["motor1.theta"][-1] > 0.5 and package["motor2.theta"][-1] > 0.5   # the set point reached both


def test_a_checkpoint_of_the_package_resumes_into_the_uninterrupted_run(master, tmp_path):
    folder = master["package"]["folder"]
    ckpt = folder / "checkpoints" / f"t{CHECKPOINT_AT:.9g}.ckpt"
    _finish(_ehsm("run", "--resume", str(ckpt), "--out", str(tmp_path / "resumed"), cwd=tmp_path), "the resume")
    for f in ("results.csv", "results.mat", "quality.json", "warnings.txt", "fmu_warnings.txt"):
        assert (folder / f).read_bytes() == (tmp_path / "resumed" / f).read_bytes(), f


def test_ecos_runs_the_package_as_ehsm(package, master, tmp_path):
    ecos = ThirdPartyRun("ecos", package, tmp_path, step=STEP, stop=STOP,
                         variables=[READ["ecos"].get(v, v) for v in VARIABLES]).values()
    ehsm = np.column_stack([master["package"][v][1:] for v in VARIABLES])   # row k of Ecos: after step k + 1
    assert ecos.shape == ehsm.shape
    worst, var = _worst(ecos, ehsm, VARIABLES)
    assert worst < AGREEMENT, f"Ecos: {var} differs by {worst:.2g} of its peak from ehsm run of the package"


@pytest.mark.parametrize("tool, reason", [
    # simulate_ssp opens every FMU that is not FMI 1.0 as FMI 2.0, so it looks for the FMI 2.0 binary folder
    ("fmpy", ("FMU2Slave", "Cannot find shared library", "/binaries/linux64/HPS.so")),
    ("libcosim", ("libcosim cannot load", "Unsupported feature: Unsupported FMI version for FMU")),
])
def test_readers_without_fmi3_refuse_the_package(tool, reason, package, tmp_path):
    run = ThirdPartyRun(tool, package, tmp_path, step=STEP, stop=STOP, variables=VARIABLES[:1])
    _, err = run.proc.communicate(timeout=600)
    assert run.proc.returncode != 0 and not run.result.exists()
    assert all(r in err for r in reason), err[-3000:]


def _omsimulator() -> Path | None:
    exe = os.environ.get("OMSIMULATOR")
    return Path(exe) if exe and Path(exe).is_file() else None


@pytest.mark.skipif(_omsimulator() is None, reason="OMSimulator not found: build it from its sources, docs/ssp.md")
def test_omsimulator_runs_the_package_as_the_fmi2_package(package, ssp_fmus, tmp_path):
    from test_omsimulator import _oms_values, _read_mat, _with_oms_annotation

    packages = {3: package, 2: _export("default", ssp_fmus, tmp_path / "fmi2", EXPORT)}
    procs = {}
    for fmi, path in packages.items():
        out = tmp_path / f"oms{fmi}"
        out.mkdir()
        oms = _with_oms_annotation(path, out / "package_oms.ssp", STEP)
        # a C++ host: ehsm host-env gives it libpython, which an FMU whose binary does not link it needs
        procs[fmi] = (out, _ehsm("host-env", "--run", str(_omsimulator()), str(oms), f"--stopTime={STOP!r}",
                                 "--resultFile=result.mat", "--suppressPath=true", cwd=out))
    values = {}
    for fmi, (out, proc) in procs.items():
        log = _finish(proc, f"OMSimulator on the FMI {fmi}.0 package")
        assert (out / "result.mat").is_file() and "error:" not in log, log[-3000:]
        values[fmi], _ = _oms_values(_read_mat(out / "result.mat"), VARIABLES, round(STOP / STEP), STEP)
    assert np.array_equal(values[3], values[2])
    assert np.abs(values[3][:, 0]).max() > 0.5   # the set point reached the motor


def test_docs_quote_this_test():
    """docs/ssp.md's FMI 3.0 section describes these runs and this test's bound."""
    text = (ROOT / "docs" / "ssp.md").read_text()
    section = " ".join(text.split("## FMI 3.0 FMUs in a package", 1)[1].split("\n## ", 1)[0].split())
    assert f"{STOP:g} s at its step of {_short(STEP)} s" in section
    assert f"to {_short(AGREEMENT)} of each variable's peak" in section


def _short(x: float) -> str:
    """A power of ten as the docs write it: 1e-4."""
    return f"{x:.0e}".replace("e-0", "e-")
