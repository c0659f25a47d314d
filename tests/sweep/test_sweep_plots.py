"""Sweep plots carry units (issue 16, item 5): metrics of a variable in its display unit, times in s, overshoot in
%, integrals in unit.s, factors in the display unit of the parameter or input they set. The slaves declare display
units (Pa -> bar) the way this project's FMUs do."""
from __future__ import annotations

import pytest

from ehsm.slaves.mock import LinearSlave, linear
from ehsm.sweep import load_sweep
from ehsm.sweep.plots import factor_scale, metric_scale, plot_sweep
from ehsm.scenario.system import load_system
from sweep_helpers import lag

SWEEP = """
[sweep]
[[sweep.factors]]
input = "lag.u"
field = "after"
name = "u"
unit = "Pa"
values = [1e5, 2e5]
[[sweep.factors]]
key = "components.lag.parameters.bias_y"
name = "bias"
unit = "Pa"
values = [0.0, 5e4]
[[sweep.factors]]
input = "lag.u"
field = "time"
name = "t_step"
unit = "s"
values = [0.05]
[[sweep.metrics]]
name = "y_ss"
kind = "steady"
variable = "lag.y"
[[sweep.metrics]]
name = "rise"
kind = "rise_time"
variable = "lag.y"
start = 0.05
[[sweep.metrics]]
name = "over"
kind = "overshoot"
variable = "lag.y"
start = 0.05
[[sweep.metrics]]
name = "area"
kind = "integral"
variable = "lag.y"
"""


def shown(name, **options) -> LinearSlave:
    slave = linear(name, **options)
    slave.info.display_units = {"Pa": (("bar", 1e-5, 0.0),)}
    return slave


@pytest.fixture
def sweep(scenario):
    text = lag(SWEEP, lag_extra=', units = { u = "Pa", y = "Pa", bias_y = "Pa" }').replace(
        'model = "ehsm.slaves.mock:linear"', 'model = "shown"', 1)
    path = scenario(text)
    return load_sweep(path), load_system(path, models={"shown": shown})


def test_metric_axes_name_the_metric_and_its_display_unit(sweep):
    spec, system = sweep
    y_ss = metric_scale(spec, system, "y_ss")
    assert y_ss.label == "y_ss: steady of lag.y [bar]" and y_ss.value(2e5) == pytest.approx(2.0, rel=1e-12)
    assert metric_scale(spec, system, "rise").label == "rise: rise time of lag.y [s]"
    over = metric_scale(spec, system, "over")
    assert over.label.endswith("[%]") and over.value(0.2) == pytest.approx(20.0)
    assert metric_scale(spec, system, "area").label.endswith("[Pa.s]")
    final = metric_scale(spec, system, "final(lag.y)")
    assert final.label == "final(lag.y) [bar]" and final.value(1e5) == pytest.approx(1.0)


def test_factor_axes_and_group_labels_in_display_units(sweep):
    spec, system = sweep
    u = factor_scale(spec, system, "u")
    assert u.label == "u [bar]" and u.value(2e5) == pytest.approx(2.0)
    bias = factor_scale(spec, system, "bias")
    assert bias.label == "bias [bar]" and bias.text(5e4) == "0.5 bar"
    assert factor_scale(spec, system, "t_step").label == "t_step [s]"      # a time field keeps its own unit


def test_plot_sweep_writes_a_plot_with_and_without_the_system(sweep, tmp_path):
    spec, system = sweep
    rows = [{"run_id": f"r{k}", "status": "completed", "u": u, "bias": b, "t_step": 0.05, "y_ss": u + b,
             "rise": 0.2, "over": 0.0, "area": 0.1 * u, "final(lag.y)": u + b}
            for k, (u, b) in enumerate([(1e5, 0.0), (2e5, 0.0), (1e5, 5e4), (2e5, 5e4)])]
    with_units = plot_sweep(spec, rows, tmp_path / "a", system)
    without = plot_sweep(spec, rows, tmp_path / "b")
    assert with_units and len(with_units) == len(without)
    assert all(p.stat().st_size > 1000 for p in with_units.values())
