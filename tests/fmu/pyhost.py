"""A minimal FMI 2.0 Co-Simulation host in Python with the standard library only (ctypes): the calls of ``chost.c``,
same arguments, same output, for a Python host whose environment has no numpy or numba (a bare virtual
environment): the FMU's interpreter is then the host's own.

    python pyhost.py UNZIPPED_FMU MODEL_IDENTIFIER GUID STEP N_STEPS [set:VR=VALUE ...] [get:VR,VR,...]
"""
from __future__ import annotations

import ctypes
import sys
from ctypes import POINTER, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

LOGGER = ctypes.CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ctypes.CFUNCTYPE(c_void_p, c_size_t, c_size_t)),
                ("freeMemory", ctypes.CFUNCTYPE(None, c_void_p)), ("stepFinished", c_void_p),
                ("componentEnvironment", c_void_p)]


def log(env, name, status, category, message):
    print(f"[{(name or b'').decode()} status {status}] {(message or b'').decode()}", file=sys.stderr)


def main(argv: list[str]) -> int:
    folder, ident, guid, h, n = argv[0], argv[1], argv[2], float(argv[3]), int(argv[4])
    sets = [a[4:].split("=") for a in argv[5:] if a.startswith("set:")]
    gets = [int(x) for a in argv[5:] if a.startswith("get:") for x in a[4:].split(",")]
    lib = ctypes.CDLL(f"{folder}/binaries/linux64/{ident}.so")
    libc = ctypes.CDLL(None)
    libc.calloc.restype, libc.calloc.argtypes = c_void_p, [c_size_t, c_size_t]
    libc.free.argtypes = [c_void_p]
    callbacks = Callbacks(LOGGER(log), ctypes.CFUNCTYPE(c_void_p, c_size_t, c_size_t)(libc.calloc),
                          ctypes.CFUNCTYPE(None, c_void_p)(libc.free), None, None)
    lib.fmi2Instantiate.restype = c_void_p
    lib.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p, POINTER(Callbacks), c_int, c_int]
    c = lib.fmi2Instantiate(ident.encode(), 1, guid.encode(), f"file://{folder}/resources".encode(),
                            ctypes.byref(callbacks), 0, 1)
    if not c:
        print("pyhost: fmi2Instantiate returned NULL", file=sys.stderr)
        return 1
    c = c_void_p(c)

    def check(status: int, what: str) -> None:
        if status > 1:
            print(f"pyhost: {what} returned status {status}", file=sys.stderr)
            sys.exit(1)

    def show(t: float) -> None:
        if gets:
            values = (c_double * len(gets))()
            check(lib.fmi2GetReal(c, (c_uint * len(gets))(*gets), c_size_t(len(gets)), values), "fmi2GetReal")
            print(" ".join(repr(float(x)) for x in [t, *values]))

    lib.fmi2SetupExperiment.argtypes = [c_void_p, c_int, c_double, c_double, c_int, c_double]
    check(lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment")
    if sets:
        vrs = (c_uint * len(sets))(*[int(vr) for vr, _ in sets])
        check(lib.fmi2SetReal(c, vrs, c_size_t(len(sets)), (c_double * len(sets))(*[float(v) for _, v in sets])),
              "fmi2SetReal")
    check(lib.fmi2EnterInitializationMode(c), "fmi2EnterInitializationMode")
    check(lib.fmi2ExitInitializationMode(c), "fmi2ExitInitializationMode")
    show(0.0)
    lib.fmi2DoStep.argtypes = [c_void_p, c_double, c_double, c_int]
    for k in range(n):
        check(lib.fmi2DoStep(c, k * h, h, 1), "fmi2DoStep")
        show((k + 1) * h)
    check(lib.fmi2Terminate(c), "fmi2Terminate")
    lib.fmi2FreeInstance.argtypes = [c_void_p]
    lib.fmi2FreeInstance(c)
    print(f"pyhost: {n} steps of {h:g} s done")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
