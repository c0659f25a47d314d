"""Sweeps on a two-worker local Dask cluster: the gathered table equals runs made one by one, failures stay
isolated and recorded, and a rerun resumes from the status files on disk."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from ehsm.runner import run_scenario
from ehsm.sweep import load_sweep, run_sweep
from ehsm.sweep.gather import read_table
from sweep_helpers import lag

GRID = """
[sweep]
[[sweep.factors]]
input = "lag.u"
field = "after"
name = "u"
values = [0.5, 1.0, 2.0]
[[sweep.factors]]
key = "experiment.algorithm"
values = ["jacobi", "gauss-seidel"]
[[sweep.metrics]]
name = "y_ss"
kind = "steady"
variable = "lag.y"
window = 0.05
[[sweep.metrics]]
name = "rise"
kind = "rise_time"
variable = "lag.y"
start = 0.05
[[sweep.metrics]]
name = "z_half"
kind = "value_at"
variable = "acc.z"
time = 0.25
"""


def test_grid_table_equals_runs_made_one_by_one(scenario, tmp_path, client):
    """Determinism: each row of summary.csv, read back as text, equals exactly (==) what run_scenario gives
    for the same overrides in this process, and each run's results.csv is byte-identical."""
    path = scenario(lag(GRID))
    res = run_sweep(path, tmp_path / "sweep", client=client)
    assert res.counts() == {"completed": 6} and len(res.ran) == 6
    table = read_table(res.files["csv"])
    spec = load_sweep(path)
    assert [r["run_id"] for r in table] == [v.run_id for v in spec.variants]
    worker_pids = set(client.run(os.getpid).values())
    pids = set()
    for row, v in zip(table, spec.variants):
        folder = tmp_path / "sweep" / row["folder"]
        st = json.loads((folder / "status.json").read_text())
        pids.add(st["pid"])
        one = run_scenario(path, tmp_path / "one" / v.run_id, overrides=st["overrides"], progress=False)
        t = one["time"]
        assert row["u"] == v.values["u"] and row["experiment.algorithm"] == v.values["experiment.algorithm"]
        for m in spec.metrics:
            assert row[m.name] == m.evaluate(t, one[m.variable])
        for name in ("lag.y", "acc.z"):
            y = one[name]
            assert row[f"final({name})"] == y[-1]
            assert row[f"max({name})"] == np.max(y) and row[f"min({name})"] == np.min(y)
        assert (folder / "results.csv").read_bytes() == (one.out_dir / "results.csv").read_bytes()
        assert json.loads((folder / "manifest.json").read_text())["status"] == "completed"
    # against the analytic lag response y = u (1 - exp(-(t - 0.05) / tau)), tau = 0.1 (the mock integrates
    # exactly with the input held, so the recorded points are exact): y_ss is its mean over [0.45, 0.5],
    # u (1 - tau / 0.05 (e^-4 - e^-4.5)), to the trapezoidal error (dt^2 / 12) |y''| ~ 1e-6 relative;
    # the rise time between 10 % and 90 % of y_ss is tau ln((u - 0.1 y_ss) / (u - 0.9 y_ss)), to the linear
    # interpolation error dt^2 / (8 tau) ~ 1.3e-6 s (tolerance 1e-5 s)
    for row in table:
        u, tau = row["u"], 0.1
        y_ss = u * (1 - tau / 0.05 * (np.exp(-4.0) - np.exp(-4.5)))
        assert abs(row["y_ss"] - y_ss) < 1e-6 * u
        assert abs(row["rise"] - tau * np.log((u - 0.1 * y_ss) / (u - 0.9 * y_ss))) < 1e-5
    assert pids <= worker_pids and os.getpid() not in pids and len(pids) == 2
    assert (tmp_path / "sweep" / "plots").is_dir() and list((tmp_path / "sweep" / "plots").glob("*.png"))


FAIL = """
[sweep]
[[sweep.factors]]
key = "components.lag.options.fail_at"
name = "fail_at"
values = [10.0, 0.25, 20.0, 30.0]
"""


def test_a_failing_variant_is_recorded_and_the_others_finish(scenario, tmp_path, client):
    res = run_sweep(scenario(lag(FAIL)), tmp_path / "sweep", client=client)
    by = {r["fail_at"]: r for r in read_table(res.files["csv"])}
    assert [by[v]["status"] for v in (10.0, 20.0, 30.0)] == ["completed"] * 3
    bad = by[0.25]
    assert bad["status"] == "failed"
    assert "fmi2DoStep" in bad["error"] and "failure injected at t >= 0.25" in bad["error"]
    assert bad["final_time"] == 0.25 and bad["final(lag.y)"] is None
    err = json.loads((tmp_path / "sweep" / bad["folder"] / "error.json").read_text())
    assert err["error"]["component"] == "lag" and err["error"]["function"] == "fmi2DoStep"
    assert not res.ok
    again = run_sweep(scenario(lag(FAIL)), tmp_path / "sweep", client=client)
    assert again.ran == []  # a failure is final: it would fail again
    retried = run_sweep(scenario(lag(FAIL)), tmp_path / "sweep", client=client, retry_failed=True)
    assert retried.ran == [bad["run_id"]]


def test_a_variant_invalid_for_the_master_is_recorded(scenario, tmp_path, client):
    text = lag('[sweep]\n[[sweep.factors]]\nkey = "experiment.stop"\nname = "stop"\nvalues = [0.5, -1.0]\n')
    res = run_sweep(scenario(text), tmp_path / "sweep", client=client, plots=False)
    rows = {r["stop"]: r for r in res.rows}
    assert rows[0.5]["status"] == "completed"
    assert rows[-1.0]["status"] == "invalid" and "experiment" in rows[-1.0]["error"]


def test_resume_from_disk(scenario, tmp_path, client):
    path = scenario(lag(GRID))
    out = tmp_path / "sweep"
    first = run_sweep(path, out, client=client, plots=False)
    csv1 = (out / "summary.csv").read_bytes()
    second = run_sweep(path, out, client=client, plots=False)
    assert second.ran == [] and len(second.skipped) == 6
    assert (out / "summary.csv").read_bytes() == csv1  # rebuilt from the status files: the same table
    assert [r["run_id"] for r in second.rows] == [r["run_id"] for r in first.rows]
    gone, killed = first.rows[2]["run_id"], first.rows[4]["run_id"]
    shutil.rmtree(out / "runs" / gone)
    (out / "runs" / killed / "status.json").unlink()  # as if the sweep was killed while this run was writing
    third = run_sweep(path, out, client=client, plots=False)
    assert sorted(third.ran) == sorted([gone, killed]) and third.counts() == {"completed": 6}
    path.write_text(path.read_text().replace("stop = 0.5", "stop = 0.4"))  # another scenario: rerun all
    fourth = run_sweep(path, out, client=client, plots=False)
    assert len(fourth.ran) == 6 and all(r["final_time"] == 0.4 for r in fourth.rows)


def test_existing_scheduler_by_address(scenario, tmp_path, client):
    text = lag('[sweep]\n[[sweep.factors]]\nkey = "experiment.stop"\nname = "stop"\nvalues = [0.1, 0.2]\n')
    res = run_sweep(scenario(text), tmp_path / "sweep", scheduler=client.scheduler.address, plots=False)
    assert res.counts() == {"completed": 2}


def test_cli_sweep_with_a_failure_exits_1(scenario, tmp_path):
    path = scenario(lag(FAIL.replace("[10.0, 0.25, 20.0, 30.0]", "[10.0, 0.25]")))
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    p = subprocess.run([sys.executable, "-m", "ehsm.commands.cli", "sweep", str(path), "--workers", "1", "--out",
                        str(tmp_path / "cli")], capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 1, p.stderr
    assert "1 completed, 1 failed" in p.stderr and "Traceback" not in p.stderr
    assert (tmp_path / "cli" / "summary.csv").is_file()
