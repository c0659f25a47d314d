"""Helpers of the report's document: columns of a run, errors on the reference's grid, number and table
formatting, and the figures' style and atomic saving."""
from __future__ import annotations

import math
from pathlib import Path



def col(r: dict, name: str):
    return r["columns"][name]


def on_grid(t_ref, t, y):
    import numpy as np
    return np.interp(t_ref, t, y)


def angle_errors(cs: dict, var: str, ref: dict) -> tuple[float, float]:
    """(max, final) |theta_cosim - theta_ref| in rad on the reference's time points."""
    import numpy as np
    tc = col(cs, "time")
    t = col(ref, "time")
    keep = t <= tc[-1] + 1e-12
    e = np.abs(on_grid(t[keep], tc, col(cs, var)) - col(ref, "theta")[keep])
    return float(e.max()), float(e[-1])


def fmt(v, f="{:.3g}") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f.format(v)


def table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


# --- figures ----------------------------------------------------------------------------------------------------
def figure_style():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"figure.dpi": 110, "axes.grid": True, "grid.alpha": 0.35, "font.size": 9,
                         "legend.fontsize": 8, "axes.titlesize": 10, "lines.linewidth": 1.4})
    return plt


def write_atomic(path: Path, write) -> None:
    """``write(tmp)`` then rename into place: a file of the report is complete or as it was before."""
    from ehsm.files import write_atomic as atomic

    atomic(path, write)


def save_figure(fig, figdir: Path, name: str) -> str:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    try:
        write_atomic(figdir / name, lambda tmp: fig.savefig(tmp, dpi=110))
    finally:
        plt.close(fig)
    return f"validation/{name}"
