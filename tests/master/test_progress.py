"""The progress observer: phase lines at once, one line when numba compiles, a rate that counts stepping only."""
from __future__ import annotations

import io
import re

from numba import njit

from ehsm.execution.algorithms import TimeBase
from ehsm.observers import Progress


class _Execution:
    timebase = TimeBase(0.0, 1e-3, 1024)


def test_phases_are_shown_at_once_and_compilation_once_with_its_reason():
    out = io.StringIO()
    progress = Progress(stream=out)
    progress.phase("loading 2 FMUs (1 files)")
    first = out.getvalue().splitlines()
    assert len(first) == 1 and first[0].endswith("loading 2 FMUs (1 files) ...")
    assert float(re.match(r"\[\s*([0-9.]+) s\]", first[0]).group(1)) < 1.0

    @njit
    def one(x):
        return x + 1.0

    @njit
    def two(x):
        return one(x) * 2.0

    assert two(1.0) == 4.0 and one(2.0) == 3.0
    lines = out.getvalue().splitlines()
    compiling = [ln for ln in lines if "compiling kernels (" in ln]
    assert len(compiling) == 1, lines
    assert progress._compilations.count >= 1 and progress._compilations.seconds > 0.0
    progress.phase("initialising")
    assert out.getvalue().splitlines()[-1].endswith("initialising ...")
    progress.finish(_Execution())


def test_rate_and_eta_leave_out_compile_time():
    out = io.StringIO()
    progress = Progress(stream=out, delay=0.0)
    progress.phase("loading")
    progress.start(_Execution())
    progress.t0 -= 10.0                       # 10 s of wall time since the first step ...
    progress._compilations.seconds += 8.0     # ... of which 8 s compiling
    for k in range(256):
        progress.step_complete(512, 0.512)   # half-way
    text = out.getvalue().split("\r")[-1]
    rate = float(re.search(r"([0-9.]+)x real time", text).group(1))
    eta = float(re.search(r"ETA ([0-9.]+) s", text).group(1))
    assert abs(rate - 0.512 / 2.0) < 0.02      # 0.512 s simulated in 2 s of stepping
    assert abs(eta - 2.0) < 0.2
    progress.finish(_Execution())
    assert progress._compilations is None
