"""No module of the master reads another object's private attribute: every ``x._name`` in ehsm/ (found on the
syntax tree) is on ``self`` or ``cls``, a dunder, or on the allow-list below, each entry argued. What one object
needs of another is public (the exchange's ``input_groups``, a call batch's ``check_status``, an observer's
``compiled_step``)."""
from __future__ import annotations

import ast
from pathlib import Path

import ehsm

ROOT = Path(ehsm.__file__).parent

THIRD_PARTY = {
    ("slave.py", "self._fmu._functions"):
        "fmpy's FMU2Slave / FMU3Slave keep the loaded FMI functions only in _functions (no public accessor); the "
        "slave calls them directly, and hands their addresses to the compiled call batch",
}
"""(module, expression) -> why: private attributes of third-party objects the master cannot reach otherwise."""

PENDING = {
    ("api.py", "runner._load_system"), ("api.py", "runner._check_scale"), ("api.py", "runner._execute"),
    ("api.py", "runner._outcome"),
}
"""ehsm/api.py calling ehsm/runner.py's module-private functions: both files are being reworked by the run-pipeline
unification (issue 29 item 1) on another branch, which this branch does not touch. Delete these entries when it
lands; the test fails on an entry that no longer matches anything."""


def private_accesses_in(tree: ast.AST) -> list[str]:
    """Every ``x._name`` in ``tree`` whose x is not ``self`` or ``cls`` and whose name is not a dunder."""
    return [ast.unparse(node) for node in ast.walk(tree)
            if isinstance(node, ast.Attribute) and node.attr.startswith("_")
            and not (node.attr.startswith("__") and node.attr.endswith("__"))
            and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))]


def private_accesses() -> set[tuple[str, str]]:
    """(module relative to ehsm/, expression) of every private access in the package."""
    return {(path.relative_to(ROOT).as_posix(), expr) for path in sorted(ROOT.rglob("*.py"))
            for expr in private_accesses_in(ast.parse(path.read_text(encoding="utf-8"), str(path)))}


def test_no_module_reads_another_objects_private_attribute():
    allowed = set(THIRD_PARTY) | PENDING
    found = private_accesses()
    assert sorted(found - allowed) == []
    assert sorted(allowed - found) == [], "allow-list entries that match nothing any more: remove them"


def test_the_scan_finds_a_private_access():
    """The scan itself: ``other._c`` and ``a.b._d`` are found; ``self._a``, ``cls._b`` and ``x.__dict__`` are not."""
    tree = ast.parse("def f(self, other):\n    return self._a, cls._b, other._c, other.__dict__, a.b._d\n")
    assert sorted(private_accesses_in(tree)) == ["a.b._d", "other._c"]
