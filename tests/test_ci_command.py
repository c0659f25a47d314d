"""README's test command is the one .ci/run runs, so a green CI means the command a developer types passes."""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_and_ci_run_the_same_test_command():
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"Run the tests .*?```sh\n(.*?)\n```", readme, flags=re.S)
    assert block, "README.md: the test command block after 'Run the tests' not found"
    ci = [line for line in (ROOT / ".ci" / "run").read_text().splitlines() if " -m pytest" in line]
    assert ci == [block[1]], (ci, block[1])
