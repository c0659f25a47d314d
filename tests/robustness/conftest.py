"""Session fixtures of the robustness tests: every FMU of the catalogue but HPS2 (HPS4 covers the shared supply)
from the session's shared build, the faulty FMU, and a private FMU cache folder (so the tests can check that
nothing is left behind in it)."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

from ehsm_fmi.catalog import fmu_names

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

FMU_NAMES = tuple(n for n in fmu_names() if n != "HPS2")


@pytest.fixture(scope="session")
def fmus(catalogue_fmus) -> dict[str, Path]:
    """FMU name -> path, built from fmu_src/ (no smoke run: tests/fmu covers that)."""
    return catalogue_fmus(FMU_NAMES)


@pytest.fixture(scope="session")
def faulty_fmu(tmp_path_factory) -> Path:
    from faulty import build_faulty

    return build_faulty(tmp_path_factory.mktemp("faulty"))


@pytest.fixture
def fmu_cache(tmp_path, monkeypatch) -> Path:
    """A fresh $EHSM_CACHE_DIR for the master's FMU extraction."""
    cache = tmp_path / "fmu_cache"
    monkeypatch.setenv("EHSM_CACHE_DIR", str(cache))
    return cache


@pytest.fixture
def run_cache(tmp_path, monkeypatch) -> Path:
    """A fresh $EHSM_CACHE_DIR for the master's FMU extraction whose ``numba/`` is a link to the session's kernel
    cache (the one every other test loads its kernels from): the runs check what they extract and leave behind, and
    load the FMUs' kernels instead of compiling all of them again in each test (up to a minute of a test's time,
    and a compilation inside a call that experiment.call_timeout watches)."""
    from ehsm_physics import _numba_cache

    kernels = _numba_cache.cache_base() / "numba"
    kernels.mkdir(parents=True, exist_ok=True)
    cache = tmp_path / "fmu_cache"
    cache.mkdir()
    (cache / "numba").symlink_to(kernels, target_is_directory=True)
    monkeypatch.setenv("EHSM_CACHE_DIR", str(cache))
    return cache
