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
    estimate (2 |y_H - y_H/2| for order 1) must be within 20 % of the true error of the H run (Richardson
    with the exact order; the pre-asymptotic term is below 1 % at this H)."""
    H = 1e-3
    res = run_scenario(scenario(oscillator("jacobi", H) + BOND), tmp_path / "o", plot=True)
    q = json.loads((tmp_path / "o" / "quality.json").read_text())
    bond = q["bonds"][0]
    assert abs(bond["side_a"]["energy_J"] + np.sin(1.0) ** 2 / 2) < 2e-3
    assert 0 < abs(bond["energy_residual_J"]) < 2e-3
    t = res.column("time")
    true_err = np.max(np.abs(res.column("a.y") - np.cos(t)))
    est = q["step_halving"]["variables"]["a.y"]["estimated_error"]
    assert abs(est - true_err) < 0.2 * true_err
    assert (tmp_path / "o" / "states.png").stat().st_size > 1000
    manifest = json.loads((tmp_path / "o" / "manifest.json").read_text())
    assert manifest["environment"]["packages"]["fmpy"] and manifest["wall_time_s"] > 0
    assert len(manifest["scenario"]["sha256"]) == 64 and manifest["master"]["ticks"] == 1000
