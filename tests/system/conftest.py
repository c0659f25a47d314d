"""Fixtures of the system tests (bonds, line delays, parameter checks, results on disk): the FMUs the shipped
scenarios use, from the session's shared build of the catalogue (fmu_src/), and scenario runs on them."""
from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
FMU_NAMES = sorted({Path(c["fmu"]).stem for p in SCENARIOS.glob("*.toml")
                    for c in tomllib.loads(p.read_text())["components"].values() if "fmu" in c})
"""The catalogue's FMUs the shipped scenarios name."""


HELD = {**{f"components.{c}.parameters.wave_interpolation": 0.0 for c in ("hps1", "hps2", "motor1", "motor2")},
        **{f"components.{c}.parameters.theta_interpolation": 0.0 for c in ("pid", "pdpi")},
        "experiment.options.inputs": "hold", "quality.accuracy": {}}
"""The default scenario with the held coupling (what any FMI host does with the FMUs' defaults: waves and inputs
held over the step, first order), without the accuracy check that the shipped scenario states for its
interpolated coupling."""


def set_args(overrides: dict) -> list[str]:
    """``ehsm run --set KEY=VALUE`` arguments for ``overrides`` (VALUE written as TOML)."""
    def toml(v) -> str:
        if isinstance(v, dict):
            return "{" + ", ".join(f'"{k}" = {toml(x)}' for k, x in v.items()) + "}"
        if isinstance(v, list):
            return "[" + ", ".join(toml(x) for x in v) + "]"
        return f'"{v}"' if isinstance(v, str) else repr(v)

    return [a for k, v in overrides.items() for a in ("--set", f"{k}={toml(v)}")]


@pytest.fixture(scope="session")
def fmus(catalogue_fmus):
    return catalogue_fmus(FMU_NAMES)


def fmu_overrides(path: Path, fmus: dict) -> dict:
    """Point every FMU component of a scenario at the freshly built FMU of the same name."""
    data = tomllib.loads(Path(path).read_text())
    return {f"components.{c}.fmu": str(fmus[Path(spec["fmu"]).stem])
            for c, spec in data["components"].items() if "fmu" in spec}


@pytest.fixture
def run(fmus, tmp_path):
    """run(name_or_path, overrides, out) -> RunResult, asserting the run completed."""
    from ehsm.runner import run_scenario

    def go(name, overrides: dict | None = None, out: str = "run", **kw):
        path = Path(name) if str(name).endswith(".toml") else SCENARIOS / f"{name}.toml"
        ov = fmu_overrides(path, fmus)
        ov.update(overrides or {})
        res = run_scenario(path, tmp_path / out, overrides=ov, progress=False, **kw)
        assert res.status == "completed", f"{name}: {res.status} {res.reason} {res.message}"
        return res

    return go
