"""The closed loop HPS - EHSV - BentAxisMotor - PID run by three hosts, each in its own process (a child of the
tests): libcosim (libcosimpy), the C container of fmu-manipulation-toolbox, and a plain fmpy Jacobi loop that
makes the calls libcosim's fixed-step algorithm makes (N = 4 transfer passes in initialisation mode, one after it,
then doStep all / read all / set all). Prints one ``RESULT {json}`` line with the final values of RESULT_VARS.

    python host_runs.py {libcosim|container|fmpy} FMU_DIR OUT_DIR
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

H = 1e-5
N_STEPS = 2000  # 20 ms
SETTINGS = {"theta_ref": 0.5, "K_fb": 0.05}  # a stable loop with the paper's gains (K_fb scaling of the error)
NAMES = ("HPS", "EHSV", "BentAxisMotor", "PID")
RESULT_VARS = [("BentAxisMotor", "theta"), ("BentAxisMotor", "omega"), ("BentAxisMotor", "p_A"),
               ("BentAxisMotor", "p_B"), ("HPS", "p")]


def connections():
    conns = [("HPS", k, "EHSV", k) for k in ("P_c", "P_Zc")] + [("EHSV", k, "HPS", k) for k in ("P_q", "P_p")]
    for port in "AB":
        conns += [("BentAxisMotor", f"{port}_{k}", "EHSV", f"{port}_{k}") for k in ("c", "Zc")]
        conns += [("EHSV", f"{port}_{k}", "BentAxisMotor", f"{port}_{k}") for k in ("q", "p")]
    return conns + [("BentAxisMotor", "theta", "PID", "theta"), ("PID", "i", "EHSV", "i")]


def run_libcosim(fmu_dir: Path, out: Path):
    from libcosimpy.CosimEnums import CosimVariableType  # noqa: F401
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_step_size(step_size=int(round(H * 1e9)))
    idx = {n: ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu_dir / f"{n}.fmu"), instance_name=n))
           for n in NAMES}
    vr = {n: {(v.name.decode() if isinstance(v.name, bytes) else v.name): v.reference
              for v in ex.slave_variables(i)} for n, i in idx.items()}
    for a, av, b, bv in connections():
        if ex.connect_real_variables(idx[a], vr[a][av], idx[b], vr[b][bv]) != 0:
            raise RuntimeError(f"libcosim refused the connection {a}.{av} -> {b}.{bv}")
    for k, v in SETTINGS.items():
        ex.real_initial_value(idx["PID"], vr["PID"][k], v)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    if not ex.simulate_until(target_time=int(round(N_STEPS * H * 1e9))):
        raise RuntimeError("libcosim simulation failed")
    return [obs.last_real_values(idx[n], [vr[n][v]])[0] for n, v in RESULT_VARS]


def run_fmpy(fmu_dir: Path, out: Path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    slaves, vr = {}, {}
    for n in NAMES:
        md = read_model_description(str(fmu_dir / f"{n}.fmu"))
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu_dir / f"{n}.fmu")), modelIdentifier=n,
                      instanceName=n)
        s.instantiate()
        slaves[n], vr[n] = s, {v.name: v.valueReference for v in md.modelVariables}
    conns = connections()

    def transfer():
        values = [slaves[a].getReal([vr[a][av]])[0] for a, av, _, _ in conns]
        for (_, _, b, bv), v in zip(conns, values):
            slaves[b].setReal([vr[b][bv]], [v])

    for s in slaves.values():
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
    slaves["PID"].setReal([vr["PID"][k] for k in SETTINGS], list(SETTINGS.values()))
    for _ in NAMES:
        transfer()
    for s in slaves.values():
        s.exitInitializationMode()
    transfer()
    t = 0.0
    for k in range(N_STEPS):
        for s in slaves.values():
            s.doStep(t, H)
        t = (k + 1) * H
        transfer()
    return [slaves[n].getReal([vr[n][v]])[0] for n, v in RESULT_VARS]


def run_container(fmu_dir: Path, out: Path):
    import shutil
    import subprocess

    from fmpy import simulate_fmu

    for n in NAMES:
        shutil.copy(fmu_dir / f"{n}.fmu", out / f"{n}.fmu")
    rows = ["rule;from_fmu;from_port;to_fmu;to_port"] + [f"FMU;{n}.fmu;;;" for n in NAMES]
    rows += [f"LINK;{a}.fmu;{av};{b}.fmu;{bv}" for a, av, b, bv in connections()]
    rows += [f"START;PID.fmu;{k};{v!r};" for k, v in SETTINGS.items()]
    rows += [f"OUTPUT;{n}.fmu;{v};;{n}_{v}" for n, v in RESULT_VARS]
    (out / "loop.csv").write_text("\n".join(rows) + "\n")
    tool = Path(sys.executable).with_name("fmucontainer")
    proc = subprocess.run([str(tool), "-container", f"loop.csv:{H!r}", "-fmu-directory", str(out),
                           "-no-auto-input", "-no-auto-output", "-no-auto-link"], capture_output=True, text=True)
    if not (out / "loop.fmu").exists():
        raise RuntimeError(f"fmucontainer failed: {proc.stdout} {proc.stderr}")
    res = simulate_fmu(str(out / "loop.fmu"), stop_time=N_STEPS * H, step_size=H, output_interval=H,
                       output=[f"{n}_{v}" for n, v in RESULT_VARS])
    return [float(res[f"{n}_{v}"][-1]) for n, v in RESULT_VARS]


if __name__ == "__main__":
    mode, fmu_dir, out = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
    t0 = time.perf_counter()
    values = {"libcosim": run_libcosim, "fmpy": run_fmpy, "container": run_container}[mode](fmu_dir, out)
    print("RESULT " + json.dumps({"values": values, "wall": time.perf_counter() - t0}), flush=True)
