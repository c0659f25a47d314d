"""Every FMU of this project passes ``ehsm validate`` with no error and no warning.

The FMUs are the session's shared build of the catalogue (fmu_src/, tests/shared_fmus.py: what ``ehsm build
--no-smoke`` writes, the validator's dynamic checks cover more than the build's smoke run; the command itself is
tested by tests/fmu/test_units_and_build.py). A build that fails fails the tests: nothing here is skipped.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from ehsm_fmi.catalog import fmu_names

NAMES = fmu_names()


@pytest.fixture(scope="session")
def project_fmus(catalogue_fmus) -> dict[str, Path]:
    return catalogue_fmus(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_project_fmu_passes_without_error_or_warning(project_fmus, name):
    from ehsm.validate import validate_fmu

    report = validate_fmu(project_fmus[name], steps=30, timeout=60.0)
    bad = [f for f in report.findings if f.severity in ("error", "warning")]
    assert not bad, "\n".join(f"{f.severity} {f.rule} {f.variable} line {f.line} [{f.check}] {f.message}"
                              for f in bad)
