"""PNG plots of sweep metrics against the swept factors.

``[[sweep.plots]]`` names them (``x`` a factor, ``y`` metrics, ``group`` factors drawn as separate lines).
Without it: for a grid, each named metric (or, when none is named, the final value of each recorded
variable, at most six) against the first factor, one line per combination of the other factors; for random /
LHS samples, each metric against every factor as a scatter. Runs that did not complete are left out.
"""
from __future__ import annotations

import itertools
import json
import re
from pathlib import Path

from .spec import SweepPlot, SweepSpec

MAX_LINES = 12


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


def _label(spec: SweepSpec, name: str) -> str:
    f = next((f for f in spec.factors if f.name == name), None)
    return f"{name} [{f.unit}]" if f is not None and f.unit else name


def plot_sweep(spec: SweepSpec, rows: list[dict], folder: Path) -> dict[str, Path]:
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
        fig, ax = plt.subplots(figsize=(7.5, 4.5))
        markers = itertools.cycle("os^vD<>p*")
        for y in ys:
            for key in (keys if lines else [None]):
                sel = [r for r in ok if r.get(y) is not None
                       and (key is None or _key(r, p.group) == key)]
                if not sel:
                    continue
                if numeric_x:
                    sel.sort(key=lambda r: r[p.x])
                xs = [r[p.x] if numeric_x else json.dumps(r[p.x]) for r in sel]
                label = y if len(ys) > 1 or key is None or not p.group else ""
                if key is not None and p.group:
                    label = (label + " " if label else "") + ", ".join(f"{g} = {v:.4g}" if isinstance(v, float)
                                                                      else f"{g} = {v}" for g, v in zip(p.group, key))
                style = "-" if lines and numeric_x else "none"
                ax.plot(xs, [r[y] for r in sel], linestyle=style, marker=next(markers), markersize=4,
                        label=label or None)
        ax.set_xlabel(_label(spec, p.x))
        ax.set_ylabel(ys[0] if len(ys) == 1 else "metric")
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
