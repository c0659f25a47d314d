"""The master ``ehsm`` knows FMI and nothing about hydraulics: it imports nothing of the physics (``ehsm_physics``)
or of the paper's reproduction (``ehsm_report``, an application of the master); and its modules import each other
without a cycle when they are loaded.

Two checks, because neither alone is sound: the syntax tree of every module of ``ehsm/`` finds every import
statement, including the ones inside functions that run only on some paths (a runtime check misses those);
importing every module in a fresh interpreter finds what comes in transitively through a third package (the syntax
tree of ``ehsm/`` cannot see that). ``importlib.import_module`` with a name computed at run time is how the CLI
reaches ``ehsm_report`` for ``ehsm report`` only; it is not an import of the master.
"""
from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import ehsm

FORBIDDEN = ("ehsm_physics", "ehsm_report")
MASTER = Path(ehsm.__file__).resolve().parent
ROOT = MASTER.parent

DIRECT = {
    "ehsm/build.py": "the FMU builder bundles ehsm_physics into resources/ and checks that a built FMU imports it "
                     "from there, not from the checkout",
}
"""Modules of ehsm/ allowed to import ehsm_physics, and why (none may import ehsm_report)."""

TRANSITIVE = {"ehsm_physics", "ehsm_physics._numba_cache", "ehsm_physics.params", "ehsm_physics.tlm"}
"""What importing the master loads of the physics today: ehsm.ports -> ehsm_fmi.ports, which takes the TLM port
vocabulary (MEDIUM, MEMBERS, check_ports) from ehsm_physics.tlm and the constraint evaluator from
ehsm_physics.params. To be moved to a package both sides may import; until then this test fails if anything is added
to it, and fails when it is gone so that the allowance is removed."""


def _imports(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", None)) in (
                "import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant)):
            yield node.lineno, str(node.args[0].value)


def test_no_module_of_the_master_imports_the_physics_or_the_report():
    found = []
    for path in sorted(MASTER.rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        for line, name in _imports(ast.parse(path.read_text(), str(path))):
            top = name.split(".")[0]
            if top in FORBIDDEN and not (top == "ehsm_physics" and rel in DIRECT):
                found.append(f"{rel}:{line}: import {name}")
    assert not found, "the master imports the physics or the report:\n" + "\n".join(found)


def test_importing_every_module_of_the_master_loads_no_more_of_the_physics():
    code = ("import importlib, json, pkgutil, sys, ehsm\n"
            "for m in pkgutil.walk_packages(ehsm.__path__, 'ehsm.'):\n"
            "    importlib.import_module(m.name)\n"
            f"print(json.dumps(sorted(n for n in sys.modules if n.split('.')[0] in {FORBIDDEN!r})))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    loaded = set(json.loads(out.stdout.strip().splitlines()[-1]))
    assert loaded <= TRANSITIVE, f"importing ehsm now also loads {sorted(loaded - TRANSITIVE)}"
    assert loaded == TRANSITIVE, (f"ehsm no longer loads {sorted(TRANSITIVE - loaded)}: shrink TRANSITIVE in "
                                  f"{Path(__file__).name}")


def _module_level_imports(path: Path, name: str, is_package: bool):
    """Modules of ehsm that ``path`` imports when it is loaded (statements at module level, inside ``if`` and
    ``try`` included; imports inside functions run later and cannot meet a half-initialised module)."""
    package = name.split(".") if is_package else name.split(".")[:-1]
    stack = list(ast.parse(path.read_text()).body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.If, ast.Try)):
            stack += [*node.body, *node.orelse, *getattr(node, "finalbody", []),
                      *(s for h in getattr(node, "handlers", []) for s in h.body)]
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(package[:len(package) - node.level + 1] + ([node.module] if node.module else [])) \
                if node.level else node.module
            yield base
            yield from (f"{base}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            yield from (a.name for a in node.names)


def test_no_import_cycle_when_the_master_is_loaded():
    modules = {}
    for path in sorted(MASTER.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        name = ".".join(parts[:-1] if is_package else parts)
        modules[name] = (path, is_package)
    graph = {m: {d for d in _module_level_imports(p, m, pkg) if d in modules and d != m}
             for m, (p, pkg) in modules.items()}
    state: dict[str, int] = {}
    cycles = []

    def visit(m, trail):
        state[m] = 1
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                cycles.append(" -> ".join(trail[trail.index(d):] + [d]))
            elif d not in state:
                visit(d, trail + [d])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not cycles, "import cycles at load time:\n" + "\n".join(cycles)
