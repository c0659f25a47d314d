"""What every test directory shares: the catalogue's FMUs, built once per session (:mod:`shared_fmus`), and the
grouping of the tests for pytest-xdist (README's test command: ``-n 2 --dist loadgroup``)."""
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


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items):
    """A test without an ``xdist_group`` mark joins its file's group, so under ``--dist loadgroup`` a file runs in
    one worker and its module fixtures are made once (xdist's ``loadfile``), while a group marked explicitly may
    span files. Runs before xdist's own hook, which reads the marks."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
