"""FMI call-sequence fuzzing of the FMUs through fmpy: hypothesis strategies and the supervised worker.

A sequence is a list of JSON-able operations (see :mod:`fuzz_worker`): legal and illegal FMI 2.0 calls in any
order, values from the variables' ranges and from the extremes (NaN, +-inf, +-1e308, subnormals), step sizes
including 0, negative, non-finite and huge, FMU states got, set, freed, serialized and deserialized (intact or
damaged). :class:`Worker` runs sequences in a long-lived child process and classifies each outcome:

- ``ok``: every call returned a status, no violation;
- ``violation``: fmi2Fatal, an illegal status, or a non-finite value returned with status OK;
- ``crash``: the child died during the sequence (the sequence and the child's last stderr lines are kept);
- ``hang``: no answer within the timeout (the child is killed).

After a crash or a hang the child is restarted and the next sequence goes on.
"""
from __future__ import annotations

import json
import math
import os
import select
import subprocess
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

from hypothesis import strategies as st

HERE = Path(__file__).resolve().parent
WORKER = HERE / "fuzz_worker.py"

EXTREMES = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308, -1e308, 5e-324, -5e-324, 1e-300, 1e30, -1e30,
            1e9, -1e9, 2.0 ** 63, -1.0]
STEP_SIZES = [1e-5, 1e-5, 1e-5, 2e-5, 1e-6, 5e-4, 0.0, -0.0, -1e-5, -1.0, 1e-300, 5e-324, math.nan, math.inf,
              -math.inf, 1e-3, 0.01, 1e300]
UNKNOWN_VRS = [99999, 2 ** 31, 2 ** 32 - 1]


@dataclass
class ModelMeta:
    """What the strategies need of one FMU: value references by kind, start values and ranges."""

    name: str
    path: str
    vrs: dict[str, list[int]]
    start: dict[int, float]
    lo: dict[int, float]
    hi: dict[int, float]

    @property
    def all_vrs(self) -> list[int]:
        return sorted(v for vs in self.vrs.values() for v in vs)


def model_meta(path) -> ModelMeta:
    from fmpy import read_model_description

    md = read_model_description(str(path), validate=False)
    vrs: dict[str, list[int]] = {"parameter": [], "input": [], "output": [], "local": []}
    start, lo, hi = {}, {}, {}
    for v in md.modelVariables:
        vrs.setdefault(v.causality, []).append(v.valueReference)
        if v.start is not None:
            start[v.valueReference] = float(v.start)
        lo[v.valueReference] = float(v.min) if v.min is not None else -math.inf
        hi[v.valueReference] = float(v.max) if v.max is not None else math.inf
    return ModelMeta(md.modelName, str(path), vrs, start, lo, hi)


def _values_for(meta: ModelMeta, vr: int):
    s = meta.start.get(vr, 0.0)
    lo, hi = meta.lo.get(vr, -math.inf), meta.hi.get(vr, math.inf)
    options = [st.sampled_from(EXTREMES),
               st.just(s),
               st.floats(min_value=-1.0, max_value=1.0).map(lambda f: s * (1.0 + 0.1 * f)),
               st.floats(allow_nan=True, allow_infinity=True)]
    if math.isfinite(lo) and math.isfinite(hi):
        options.append(st.floats(min_value=lo, max_value=hi))
        options.append(st.sampled_from([lo, hi, math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)]))
    return st.one_of(*options)


def sequences(meta: ModelMeta, max_ops: int = 25):
    """Hypothesis strategy: one instance's call sequence for this FMU."""
    settable = meta.vrs["parameter"] + meta.vrs["input"]
    known = meta.all_vrs
    any_vr = st.one_of(st.sampled_from(known), st.sampled_from(UNKNOWN_VRS))
    set_vr = st.one_of(st.sampled_from(settable), st.sampled_from(settable), st.sampled_from(known),
                       st.sampled_from(UNKNOWN_VRS))

    @st.composite
    def set_op(draw):
        vrs = draw(st.lists(set_vr, min_size=0, max_size=4))
        return ["set", vrs, [draw(_values_for(meta, vr)) for vr in vrs]]

    time_arg = st.one_of(st.none(), st.none(), st.none(), st.sampled_from([0.0, -1.0, 1e9, math.nan, math.inf]))
    step = st.builds(lambda t, h, flag: ["step", t, h, flag], time_arg, st.sampled_from(STEP_SIZES), st.booleans())
    steps = st.builds(lambda n, h: [["step", None, h, True]] * n, st.integers(1, 20), st.sampled_from([1e-5, 2e-5]))
    idx = st.integers(0, 7)
    single = st.one_of(
        st.builds(lambda a, b, c, d, e: ["setup", a, b, c, d, e], st.booleans(),
                  st.sampled_from([1e-6, 0.0, -1.0, math.nan]), st.sampled_from([0.0, 0.0, 1.0, -1.0, math.nan]),
                  st.booleans(), st.sampled_from([1.0, 0.0, -1.0, math.inf])),
        st.just(["enter"]), st.just(["exit"]),
        set_op(),
        st.builds(lambda vrs: ["get", vrs], st.lists(any_vr, max_size=6)),
        st.builds(lambda vrs: ["get", vrs], st.just(known)),
        st.builds(lambda k, vrs: [k, vrs], st.sampled_from(["geti", "getb", "gets"]), st.lists(any_vr, max_size=2)),
        st.builds(lambda vrs: ["seti", vrs, [7] * len(vrs)], st.lists(any_vr, max_size=2)),
        st.builds(lambda vrs: ["setb", vrs, [1] * len(vrs)], st.lists(any_vr, max_size=2)),
        st.builds(lambda vrs: ["sets", vrs, ["x"] * len(vrs)], st.lists(any_vr, max_size=2)),
        step, step, step,
        st.just(["getstate"]),
        st.builds(lambda i: ["setstate", i], idx),
        st.builds(lambda i: ["freestate", i], idx),
        st.builds(lambda i: ["serialize", i], idx),
        st.builds(lambda i, how, w: ["deserialize", i, how, w], idx,
                  st.sampled_from(["none", "none", "truncate", "flip", "garbage", "empty", "nan", "inf", "huge",
                                   "string", "wrongtype"]), st.integers(0, 10 ** 6)),
        st.just(["reset"]), st.just(["terminate"]), st.just(["cancel"]),
        st.builds(lambda k: ["realstatus", k], st.integers(0, 4)),
        st.builds(lambda k: ["status", k], st.integers(0, 4)),
        st.builds(lambda vrs, s: ["derivs", vrs, s], st.lists(st.sampled_from(known), max_size=2), st.booleans()),
    )
    valid_set = st.builds(lambda vr, f: ["set", [vr], [meta.start.get(vr, 0.0) * (1.0 + 0.2 * f)]],
                          st.sampled_from(settable), st.floats(min_value=-1.0, max_value=1.0))
    chunk = st.one_of(single.map(lambda op: [op]), single.map(lambda op: [op]), steps, valid_set.map(lambda o: [o]))
    body = st.lists(chunk, min_size=3, max_size=max_ops).map(lambda chunks: [op for c in chunks for op in c])
    legal_prefix = st.sampled_from([
        [],
        [["setup", False, 0.0, 0.0, False, 0.0], ["enter"], ["exit"]],
        [["setup", False, 0.0, 0.0, False, 0.0], ["enter"], ["exit"]],
    ])
    return st.builds(lambda pre, ops: pre + ops, legal_prefix, body)


@dataclass
class Outcome:
    kind: str  # ok | violation | crash | hang
    fmu: str
    ops: list
    detail: list[str] = field(default_factory=list)
    statuses: list = field(default_factory=list)

    def report(self) -> str:
        return (f"{self.kind} in {self.fmu}: {'; '.join(self.detail)}\n  sequence: "
                f"{json.dumps(self.ops)}")


class Worker:
    """A long-lived child process executing sequences (restarted after a crash or a hang)."""

    def __init__(self, timeout: float = 120.0, env: dict | None = None):
        self.timeout = timeout
        self.env = env
        self.proc = None
        self.restarts = 0
        self._id = 0
        self.stderr_tail: deque[str] = deque(maxlen=30)

    def _start(self):
        r, w = os.pipe()
        self._stderr_path = None
        self.proc = subprocess.Popen([sys.executable, str(WORKER), str(w)], stdin=subprocess.PIPE,
                                     stderr=subprocess.PIPE, pass_fds=(w,), env=self.env, text=True, bufsize=1)
        os.close(w)
        self._out = os.fdopen(r, "r")
        self._err_fd = self.proc.stderr.fileno()
        os.set_blocking(self._err_fd, False)
        self._err_buf = ""

    def _drain_stderr(self):
        try:
            chunk = os.read(self._err_fd, 1 << 16)
        except (BlockingIOError, OSError):
            return
        if chunk:
            self._err_buf += chunk.decode("utf-8", "replace")
            *lines, self._err_buf = self._err_buf.split("\n")
            self.stderr_tail.extend(lines)

    def _kill(self):
        if self.proc is not None:
            try:
                self.proc.kill()
            except ProcessLookupError:
                pass
            self.proc.wait()
            self._drain_stderr()
            self._out.close()
            self.proc.stdin.close()
            self.proc.stderr.close()
            self.proc = None

    def close(self):
        if self.proc is not None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=30)
            except (subprocess.TimeoutExpired, BrokenPipeError, OSError):
                pass
            self._kill()

    def run(self, meta: ModelMeta, ops: list) -> Outcome:
        if self.proc is None:
            self._start()
        self._id += 1
        self.stderr_tail.clear()
        try:
            self.proc.stdin.write(json.dumps({"id": self._id, "fmu": meta.path, "ops": ops}) + "\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            pass
        deadline = time.monotonic() + self.timeout
        rfd = self._out.fileno()
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                self._kill()
                self.restarts += 1
                return Outcome("hang", meta.name, ops, [f"no answer within {self.timeout:g} s"])
            ready, _, _ = select.select([rfd, self._err_fd], [], [], min(left, 1.0))
            if self._err_fd in ready:
                self._drain_stderr()
            if rfd in ready:
                line = self._out.readline()
                if not line:
                    code = self.proc.wait()
                    self._kill()
                    self.restarts += 1
                    return Outcome("crash", meta.name, ops,
                                   [f"worker died (exit status {code})"] + list(self.stderr_tail)[-8:])
                res = json.loads(line)
                if res["id"] != self._id:
                    continue
                kind = "violation" if res["violations"] else "ok"
                return Outcome(kind, meta.name, ops, res["violations"], res["statuses"])


@dataclass
class Tally:
    tried: int = 0
    counts: dict[str, int] = field(default_factory=lambda: {"ok": 0, "violation": 0, "crash": 0, "hang": 0})
    nan_after_ok: int = 0
    fatal: int = 0
    statuses: dict[int, int] = field(default_factory=dict)
    calls: int = 0
    steps_ok: int = 0
    bad: list[Outcome] = field(default_factory=list)

    def add(self, o: Outcome) -> None:
        self.tried += 1
        self.counts[o.kind] += 1
        for op, s in zip(o.ops, o.statuses):
            if op[0] == "step" and s in (0, 1):
                self.steps_ok += 1
            if s is not None:
                self.calls += 1
                self.statuses[s] = self.statuses.get(s, 0) + 1
        if o.kind != "ok":
            self.nan_after_ok += sum("non-finite" in d for d in o.detail)
            self.fatal += sum("Fatal" in d for d in o.detail)
            if len(self.bad) < 50:
                self.bad.append(o)
