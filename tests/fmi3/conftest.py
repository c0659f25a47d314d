"""Session fixtures of the FMI 3.0 tests: every FMU built twice from the same tree, FMI 2.0 (pythonfmu) and
FMI 3.0 (pythonfmu3), each into its own folder with the file names of dist/ (so a scenario can be pointed at either
with ``--fmu-dir``). Both builds run fmpy's validation (a failure is an error of the fixture); the smoke runs are
left to tests/fmi3/test_fmi3_build.py::test_build_command_fmi3, which runs the command end to end."""
from __future__ import annotations

import sys
from pathlib import Path
from time import perf_counter

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


@pytest.fixture(scope="session")
def fmi_builds(tmp_path_factory):
    """{2: folder of the FMI 2.0 build, 3: folder of the FMI 3.0 build, "seconds": {2: s, 3: s}}."""
    from ehsm_build.build import FMU_NAMES, build_all

    root = tmp_path_factory.mktemp("fmi_builds")
    out: dict = {"seconds": {}}
    for fmi in (2, 3):
        t0 = perf_counter()
        build_all(root / f"fmi{fmi}", FMU_NAMES, smoke=False, fmi=fmi)
        out["seconds"][fmi] = perf_counter() - t0
        out[fmi] = root / f"fmi{fmi}"
    return out
