"""Child process of the FMI call-sequence fuzzer (:mod:`fuzzlib`): executes sequences, reports one outcome each.

Protocol: one JSON line per request on stdin, ``{"id": n, "fmu": path, "ops": [...]}``; one JSON line per outcome
on the file descriptor given as the first argument (stdout is redirected to stderr, so nothing an FMU or a library
prints can corrupt the protocol). The process lives for many sequences; if it dies or stops answering, the parent
knows the sequence it was executing is the culprit.

Every call goes through fmpy's raw ctypes functions so that the returned status is seen as it is (fmpy's wrappers
raise on a non-OK status). Each sequence is one instance's life: ``fmi2Instantiate``, the operations, then the
live FMU states and the instance are freed (not after fmi2Fatal: FMI 2.0 allows no further call then).

Outcome: ``{"id", "statuses": [...], "violations": [...]}``. A violation is fmi2Fatal (an exception escaped the
Python model), a status outside 0..3, or a non-finite value returned with status OK or Warning (read by the
operation itself, or by the check that follows every accepted ``fmi2DoStep``: all outputs and local states).
"""
from __future__ import annotations

import json
import math
import os
import shutil
import sys
import tempfile
from ctypes import byref, c_char, c_double, c_int, c_size_t, c_uint, create_string_buffer


def _setup_streams(fd: int):
    out = os.fdopen(fd, "w", buffering=1)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    return out


class Runner:
    """Loads each FMU once per process (extracted to a private temporary folder removed at exit)."""

    def __init__(self):
        self.tmp = tempfile.mkdtemp(prefix="ehsm_fuzz_")
        self.fmus: dict[str, tuple] = {}
        self.count = 0

    def close(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def load(self, path: str):
        if path not in self.fmus:
            import zipfile

            from fmpy import read_model_description
            from fmpy.fmi2 import FMU2Slave

            md = read_model_description(path, validate=False)
            unzip = os.path.join(self.tmp, str(len(self.fmus)))
            with zipfile.ZipFile(path) as zf:
                zf.extractall(unzip)
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName="fuzz")
            observed = [v.valueReference for v in md.modelVariables if v.causality in ("output", "local")]
            names = {v.valueReference: v.name for v in md.modelVariables}
            self.fmus[path] = (fmu, observed, names)
        return self.fmus[path]

    def run(self, path: str, ops: list) -> dict:
        from ehsm.slaves.slave import LOGBOOK
        from fmpy.fmi2 import fmi2FMUstate

        fmu, observed, names = self.load(path)
        fn = fmu._functions
        self.count += 1
        name = f"fuzz{self.count}"
        fmu.instanceName = name
        statuses: list = []
        violations: list[str] = []
        LOGBOOK.clear(name)
        try:
            fmu.instantiate(callbacks=LOGBOOK.callbacks_structure(), loggingOn=True)
        except Exception as exc:  # noqa: BLE001
            return {"statuses": [], "violations": [f"fmi2Instantiate failed: {exc}"]}
        c = fmu.component
        states: list = []
        blobs: list[bytes] = []
        now = 0.0
        dead = False

        def finite(values, vrs, what):
            bad = [f"{names.get(vr, vr)} = {x!r}" for vr, x in zip(vrs, values) if not math.isfinite(x)]
            if bad:
                violations.append(f"op {k} {what}: non-finite value after status OK: {', '.join(bad[:4])}")

        def reals(vrs):
            n = len(vrs)
            return (c_uint * n)(*vrs), (c_double * n)(), n

        for k, op in enumerate(ops):
            kind = op[0]
            st = None
            if kind == "setup":
                _, tol_on, tol, start, stop_on, stop = op
                st = fn["fmi2SetupExperiment"](c, int(tol_on), tol, start, int(stop_on), stop)
                if st == 0 and math.isfinite(start):
                    now = start
            elif kind == "enter":
                st = fn["fmi2EnterInitializationMode"](c)
            elif kind == "exit":
                st = fn["fmi2ExitInitializationMode"](c)
            elif kind == "set":
                vr, val, n = reals(op[1])
                val[:] = op[2]
                st = fn["fmi2SetReal"](c, vr, n, val)
            elif kind == "get":
                vr, val, n = reals(op[1])
                st = fn["fmi2GetReal"](c, vr, n, val)
                if st in (0, 1):
                    finite(list(val), op[1], "fmi2GetReal")
            elif kind in ("geti", "getb"):
                n = len(op[1])
                vr, val = (c_uint * n)(*op[1]), (c_int * n)()
                st = fn["fmi2GetInteger" if kind == "geti" else "fmi2GetBoolean"](c, vr, n, val)
            elif kind in ("seti", "setb"):
                n = len(op[1])
                vr, val = (c_uint * n)(*op[1]), (c_int * n)(*op[2])
                st = fn["fmi2SetInteger" if kind == "seti" else "fmi2SetBoolean"](c, vr, n, val)
            elif kind == "gets":
                from fmpy.fmi2 import fmi2String
                n = len(op[1])
                vr, val = (c_uint * n)(*op[1]), (fmi2String * n)()
                st = fn["fmi2GetString"](c, vr, n, val)
            elif kind == "sets":
                from fmpy.fmi2 import fmi2String
                n = len(op[1])
                vr, val = (c_uint * n)(*op[1]), (fmi2String * n)(*[s.encode() for s in op[2]])
                st = fn["fmi2SetString"](c, vr, n, val)
            elif kind == "step":
                t = now if op[1] is None else op[1]
                h = op[2]
                st = fn["fmi2DoStep"](c, t, h, int(op[3]))
                if st in (0, 1):
                    now = t + h
                    vr, val, n = reals(observed)
                    st2 = fn["fmi2GetReal"](c, vr, n, val)
                    if st2 in (0, 1):
                        finite(list(val), observed, f"outputs after fmi2DoStep(t={t!r}, h={h!r})")
                    elif st2 >= 4:
                        st = st2
            elif kind == "getstate":
                s = fmi2FMUstate()
                st = fn["fmi2GetFMUstate"](c, byref(s))
                if st in (0, 1) and s:
                    states.append(s)
            elif kind == "setstate":
                if states:
                    st = fn["fmi2SetFMUstate"](c, states[op[1] % len(states)])
            elif kind == "freestate":
                if states:
                    s = states.pop(op[1] % len(states))
                    st = fn["fmi2FreeFMUstate"](c, byref(s))
            elif kind == "serialize":
                if states:
                    s = states[op[1] % len(states)]
                    size = c_size_t()
                    st = fn["fmi2SerializedFMUstateSize"](c, s, byref(size))
                    if st in (0, 1):
                        buf = create_string_buffer(size.value)
                        st = fn["fmi2SerializeFMUstate"](c, s, buf, size)
                        if st in (0, 1):
                            blobs.append(buf.raw)
            elif kind == "deserialize":
                data = _corrupt(blobs[op[1] % len(blobs)] if blobs else b"{}", op[2], op[3])
                s = fmi2FMUstate()
                buf = (c_char * len(data)).from_buffer_copy(data) if data else (c_char * 1)()
                st = fn["fmi2DeSerializeFMUstate"](c, buf, len(data), byref(s))
                if st in (0, 1) and s:
                    states.append(s)
            elif kind == "reset":
                st = fn["fmi2Reset"](c)
                if st in (0, 1):
                    now = 0.0
            elif kind == "terminate":
                st = fn["fmi2Terminate"](c)
            elif kind == "cancel":
                st = fn["fmi2CancelStep"](c)
            elif kind == "realstatus":
                v = c_double()
                st = fn["fmi2GetRealStatus"](c, op[1], byref(v))
            elif kind == "status":
                v = c_int()
                st = fn["fmi2GetStatus"](c, op[1], byref(v))
            elif kind == "derivs":
                vr, val, n = reals(op[1])
                order = (c_int * n)(*([1] * n))
                val[:] = [1.0] * n
                f = "fmi2SetRealInputDerivatives" if op[2] else "fmi2GetRealOutputDerivatives"
                st = fn[f](c, vr, n, order, val)
            elif kind == "_crash":  # self-test of the harness: the worker dies as a segfaulting FMU would
                import signal
                os.kill(os.getpid(), signal.SIGSEGV)
            elif kind == "_hang":  # self-test of the harness: a call that never returns
                import time
                time.sleep(3600)
            else:
                raise ValueError(f"unknown operation {op!r}")
            statuses.append(st)
            if st is not None and not 0 <= st <= 3:
                violations.append(f"op {k} {op[0]}: status {st} "
                                  f"({'Fatal' if st == 4 else 'illegal'}); FMU log: {LOGBOOK.take(name)[-2:]}")
                if st >= 4:
                    dead = True
                    break
        if not dead:
            for s in states:
                fn["fmi2FreeFMUstate"](c, byref(s))
            fn["fmi2FreeInstance"](c)
        LOGBOOK.clear(name)
        return {"statuses": statuses, "violations": violations}


def _corrupt(data: bytes, how: str, where: int) -> bytes:
    """A serialized state damaged the way a broken file or transfer would damage it."""
    if how == "none":
        return data
    if how == "truncate":
        return data[: where % max(1, len(data))]
    if how == "flip" and data:
        i = where % len(data)
        return data[:i] + bytes([data[i] ^ 0x5A]) + data[i + 1:]
    if how == "garbage":
        return bytes((where * 7919 + i * 131) % 256 for i in range(64))
    if how == "empty":
        return b""
    if how in ("nan", "inf", "huge", "string"):
        try:
            obj = json.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, ValueError):
            return data
        repl = {"nan": math.nan, "inf": -math.inf, "huge": 1e308, "string": "x"}[how]
        if isinstance(obj, dict) and isinstance(obj.get("state"), list) and obj["state"]:
            i = where % len(obj["state"])
            obj["state"][i] = repl
        return json.dumps(obj).encode()
    if how == "wrongtype":
        return b"[1, 2, 3]"
    return data


def main() -> None:
    out = _setup_streams(int(sys.argv[1]))
    runner = Runner()
    try:
        for line in sys.stdin:
            req = json.loads(line)
            res = runner.run(req["fmu"], req["ops"])
            res["id"] = req["id"]
            out.write(json.dumps(res) + "\n")
    finally:
        runner.close()


if __name__ == "__main__":
    main()
