"""The runner's reports: bond energy, step-halving estimate, plots, manifest."""
from __future__ import annotations

import json

import numpy as np

from ehsm.runner import run_scenario

from master_helpers import oscillator

BOND = """
[[bonds]]
name = "shaft"
kind = "mechanical"
a = { effort = "a.y", flow = "b.y" }
b = { effort = "b.u", flow = "a.u" }
[[plots]]
title = "states"
variables = ["a.y", "b.y"]
file = "states.png"
[quality]
step_halving = true
"""


def test_quality_report_and_plots(scenario, tmp_path):
    """Oscillator x1 = cos t, x2 = -sin t, H = 1e-3. Bond power P_a = x1 x2 = -sin(2t)/2, so the energy to
    t = 1 is -(sin 1)^2 / 2; first-order coupling error ~ H: tolerance 2e-3. Side b reads the same values one
    exchange later (inputs are the held outputs), so the residual is O(H) too and nonzero. The step-halving
    estimate (2 |y_H - y_H/2| for order 1) must be within 0.1 % of the true error of the H run (Richardson
    with the exact order; measured +0.05 %)."""
    H = 1e-3
    res = run_scenario(scenario(oscillator("jacobi", H) + BOND), tmp_path / "o", plot=True)
    q = json.loads((tmp_path / "o" / "quality.json").read_text())
    bond = q["bonds"][0]
    assert abs(bond["side_a"]["energy_J"] + np.sin(1.0) ** 2 / 2) < 4.5e-4   # measured 2.18e-4 J
    assert 0 < abs(bond["energy_residual_J"]) < 9.5e-4                       # measured 4.55e-4 J
    t = res["time"]
    true_err = np.max(np.abs(res["a.y"] - np.cos(t)))
    est = q["step_halving"]["variables"]["a.y"]["estimated_error"]
    print(f"step-halving estimate {est:.4e} against the true error {true_err:.4e}: {est / true_err - 1:+.4f}; "
          f"energy {bond['side_a']['energy_J'] + np.sin(1.0) ** 2 / 2:+.3e} J, "
          f"residual {bond['energy_residual_J']:+.3e} J")
    assert abs(est - true_err) < 1e-3 * true_err   # measured +0.05 % (pytest -s prints it)
    assert (tmp_path / "o" / "states.png").stat().st_size > 1000
    manifest = json.loads((tmp_path / "o" / "manifest.json").read_text())
    assert manifest["environment"]["packages"]["fmpy"] and manifest["wall_time_s"] > 0
    assert len(manifest["scenario"]["sha256"]) == 64 and manifest["master"]["ticks"] == 1000
