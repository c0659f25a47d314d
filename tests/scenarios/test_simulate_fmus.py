"""``ehsm.simulate`` on the project's FMUs (built once for the session, conftest.py): the default scenario's first
3 ms kept in memory are the rows ``ehsm run`` writes, bit for bit, with the same quality report."""
from __future__ import annotations

import csv
import json
import tomllib
from pathlib import Path

import numpy as np

import ehsm
from ehsm.commands.cli import main

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def test_simulate_in_memory_is_ehsm_run_bit_for_bit(fmus, tmp_path, capsys):
    path = SCENARIOS / "default.toml"
    data = tomllib.loads(path.read_text())
    ov = {f"components.{c}.fmu": str(fmus[Path(spec["fmu"]).stem])
          for c, spec in data["components"].items() if "fmu" in spec}
    sets = [a for k, v in ov.items() for a in ("--set", f'{k}="{v}"')]
    assert main(["run", str(path), "--out", str(tmp_path / "cli"), "--set", "experiment.stop=0.003", *sets]) == 0
    capsys.readouterr()
    r = ehsm.simulate(path, overrides=ov, stop=0.003)
    with open(tmp_path / "cli" / "results.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert list(r.timeseries.dtype.names) == rows[0]
    table = np.column_stack([r[n] for n in rows[0]])
    assert np.array_equal(table, np.array([[float(x) for x in row] for row in rows[1:]]))
    assert len(table) > 10
    assert json.loads(json.dumps(r.quality, default=str)) == json.loads((tmp_path / "cli" / "quality.json").read_text())
    assert r.status == "completed" and r.verdict == r.quality["verdict"]
