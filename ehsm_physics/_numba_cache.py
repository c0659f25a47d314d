"""A numba cache locator that keeps compiled kernels across processes and extraction folders.

numba's own locators key the cache by the absolute path of the source file. An FMU is extracted to a fresh folder
each time it is loaded, so its bundled copy of this package would recompile every kernel in every process (seconds
per kernel). This locator keys the cache by the package's content instead: every module of ``ehsm_physics`` is
cached under ``<cache root>/<hash of all package sources>/``, so any identical copy of the package, wherever it
lies, shares one cache, and a change to any module (a kernel inlines functions from other modules) starts a fresh
one. The root is ``$EHSM_CACHE_DIR`` or ``~/.cache/ehsm/numba``; when it is not writable numba's default
locators are used.
"""
from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

from numba.core import caching

PACKAGE_DIR = Path(__file__).resolve().parent


def _package_digest() -> str:
    h = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    h.update(sys.version.encode())
    return h.hexdigest()[:20]


def cache_root() -> Path:
    root = os.environ.get("EHSM_CACHE_DIR")
    base = Path(root) if root else Path.home() / ".cache" / "ehsm"
    return base / "numba" / _DIGEST


_DIGEST = _package_digest()


class PackageContentCacheLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """Cache path derived from the package content, not from where the package lies."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(cache_root())

    def get_cache_path(self):
        return self._cache_path

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            inside = Path(py_file).resolve().parent == PACKAGE_DIR
        except OSError:
            return None
        if not inside:
            return None
        return super().from_function(py_func, py_file)


def install() -> None:
    classes = (getattr(caching, "CacheImpl", None) or caching._CacheImpl)._locator_classes
    if PackageContentCacheLocator not in classes:
        classes.insert(0, PackageContentCacheLocator)
