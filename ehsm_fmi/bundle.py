"""What every FMU script runs first: :func:`script_prologue`.

Two pythonfmu 0.7.0 behaviours make it necessary.

1. Shared packages. pythonfmu puts each FMU's ``resources/`` first on ``sys.path``, but all its FMUs share one
   interpreter and ``sys.modules``: ``ehsm_physics`` and ``ehsm_fmi`` are imported from whichever FMU came first, and
   their submodules are then looked up in that FMU's folder only. A host that unloads that FMU and deletes its
   extraction folder would break the import of a submodule the first FMU never needed. The prologue adds the
   calling FMU's copies to the packages' search paths, so a submodule is found in any FMU still present.
2. A reference-count bug. At every ``fmi2Instantiate`` the binary's ``findClass`` executes the script's source again
   in the module's namespace and then releases the module's ``__dict__``, a borrowed reference it does not own
   (``Py_DECREF(PyModule_GetDict(module))``). A thin script has no function holding that dict, so after one or two
   instantiations it is freed while still in use: a segmentation fault in the garbage collector, or "Failed to
   instantiate model" for a second instance. The script body runs once per instantiation (plus once at import), so
   taking one reference here per run balances the release exactly (one reference is kept for good).
3. A growing ``sys.path``. Every ``fmi2Instantiate`` inserts the FMU's ``resources/`` folder at the front of
   ``sys.path`` again (and never removes it): 1,000 instantiations leave 1,000 copies, each scanned by every later
   import. The prologue removes the extra copies (the first stays).
"""
from __future__ import annotations

import ctypes
import sys
from pathlib import Path

BUNDLED = ("ehsm_physics", "ehsm_fmi")


def script_prologue(script_globals: dict) -> None:
    """Call as ``ehsm_fmi.script_prologue(globals())`` at the top of every FMU script (see the module docstring)."""
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(script_globals))
    adopt_resources(script_globals["__file__"])


def adopt_resources(script_file: str) -> None:
    """Append the bundled package folders next to ``script_file`` to the search path of the loaded packages."""
    resources = Path(script_file).resolve().parent
    drop_repeated_path(resources)
    for name in BUNDLED:
        module = sys.modules.get(name)
        folder = resources / name
        if module is None or not folder.is_dir() or not hasattr(module, "__path__"):
            continue
        if str(folder) not in list(module.__path__):
            module.__path__.append(str(folder))


def drop_repeated_path(folder: Path) -> None:
    """Keep only the first ``sys.path`` entry naming ``folder`` (pythonfmu adds one per instantiation)."""
    seen = False
    keep = []
    for entry in sys.path:
        try:
            same = Path(entry).resolve() == folder if entry else False
        except OSError:
            same = False
        if same and seen:
            continue
        seen = seen or same
        keep.append(entry)
    if len(keep) != len(sys.path):
        sys.path[:] = keep
