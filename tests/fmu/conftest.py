"""Session fixtures of the FMU tests: every FMU of the catalogue (the session's shared build), plus the toy FMU."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE / "toy"))

from fmu_testing import FMU_SUBSYSTEMS  # noqa: E402


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def built(catalogue_fmus):
    """FMU name -> path of the built FMU (a missing physics class fails the build, loudly)."""
    return catalogue_fmus(FMU_SUBSYSTEMS)


@pytest.fixture(params=list(FMU_SUBSYSTEMS))
def fmu(request, built):
    """(name, path) for each FMU."""
    return request.param, built[request.param]


@pytest.fixture(scope="session")
def toy_fmu(fmu_dir):
    from ehsm_build.build import build_fmu

    return build_fmu(HERE / "toy" / "ToyVolume.py", fmu_dir / "toy", [HERE / "toy" / "ehsm_toy_volume.py"])


@pytest.fixture(scope="session")
def chost(tmp_path_factory) -> Path:
    """The minimal C host ``chost.c``, compiled (the tests using it are skipped without gcc on Linux)."""
    if shutil.which("gcc") is None or not sys.platform.startswith("linux"):
        pytest.skip("gcc on Linux is needed to compile the C host")
    exe = tmp_path_factory.mktemp("chost") / "chost"
    proc = subprocess.run(["gcc", "-O1", "-Wall", "-Wextra", "-Werror", "-o", str(exe), str(HERE / "chost.c"), "-ldl"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe
