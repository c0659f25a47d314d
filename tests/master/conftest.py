"""Helpers for the master tests: scenario files written into tmp_path, mock slaves from ehsm.slaves.mock."""
from __future__ import annotations

import textwrap
from pathlib import Path

import pytest


@pytest.fixture
def scenario(tmp_path):
    """Write a scenario text (dedented) into tmp_path and return its path."""
    def write(text: str, name: str = "scenario.toml") -> Path:
        p = tmp_path / name
        p.write_text(textwrap.dedent(text))
        return p
    return write
