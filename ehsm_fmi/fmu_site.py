"""Where an EHSM FMU finds its Python packages: run by the FMU binary (``ehsm_build.wrapper``) before the model's
script.

Standard library only: it runs before numpy or any bundled package can be imported, executed from its file (not
imported as part of ``ehsm_fmi``, whose ``__init__`` needs numpy). ``ehsm build`` records in
``resources/ehsm_fmu_site.json`` the build interpreter's Python version, its site-packages folders and the versions
of the packages the FMU imports at run time (:data:`ehsm_build.wrapper.RUNTIME_PACKAGES`).

Search order, in a host that is not Python (the binary started the interpreter, without ``site``; the standard
library comes from libpython's own prefix, or ``PYTHONHOME``):

1. ``PYTHONPATH``, if the host's environment sets it (Python's own rule, kept so that a user can always override);
2. the FMU's ``resources/`` (pythonfmu's rule: the bundled ``ehsm_physics``, ``ehsm_fmi``, ``pythonfmu``);
3. the FMU's ``resources/site-packages`` (``ehsm build --self-contained`` only): the packages it was tested with
   win over whatever the machine has;
4. the folders named by ``EHSM_FMU_SITE_PACKAGES`` (``os.pathsep``-separated) if that variable is set, *instead of*
   the build's folders (set it empty to use none: the override has to be able to hide packages, not only add
   them); otherwise the build's site-packages folders that exist on this machine (the same machine, or one set up
   the same way, needs no variable at all). Each is added with ``site.addsitedir`` (``.pth`` files honoured).

The site-packages of libpython's own prefix are *not* searched unless they are one of the folders of step 4: an
FMU built in a virtual environment sees that environment's packages, as at build time, not the base
interpreter's (which may hold other versions of numpy).

In a Python host (fmpy, libcosimpy, ...) the host's interpreter and ``sys.path`` are left alone: the host's
environment is the one its user chose. A self-contained FMU's ``site-packages`` is then appended after the host's
own folders, so it only supplies what the host lacks.

Then every package of the record must be importable (``importlib.util.find_spec``, nothing imported); a missing
one raises ImportError with the folders searched and the fixes, which the binary logs as the reason
``fmi2Instantiate`` returned NULL.
"""
from __future__ import annotations

import importlib.util
import json
import os
import site
import sys

RECORD = "ehsm_fmu_site.json"
OVERRIDE = "EHSM_FMU_SITE_PACKAGES"
VENDORED = "site-packages"


def configure(resources: str, owns_interpreter: bool) -> list[str]:
    """Apply the search order for the FMU whose resources folder is ``resources``; return the folders added to
    ``sys.path``. Raise ImportError naming what is missing and how to fix it."""
    try:
        with open(os.path.join(resources, RECORD), encoding="utf-8") as f:
            record = json.load(f)
    except FileNotFoundError:
        return []
    built_for = tuple(record["python"])
    if tuple(sys.version_info[:2]) != built_for:
        raise ImportError(f"this FMU was built for Python {'.'.join(map(str, built_for))}, but the host runs "
                          f"Python {sys.version.split()[0]} (rebuild the FMU with that Python)")
    vendored = os.path.join(resources, VENDORED) if record.get("self_contained") else None
    added: list[str] = []
    if owns_interpreter:
        for folder in search_folders(record, vendored):
            if os.path.isdir(folder) and folder not in sys.path:
                site.addsitedir(folder)
                added.append(folder)
    elif vendored and vendored not in sys.path:
        sys.path.append(vendored)
        added.append(vendored)
    missing = [name for name in record["requires"] if importlib.util.find_spec(name) is None]
    if missing:
        raise ImportError(missing_message(missing, record, owns_interpreter, vendored))
    return added


def search_folders(record: dict, vendored: str | None) -> list[str]:
    """Steps 3 and 4 of the search order: the folders an FMU adds in a host that is not Python."""
    override = os.environ.get(OVERRIDE)
    folders = override.split(os.pathsep) if override is not None else list(record["site_packages"])
    return ([vendored] if vendored else []) + [f for f in folders if f]


def missing_message(missing: list[str], record: dict, owns_interpreter: bool, vendored: str | None) -> str:
    """Which packages are missing, where the FMU looked, and the fixes (for a stranger reading a host's log)."""
    wanted = ", ".join(f"{name} (built with {record['requires'][name]})" for name in missing)
    python = ".".join(map(str, record["python"]))
    looked = [p for p in sys.path if p]
    head = f"this FMU needs the Python package{'s' if len(missing) > 1 else ''} {wanted}, not found."
    if not owns_interpreter:
        return (f"{head} The host runs Python itself ({sys.executable or 'embedded'}); its sys.path: "
                f"{os.pathsep.join(looked)}. Fix: install {' '.join(missing)} into the host's Python environment "
                f"(python -m pip install {' '.join(missing)}), or use an FMU built with `ehsm build --self-contained`.")
    override = os.environ.get(OVERRIDE)
    source = (f"{OVERRIDE}={override!r} (it replaces the build's folders)" if override is not None else
              f"the build's site-packages {os.pathsep.join(record['site_packages']) or '(none)'} "
              f"({OVERRIDE} unset)")
    absent = [f for f in search_folders(record, vendored) if not os.path.isdir(f)]
    return (f"{head} It searched: {os.pathsep.join(looked)}; its site-packages came from {source}"
            f"{' after its own ' + vendored if vendored else ''}"
            f"{' (not folders on this machine: ' + ', '.join(absent) + ')' if absent else ''}. "
            f"Fix: set {OVERRIDE} to a site-packages folder of Python {python} that has "
            f"{', '.join(record['requires'])} (python{python} -m pip install --target DIR "
            f"{' '.join(f'{n}=={v}' for n, v in record['requires'].items())}), or install them where the build had "
            f"them, or use an FMU built with `ehsm build --self-contained` (it needs only libpython{python}).")
