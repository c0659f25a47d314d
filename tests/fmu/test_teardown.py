"""No abort at exit: each FMU run in fresh processes of a minimal C host (``chost.c``: dlopen, the FMI 2.0 CS calling
sequence, fmi2FreeInstance, exit; no environment for ehsm's FMU binary, only ``ehsm host-env``'s for pythonfmu's
stock one: ``teardown_hosts.c_host_environment``), one run leaving the library
loaded at exit, one unloading it first (dlclose); PDPI, the FMU that aborted most often, also once in each of the two
other hosts of ``teardown_hosts.py`` (a fmu-manipulation-toolbox container in the C host, libcosim).

Before the fix in ``ehsm_fmi.bundle`` (item 3 of its docstring) runs that exit with the library loaded aborted
("free(): corrupted unsorted chunks", exit 134) or hung in the interpreter's finalisation (``docs/fmus.md``); any
abort or hang now fails the test. Two runs per FMU keep it to about a minute in CI; ``bench/teardown.py`` repeats the
runs in all three hosts as often as asked.
"""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

from teardown_hosts import build_chost, build_container, run_c_host, run_libcosim, unpack, verdict

RUNS_PER_FMU = 2
STEPS = 100

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or not sys.platform.startswith("linux"),
                                reason="gcc on Linux is needed to compile the C host")


@pytest.fixture(scope="module")
def chost(tmp_path_factory) -> Path:
    return build_chost(tmp_path_factory.mktemp("chost"))


def _failure(what: str, out) -> str | None:
    if verdict(out) == "clean":
        return None
    status = "hung at exit (killed)" if out.status is None else f"exit {out.status}"
    return f"{what}: {status}, work done: {out.done}: {out.tail}"


def test_every_fmu_exits_cleanly_from_a_c_host(built, chost, tmp_path):
    fmus = dict(built)
    failures = []
    for name, path in fmus.items():
        unpacked = unpack(Path(path), tmp_path / name)
        for k in range(RUNS_PER_FMU):
            unload = k % 2 == 1
            failures.append(_failure(f"{name} run {k + 1} ({'unloaded' if unload else 'loaded'} at exit)",
                                     run_c_host(chost, unpacked, STEPS, unload)))
    failures = [f for f in failures if f]
    assert not failures, f"{len(failures)} of {len(fmus) * RUNS_PER_FMU} runs failed:\n" + "\n".join(failures)


def test_pdpi_exits_cleanly_from_a_container_and_from_libcosim(built, chost, tmp_path):
    fmu = Path(built["PDPI"])
    contained = build_container(fmu, tmp_path / "container")
    step = unpack(fmu, tmp_path / "plain").step
    failures = [_failure("container in the C host", run_c_host(chost, contained, STEPS, unload=False)),
                _failure("libcosim", run_libcosim(fmu, step, STEPS, unload=False, cwd=tmp_path))]
    failures = [f for f in failures if f]
    assert not failures, "\n".join(failures)
