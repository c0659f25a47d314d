"""Run plots (ehsm.results.plotting, issue 16 item 5): display units from the model description, y labels with units,
one panel per dimension on a shared time axis, magnitudes split, set points drawn, labels, no offset notation.

The slaves are ehsm.slaves.mock linear models (y = D u) whose model info declares display units the way this project's
FMUs do (``Pa`` -> ``bar``, ``m`` -> ``mm``), so the values drawn are known exactly."""
from __future__ import annotations

import matplotlib
import numpy as np
import pytest

from ehsm.errors import ScenarioError
from ehsm.slaves.mock import LinearSlave, linear
from ehsm.results.plotting import figure, plot_run
from ehsm.runner import run_scenario
from ehsm.scenario.system import load_system

matplotlib.use("Agg")


def shown(name, **options) -> LinearSlave:
    """A linear mock whose model description declares DisplayUnits (FMI 2.0 UnitDefinitions), as the FMUs do."""
    slave = linear(name, **options)
    slave.info.display_units = {"Pa": (("bar", 1e-5, 0.0),), "m": (("mm", 1e3, 0.0),)}
    return slave


def gain(name: str, d: float, unit: str) -> str:
    return (f"""
[components.{name}]
model = "shown"
options = {{ A = [[0.0]], B = [[0.0]], C = [[0.0]], D = [[{d}]], x0 = [0.0], inputs = ["u"], outputs = ["y"], \
units = {{ u = "{unit}", y = "{unit}" }} }}
""").replace("\\\n", "")


SCENARIO = """
[experiment]
stop = 0.1
step = 0.01
""" + gain("p", 1.0, "Pa") + gain("q", 100.0, "Pa") + gain("l", 1.0, "m") + gain("s", 1.0, "Pa") + """
[[inputs]]
to = "p.u"
signal = "step"
time = 0.05
after = 2e5

[[inputs]]
to = "q.u"
signal = "step"
time = 0.05
after = 2e5

[[inputs]]
to = "l.u"
signal = "step"
time = 0.03
after = 0.002

[[inputs]]
to = "s.u"
signal = "sine"
amplitude = 100.0
frequency = 20.0
offset = 2e7

[[plots]]
title = "pressure and length"
variables = ["p.y", "l.y"]
file = "dims.png"

[[plots]]
title = "small and large pressure"
variables = ["p.y", "q.y"]
labels = ["small pressure", "large pressure"]
file = "split.png"

[[plots]]
title = "a small ripple on 200 bar"
variables = ["s.y"]
units = ["Pa"]
file = "ripple.png"
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plots")
    path = folder / "plots.toml"
    path.write_text(SCENARIO)
    res = run_scenario(path, folder / "out", models={"shown": shown})
    assert res.status == "completed", res.reason
    return load_system(path, models={"shown": shown}), res.timeseries, folder / "out"


def _figure(run, k):
    system, ts, _ = run
    fig = figure(system, ts, system.plots[k])
    fig.canvas.draw()
    return fig


def _lines(ax) -> dict[str, object]:
    return {line.get_label().replace("\n", " "): line for line in ax.get_lines()}


def test_one_panel_per_dimension_in_display_units_with_the_set_points(run):
    fig = _figure(run, 0)
    top, bottom = fig.axes
    assert top.get_shared_x_axes().joined(top, bottom)
    assert top.get_ylabel().endswith("[bar]") and bottom.get_ylabel().endswith("[mm]")
    lines = _lines(top)
    assert np.max(lines["p.y"].get_ydata()) == pytest.approx(2.0, rel=1e-12)          # 2e5 Pa shown in bar
    # p.u and q.u get the same step: one set-point line for both, dashed, beside p.y
    (setpoint,) = [k for k in lines if "scenario input to" in k]
    assert "p.u" in setpoint and "q.u" in setpoint and lines[setpoint].get_linestyle() == "--"
    assert np.max(lines[setpoint].get_ydata()) == pytest.approx(2.0, rel=1e-12)
    length = _lines(bottom)
    assert np.max(length["l.y"].get_ydata()) == pytest.approx(2.0, rel=1e-12)         # 0.002 m shown in mm
    assert any("scenario input to l.u" in k for k in length) and not any("p.u" in k for k in length)


def test_magnitudes_a_factor_100_apart_get_their_own_panels_and_labels(run):
    fig = _figure(run, 1)
    assert len(fig.axes) == 2 and all(ax.get_ylabel().endswith("[bar]") for ax in fig.axes)
    small, large = (set(_lines(ax)) for ax in fig.axes)
    assert "small pressure" in small and "large pressure" in large
    # the 2 bar step drives the small panel's variable; the 200 bar sine of s.u fits only the large one
    assert any("input to p.u" in k for k in small) and not any("s.u" in k for k in small)
    assert any("input to s.u" in k for k in large) and not any("p.u" in k for k in large)


def test_no_offset_notation_and_the_chosen_unit(run):
    fig = _figure(run, 2)
    (ax,) = fig.axes
    assert ax.get_ylabel().endswith("[Pa]")
    assert ax.yaxis.get_offset_text().get_text() == ""
    ticks = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
    values = [float(t.replace("\u2212", "-")) for t in ticks]
    assert values and all(1.99e7 < v < 2.01e7 for v in values), ticks      # full values, no 1e7 or offset


def test_identical_traces_stay_visible(run):
    """The same variable twice: the second line differs in style and width, so it cannot hide the first."""
    from ehsm.scenario.system import Plot

    system, ts, _ = run
    p_y = system.plots[0].variables[0]
    fig = figure(system, ts, Plot("twice", [p_y, p_y], "twice.png", ["first", "second"]))
    lines = _lines(fig.axes[0])
    first, second = lines["first"], lines["second"]
    assert first.get_linestyle() != second.get_linestyle() and first.get_linewidth() > second.get_linewidth()
    assert second.get_zorder() > first.get_zorder()
    # markers of different shapes, at different places along the lines
    assert first.get_marker() != second.get_marker() and first.get_markevery() != second.get_markevery()


def test_plot_run_writes_the_files(run):
    system, ts, out = run
    files = plot_run(system, ts, out)
    assert [f.name for f in files] == ["dims.png", "split.png", "ripple.png"]
    assert all(f.stat().st_size > 1000 for f in files)


@pytest.mark.parametrize("extra, key, message", [
    ('labels = ["only one"]\n', "plots[0].labels", "expected 2 strings, one per variable"),
    ('units = ["furlong"]\n', "plots[0].units[0]", "unknown symbol 'furlong'"),
])
def test_bad_labels_and_units_are_refused(tmp_path, extra, key, message):
    path = tmp_path / "bad.toml"
    path.write_text(SCENARIO.replace('file = "dims.png"\n', 'file = "dims.png"\n' + extra))
    with pytest.raises(ScenarioError) as err:
        load_system(path, models={"shown": shown})
    assert any(p.key == key and message in p.message for p in err.value.problems), err.value


def _boxes(fig) -> list[tuple[float, ...]]:
    """Each panel's box in pixels: x0, x1 and height."""
    fig.canvas.draw()
    return [tuple(round(v, 6) for v in (b.x0, b.x1, b.height)) for b in (ax.get_window_extent() for ax in fig.axes)]


def test_the_plots_line_up(run):
    """Fixed figure width and margins: every panel of every plot has the same left and right edges and height,
    the one-panel plots the same box, and nothing drawn (tick labels, y labels, legends, title) leaves the
    figure."""
    system, ts, _ = run
    figs = [figure(system, ts, p) for p in system.plots]
    boxes = [_boxes(f) for f in figs]
    assert len({b for panels in boxes for b in panels}) == 1, boxes
    singles = [f for f in figs if len(f.axes) == 1]
    assert len({tuple(f.axes[0].get_window_extent().bounds) for f in singles}) == 1
    for f in figs:
        page = f.bbox
        renderer = f.canvas.get_renderer()
        drawn = [ax.get_tightbbox(renderer) for ax in f.axes] + [ax.get_legend().get_window_extent(renderer)
                                                                 for ax in f.axes] + [f._suptitle.get_window_extent()]
        assert all(page.x0 <= b.x0 and b.x1 <= page.x1 and page.y0 <= b.y0 and b.y1 <= page.y1 for b in drawn)


def test_titles_are_in_display_units(run):
    """A quantity in the title (or a label) in another unit of a panel's dimension gets its value in the panel's
    unit; a quantity of no panel's dimension, or a number followed by a word that is no unit, is left alone."""
    from ehsm.scenario.system import Plot

    system, ts, _ = run
    title = "2e5 Pa step of 1 line at 0.05 s, 2 mm"
    fig = figure(system, ts, Plot(title, list(system.plots[0].variables), "t.png", ["p at 2e5 Pa", "l of 0.002 m"]))
    assert fig._suptitle.get_text().replace("\n", " ") == "2e5 Pa = 2 bar step of 1 line at 0.05 s, 2 mm"
    # legend labels too, each in its own panel's unit
    assert "p at 2e5 Pa = 2 bar" in _lines(fig.axes[0]) and "l of 0.002 m = 2 mm" in _lines(fig.axes[1])


def test_a_step_is_drawn_at_its_time_as_held(tmp_path):
    """Recorded every 4th step (0.04 s), a step at 0.05 s is drawn as a jump at 0.05 s (the first communication
    point at or after it, where the slave sees it), not as a ramp from the sample at 0.04 s; the sine is held at
    every communication point (0.01 s), as the slave receives it."""
    path = tmp_path / "coarse.toml"
    path.write_text(SCENARIO + "\n[recording]\ndecimation = 4\n")
    res = run_scenario(path, tmp_path / "out", models={"shown": shown})
    system = load_system(path, models={"shown": shown})
    lines = _lines(figure(system, res.timeseries, system.plots[0]).axes[0])
    step = next(v for k, v in lines.items() if "input to p.u" in k)
    assert step.get_drawstyle() == "steps-post"
    x, y = np.asarray(step.get_xdata()), np.asarray(step.get_ydata())
    assert 0.05 in np.round(x, 12) and 0.04 in np.round(x, 12)
    assert y[np.isclose(x, 0.04)][0] == 0.0 and y[np.isclose(x, 0.05)][0] == pytest.approx(2.0)
    sine = next(v for k, v in _lines(figure(system, res.timeseries, system.plots[1]).axes[1]).items()
                if "input to s.u" in k)
    assert sine.get_drawstyle() == "steps-post"
    assert np.allclose(sine.get_xdata(), np.arange(11) * 0.01)
