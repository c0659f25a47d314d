"""PNG plots of sweep metrics against the swept factors.

``[[sweep.plots]]`` names them (``x`` a factor, ``y`` metrics, ``group`` factors drawn as separate lines).
Without it: for a grid, each named metric (or, when none is named, the final value of each recorded
variable, at most six) against the first factor, one line per combination of the other factors; for random /
LHS samples, each metric against every factor as a scatter. Runs that did not complete are left out.

With the validated system at hand (``system``, as :func:`ehsm.sweep.execute.run_sweep` passes it), axes carry
units from the model descriptions, shown in their display units (:mod:`ehsm.results.plotting`): a metric of a variable
in the variable's display unit (``steady``, ``mean``, ``rms``, ``value_at``, ``final``, ``max``, ``min``), ``integral``
in the unit times s, times in s, ``overshoot`` in %; a factor in the display unit of the parameter or input it sets
when its declared ``unit`` has that dimension, else in its declared unit.
"""
from __future__ import annotations

import itertools
import json
import re
from pathlib import Path

from ehsm.sweep.spec import SweepPlot, SweepSpec

MAX_LINES = 12
TIME_KINDS = ("crossing_time", "rise_time", "settling_time")
SAME_UNIT_KINDS = ("steady", "mean", "rms", "value_at", "final", "max", "min")


class Scale:
    """How one sweep quantity is shown: a label with its unit and the conversion of its values."""

    def __init__(self, label: str, convert=lambda v: v, unit: str = ""):
        self.label, self.convert, self.unit = label, convert, unit

    def value(self, v):
        return self.convert(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v

    def text(self, v) -> str:
        v = self.value(v)
        number = f"{v:.4g}" if isinstance(v, float) else f"{v}"
        return f"{number} {self.unit}".strip()


def _variable(system, name: str):
    comp, _, var = str(name).partition(".")
    c = system.components.get(comp) if system is not None else None
    return (c.info, c.info.variables[var]) if c is not None and var in c.info.variables else (None, None)


def _shown(info, var, unit: str | None = None) -> tuple[str, object]:
    """(display unit, values in ``unit`` (default: the variable's) -> display values) of a variable."""
    from ehsm.results.plotting import display_unit, unit_dimension

    shown = display_unit(info, var)
    dim = unit_dimension(info, unit or var.unit)
    if dim is None or shown.dimension is None or not dim.same_dimension(shown.dimension):
        return unit or var.unit or "", lambda v: v
    return shown.name, lambda v: shown.from_si(dim.factor * v + dim.offset)


def metric_scale(spec: SweepSpec, system, name: str) -> Scale:
    """Label and unit of a metric column: a named ``[[sweep.metrics]]`` entry or ``final(v)`` / ``max(v)`` /
    ``min(v)``."""
    m = next((m for m in spec.metrics if m.name == name), None)
    kind, variable = (m.kind, m.variable) if m is not None else (name.partition("(")[0], name.partition("(")[2][:-1])
    info, var = _variable(system, variable)
    what = f"{kind.replace('_', ' ')} of {variable}" if m is not None else name
    if kind in TIME_KINDS:
        unit, convert = "s", (lambda v: v)
    elif kind == "overshoot":
        unit, convert = "%", (lambda v: 100.0 * v)
    elif var is None:
        unit, convert = "", (lambda v: v)
    elif kind == "integral":
        unit, convert = (f"{var.unit}.s" if var.unit else "s"), (lambda v: v)
    elif kind in SAME_UNIT_KINDS:
        unit, convert = _shown(info, var)
    else:
        unit, convert = "", (lambda v: v)
    label = f"{name}: {what}" if m is not None else what
    return Scale(f"{label} [{unit}]" if unit else label, convert, unit)


def factor_scale(spec: SweepSpec, system, name: str) -> Scale:
    """Label and unit of a factor: the display unit of what it sets when the declared unit fits, else that unit."""
    f = next((f for f in spec.factors if f.name == name), None)
    if f is None:
        return Scale(name)
    target = None
    if f.key is not None and f.key.startswith("components."):
        parts = f.key.split(".")
        if len(parts) == 4 and parts[2] == "parameters":
            target = f"{parts[1]}.{parts[3]}"
    elif f.input is not None and f.field in ("value", "after", "before", "start", "stop", "amplitude", "offset"):
        target = f.input
    info, var = _variable(system, target) if target else (None, None)
    unit, convert = (_shown(info, var, f.unit) if var is not None and f.unit else (f.unit, lambda v: v))
    return Scale(f"{name} [{unit}]" if unit else name, convert, unit)


def _key(r: dict, group) -> tuple:
    """Hashable values of the group factors of a row (an array value becomes its JSON text)."""
    return tuple(json.dumps(r.get(g)) if isinstance(r.get(g), list) else r.get(g) for g in group)


def _safe(name: str) -> str:
    return re.sub(r"[^\w.-]+", "_", name).strip("_") or "metric"


def _default_plots(spec: SweepSpec, rows: list[dict]) -> list[SweepPlot]:
    names = [m.name for m in spec.metrics]
    if not names and rows:
        names = [k for r in rows for k in r if k.startswith("final(")]
        names = list(dict.fromkeys(names))[:6]
    f0 = spec.factors[0]
    if all(not f.sampled for f in spec.factors):
        group = tuple(f.name for f in spec.factors[1:])
        return [SweepPlot(f0.name, (n,), group, f"{n} against {f0.name}", f"{_safe(n)}_vs_{_safe(f0.name)}.png")
                for n in names]
    return [SweepPlot(f.name, (n,), (), f"{n} against {f.name}", f"{_safe(n)}_vs_{_safe(f.name)}.png")
            for n in names for f in spec.factors]


def plot_sweep(spec: SweepSpec, rows: list[dict], folder: Path, system=None) -> dict[str, Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r["status"] in ("completed", "stopped")]
    if not ok:
        return {}
    folder.mkdir(parents=True, exist_ok=True)
    files = {}
    for k, p in enumerate(spec.plots or _default_plots(spec, rows)):
        ys = [y for y in p.y if any(r.get(y) is not None for r in ok)]
        if not ys:
            continue
        numeric_x = all(isinstance(r.get(p.x), (int, float)) and not isinstance(r.get(p.x), bool) for r in ok)
        keys = sorted({_key(r, p.group) for r in ok}, key=str)
        lines = len(keys) <= MAX_LINES and any(not f.sampled for f in spec.factors if f.name == p.x)
        fig, ax = plt.subplots(figsize=(8.5, 4.8))
        markers = itertools.cycle("os^vD<>p*")
        xs_scale = factor_scale(spec, system, p.x)
        groups = [factor_scale(spec, system, g) for g in p.group]
        ys_scale = {y: metric_scale(spec, system, y) for y in ys}
        for y in ys:
            for key in (keys if lines else [None]):
                sel = [r for r in ok if r.get(y) is not None
                       and (key is None or _key(r, p.group) == key)]
                if not sel:
                    continue
                if numeric_x:
                    sel.sort(key=lambda r: r[p.x])
                xs = [xs_scale.value(r[p.x]) if numeric_x else json.dumps(r[p.x]) for r in sel]
                label = y if len(ys) > 1 or key is None or not p.group else ""
                if key is not None and p.group:
                    label = (label + " " if label else "") + ", ".join(
                        f"{g} = {scale.text(v)}" for g, scale, v in zip(p.group, groups, key))
                style = "-" if lines and numeric_x else "none"
                ax.plot(xs, [ys_scale[y].value(r[y]) for r in sel], linestyle=style, marker=next(markers),
                        markersize=4, label=label or None)
        ax.set_xlabel(xs_scale.label)
        units = {ys_scale[y].unit for y in ys}
        ax.set_ylabel(ys_scale[ys[0]].label if len(ys) == 1 else
                      f"metric [{units.pop()}]" if len(units) == 1 and "" not in units else "metric")
        ax.ticklabel_format(axis="y", useOffset=False)
        if numeric_x:
            ax.ticklabel_format(axis="x", useOffset=False)
        ax.set_title(p.title)
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize="small")
        fig.tight_layout()
        path = folder / p.file
        fig.savefig(path, dpi=120)
        plt.close(fig)
        files[f"plot{k}"] = path
    return files
