"""Defaults that work (issue 28): the FMUs wired together with no parameter set make the working closed loop the
paper describes, and the values kept in several places (the tuned PD-PI gains, the paper's relief calibration in
the scenarios that reproduce its figures) are the ones the code declares."""
from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from conftest import ROOT, SCENARIOS

STEP_TIME, STEP = 0.05, 0.5


def test_a_loop_wired_with_every_default_settles_within_a_tenth_of_a_second(run):
    from ehsm.results.metrics import step_metrics

    data = tomllib.loads((SCENARIOS / "fmu_defaults.toml").read_text())
    assert all("parameters" not in spec for spec in data["components"].values())  # really no parameter set
    assert data["inputs"] == [{"to": "pid.theta_ref", "signal": "step", "time": STEP_TIME, "after": STEP}]
    res = run("fmu_defaults")
    t, theta = res["time"], res["motor.theta"]
    m = step_metrics(t, theta, STEP, STEP_TIME, band=0.02)
    assert m.settling_time < 0.1, f"settles {m.settling_time:.3g} s after the step (2 % band)"
    assert abs(theta[-1] - STEP) < 0.02 * STEP
    assert np.max(res["hps.p"]) < 250e5       # a supply at the working pressure, not cavitating


def test_the_pdpi_defaults_are_the_tuned_gains_the_scenarios_use():
    from ehsm_physics.controllers import PDPI_PARAMETERS

    chosen = json.loads((ROOT / "docs" / "validation" / "tune_pdpi.json").read_text())["chosen"]
    defaults = {name: PDPI_PARAMETERS[name].value for name in chosen}
    assert defaults == chosen
    for scenario, comp in (("default", "pdpi"), ("fig15_pdpi", "pdpi")):
        params = tomllib.loads((SCENARIOS / f"{scenario}.toml").read_text())["components"][comp]["parameters"]
        assert {k: params[k] for k in chosen} == chosen, scenario


@pytest.mark.parametrize("scenario", ["fig02_hps", "fig09_motor"])
def test_the_paper_figure_scenarios_set_the_papers_pump_and_relief(scenario):
    from ehsm_physics.supply import D_P_PAPER, HPS_PARAMETERS, P_CR_CAL

    hps = [spec for spec in tomllib.loads((SCENARIOS / f"{scenario}.toml").read_text())["components"].values()
           if spec.get("fmu", "").endswith("/HPS.fmu")]
    assert hps
    for spec in hps:
        assert spec["parameters"] == {"D_p": D_P_PAPER, "p_cr": P_CR_CAL}
    assert (HPS_PARAMETERS["D_p"].value, HPS_PARAMETERS["p_cr"].value) != (D_P_PAPER, P_CR_CAL)
