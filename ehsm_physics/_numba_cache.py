"""The persistent cache of compiled kernels: one per machine and package content, shared by every process.

Where. Every ``@njit(cache=True)`` function of ``ehsm_physics`` (right-hand sides, port solves, and the steppers
specialised per subsystem, :mod:`ehsm_physics.integrator`) is stored under
``<root>/numba/<digest>/``, with ``<root>`` = ``$EHSM_CACHE_DIR`` or ``~/.cache/ehsm``. ``<digest>`` is a hash of
the content of every module of the package plus the Python, numba and numpy versions, so

- any identical copy of the package, wherever it lies (the source tree, each FMU's ``resources/``, an FMU extracted
  to a fresh folder by any host), shares one cache: numba's own locators key the cache by the absolute path of the
  source file, which would recompile every kernel in every extraction folder;
- a change to any module starts a fresh folder: a kernel inlines functions of other modules, which numba's own
  check (the hash of the function's own file) would not see, so a stale kernel is never loaded. Old folders are
  left behind; removing ``<root>/numba`` clears the cache (it is refilled on first use).

Concurrent processes. numba writes each index and data file to a temporary name and renames it into place; the
index update (read, add an entry, write) is made under an exclusive ``fcntl`` lock on ``<index>.lock`` here (POSIX),
so two processes filling the same cache (Dask workers, parallel test processes) never lose or mix each other's
entries.

Read-only or missing cache. A cache folder that cannot be created or written is still read; what cannot be stored
is compiled in the process and one warning (:class:`KernelCacheWarning`) says so; the run never fails for it.

numba's private API. The locator and the locked index extend private classes of ``numba.core.caching`` (numba is
bounded from above in pyproject.toml for that reason). A numba without them (:data:`PRIVATE_API_MISSING` says what
is missing) gets numba's own locators with ``numba.config.CACHE_DIR`` set to :func:`cache_root`: still one folder
per package content, so no stale kernel is ever loaded, but keyed by each source file's absolute path (every new
extraction folder compiles again) and without the index lock; one :class:`KernelCacheWarning` says so.
"""
from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import pickle
import sys
import warnings
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent

try:
    from numba.core import caching

    _LOCATOR_BASES = (caching._SourceFileBackedLocatorMixin, caching._CacheLocator)
    _LOCATOR_CLASSES = (getattr(caching, "CacheImpl", None) or caching._CacheImpl)._locator_classes
    _INDEX_FILE = caching.IndexDataCacheFile
except (ImportError, AttributeError) as _exc:
    PRIVATE_API_MISSING: str | None = f"{type(_exc).__name__}: {_exc}"
    _LOCATOR_BASES, _INDEX_FILE = (object,), object
else:
    PRIVATE_API_MISSING = None


class KernelCacheWarning(UserWarning):
    """The kernel cache could not be read or written: kernels are compiled in this process (once per process)."""


def _package_digest() -> str:
    import numba
    import numpy

    h = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    h.update(f"{sys.version}|numba {numba.__version__}|numpy {numpy.__version__}".encode())
    return h.hexdigest()[:20]


def cache_base() -> Path:
    """``$EHSM_CACHE_DIR`` or ``~/.cache/ehsm``; the kernels are under ``numba/`` in it."""
    root = os.environ.get("EHSM_CACHE_DIR")
    return Path(root) if root else Path.home() / ".cache" / "ehsm"


def cache_root() -> Path:
    """The folder of this package content's kernels: ``<cache_base>/numba/<digest>``."""
    return cache_base() / "numba" / _DIGEST


_DIGEST = _package_digest()


def covers(py_func) -> bool:
    """True if ``py_func`` is defined in a module of this package (its kernels are cached here)."""
    try:
        return Path(py_func.__code__.co_filename).resolve().parent == PACKAGE_DIR
    except (OSError, AttributeError):
        return False


def _initial_state() -> str:
    """What the cache held for this package content when the package was imported (before this process wrote)."""
    root = cache_root()
    if root.is_dir() and any(root.glob("*.nbi")):
        return "filled"
    others = root.parent.is_dir() and any(p.is_dir() and p.name != _DIGEST for p in root.parent.iterdir())
    return "changed" if others else "empty"


_STATE_AT_IMPORT = _initial_state()
_writable: dict[str, bool] = {}
_not_writable: dict[str, OSError] = {}
_warned = False


def _warn_once(what: str, exc: BaseException) -> None:
    global _warned
    if _warned:
        return
    _warned = True
    warnings.warn(f"ehsm_physics: cannot {what} the compiled-kernel cache {cache_root()} "
                  f"({exc.strerror if isinstance(exc, OSError) and exc.strerror else exc}); kernels not found "
                  f"there are compiled in this process and not kept (set EHSM_CACHE_DIR to a writable folder)",
                  KernelCacheWarning, stacklevel=2)


def compile_reason() -> str:
    """Why a kernel of this package is being compiled in this process, in words for a progress line."""
    root = cache_root()
    if _writable.get(str(root)) is False:
        return f"the kernel cache {root} is not writable: compiled in every process"
    if _STATE_AT_IMPORT == "empty":
        return f"first use on this machine; cached in {root}"
    if _STATE_AT_IMPORT == "changed":
        return f"the physics sources changed since kernels were last cached; cached in {root}"
    return f"kernels missing from the cache {root}; cached there now"


class PackageContentCacheLocator(*_LOCATOR_BASES):
    """Cache path derived from the package content, not from where the package lies."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(cache_root())

    def get_cache_path(self):
        return self._cache_path

    def ensure_cache_path(self):
        """Create and probe the folder once per process; never raises: a folder that cannot be written is still
        read, and a kernel that cannot be saved is kept in memory (one warning, when the first one is saved)."""
        if self._cache_path in _writable:
            return
        try:
            super().ensure_cache_path()
            _writable[self._cache_path] = True
        except OSError as exc:
            _writable[self._cache_path] = False
            _not_writable[self._cache_path] = exc

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            inside = Path(py_file).resolve().parent == PACKAGE_DIR
        except OSError:
            return None
        if not inside:
            return None
        return super().from_function(py_func, py_file)


class LockedIndexDataCacheFile(_INDEX_FILE):
    """numba's index and data files, with the index update under a file lock and I/O errors in this package's
    cache reported once instead of raised (outside it, numba's behaviour is unchanged)."""

    def __init__(self, cache_path, filename_base, source_stamp):
        super().__init__(cache_path, filename_base, source_stamp)
        self._ours = os.path.abspath(cache_path) == os.path.abspath(cache_root())

    @contextlib.contextmanager
    def _locked(self):
        try:
            import fcntl
        except ImportError:     # not POSIX: numba's own write-and-rename only
            yield
            return
        with open(self._index_path + ".lock", "a+b") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)

    def save(self, key, data):
        if not self._ours:
            return super().save(key, data)
        if _writable.get(self._cache_path) is False:
            _warn_once("write", _not_writable[self._cache_path])
            return None
        try:
            with self._locked():
                return super().save(key, data)
        except OSError as exc:
            _writable[self._cache_path] = False
            _warn_once("write", exc)
            return None

    def load(self, key):
        if not self._ours:
            return super().load(key)
        try:
            return super().load(key)
        except (OSError, EOFError, pickle.UnpicklingError, ValueError, TypeError, AttributeError) as exc:
            if isinstance(exc, OSError) and exc.errno == errno.ENOENT:
                return None
            _warn_once("read", exc)
            return None


def cache_statistics(modules=None) -> dict[str, dict[str, int]]:
    """Per compiled function of this package loaded in the process: ``{"hits": n, "misses": n}`` from numba's
    dispatcher statistics (a miss is a compilation). ``modules``: the module objects to scan (default: every
    loaded ``ehsm_physics`` module, and the steppers of :func:`ehsm_physics.integrator.specialise`)."""
    from numba.core.registry import CPUDispatcher

    if modules is None:
        modules = [m for name, m in list(sys.modules.items())
                   if m is not None and (name == "ehsm_physics" or name.startswith("ehsm_physics."))]
    found = {}
    for module in modules:
        for value in list(vars(module).values()):
            if isinstance(value, CPUDispatcher):
                found[id(value)] = value
        for steppers in getattr(module, "_SPECIALISED", {}).values():
            for value in vars(steppers).values():
                if isinstance(value, CPUDispatcher):
                    found[id(value)] = value
    out = {}
    for disp in found.values():
        stats = disp.stats
        hits, misses = sum(stats.cache_hits.values()), sum(stats.cache_misses.values())
        if hits or misses:
            out[f"{disp.py_func.__module__}.{disp.py_func.__qualname__}"] = {"hits": hits, "misses": misses}
    return out


def install() -> None:
    """Put this package's locator and locked index in front of numba's (or, without numba's private caching API,
    point numba's own locators at :func:`cache_root`)."""
    if PRIVATE_API_MISSING is not None:
        _install_fallback()
        return
    if PackageContentCacheLocator not in _LOCATOR_CLASSES:
        _LOCATOR_CLASSES.insert(0, PackageContentCacheLocator)
    if not issubclass(caching.IndexDataCacheFile, LockedIndexDataCacheFile):
        caching.IndexDataCacheFile = LockedIndexDataCacheFile


def _install_fallback() -> None:
    import numba

    root = str(cache_root())
    if numba.config.CACHE_DIR == root:
        return
    numba.config.CACHE_DIR = root
    warnings.warn(f"ehsm_physics: numba {numba.__version__} lacks the caching API this package extends "
                  f"({PRIVATE_API_MISSING}); numba's own cache locators keep the compiled kernels in {root}, keyed "
                  f"by the path of each source file (a copy of the package in another folder compiles again)",
                  KernelCacheWarning, stacklevel=2)
