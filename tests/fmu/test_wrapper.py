"""ehsm's FMU binary (``ehsm_build.wrapper``): FMUs that load in a C host started with no environment (issue 21), a
parameter refused at initialisation as Error (issue 16), a missing package as a message, the search order, the
cache and the fall-back to pythonfmu's stock binary.

The FMUs are the session's (``conftest.built``, built by ``ehsm_build.build.build_fmu`` with this binary); the C host is
``chost.c``. The reference run is the master's own slave (``ehsm.slaves.slave.FmuSlave``, what ``ehsm run`` drives, on
fmpy) in this process, with the same calls in the same order: the outputs must be bit-identical (same code, same
kernels, same IEEE arithmetic on the same machine; ``%.17g`` round-trips a double exactly).
"""
from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fmu_testing import CLEAN_ENVIRONMENT, has_ehsm_binary, master_run, printed_rows, run_chost, unpack

ROOT = Path(__file__).resolve().parents[2]
FMU = "BentAxisMotor"
INPUTS = {"A_q": 2e-5, "B_q": -2e-5, "T_load": 1.0}
OUTPUTS = ["theta", "omega", "p_A", "p_B", "Q_leak"]
STEPS = 200


@pytest.fixture(scope="module")
def motor(built, tmp_path_factory):
    path = built[FMU]
    unpacked = unpack(Path(path), tmp_path_factory.mktemp("motor"))
    assert has_ehsm_binary(unpacked[0]), "the session's FMUs were built with pythonfmu's stock binary"
    return Path(path), unpacked


def test_an_fmu_runs_in_a_c_host_with_no_environment_and_matches_the_master(chost, motor):
    fmu, unpacked = motor
    proc = run_chost(chost, unpacked, STEPS, INPUTS, OUTPUTS)
    assert proc.returncode == 0, proc.stderr
    rows = printed_rows(proc.stdout)
    assert len(rows) == STEPS + 1
    reference = master_run(fmu, INPUTS, OUTPUTS, STEPS, unpacked[3])
    assert abs(rows[-1][2]) > 1.0, "the motor should turn under these flows (omega)"
    assert rows == reference


def test_a_refused_parameter_is_an_error_of_initialisation_in_the_c_host_and_the_master_headline(chost, motor):
    from ehsm.errors import SlaveError

    fmu, unpacked = motor
    proc = run_chost(chost, unpacked, 3, {"V_A": -1e-5}, [])
    assert proc.returncode == 1
    assert "fmi2ExitInitializationMode returned status 3" in proc.stderr, proc.stderr
    assert "V_A = -1e-05" in proc.stderr and "outside the allowed range" in proc.stderr, proc.stderr
    with pytest.raises(SlaveError) as exc:
        master_run(fmu, {"V_A": -1e-5}, OUTPUTS, 1, unpacked[3])
    headline = str(exc.value).splitlines()[0]
    assert "fmi2ExitInitializationMode returned Error" in headline and "V_A = -1e-05" in headline, headline


def test_a_missing_package_makes_instantiation_fail_with_the_package_and_the_fix(chost, motor, tmp_path):
    _, unpacked = motor
    empty = tmp_path / "empty-site-packages"
    empty.mkdir()
    override = os.pathsep.join([str(empty), str(tmp_path / "absent")])
    proc = run_chost(chost, unpacked, 1, {}, [], env={**CLEAN_ENVIRONMENT, "EHSM_FMU_SITE_PACKAGES": override})
    assert proc.returncode == 1 and "fmi2Instantiate returned NULL" in proc.stderr, proc.stderr
    message = proc.stderr
    assert "numpy (built with" in message and "numba" in message, message
    assert f"EHSM_FMU_SITE_PACKAGES='{override}'" in message and "--self-contained" in message, message
    assert f"(not folders on this machine: {tmp_path / 'absent'})" in message, message
    assert "pip install --target DIR numpy==" in message, message


def test_search_order_override_replaces_the_recorded_folders(monkeypatch):
    from ehsm_build import wrapper
    from ehsm_fmi import fmu_site

    assert fmu_site.RECORD == wrapper.RECORD  # the file the build writes is the one the FMU reads
    record = {"site_packages": ["/built/site-packages"]}
    monkeypatch.delenv(fmu_site.OVERRIDE, raising=False)
    assert fmu_site.search_folders(record, None) == ["/built/site-packages"]
    assert fmu_site.search_folders(record, "/fmu/resources/site-packages") == ["/fmu/resources/site-packages",
                                                                               "/built/site-packages"]
    monkeypatch.setenv(fmu_site.OVERRIDE, os.pathsep.join(["/a", "/b"]))
    assert fmu_site.search_folders(record, None) == ["/a", "/b"]
    monkeypatch.setenv(fmu_site.OVERRIDE, "")
    assert fmu_site.search_folders(record, "/v") == ["/v"]


def test_the_runtime_packages_are_what_the_bundled_sources_import():
    """RUNTIME_PACKAGES (recorded in every FMU and vendored by --self-contained) against the imports of the
    packages an FMU bundles, function-level imports included; scipy only in the reference solutions."""
    from ehsm_build.wrapper import RUNTIME_PACKAGES

    bundled = {"ehsm_physics", "ehsm_fmi", "ehsm_format", "pythonfmu", "pythonfmu3"}
    found: dict[str, set[str]] = {}
    for pkg in ("ehsm_physics", "ehsm_fmi", "ehsm_format"):
        for path in (ROOT / pkg).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                    [node.module] if isinstance(node, ast.ImportFrom) and node.module and not node.level else []
                for name in names:
                    top = name.split(".")[0]
                    if top not in sys.stdlib_module_names and top not in bundled:
                        found.setdefault(top, set()).add(path.relative_to(ROOT).as_posix())
    assert found.pop("scipy", set()) <= {"ehsm_physics/reference.py"}
    assert set(found) | {"llvmlite"} == set(RUNTIME_PACKAGES), found


def test_the_compiled_binary_is_cached():
    from ehsm_build.wrapper import compiled_wrapper

    first, second = {}, {}
    assert compiled_wrapper(first) == compiled_wrapper(second)
    assert second["cached"] and second["seconds"] == 0.0


def test_without_a_compiler_the_build_keeps_the_stock_binary_and_says_so(monkeypatch):
    import ehsm_build.build as build
    from ehsm_build.wrapper import WrapperUnavailable, toolchain

    monkeypatch.setenv("CXX", "no-such-compiler++")
    with pytest.raises(WrapperUnavailable, match="no C\\+\\+ compiler 'no-such-compiler\\+\\+'"):
        toolchain()
    monkeypatch.setattr(build, "_BINARY", {})
    binary = build.fmu_binary()
    assert binary["library"] is None
    summary = build.binary_summary(binary)
    assert summary.startswith("WARNING: FMU binary: pythonfmu's stock binary") and "ehsm host-env" in summary
    with pytest.raises(build.BuildError, match="--self-contained needs ehsm's FMU binary"):
        build.fmu_binary(required=True)


def test_initialisation_calls_after_initialisation_return_error_and_keep_the_state(motor):
    from fmpy.fmi1 import FMICallException

    from fmu_testing import Instance, fmi_status, messages

    inst = Instance(motor[0])
    try:
        inst.init(inputs=INPUTS)
        inst.step(3)
        before = inst.get(OUTPUTS)
        for call in (lambda: inst.fmu.setupExperiment(startTime=0.0), inst.fmu.enterInitializationMode,
                     inst.fmu.exitInitializationMode):
            with pytest.raises(FMICallException) as exc:
                call()
            assert fmi_status(exc.value) == 3
        assert sum("after initialisation ignored" in m for m in messages(inst.name)) == 3
        assert inst.get(OUTPUTS) == before
        inst.step()
    finally:
        inst.close()


def test_a_missing_libpython_makes_instantiation_fail_with_the_library_and_the_fix(chost, motor, tmp_path):
    """The FMU's binary is a loader that needs only libc: when the wrapper beside it cannot be loaded (here one
    that needs a libpython9.99 no folder has), fmi2Instantiate returns NULL and logs the loader's reason and the
    fix, where the host's own dlopen would have failed."""
    import shutil

    from ehsm_build.wrapper import LIBRARY

    folder = tmp_path / "fmu"
    shutil.copytree(motor[1][0], folder)
    (tmp_path / "fake.c").write_text("int fake_py(void) { return 0; }\n")
    (tmp_path / "wrapper.c").write_text("extern int fake_py(void); int fmi2Instantiate(void) { return fake_py(); }\n")
    gcc = ["gcc", "-shared", "-fPIC"]
    subprocess.run([*gcc, "-o", str(tmp_path / "libpython9.99.so.1.0"), str(tmp_path / "fake.c"),
                    "-Wl,-soname,libpython9.99.so.1.0"], check=True)
    subprocess.run([*gcc, "-o", str(folder / "binaries" / "linux64" / LIBRARY), str(tmp_path / "wrapper.c"),
                    f"-L{tmp_path}", "-l:libpython9.99.so.1.0"], check=True)
    (tmp_path / "libpython9.99.so.1.0").unlink()
    proc = run_chost(chost, (folder, *motor[1][1:]), 1, {}, [])
    assert proc.returncode == 1 and "fmi2Instantiate returned NULL" in proc.stderr, proc.stderr
    assert "libpython9.99.so.1.0: cannot open shared object file" in proc.stderr, proc.stderr
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    assert f"needs its shared library libpython{version}.so.1.0" in proc.stderr, proc.stderr
    assert "LD_LIBRARY_PATH" in proc.stderr and f"apt-get install libpython{version}" in proc.stderr, proc.stderr
