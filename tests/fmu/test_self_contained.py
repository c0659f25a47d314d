"""``ehsm build --self-contained``: numpy, numba and llvmlite inside the FMU, so that a host needs only the matching
libpython. One FMU (PID, the smallest) is built here (about 20 s of CPU; ``bench/self_contained.py`` gives its size
and first-step time); it runs

- in the C host from ``env -i`` with ``EHSM_FMU_SITE_PACKAGES`` empty: no site-packages folder at all besides its own
  (the same FMU built without ``--self-contained`` fails there for want of numpy, which shows the isolation);
- in a Python host (``pyhost.py``, standard library only) inside a bare virtual environment with neither numpy nor
  numba;
- in the C host with another build of the same Python version's libpython (Debian's, where installed) and its
  standard library;

both bit-identical to the master's slave running the session's (not self-contained) PID FMU.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from fmu_testing import CLEAN_ENVIRONMENT, master_run, printed_rows, run_chost, unpack

HERE = Path(__file__).resolve().parent
FMU = "PID"
INPUTS = {"theta_ref": 1.0, "theta": 0.2}
OUTPUTS = ["i", "error", "i_unsat"]
STEPS = 50
NO_SITE_PACKAGES = {**CLEAN_ENVIRONMENT, "EHSM_FMU_SITE_PACKAGES": ""}


@pytest.fixture(scope="module")
def self_contained(tmp_path_factory):
    from ehsm_build.build import FMU_SRC, build_fmu

    out = tmp_path_factory.mktemp("self_contained")
    path = build_fmu(FMU_SRC / f"{FMU}.py", out, self_contained=True)
    return unpack(path, out / "unpacked")


@pytest.fixture(scope="module")
def reference(built):
    path = built[FMU]
    from fmpy import read_model_description

    h = float(read_model_description(str(path)).defaultExperiment.stepSize)
    return Path(path), master_run(Path(path), INPUTS, OUTPUTS, STEPS, h)


def test_self_contained_fmu_in_a_c_host_with_no_site_packages(chost, self_contained, reference, tmp_path):
    proc = run_chost(chost, self_contained, STEPS, INPUTS, OUTPUTS, env=NO_SITE_PACKAGES)
    assert proc.returncode == 0, proc.stderr
    assert printed_rows(proc.stdout) == reference[1]
    plain = run_chost(chost, unpack(reference[0], tmp_path / "plain"), 1, {}, [], env=NO_SITE_PACKAGES)
    assert plain.returncode == 1 and "numpy (built with" in plain.stderr, plain.stderr


def test_self_contained_fmu_in_a_python_host_without_numpy_or_numba(self_contained, reference, tmp_path):
    venv = tmp_path / "bare"
    subprocess.run([sys._base_executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    probe = subprocess.run([str(python), "-c", "import numpy"], capture_output=True, text=True, env=CLEAN_ENVIRONMENT)
    assert probe.returncode == 1 and "No module named 'numpy'" in probe.stderr, "the bare venv has numpy"
    proc = run_chost([python, HERE / "pyhost.py"], self_contained, STEPS, INPUTS, OUTPUTS)
    assert proc.returncode == 0, proc.stderr
    assert printed_rows(proc.stdout) == reference[1]


DEBIAN_LIBPYTHON = Path(f"/usr/lib/x86_64-linux-gnu/libpython{sys.version_info.major}.{sys.version_info.minor}.so.1.0")


@pytest.mark.skipif(not DEBIAN_LIBPYTHON.is_file(), reason=f"no {DEBIAN_LIBPYTHON} (Debian's libpython of this "
                                                           f"Python version) on this machine")
def test_self_contained_fmu_with_another_build_of_libpython(chost, self_contained, reference):
    """Only a matching libpython is needed: Debian's (another build of this Python version, with its own standard
    library under /usr/lib) put first by LD_LIBRARY_PATH instead of the build's, with no site-packages at all."""
    env = {**NO_SITE_PACKAGES, "LD_LIBRARY_PATH": str(DEBIAN_LIBPYTHON.parent), "LD_DEBUG": "libs"}
    proc = run_chost(chost, self_contained, STEPS, INPUTS, OUTPUTS, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f"calling init: {DEBIAN_LIBPYTHON}" in proc.stderr
    assert printed_rows(proc.stdout) == reference[1]
