"""The PD-PI gains written in the scenarios meet the tuning constraints of tools/tune_pdpi.py and beat the
paper's PID on the step metrics, on the monolithic reference model (the tuning's own plant)."""
import importlib.util
from pathlib import Path

import pytest

from ehsm_report.paper import PID_GAINS, pdpi_gains

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tune():
    spec = importlib.util.spec_from_file_location("tune_pdpi", ROOT / "tools" / "tune_pdpi.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_tuned_pdpi_meets_its_constraints_and_beats_the_pid(tune):
    # Constraints as in the tuning (overshoot <= 2 %, line pressures >= 10 bar); the claims: ITAE at least 3 times
    # smaller (the tuning finds 4.3; 7.3 before issue 33's land law, which halved the PID's own residual error and
    # ITAE), shorter settling, smaller error at the end of the 0.3 s horizon. Not claimed: the rise time; the PID
    # rises faster (10 ms against 13 ms) because it overshoots by 16 %, which the PD-PI may not. Radau at rtol
    # 1e-6, the search tolerance.
    g = pdpi_gains()
    pdpi = tune.evaluate("PDPI", g)
    pid = tune.evaluate("PID", PID_GAINS)
    assert pdpi["overshoot"] <= tune.MAX_OVERSHOOT and pdpi["p_min"] >= tune.P_MIN
    assert pdpi["itae"] < pid["itae"] / 3
    assert pdpi["settling_time"] < pid["settling_time"]
    assert abs(pdpi["steady_state_error"]) < abs(pid["steady_state_error"])
    # the gains written in the scenario are the tuning log's choice (the report shows that log)
    import json
    chosen = json.loads((ROOT / "docs" / "validation" / "tune_pdpi.json").read_text())["chosen"]
    assert {k: g[k] for k in chosen} == chosen
    # the PI stage is the paper's (K_pi = Kp); the default scenario carries the same gains
    assert g["K_pi"] == 21.0 and g["K_fb"] == PID_GAINS["K_fb"]
    import tomllib
    default = tomllib.loads((ROOT / "scenarios" / "default.toml").read_text())["components"]["pdpi"]["parameters"]
    # theta_interpolation is the coupling (the controller's linear angle inside a step), not a gain of the tuning
    assert {k: v for k, v in default.items() if k != "theta_interpolation"} == g
