"""What every FMU script runs first: :func:`script_prologue`.

Four pythonfmu 0.7.0 behaviours make it necessary.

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
3. A use-after-free at process exit in its binary, the cause of the "corrupted double-linked list" / "free():
   corrupted unsorted chunks" aborts after all work is done. The binary keeps its interpreter state in a global
   ``std::shared_ptr<PyState>``. When a host exits without unloading the FMU, ``exit()`` first runs the C++ static
   destructors (``__cxa_atexit``), which destroy that pointer and free the state, and then the library's
   ``__attribute__((destructor))``, which calls ``finalizePythonInterpreter()``: ``pyState = nullptr`` on the
   destroyed pointer releases the freed block once more, decrementing a reference count inside freed memory (valgrind:
   "Invalid read of size 4 in finalizePythonInterpreter", block freed by ``__run_exit_handlers``). Whether that write
   hits malloc's free-list pointers depends on the heap's state (in a plain C host most runs of some FMUs, rarely
   for others; now and then in other hosts); glibc then aborts at a later ``free`` (libgfortran's exit-time
   clean-up), or the interpreter's finalisation loops in the garbage collector over the corrupted heap.
   The binary ``ehsm build`` compiles (``ehsm_build.wrapper``) has this fixed at its source; for pythonfmu's stock
   binary (kept when no compiler is available), :func:`release_interpreter_state_at_exit` registers the library's own
   exported ``finalizePythonInterpreter`` as
   an exit handler. Registered after the library's static destructor, it runs before it (exit handlers run last
   registered, first called): the state is released once while the pointer is valid (a C host's interpreter is
   finalised there, as the static destructor would have done) and both later destructors find an empty pointer. The
   library is pinned (``RTLD_NODELETE``) so that the handler stays mapped when a host unloads the FMU; pythonfmu's
   interpreter state could not survive an unload and reload anyway (numpy cannot be initialised twice).
4. A growing ``sys.path``. Every ``fmi2Instantiate`` inserts the FMU's ``resources/`` folder at the front of
   ``sys.path`` again (and never removes it): 1,000 instantiations leave 1,000 copies, each scanned by every later
   import. The prologue removes the extra copies (the first stays).
"""
from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path

BUNDLED = ("ehsm_physics", "ehsm_fmi", "ehsm_format")
BINARY_FOLDERS = ("linux64", "x86_64-linux")
"""Where an FMI 2.0 (pythonfmu) or FMI 3.0 (pythonfmu3) FMU keeps its Linux binary."""

_released_at_exit: set[str] = set()
"""Binaries whose ``finalizePythonInterpreter`` is registered as an exit handler (one registration per binary; all
FMUs of a process share this module)."""


def script_prologue(script_globals: dict) -> None:
    """Call as ``ehsm_fmi.script_prologue(globals())`` at the top of every FMU script (see the module docstring)."""
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(script_globals))
    adopt_resources(script_globals["__file__"])
    release_interpreter_state_at_exit(script_globals["__file__"])


def release_interpreter_state_at_exit(script_file: str) -> list[str]:
    """Register the loaded FMU binary's ``finalizePythonInterpreter`` as an exit handler and pin the binary (item 3
    of the module docstring); return the binaries registered by this call.

    The binary is the one this script's FMU was loaded from (``<fmu>/binaries/<platform>/*.so`` next to its
    ``resources/``), looked up with ``RTLD_NOLOAD``: a binary the host loaded from elsewhere, or a binary without
    the function, is left alone. Linux only (the exit-time order described is glibc's)."""
    if not sys.platform.startswith("linux"):
        return []
    root = Path(script_file).resolve().parent.parent
    registered = []
    for folder in BINARY_FOLDERS:
        for lib in sorted((root / "binaries" / folder).glob("*.so")):
            key = str(lib)
            if key in _released_at_exit:
                continue
            try:
                handle = ctypes.CDLL(key, mode=os.RTLD_NOLOAD | os.RTLD_NOW)
                if _is_ehsm_wrapper(handle):
                    continue
                handle = ctypes.CDLL(key, mode=os.RTLD_NOLOAD | os.RTLD_NODELETE | os.RTLD_NOW)
                release = handle.finalizePythonInterpreter
            except (OSError, AttributeError):
                continue
            libc = ctypes.CDLL(None)
            libc.__cxa_atexit.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
            libc.__cxa_atexit.restype = ctypes.c_int
            if libc.__cxa_atexit(ctypes.cast(release, ctypes.c_void_p), None, None) == 0:
                _released_at_exit.add(key)
                registered.append(key)
    return registered


def _is_ehsm_wrapper(handle) -> bool:
    """True for ehsm's build of the wrapper (``ehsm_build.wrapper``), which fixes item 3 at its source: it keeps its
    state in a plain pointer released once by its own exit handler, and pins itself."""
    try:
        handle.ehsmWrapperVersion
    except AttributeError:
        return False
    return True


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
