"""``ehsm.simulate``, the public API: the same time series as ``ehsm run``, bit for bit, written or kept in memory,
with the status, quality verdicts and manifest of the run."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import ehsm
from ehsm.commands.cli import main
from ehsm.errors import ScenarioError

from master_helpers import oscillator

SCHEMES = {"jacobi": "", "gauss-seidel": "", "iterative": "", "variable": "options = { rtol = 1e-3 }",
           "adaptive": "options = { rtol = 1e-3, max_step = 0.8 }"}


def _csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


@pytest.mark.parametrize("algorithm", sorted(SCHEMES))
def test_simulate_gives_the_results_of_ehsm_run_bit_for_bit(scenario, tmp_path, capsys, algorithm):
    path = scenario(oscillator(algorithm, 0.1, stop=2.0, extra=SCHEMES[algorithm]))
    assert main(["run", str(path), "--out", str(tmp_path / "cli"), "--step", "0.05"]) == 0
    capsys.readouterr()
    written = ehsm.simulate(path, step=0.05, out=tmp_path / "api")
    kept = ehsm.simulate(path, step=0.05)
    cli_csv = (tmp_path / "cli" / "results.csv").read_bytes()
    assert (tmp_path / "api" / "results.csv").read_bytes() == cli_csv
    header, rows = _csv(tmp_path / "cli" / "results.csv")
    for r in (written, kept):
        assert r.status == "completed" and r.ok and r.exit_code == 0
        assert list(r.timeseries.dtype.names) == header
        table = np.column_stack([r.timeseries[n] for n in header])
        assert table.shape == rows.shape and np.array_equal(table, rows)   # exact: repr round-trips a double
    assert kept.out_dir is None and kept.files == {}
    cli_quality = json.loads((tmp_path / "cli" / "quality.json").read_text())
    assert json.loads(json.dumps(kept.quality, default=str)) == cli_quality
    cli_manifest = json.loads((tmp_path / "cli" / "manifest.json").read_text())
    for key in ("scenario", "components", "master", "status", "steps", "line_delays", "checkpoints"):
        assert json.loads(json.dumps(kept.manifest[key], default=str)) == cli_manifest[key], key
    assert kept.steps == cli_manifest["steps"] > 0


def test_result_columns_and_arguments(scenario):
    """Time series by name; ``stop`` and ``record`` as their scenario keys; the analytic oscillator values."""
    path = scenario(oscillator("gauss-seidel", 0.01, stop=1.0))
    r = ehsm.simulate(path, stop=0.5, record=["a.y"])
    assert r.timeseries.dtype.names == ("time", "a.y")
    assert r["time"][-1] == pytest.approx(0.5, abs=1e-12)
    assert np.max(np.abs(r["a.y"] - np.cos(r["time"]))) < 0.01
    assert r.verdict == "ok" and r.manifest["scenario"]["overrides"] == {"experiment.stop": 0.5,
                                                                      "recording.variables": ["a.y"]}


def test_a_failed_run_is_a_result_and_an_invalid_scenario_an_error(scenario, tmp_path):
    text = oscillator("jacobi", 0.1, stop=1.0).replace('outputs = ["y"] }\n    [components.b]',
                                                       'outputs = ["y"], fail_at = 0.6 }\n    [components.b]', 1)
    r = ehsm.simulate(scenario(text))
    assert r.status == "failed" and r.exit_code == 1 and not r.ok
    assert r["time"][-1] == pytest.approx(0.6, abs=1e-12)    # the rows up to the failing step are kept
    assert r.reason.startswith("component 'a': fmi2DoStep returned Error at t = 0.6 s"), r.reason
    with pytest.raises(ScenarioError, match="experiment.step"):
        ehsm.simulate(scenario(oscillator("jacobi", 0.1)), step=-1.0)
    with pytest.raises(ValueError, match="plot, checkpoints write"):
        ehsm.simulate(scenario(oscillator("jacobi", 0.1)), plot=True, checkpoints={"at": [0.5]})
