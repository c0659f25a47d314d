"""Failures lose nothing: partial results, manifest and error report on disk, non-zero exit status."""
from __future__ import annotations

import json
import os
import signal

import numpy as np

from ehsm.commands.cli import main
from ehsm.slaves.mock import LinearSlave
from ehsm.runner import run_scenario

from master_helpers import oscillator

FAILING = oscillator("jacobi", 0.1, stop=1.0).replace('outputs = ["y"] }\n    [components.b]',
                                                      'outputs = ["y"], fail_at = 0.5 }\n    [components.b]', 1)


def test_component_failure_mid_run_leaves_everything_on_disk(scenario, tmp_path, capsys):
    code = main(["run", str(scenario(FAILING)), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    assert "component 'a'" in err and "fmi2DoStep" in err and "failure injected" in err
    out = tmp_path / "out.failed"  # a run that does not complete always goes to <out>.failed
    assert f"results in {out}" in err and not (tmp_path / "out").exists()
    rows = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
    assert np.allclose(rows[:, 0], np.arange(6) * 0.1)  # 0 ... 0.5: the last good communication point
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "failed" and manifest["error"]["component"] == "a"
    assert manifest["components"]["a"]["model"].startswith("LinearSlave")
    report = json.loads((out / "error.json").read_text())
    assert report["error"]["time"] == 0.5 and report["error"]["status"] == "Error"
    assert report["last_good_time"] == 0.5 and any("failure injected" in m for m in report["error"]["log"])
    assert (out / "quality.json").is_file()


class _Interrupting(LinearSlave):
    """Sends SIGINT to its own process at t >= 0.3 (what Ctrl-C does), once."""

    def do_step(self, t, h):
        super().do_step(t, h)
        if t >= 0.3 - 1e-12 and not getattr(self, "_sent", False):
            self._sent = True
            os.kill(os.getpid(), signal.SIGINT)


def test_sigint_writes_what_there_is(scenario, tmp_path):
    text = oscillator("jacobi", 0.1).replace('model = "ehsm.slaves.mock:linear"', 'model = "interrupting"', 1)
    res = run_scenario(scenario(text), tmp_path / "o", models={"interrupting": _Interrupting},
                       handle_sigint=True)
    assert res.status == "interrupted" and res.exit_code == 130 and res.out_dir == tmp_path / "o.failed"
    t = np.loadtxt(res.out_dir / "results.csv", delimiter=",", skiprows=1)[:, 0]
    assert t[-1] == np.float64(0.4) or abs(t[-1] - 0.4) < 1e-12
    assert json.loads((res.out_dir / "manifest.json").read_text())["status"] == "interrupted"


def test_finite_check_of_the_outputs():
    # The per-step check (ehsm.execution.loop.all_finite): any NaN or inf, anywhere; finite values whose sum overflows
    # are fine (the check a sum made called the element-wise check for them).
    import numpy as np

    from ehsm.execution.loop import all_finite

    assert all_finite(np.zeros(0)) and all_finite(np.array([1.0, -2.0])) and all_finite(np.array([1e308, 1e308]))
    for bad in (np.nan, np.inf, -np.inf):
        for k in range(3):
            y = np.ones(3)
            y[k] = bad
            assert not all_finite(y)
