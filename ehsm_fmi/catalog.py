"""The FMU catalogue: an FMU is its pythonfmu script ``fmu_src/NAME.py``, and nothing else lists the FMUs.

A script declares one FMU: the class ``NAME`` (the file's stem) deriving from ``ehsm_fmi.SubsystemSlave``, whose
``subsystem`` is a physics class imported as ``_Model``. Everything else about the FMU (description, ports,
parameters, inputs, outputs, states) comes from that class. The build (``ehsm build``, both FMI versions), the docs
(``tools/model_doc.py``) and the tests take the list of FMUs and their physics classes from here.

The scripts are read as text (their syntax tree), not imported: importing one runs its prologue, which is meant for
an FMU's own interpreter. The folder is package data (``ehsm_fmi/fmu_src`` links the repository's ``fmu_src/``
into the package, so a wheel carries the scripts) found with :mod:`importlib.resources`, the same way in a
checkout, an editable install and an installed wheel.
"""
from __future__ import annotations

import ast
import importlib
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

BASE = "ehsm_fmi.SubsystemSlave"


class CatalogueError(ValueError):
    """A script in the FMU folder that does not declare an FMU in the catalogue's form (the message says why)."""


@dataclass(frozen=True)
class FmuEntry:
    """One FMU of the catalogue: its name (script stem, slave class, model name and ``NAME.fmu``), its script and
    the physics class it wraps (module and class name)."""

    name: str
    script: Path
    module: str
    cls: str

    def subsystem(self):
        """The physics class (``ehsm_physics.component.Subsystem``), imported."""
        return getattr(importlib.import_module(self.module), self.cls)


def source_dir() -> Path:
    """The folder of the FMU scripts (the repository's ``fmu_src/``, shipped as package data)."""
    return Path(str(files("ehsm_fmi") / "fmu_src"))


def read_entry(script: Path) -> FmuEntry:
    """The catalogue entry a script declares; CatalogueError naming the script and what is missing."""
    script = Path(script)
    name = script.stem
    try:
        tree = ast.parse(script.read_text(encoding="utf-8"), filename=str(script))
    except (OSError, SyntaxError, UnicodeDecodeError) as exc:
        raise CatalogueError(f"{script}: cannot be read: {exc}") from None
    model = [(node.module, a.name) for node in tree.body if isinstance(node, ast.ImportFrom)
             for a in node.names if a.asname == "_Model"]
    slaves = [node for node in tree.body if isinstance(node, ast.ClassDef)
              and any(ast.unparse(b) == BASE for b in node.bases)]
    form = (f"expected `from <physics module> import <Subsystem class> as _Model` and `class {name}({BASE}): "
            f"subsystem = _Model` (docs/architecture.md, how to add an FMU)")
    if len(model) != 1 or not model[0][0]:
        raise CatalogueError(f"{script}: no single physics class imported as _Model; {form}")
    if [c.name for c in slaves] != [name]:
        found = ", ".join(c.name for c in slaves) or "none"
        raise CatalogueError(f"{script}: the slave class must be the one class named {name} deriving from {BASE} "
                             f"(found: {found}); {form}")
    assigned = [s for s in slaves[0].body if isinstance(s, ast.Assign) and ast.unparse(s) == "subsystem = _Model"]
    if not assigned:
        raise CatalogueError(f"{script}: class {name} does not set `subsystem = _Model`; {form}")
    return FmuEntry(name, script, model[0][0], model[0][1])


def catalogue(src: Path | None = None) -> dict[str, FmuEntry]:
    """Every FMU declared in ``src`` (default :func:`source_dir`), by name in alphabetical order."""
    folder = Path(src) if src is not None else source_dir()
    if not folder.is_dir():
        raise CatalogueError(f"no FMU script folder {folder}")
    return {e.name: e for e in map(read_entry, sorted(folder.glob("*.py"), key=lambda p: p.stem))}


def fmu_names(src: Path | None = None) -> tuple[str, ...]:
    """The names of the catalogue's FMUs."""
    return tuple(catalogue(src))


def subsystem_class(name: str, src: Path | None = None):
    """The physics class of the FMU ``name`` (``KeyError`` lists the known names)."""
    entries = catalogue(src)
    if name not in entries:
        raise KeyError(f"unknown FMU {name!r}; the catalogue ({source_dir() if src is None else src}) has: "
                       f"{', '.join(entries)}")
    return entries[name].subsystem()
