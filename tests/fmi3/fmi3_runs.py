"""Child process of tests/fmi3/test_fmi3_run.py: FMI 3.0 FMUs through the master's slave (ehsm.slaves.slave.fmu_slave),
in a process of their own. Writes ``result.json`` into OUT_DIR (the file is complete or absent).

    python fmi3_runs.py state FMU_DIR OUT_DIR
"""
from __future__ import annotations

import json
import math
import sys
from ctypes import c_double, c_int, c_uint
from pathlib import Path

import numpy as np

H = 1e-5


def _started(path: Path, name: str, values: dict):
    from ehsm.slaves.slave import fmu_slave

    s = fmu_slave(name, path)
    s.instantiate()
    s.setup_experiment(0.0, None, None)
    s.enter_initialization()
    s.set_values(values)
    s.exit_initialization()
    return s


def _trace(s, n: int) -> list[list[float]]:
    """Outputs and local states after each of n steps from the slave's time."""
    names = [v.name for v in s.info.variables.values() if v.causality in ("output", "local")]
    buf = np.zeros(len(names))
    get = s.bind("Real", names, buf).get
    rows = []
    for _ in range(n):
        s.do_step(s.time, H)
        get()
        rows.append(buf.tolist())
    return rows


def run_state(fmu_dir: Path) -> dict:
    from ehsm.errors import SlaveError

    out: dict = {}
    for name, values in (("PID", {"theta_ref": 0.5, "K_fb": 0.1}), ("EHSV", {"i": 5e-3, "P_c": 2e7})):
        s = _started(fmu_dir / f"{name}.fmu", f"state_{name}", values)
        _trace(s, 50)
        state = s.get_state()
        t_saved = s.time
        reference = _trace(s, 50)
        s.set_state(state)
        restored_time = s.time
        fmu_time = s.get_values(["time"])["time"]  # the FMU's independent variable, restored with its state
        again = _trace(s, 50)
        blob = s.serialize_state(state)
        copy = s.deserialize_state(blob)
        s.set_state((copy[0], t_saved))  # the bytes carry the FMU's state, not the master's clock
        from_bytes = _trace(s, 50)
        s.free_state(copy)
        s.free_state(state)
        out[name] = {"class": type(s).__name__, "restored_time": restored_time, "saved_time": t_saved,
                     "fmu_time": fmu_time,
                     "same_after_restore": again == reference, "same_after_deserialize": from_bytes == reference,
                     "moved": reference[0] != reference[-1], "serialized_bytes": len(blob)}
        s.terminate()
        s.free()

    s = _started(fmu_dir / "PID.fmu", "bad_PID", {"theta_ref": 0.5})
    s.set_values({"theta": math.nan})  # fmi3SetFloat64 cannot return a status from Python: logged, value refused
    bad = {"log_after_set": s.log_messages()[-1:]}
    try:
        s.do_step(0.0, H)
        bad["step"] = "accepted"
    except SlaveError as exc:
        bad["step"] = "refused"
        bad["status"] = exc.failure.status_name
        bad["function"] = exc.failure.function
        bad["log"] = exc.failure.log[-2:]
    s.set_values({"theta": 0.1})
    s.do_step(0.0, H)
    bad["recovered_time"] = s.time
    vr = (c_uint * 1)(s.info.variables["i"].vr)
    ints = (c_int * 1)()
    bad["wrong_type_status"] = int(s._fn["fmi3GetInt32"](s._c, vr, 1, ints, 1))
    bad["wrong_type_log"] = s.log_messages()[-1:]
    unknown = (c_uint * 1)(10_000)
    reals = (c_double * 1)()
    bad["unknown_vr_status"] = int(s._fn["fmi3GetFloat64"](s._c, unknown, 1, reals, 1))
    bad["unknown_vr_log"] = s.log_messages()[-1:]
    s.terminate()
    s.free()
    out["bad_input"] = bad
    return out


if __name__ == "__main__":
    mode, fmu_dir, out_dir = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
    result = {"state": run_state}[mode](fmu_dir)
    tmp = out_dir / "result.json.tmp"
    tmp.write_text(json.dumps(result, indent=1))
    tmp.replace(out_dir / "result.json")
    sys.stdout.flush()
