"""Gather the status files of a sweep's runs into one table (CSV always, Parquet when pyarrow is installed).

The table is rebuilt from disk every time, so it is the same whether the runs were made in this invocation
or an earlier one. Numbers are written in their shortest round-trip form (``repr``): reading a cell back with
``float`` gives the value the run computed, bit for bit. A missing value (a failed run, a metric that does
not exist for the signal) is an empty cell.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

from ehsm.sweep.spec import SweepSpec
from ehsm.sweep.worker import read_status

HEAD = ("run_id", "status")
TAIL = ("reason", "error", "final_time", "wall_time_s", "cpu_time_s", "folder")


def gather(spec: SweepSpec, runs: Path) -> tuple[list[dict], list[str]]:
    """One row per variant in the spec's order; a variant without a status file has status ``missing``."""
    rows, metric_cols = [], [m.name for m in spec.metrics]
    for v in spec.variants:
        st = read_status(runs / v.run_id) or {"status": "missing", "metrics": {}}
        row = {"run_id": v.run_id, "status": st["status"], **v.values}
        metrics = st.get("metrics") or {}
        for k in metrics:
            if k not in metric_cols:
                metric_cols.append(k)
        row.update(metrics)
        msg = st.get("message") or ""
        row.update(reason=st.get("reason", ""), error=" | ".join(ln.strip() for ln in msg.splitlines() if ln.strip())
                   if st["status"] not in ("completed", "stopped") else "",
                   final_time=st.get("final_time"), wall_time_s=st.get("wall_time_s"),
                   cpu_time_s=st.get("cpu_time_s"),
                   folder=str(Path("runs") / v.run_id))
        rows.append(row)
    columns = list(HEAD) + [f.name for f in spec.factors] + metric_cols + list(TAIL)
    return rows, columns


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if v != v else repr(v)
    if isinstance(v, (int, str)):
        return str(v)
    return json.dumps(v)


def write_table(rows: list[dict], columns: list[str], out: Path) -> dict[str, Path]:
    files = {"csv": out / "summary.csv"}
    with open(files["csv"], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([_cell(r.get(c)) for c in columns])
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return files
    data = {}
    for c in columns:
        col = [r.get(c) for r in rows]
        present = [v for v in col if v is not None]
        if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
            data[c] = [None if v is None else float(v) for v in col]
        elif len({type(v) for v in present}) <= 1:
            data[c] = col
        else:
            data[c] = [None if v is None else _cell(v) for v in col]
    pq.write_table(pa.table(data), out / "summary.parquet")
    files["parquet"] = out / "summary.parquet"
    return files


def read_table(path: Path) -> list[dict]:
    """Read ``summary.csv`` back: numbers as float, empty cells as None, other cells as text."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    out = []
    for r in rows:
        d = {}
        for k, v in r.items():
            if v == "":
                d[k] = None
            else:
                try:
                    d[k] = float(v) if k not in ("run_id", "status", "reason", "error", "folder") else v
                except ValueError:
                    d[k] = v
        out.append(d)
    return out
