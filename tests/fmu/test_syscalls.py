"""System calls per FMI call in a C host: none in steady stepping (issue 34).

The FMU's wrapper keeps one Python thread state per host thread (ehsm_build/native/pythonfmu/PySlaveInstance.cpp,
``keepThreadState``). Before it, every FMI call of a C host built a thread state and destroyed it again: an mmap,
a munmap and a gettid per call (measured on PID in chost: 2 of each per step of fmi2DoStep + fmi2GetReal). The
test runs the C host under strace twice, 50 and 550 steps, and counts what the 500 extra steps (1,000 FMI calls)
add: no gettid, and at most a couple of mmap and munmap (an allocator growing or trimming its arenas, measured 0 or
1; a thread state per call would add 1,000 of each).
"""
from __future__ import annotations

import shutil

import pytest

from fmu_testing import FMU_SUBSYSTEMS, has_ehsm_binary, run_chost, unpack

COUNTED = ("mmap", "munmap", "gettid")
EXTRA_STEPS = 500
CALLS_PER_STEP = 2
"""fmi2DoStep and the fmi2GetReal of one output after it."""


def _counts(chost, unpacked, output: str, steps: int, log) -> dict[str, int]:
    strace = shutil.which("strace")
    proc = run_chost([strace, "-f", "-e", f"trace={','.join(COUNTED)}", "-o", str(log), chost], unpacked, steps,
                     {}, [output])
    assert proc.returncode == 0, proc.stderr[-2000:]
    calls = [line.split("(", 1)[0].split()[-1] for line in log.read_text().splitlines() if "(" in line]
    return {name: calls.count(name) for name in COUNTED}


@pytest.mark.skipif(shutil.which("strace") is None, reason="strace is needed to count system calls "
                    "(apt-get install strace; .ci/run installs it)")
@pytest.mark.parametrize("name", list(FMU_SUBSYSTEMS))
def test_no_system_call_per_fmi_call_in_a_c_host(name, built, chost, tmp_path):
    from fmpy import read_model_description

    unpacked = unpack(built[name], tmp_path / name)
    assert has_ehsm_binary(unpacked[0]), "the FMU carries pythonfmu's stock binary: this test is about ehsm's"
    output = next(v.name for v in read_model_description(str(built[name])).modelVariables if v.causality == "output")
    short = _counts(chost, unpacked, output, 50, tmp_path / "short.txt")
    long = _counts(chost, unpacked, output, 50 + EXTRA_STEPS, tmp_path / "long.txt")
    extra = {k: long[k] - short[k] for k in COUNTED}
    calls = EXTRA_STEPS * CALLS_PER_STEP
    assert extra["gettid"] == 0 and extra["mmap"] <= 2 and extra["munmap"] <= 2, \
        f"{name}: {extra} over {calls} FMI calls (one of each per call means a thread state built per call)"
