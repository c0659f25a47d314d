"""Every FMU of this project passes ``ehsm validate`` with no error and no warning.

The FMUs are built once per session with ``ehsm build --out <tmp> --no-smoke`` (the validator's dynamic checks
cover more than the build's smoke run). The FMUs are those of the catalogue (fmu_src/); a build that fails, or an FMU
missing from its output, fails the tests: nothing here is skipped.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ehsm_fmi.catalog import fmu_names

ROOT = Path(__file__).resolve().parents[2]
NAMES = fmu_names()


@pytest.fixture(scope="session")
def project_fmus(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("project_fmus")
    proc = subprocess.run([sys.executable, "-m", "ehsm.commands.cli", "build", "--out", str(out), "--no-smoke"],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    if proc.returncode != 0:
        pytest.fail(f"ehsm build failed:\n{proc.stdout}\n{proc.stderr}")
    missing = [n for n in NAMES if not (out / f"{n}.fmu").is_file()]
    assert not missing, f"ehsm build wrote no FMU for {', '.join(missing)}:\n{proc.stdout}"
    return {n: out / f"{n}.fmu" for n in NAMES}


@pytest.mark.parametrize("name", NAMES)
def test_project_fmu_passes_without_error_or_warning(project_fmus, name):
    from ehsm.validate import validate_fmu

    report = validate_fmu(project_fmus[name], steps=30, timeout=60.0)
    bad = [f for f in report.findings if f.severity in ("error", "warning")]
    assert not bad, "\n".join(f"{f.severity} {f.rule} {f.variable} line {f.line} [{f.check}] {f.message}"
                              for f in bad)
