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

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

import ehsm

FORBIDDEN = ("ehsm_physics", "ehsm_report")
MASTER = Path(ehsm.__file__).resolve().parent
ROOT = MASTER.parent

DIRECT = {
    "ehsm/build.py": "the FMU builder bundles ehsm_physics into resources/ and checks that a built FMU imports it "
                     "from there, not from the checkout",
}
"""Modules of ehsm/ allowed to import ehsm_physics, and why (none may import ehsm_report)."""

SHARED = "ehsm_format"
"""What the master shares with the FMU side: the model-description vocabulary (annotation names, TLM port members,
the constraint language), a package that imports nothing, so that reading a model description loads nothing of
the physics."""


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


def test_importing_every_module_of_the_master_loads_nothing_of_the_physics():
    code = ("import importlib, json, pkgutil, sys, ehsm\n"
            "for m in pkgutil.walk_packages(ehsm.__path__, 'ehsm.'):\n"
            "    importlib.import_module(m.name)\n"
            f"print(json.dumps(sorted(n for n in sys.modules if n.split('.')[0] in {FORBIDDEN!r})))\n"
            f"print(json.dumps({SHARED!r} in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    *_, loaded, shared = out.stdout.strip().splitlines()
    assert json.loads(loaded) == [], f"importing ehsm loads {json.loads(loaded)}"
    assert json.loads(shared), f"the master no longer reads the shared vocabulary of {SHARED}"


def test_the_shared_vocabulary_imports_nothing():
    tree = ast.parse((ROOT / SHARED / "__init__.py").read_text())
    names = [name for _, name in _imports(tree)]
    assert set(names) <= {"__future__", "math", "typing", "ast"}, names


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


LAZY_CYCLES: dict[frozenset[str], str] = {}
"""Cycles through imports inside functions allowed to stay, each with its reason: none (issue 19 item 6). They cannot
meet a half-initialised module, but they are couplings a maintainer should know about: a new one fails the test
unless listed here with its reason, and so does a listed one that is gone (shrink the list)."""


def test_no_import_cycle_through_function_level_imports_but_the_known_ones():
    modules = {}
    for path in sorted(MASTER.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        modules[".".join(parts[:-1] if is_package else parts)] = (path, is_package)

    def deps(name, path, is_package):
        package = name.split(".") if is_package else name.split(".")[:-1]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                base = ".".join(package[:len(package) - node.level + 1] + ([node.module] if node.module else [])) \
                    if node.level else node.module
                subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in modules]
                yield from subs if len(subs) == len(node.names) else [base, *subs]
            elif isinstance(node, ast.Import):
                yield from (a.name for a in node.names)

    graph = {m: {d for d in deps(m, *v) if d in modules and d != m} for m, v in modules.items()}
    names = sorted(graph)
    at = {m: k for k, m in enumerate(names)}
    edges = [(at[m], at[d]) for m in names for d in graph[m]]
    adjacency = csr_matrix((np.ones(len(edges)), ([e[0] for e in edges], [e[1] for e in edges])),
                           shape=(len(names), len(names)))
    _, label = connected_components(adjacency, directed=True, connection="strong")
    found = {frozenset(m for m, lab in zip(names, label) if lab == c) for c in set(label)}
    found = {c for c in found if len(c) > 1}
    assert found <= set(LAZY_CYCLES), f"new import cycles: {[sorted(c) for c in found - set(LAZY_CYCLES)]}"
    assert found == set(LAZY_CYCLES), f"cycles gone, remove them from LAZY_CYCLES: " \
                                      f"{[sorted(c) for c in set(LAZY_CYCLES) - found]}"
