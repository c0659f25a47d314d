"""What ``ehsm run`` tells about a run (issue 31): the step to use when the coupling warns, the control summary of
every closed-loop axis (the default scenario's two axes settle; the literal-gains PID limit-cycles), the plots of
``--plot`` (aligned axes, titles in display units, the set point drawn as the step it is, the two supply traces
distinguishable) and the output interval under ``--step``. Shortened runs of the shipped scenarios on the FMUs built
from the catalogue."""
from __future__ import annotations

import contextlib
import csv
import io
import json
import re

import numpy as np
import pytest

from conftest import HELD, SCENARIOS, fmu_overrides, set_args
from ehsm.commands.cli import main


def _cli(fmus, scenario: str, out, *extra: str) -> tuple[int, str]:
    args = ["run", str(SCENARIOS / scenario), "--out", str(out), *extra]
    for k, v in fmu_overrides(SCENARIOS / scenario, fmus).items():
        args += ["--set", f'{k}="{v}"']
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(args)
    return code, printed.getvalue()


def _rows(path) -> np.ndarray:
    """results.csv as a run's time series (:attr:`ehsm.runner.Result.timeseries`), which the plots read."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    return data.view(np.dtype([(n, np.float64) for n in rows[0]])).reshape(len(data))


@pytest.fixture(scope="module")
def default(fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("default") / "run"
    code, printed = _cli(fmus, "default.toml", out, "--set", "experiment.stop=0.15")
    assert code == 0, printed
    return out, printed


@pytest.fixture(scope="module")
def figures(fmus, default):
    from ehsm.results.plotting import figure
    from ehsm.scenario.system import load_system

    out, _ = default
    system = load_system(SCENARIOS / "default.toml", {**fmu_overrides(SCENARIOS / "default.toml", fmus),
                                                      "experiment.stop": 0.15})
    rows = _rows(out / "results.csv")
    figs = {p.file: figure(system, rows, p) for p in system.plots}
    for f in figs.values():
        f.canvas.draw()
    return figs


def test_the_default_scenarios_axes_settle(default):
    out, printed = default
    control = json.loads((out / "quality.json").read_text())["control"]
    assert [(c["controller"], c["response"], c["set_point"]) for c in control] == [
        ("pid", "motor1.theta", "pid.theta_ref"), ("pdpi", "motor2.theta", "pdpi.theta_ref")]
    for c in control:
        assert c["verdict"] == "ok" and not c["limit_cycle"]["detected"], c
        assert 0 < c["settling_time"] < 0.06 and abs(c["steady_state_error_rel"]) < 0.02
    lines = [x for x in printed.splitlines() if x.startswith("control ")]
    assert len(lines) == 2 and all(": ok: rise " in x for x in lines), printed
    assert lines[0].startswith("control 'pid' (motor1.theta follows the step of pid.theta_ref to 1 rad at 0.05 s)")


def test_the_literal_gains_limit_cycle_is_reported(fmus, tmp_path):
    code, printed = _cli(fmus, "fig14_pid_literal.toml", tmp_path / "run", "--set", "experiment.stop=0.14")
    assert code == 0
    (c,) = json.loads((tmp_path / "run" / "quality.json").read_text())["control"]
    cycle = c["limit_cycle"]
    assert c["verdict"] == "warn" and cycle["detected"] and c["settling_time"] is None
    # docs/validation.md: a limit cycle of about 1 rad around the set point, some 40 ms long
    assert 0.5 < cycle["amplitude"] < 2.0 and 0.03 < cycle["period"] < 0.06, cycle
    (line,) = [x for x in printed.splitlines() if x.startswith("control ")]
    assert "'pid'" in line and ": warn: does not settle: limit cycle of amplitude" in line


def test_the_plots_line_up(figures):
    boxes = {name: tuple(ax.get_window_extent().bounds for ax in f.axes) for name, f in figures.items()}
    assert len(set(boxes.values())) == 1, boxes


def test_the_angle_title_is_in_the_axis_unit(figures):
    fig = figures["angle.png"]
    assert fig.axes[0].get_ylabel().endswith("[deg]")
    assert "1 rad = 57.3 deg set-point step" in fig._suptitle.get_text().replace("\n", " ")


def test_the_set_point_is_drawn_as_a_step_at_its_time(figures):
    (sp,) = [ln for ln in figures["angle.png"].axes[0].get_lines() if "scenario input" in ln.get_label()]
    x, y = np.asarray(sp.get_xdata()), np.asarray(sp.get_ydata())
    assert sp.get_drawstyle() == "steps-post"
    jump = x[np.nonzero(np.diff(y))[0] + 1]
    assert np.allclose(jump, [0.05], rtol=0, atol=1e-12) and y[0] == 0.0 and y[-1] == pytest.approx(np.degrees(1))


def test_the_two_supply_traces_are_distinguishable(figures):
    lines = {ln.get_label().replace("\n", " "): ln for ln in figures["pressures.png"].axes[0].get_lines()}
    pid, pdpi = lines["supply, PID axis"], lines["supply, PD-PI axis"]
    assert np.max(np.abs(np.asarray(pid.get_ydata()) - np.asarray(pdpi.get_ydata()))) < 1.0   # on one another
    assert pid.get_marker() != pdpi.get_marker() and pid.get_markevery() != pdpi.get_markevery()
    assert pdpi.get_zorder() > pid.get_zorder() and pid.get_linestyle() != pdpi.get_linestyle()


def test_step_keeps_the_output_interval(fmus, tmp_path):
    """The scenario records every 1e-4 s (its step): so does --step 2e-5 (decimation 5)."""
    code, printed = _cli(fmus, "default.toml", tmp_path / "run", "--step", "2e-5", "--set", "experiment.stop=0.01")
    assert code == 0, printed
    t = _rows(tmp_path / "run" / "results.csv")["time"]
    assert np.allclose(t, np.arange(101) * 1e-4, rtol=0, atol=1e-12)


def _advice(fmus, tmp_path, step: float) -> tuple[dict, str]:
    """The default scenario's first 0.1 s with the held coupling at ``step`` (the bonds' figures decide: no
    accuracy stated): quality.json and the advice line (None without one)."""
    out = tmp_path / f"H{step:g}"
    code, printed = _cli(fmus, "default.toml", out, "--step", repr(step), "--set", "experiment.stop=0.1",
                         *set_args(HELD))
    assert code == 0, printed
    q = json.loads((out / "quality.json").read_text())
    lines = [x for x in printed.splitlines() if x.startswith("coupling advice: ")]
    assert lines == ([f"coupling advice: {q['advice']}"] if q["advice"] else []), printed
    return q, lines[0] if lines else None


def _advised_step(q: dict, line: str, step: float) -> float:
    """The step the advice names: a 1-2-5 value at or below the first-order estimate step x 1 % / worst residual."""
    m = re.search(r"use a smaller step: this residual is first order in the step, so --step (\S+) \(", line)
    assert m, line
    h = float(m[1])
    worst = max(b["relative_abs_coupling_residual"] for b in q["bonds"])
    assert h <= step * 0.01 / worst and float(f"{h:.0e}") == h and f"{h:.0e}"[0] in "125", (h, worst)
    return h


def test_a_run_that_meets_its_accuracy_gets_no_advice(default):
    out, printed = default
    q = json.loads((out / "quality.json").read_text())
    assert q["advice"] == "" and q["accuracy"]["verdict"] == "ok"
    assert "accuracy: ok" in printed and "advice" not in printed


def test_an_ok_coupling_gets_no_advice(fmus, tmp_path):
    q, line = _advice(fmus, tmp_path, 1e-5)
    assert q["verdict"] == "ok" and q["advice"] == "" and line is None


def test_a_coarse_step_gets_the_step_to_use(fmus, tmp_path):
    """The issue's case: --step 1e-3 exits 0 with a warning, and names a smaller step to try."""
    q, line = _advice(fmus, tmp_path, 1e-3)
    assert q["verdict"] == "warn" and _advised_step(q, line, 1e-3) < 1e-3


def test_the_advised_step_is_ok(fmus, tmp_path):
    q, line = _advice(fmus, tmp_path, 1e-4)
    assert q["verdict"] == "warn"
    fine, line = _advice(fmus, tmp_path, _advised_step(q, line, 1e-4))
    assert fine["verdict"] == "ok" and line is None, fine["bonds"]
