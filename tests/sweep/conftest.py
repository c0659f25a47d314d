"""One embedded Dask cluster (two single-threaded worker processes) shared by the sweep tests, and scenario
texts built on the mock linear slaves (exact solutions, fast)."""
from __future__ import annotations

import logging
import textwrap

import pytest


@pytest.fixture(scope="session")
def client():
    import distributed  # a dependency (dask[distributed]): missing, the sweep tests fail, they are not skipped

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                  silence_logs=logging.ERROR) as cluster, distributed.Client(cluster) as c:
        yield c


@pytest.fixture
def scenario(tmp_path):
    """Write a scenario text (dedented) into tmp_path and return its path."""
    def write(text: str, name: str = "scenario.toml"):
        p = tmp_path / name
        p.write_text(textwrap.dedent(text))
        return p
    return write
