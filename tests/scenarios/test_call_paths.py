"""Every shipped scenario gives the same results.csv, byte for byte, whether its FMUs answer their steady calls on
the compiled call path (the default) or every call in Python (``EHSM_FMU_CALL_PATH=python``, the reference;
docs/fmus.md, "The compiled call path"). The sweep's runs are the scenario's own with other parameters (fig17_sweep's
base is fig17_supply's system), so the plain runs cover them. Shortened to their first ``STOP`` seconds (the set-point
steps and the supply's start lie inside), where every FMU has stepped thousands of times on both paths."""
from __future__ import annotations

import tomllib

import pytest

from conftest import SCENARIOS
from ehsm_fmi.core import CALL_PATH_VARIABLE

STOP = 0.06
RUNS = sorted(p.stem for p in SCENARIOS.glob("*.toml") if "sweep" not in tomllib.loads(p.read_text()))


@pytest.mark.parametrize("name", RUNS)
def test_results_are_byte_identical_on_the_compiled_and_the_python_call_path(name, run, monkeypatch):
    results = {}
    for path in ("python", "compiled"):
        monkeypatch.setenv(CALL_PATH_VARIABLE, path)
        res = run(name, {"experiment.stop": STOP}, out=path)
        results[path] = (res.out_dir / "results.csv").read_bytes()
    assert results["python"] == results["compiled"], f"{name}: results.csv differs between the call paths"
    assert results["python"].count(b"\n") > 10
