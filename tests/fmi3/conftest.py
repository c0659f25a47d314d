"""Session fixtures of the FMI 3.0 tests: every FMU built twice from the same tree, FMI 2.0 (pythonfmu) and
FMI 3.0 (pythonfmu3), each into its own folder with the file names of dist/ (so a scenario can be pointed at either
with ``--fmu-dir``): the session's shared builds (tests/shared_fmus.py), which run the build's validation (a failure
is an error of the fixture); the smoke runs are left to tests/fmi3/test_fmi3_build.py::test_build_command_fmi3,
which runs the command end to end."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


@pytest.fixture(scope="session")
def fmi_builds(catalogue_fmus):
    """{2: folder of the FMI 2.0 build, 3: folder of the FMI 3.0 build}, each holding every FMU of the catalogue."""
    from ehsm_build.build import FMU_NAMES

    return {fmi: catalogue_fmus(FMU_NAMES, fmi=fmi)[FMU_NAMES[0]].parent for fmi in (2, 3)}
