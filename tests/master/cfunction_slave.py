"""Slaves behind FMI 2.0 C entry points made here (ctypes callbacks around ehsm.slaves.mock's linear slave), for the
tests of the compiled call batch and the compiled runs of steps: the same slave called from Python (its own methods
call the entry points through ctypes, as ehsm.slaves.slave.FmuSlave calls an FMU's) or by a batch."""
from __future__ import annotations

import ctypes
import math
import textwrap
from ctypes import CFUNCTYPE, POINTER, c_double, c_int, c_size_t, c_uint, c_void_p

from ehsm.errors import SlaveError, SlaveFailure
from ehsm.slaves.mock import LinearSlave
from ehsm.slaves.slave import Binding, Fmi2Calls
from ehsm.scenario.system import load_system

SET = CFUNCTYPE(c_int, c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double))
STEP = CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)


class CFunctionSlave(LinearSlave):
    """ehsm.slaves.mock's linear slave behind fmi2SetReal / fmi2GetReal / fmi2DoStep C entry points, which its own
    Python methods call through ctypes as ehsm.slaves.slave.FmuSlave calls an FMU's. ``warn_at``: doStep returns Warning
    from then on; ``fail_at``: Error; ``nan_at``: fmi2GetReal gives NaN (with status OK)."""

    def __init__(self, name, warn_at=None, nan_at=None, **options):
        super().__init__(name, **options)
        self.warn_at, self.nan_at = warn_at, nan_at
        self.warnings: list[str] = []
        self.calls = {"set": 0, "get": 0, "step": 0}
        self._entry = (SET(self._c_set), SET(self._c_get), STEP(self._c_step))

    def _c_set(self, c, vr, n, value):
        self.calls["set"] += 1
        for k in range(n):
            self.values[vr[k]] = value[k]
        return 0

    def _c_get(self, c, vr, n, value):
        self.calls["get"] += 1
        self._refresh()
        bad = self.nan_at is not None and self.time >= self.nan_at - 1e-12
        for k in range(n):
            value[k] = math.nan if bad else self.values[vr[k]]
        return 0

    def _c_step(self, c, t, h, no_rollback):
        self.calls["step"] += 1
        try:
            LinearSlave.do_step(self, t, h)
        except SlaveError:
            return 3
        return 1 if self.warn_at is not None and t >= self.warn_at - 1e-12 else 0

    def check(self, status, function, detail=""):
        if status == 1:
            self.warnings.append(f"t = {self.time:.9g} s: {function} returned Warning")
        elif status:
            raise SlaveError(SlaveFailure(self.name, function, self.time, status, ["[ERROR] injected"]), detail)

    def fmi2_calls(self):
        own = vars(self).get("do_step")
        if own is not None and not getattr(own, "batch_aware", False):
            return None
        return Fmi2Calls(0, *(ctypes.cast(f, c_void_p).value for f in self._entry), self.check)

    def bind(self, vtype, names, buffer):
        vrs = (c_uint * len(names))(*[self.info.variables[n].vr for n in names])
        ptr = buffer.ctypes.data_as(POINTER(c_double))
        fset, fget = self._entry[0], self._entry[1]
        return Binding(lambda: self.check(fset(None, vrs, len(names), ptr), "fmi2SetReal"),
                       lambda: self.check(fget(None, vrs, len(names), ptr), "fmi2GetReal"), tuple(names), buffer)

    def do_step(self, t, h):
        status = self._entry[2](None, t, h, 1)
        self.time = t
        self.check(status, "fmi2DoStep", f"step size {h:.6g} s")
        self.time = t + h


def scenario(tmp_path, algorithm, extra="", warn_at=None, fail_at=None, nan_at=None, multirate=True, tail=""):
    """Three slaves: a and b an oscillator (x1' = x2, x2' = -x1), b's output in bar converted into c's input in Pa,
    a also driven by a step signal at 0.25 s, c stepping every second step (``multirate``). ``tail``: more
    scenario text (events, observers' sections)."""
    text = f"""
    connections = ["a.y -> b.u", "b.y -> a.u", {{ from = "b.y", to = "c.u", convert = true }}]
    [experiment]
    stop = 1.0
    step = 0.01
    algorithm = "{algorithm}"
    {extra}
    [components.a]
    model = "cfn"
    [components.a.options]
    A = [[0.0]]
    B = [[1.0, 1.0]]
    C = [[1.0]]
    D = [[0.0, 0.0]]
    x0 = [1.0]
    inputs = ["u", "v"]
    outputs = ["y"]
    {f"warn_at = {warn_at}" if warn_at is not None else ""}
    [components.b]
    model = "cfn"
    [components.b.options]
    A = [[0.0]]
    B = [[-1.0]]
    C = [[1.0]]
    D = [[0.0]]
    x0 = [0.0]
    inputs = ["u"]
    outputs = ["y"]
    units = {{ y = "bar" }}
    {f"fail_at = {fail_at}" if fail_at is not None else ""}
    {f"nan_at = {nan_at}" if nan_at is not None else ""}
    [components.c]
    model = "cfn"
    step_multiple = {2 if multirate else 1}
    [components.c.options]
    A = [[-1.0]]
    B = [[1e-5]]
    C = [[1.0]]
    D = [[0.0]]
    x0 = [0.0]
    inputs = ["u"]
    outputs = ["y"]
    units = {{ u = "Pa" }}
    [[inputs]]
    to = "a.v"
    signal = "step"
    time = 0.25
    after = 0.5
    [recording]
    variables = ["a.y", "b.y", "c.y"]
    {tail}
    """
    path = tmp_path / f"{algorithm}.toml"
    path.write_text(textwrap.dedent(text))
    return load_system(path, models={"cfn": CFunctionSlave})
