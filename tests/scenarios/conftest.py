"""Fixtures of the scenario tests: the FMUs the shipped scenarios use, from the session's shared build of the
catalogue (fmu_src/; dist/ is a build product, absent on a fresh clone), and a runner that points every scenario
component at them."""
from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
SCENARIOS = ROOT / "scenarios"
FMU_NAMES = sorted({Path(c["fmu"]).stem for p in SCENARIOS.glob("*.toml")
                    for c in tomllib.loads(p.read_text())["components"].values() if "fmu" in c} | {"SignalSource"})
"""The catalogue's FMUs the shipped scenarios name, and SignalSource, which carries a scenario's input signals in
an SSP package exported from it (ehsm.ssp.export looks for it beside the other FMUs)."""
sys.path.insert(0, str(HERE))


@pytest.fixture(scope="session")
def fmus(catalogue_fmus):
    return catalogue_fmus(FMU_NAMES)


@pytest.fixture
def run(fmus, tmp_path):
    """run(name, **overrides) -> RunResult of scenarios/<name>.toml with the freshly built FMUs; asserts it
    completed."""
    from ehsm.runner import run_scenario

    def go(name: str, overrides: dict | None = None, out: str = "run"):
        path = SCENARIOS / f"{name}.toml"
        data = tomllib.loads(path.read_text())
        ov = {f"components.{c}.fmu": str(fmus[Path(spec["fmu"]).stem])
              for c, spec in data["components"].items() if "fmu" in spec}
        ov.update(overrides or {})
        res = run_scenario(path, tmp_path / out, overrides=ov, progress=False)
        assert res.status == "completed", f"{name}: {res.status} {res.reason} {res.message}"
        return res

    return go
