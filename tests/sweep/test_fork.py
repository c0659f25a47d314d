"""Forked sweeps (issue 20): ``[sweep] fork_at`` runs the shared prefix once, every variant continues from its
checkpoint. Each variant's results equal the same variant run from t = 0, bit for bit: unchanged for a change
that acts only after the fork (an input step at the fork time), and with the change made by an event at the fork
time for a parameter (which a run from zero would otherwise have from the start). Resumable as any sweep; what
cannot change at the fork is refused before anything runs (a fixed FMU parameter:
tests/scenarios/test_checkpoint_fmus.py)."""
from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from ehsm.errors import ScenarioError
from ehsm.runner import run_scenario
from ehsm.sweep import run_sweep
from sweep_helpers import lag

FORK_AT = 0.05
FORKED = f"""
[sweep]
fork_at = {FORK_AT}
[[sweep.factors]]
input = "lag.u"
field = "after"
name = "u"
values = [0.5, 1.0, 1.5, 2.0]
[[sweep.factors]]
key = "components.acc.parameters.bias_z"
name = "bias"
values = [0.0, 0.25]
[[sweep.metrics]]
name = "z_end"
kind = "value_at"
variable = "acc.z"
time = 0.2
"""


def test_forked_sweep_equals_the_variants_run_from_zero(scenario, tmp_path, client):
    path = scenario(lag(FORKED, stop=0.2, algorithm="adaptive").replace(
        'algorithm = "adaptive"', 'algorithm = "adaptive"\noptions = { rtol = 0.05, max_step = 0.016 }'))
    out = tmp_path / "sweep"
    res = run_sweep(path, out, client=client, plots=False)
    assert res.counts() == {"completed": 8} and len(res.ran) == 8
    prefix = json.loads((out / "fork" / "status.json").read_text())
    assert prefix["status"] == "stopped" and Path(prefix["checkpoint"]).is_file()
    base = tomllib.loads(path.read_text())["inputs"]
    for row in res.rows:
        status = json.loads((out / "runs" / row["run_id"] / "status.json").read_text())
        assert status["forked_at"] == pytest.approx(FORK_AT, abs=1e-12)
        inputs = [dict(e, after=row["u"]) for e in base]
        events = [{"time": status["forked_at"], "set": {"acc.bias_z": row["bias"]}}]
        ref = run_scenario(path, tmp_path / "ref" / row["run_id"], overrides={"inputs": inputs, "events": events})
        forked = (out / "runs" / row["run_id"] / "results.csv").read_bytes()
        assert forked == (ref.out_dir / "results.csv").read_bytes(), row
        if row["bias"] == 0.0:    # the fork changes nothing before its time: the plain run from zero
            plain = run_scenario(path, tmp_path / "plain" / row["run_id"], overrides={"inputs": inputs})
            assert forked == (plain.out_dir / "results.csv").read_bytes(), row
    # resumable as any sweep: the finished variants and the prefix are kept
    stamp = (out / "fork" / "status.json").stat().st_mtime_ns
    victim = res.rows[3]["run_id"]
    (out / "runs" / victim / "status.json").unlink()
    again = run_sweep(path, out, client=client, plots=False)
    assert again.ran == [victim] and len(again.skipped) == 7 and again.counts() == {"completed": 8}
    assert (out / "fork" / "status.json").stat().st_mtime_ns == stamp
    timing = ("wall_time_s", "cpu_time_s")
    assert [{k: v for k, v in r.items() if k not in timing} for r in again.rows] == \
        [{k: v for k, v in r.items() if k not in timing} for r in res.rows]


def test_what_cannot_change_at_the_fork_is_refused(scenario, tmp_path):
    path = scenario(lag(FORKED.replace('key = "components.acc.parameters.bias_z"', 'key = "experiment.step"')
                        .replace("values = [0.0, 0.25]", "values = [0.001, 0.002]")))
    with pytest.raises(ScenarioError, match=r"'experiment.step' is fixed at the fork"):
        run_sweep(path, tmp_path / "x", plots=False)
