"""Shipped scenarios and the FMU catalogue as package data (ehsm/scenario/shipped.py, ehsm_fmi/catalog.py): the files
the package finds are the repository's (links, not copies that could drift), a shipped scenario is found by its name and
takes its FMUs from --fmu-dir, $EHSM_FMU_DIR or ./dist, and a missing FMU is refused saying what to do."""
from __future__ import annotations

from pathlib import Path

import pytest

from ehsm.scenario import shipped
from ehsm.errors import ScenarioError

REPO = Path(__file__).resolve().parents[2]


def test_the_package_data_are_the_repository_folders():
    from ehsm_fmi.catalog import source_dir

    assert shipped.scenario_dir().resolve() == REPO / "scenarios"
    assert source_dir().resolve() == REPO / "fmu_src"
    assert shipped.shipped_names() == sorted(p.stem for p in (REPO / "scenarios").glob("*.toml"))


def test_a_shipped_scenario_by_name_takes_its_fmus_from_the_fmu_folder(monkeypatch, tmp_path):
    monkeypatch.delenv(shipped.FMU_DIR_ENV, raising=False)
    path = shipped.scenario_dir() / "default.toml"
    assert shipped.resolve("default", None) == (path, Path("dist"))
    assert shipped.resolve("default.toml", tmp_path) == (path, tmp_path)
    assert shipped.resolve("scenarios/default.toml", None) == ("scenarios/default.toml", None)
    assert shipped.resolve("no_such_scenario", None) == ("no_such_scenario", None)
    monkeypatch.setenv(shipped.FMU_DIR_ENV, str(tmp_path))
    assert shipped.resolve("default", None) == (path, tmp_path)
    assert shipped.resolve("scenarios/default.toml", None) == ("scenarios/default.toml", tmp_path)


def test_a_missing_fmu_is_refused_saying_how_to_build_it(tmp_path, monkeypatch):
    import ehsm

    monkeypatch.delenv(shipped.FMU_DIR_ENV, raising=False)
    with pytest.raises(ScenarioError) as err:
        ehsm.simulate("fig06_ehsv", fmu_dir=tmp_path)
    text = str(err.value)
    assert f"FMU not found: {tmp_path / 'EHSV.fmu'}" in text and "`ehsm build`" in text and "--fmu-dir" in text
