"""Fixtures of the SSP tests: the FMUs they use, from the session's shared build of fmu_src/ (dist/ is a build
product, absent on a fresh clone), and small scenarios written against them."""
from __future__ import annotations

import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
SSP_FMUS = ("HPS", "EHSV", "BentAxisMotor", "PID", "PDPI", "SignalSource")

TLM_LINES = [f"motor{{k}}.{p}_{v} -> valve{{k}}.{p}_{v}" for p in "AB" for v in ("c", "Zc")] + \
            [f"valve{{k}}.{p}_{v} -> motor{{k}}.{p}_{v}" for p in "AB" for v in ("q", "p")]


@pytest.fixture(scope="session")
def ssp_fmus(catalogue_fmus):
    return catalogue_fmus(SSP_FMUS)


def _connections(lines) -> str:
    """TOML connections: strings 'a.x -> b.u', or a declared factor/offset written 'a.x -> b.u * f + o'."""
    out = []
    for c in lines:
        if " * " in c:
            link, _, conv = c.partition(" * ")
            src, dst = link.split(" -> ")
            factor, offset = conv.split(" + ")
            out.append(f'    {{ from = "{src}", to = "{dst}", factor = {factor}, offset = {offset} }},\n')
        else:
            out.append(f'    "{c}",\n')
    return "connections = [\n" + "".join(out) + "]\n"


@pytest.fixture(scope="session")
def loop_scenario(ssp_fmus, tmp_path_factory):
    """The closed loop HPS - EHSV - BentAxisMotor - PID with a constant set point (a parameter value in SSP, so
    every tool sees the whole stimulus), 20 ms under Jacobi at H = T_line = 1e-5 s."""
    lines = ["hps.P_c -> valve1.P_c", "hps.P_Zc -> valve1.P_Zc", "valve1.P_q -> hps.P_q", "valve1.P_p -> hps.P_p"]
    lines += [c.format(k=1) for c in TLM_LINES] + ["motor1.theta -> pid.theta", "pid.i -> valve1.i"]
    f = ssp_fmus
    text = _connections(lines) + textwrap.dedent(f"""
        title = "Closed loop, constant set point 0.5 rad"
        [experiment]
        stop = 0.02
        step = 1e-5
        algorithm = "jacobi"
        [components.hps]
        fmu = "{f['HPS']}"
        parameters = {{ D_p = 1.5e-5, p_cr = 195e5, T_line = 1e-5 }}
        [components.valve1]
        fmu = "{f['EHSV']}"
        parameters = {{ T_c = 0.0, T_Zc = 0.0 }}
        [components.motor1]
        fmu = "{f['BentAxisMotor']}"
        parameters = {{ T_line = 1e-5, T_load = 0.0 }}
        [components.pid]
        fmu = "{f['PID']}"
        parameters = {{ K_fb = 0.05 }}
        [[inputs]]
        to = "pid.theta_ref"
        signal = "constant"
        value = 0.5
        [recording]
        variables = ["motor1.theta", "motor1.omega", "motor1.p_A", "motor1.p_B", "hps.p", "pid.i", "valve1.x"]
        """)
    path = tmp_path_factory.mktemp("loop") / "loop.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="session")
def axes_scenario(ssp_fmus, tmp_path_factory):
    """Two open-loop axes (servo valve, lines, motor; supply held at 200 bar) under Gauss-Seidel with an explicit
    order and T_line = H/2, 10 ms: a current step on axis 1, a constant current on axis 2, a load-torque event on
    axis 2, decimated recording in both formats, a bond, a stop condition that does not fire, a connection with a
    declared factor and offset. Exercises everything
    the org.ehsm.experiment annotation carries, and two components per FMU."""
    lines = [c.format(k=k) for k in (1, 2) for c in TLM_LINES]
    lines[lines.index("valve2.A_q -> motor2.A_q")] += " * 1.0 + 0.0"  # a declared (identity) conversion
    f = ssp_fmus
    valve = "parameters = { P_c = 200e5, P_Zc = 0.0, T_c = 0.0, T_Zc = 0.0 }"
    motor = "parameters = { T_line = 5e-6, p_c0 = 64.75e5 }"
    text = _connections(lines) + textwrap.dedent(f"""
        title = "Two open-loop axes"
        description = "valve and motor, supply held at 200 bar"
        [experiment]
        stop = 0.01
        step = 1e-5
        algorithm = "gauss-seidel"
        options = {{ order = ["motor1", "valve1", "motor2", "valve2"] }}
        stop_when = ["motor1.theta > 100.0"]
        [components.valve1]
        fmu = "{f['EHSV']}"
        {valve}
        [components.motor1]
        fmu = "{f['BentAxisMotor']}"
        {motor}
        [components.valve2]
        fmu = "{f['EHSV']}"
        {valve}
        [components.motor2]
        fmu = "{f['BentAxisMotor']}"
        {motor}
        [[inputs]]
        to = "valve1.i"
        signal = "step"
        time = 0.002
        after = 0.01
        [[inputs]]
        to = "valve2.i"
        signal = "constant"
        value = 0.005
        [[events]]
        time = 0.006
        set = {{ "motor2.T_load" = 2.0 }}
        [recording]
        variables = ["motor1.theta", "motor1.omega", "motor1.p_A", "valve1.x", "motor2.theta", "motor2.omega",
                     "motor2.p_B", "valve2.A_q"]
        decimation = 5
        formats = ["csv", "mat"]
        [[bonds]]
        name = "axis 1 line A"
        kind = "hydraulic"
        a = {{ effort = "valve1.A_p", flow = "valve1.A_q" }}
        b = {{ effort = "motor1.p_A", flow = "motor1.Q_A" }}
        """)
    path = tmp_path_factory.mktemp("axes") / "axes.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="session")
def loop_package(loop_scenario, tmp_path_factory):
    from ehsm.ssp.export import export_ssp

    return export_ssp(loop_scenario, tmp_path_factory.mktemp("loop-ssp") / "loop.ssp").path


@pytest.fixture(scope="session")
def axes_package(axes_scenario, tmp_path_factory):
    from ehsm.ssp.export import export_ssp

    return export_ssp(axes_scenario, tmp_path_factory.mktemp("axes-ssp") / "axes.ssp")


@pytest.fixture(scope="session")
def ecos_command() -> Path:
    """The ``ecos`` command of the ecospy wheel, given its execute bit (the wheel installs its binaries without it)
    and checked to start: it links Debian's libtbb12, which .ci/run installs."""
    import ecospy

    exe = Path(ecospy.__file__).parent / "binaries" / "ecos"
    mode = exe.stat().st_mode
    if not mode & stat.S_IXUSR:
        exe.chmod(mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    proc = subprocess.run([str(exe), "--version"], capture_output=True, text=True)
    assert proc.returncode == 0, (f"{exe} does not start (exit {proc.returncode}: {proc.stderr.strip()}); it needs "
                                  f"libtbb.so.12: apt-get install libtbb12, as .ci/run does")
    return exe
