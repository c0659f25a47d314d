"""Fixtures every test directory shares: the catalogue's FMUs, built once per session (:mod:`shared_fmus`)."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from shared_fmus import catalogue_fmus as shared_build  # noqa: E402


@pytest.fixture(scope="session")
def catalogue_fmus(tmp_path_factory):
    """build(names, fmi=2) -> {name: path of the built FMU}: the session's one build of each (every xdist worker
    of the session reads the same files, under the base temporary folder they share)."""
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent
    return lambda names, fmi=2: shared_build(root / "catalogue-fmus", names, fmi)[0]
