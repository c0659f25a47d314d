"""The FMU binary `ehsm build` puts in every FMU: pythonfmu's (FMI 2.0) or pythonfmu3's (FMI 3.0, ``--fmi 3``) export
wrapper, compiled here, linking libpython.

pythonfmu 0.7.0 ships one prebuilt ``libpythonfmu-export.so`` that does not link libpython (a C host must
``LD_PRELOAD`` it) and lets the interpreter find packages only through ``PYTHONPATH`` / ``PYTHONHOME``. ``ehsm
build`` compiles the same sources (vendored in ``ehsm_build/native/``, origin in its README) with the build
interpreter's compiler and flags into a library (``binaries/linux64/ehsm-pythonfmu-export.so`` in the FMU) that

- links ``libpython3.X.so`` with an RPATH to the build interpreter's library folder (found there on this machine,
  otherwise through the loader's normal search: a matching libpython installed system-wide);
- makes libpython's symbols global before starting the interpreter, so that numpy's extension modules load in a
  host that opened the FMU with ``RTLD_LOCAL``;
- starts the interpreter without ``site`` and without signal handlers, then runs ``ehsm_fmi/fmu_site.py`` (the
  documented search order for site-packages, recorded at build time in ``resources/ehsm_fmu_site.json``,
  overridable with ``EHSM_FMU_SITE_PACKAGES``) and checks the packages the FMU needs: a missing one makes
  ``fmi2Instantiate`` return NULL with a logged message naming it and the fix;
- returns the Python method's status when it returns an ``Fmi2Status`` (``exit_initialization_mode`` returns Error
  for a parameter it refused, ``do_step`` and ``terminate`` Error for a call out of the calling sequence;
  pythonfmu's stock binary can only return OK, Discard from ``do_step``, or Fatal);
- logs Error and Fatal messages even with logging off, formats a Python exception as Python prints it;
- keeps its interpreter state in a plain pointer released once, by an exit handler (the stock binary's static
  ``shared_ptr`` was released twice at exit: the heap corruption ``ehsm_fmi.bundle`` works around for the stock
  binary), and pins itself in memory (an interpreter with numpy cannot be started twice);
- keeps one Python thread state per host thread, made at its first call (upstream built and destroyed one in every
  FMI call of a C or C++ host: an mmap, a munmap and a gettid each; tests/fmu/test_syscalls.py), released when the
  last instance on that thread is freed (the interpreter imports ``threading`` on its own thread first, so that
  finalisation does not wait for a host thread's kept state);
- fixes two upstream faults on error paths (a double release of the model after an exception, ``Py_Finalize`` on a
  script that does not compile).

The FMU's ``binaries/linux64/<modelIdentifier>.so`` is a small loader (``ehsm_build/native/loader.c``, libc and libdl
only) that opens that library at ``fmi2Instantiate`` and forwards every call to it: so a host can always load the
FMU, and a missing libpython is a logged message (the reason and the fix) with ``fmi2Instantiate`` returning NULL,
not a failure of the host's own ``dlopen``.

The FMI 3.0 binary is the same story (:data:`WRAPPERS`): pythonfmu3 0.3.4's sources, vendored in
``ehsm_build/native3/``, compiled with the interpreter start-up of ``native/pythonfmu/PyState.hpp`` into
``binaries/x86_64-linux/ehsm-pythonfmu3-export.so`` behind its own loader (``native3/loader3.c``), with the same
thread-state, status, logging, start-up and exit-time changes, and two of its own: a function it does not
implement (``fmi3GetFloat32``, the 8- and 16-bit integers, Binary, Clock, ...) and Scheduled Execution return
Error with a logged message (upstream threw a C++ exception out of the C interface: the host aborted), and its own
functions are compiled hidden but for the FMI functions and ``ehsmWrapperVersion`` (``finalizePythonInterpreter``,
which the master used to call after ``fmi3FreeInstance`` to work around the double release, is no longer exported).

Every change to pythonfmu's and pythonfmu3's sources is marked ``ehsm:``. The compiled library and loader are
cached under ``<cache>/wrapper/<key>`` (``$EHSM_CACHE_DIR`` or ``~/.cache/ehsm``), keyed by the sources, the compiler
command and the Python build, so a rebuild of the FMUs does not compile them again.

Without a C++ compiler or the Python headers, ``ehsm build`` falls back to pythonfmu's (pythonfmu3's) stock binary
and says so: those FMUs still run in every Python host and in ``ehsm run``; only a C or C++ host then needs ``ehsm
host-env``. ``--self-contained`` needs this binary and fails instead.
"""
from __future__ import annotations

import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

NATIVE = Path(__file__).resolve().parent / "native"
NATIVE3 = Path(__file__).resolve().parent / "native3"
LOADER = "loader.so"
"""The loader as cached; in the FMU it is ``binaries/<platform>/<modelIdentifier>.so``."""


@dataclass(frozen=True)
class Wrapper:
    """What the FMU binary of one FMI version is compiled from and where it goes in the FMU."""

    fmi: int
    sources: tuple[str, ...]
    """The wrapper's C++ sources, relative to the first of ``include``."""
    loader_source: str
    include: tuple[Path, ...]
    library: str
    """The wrapper proper, beside the loader in the FMU's ``binaries/<platform>/``."""
    platform: str
    abi: str
    """Version of the changes made to the wrapper (``ehsmWrapperVersion()`` returns ``ehsm-<abi>``)."""
    flags: tuple[str, ...] = ()


WRAPPERS = {
    2: Wrapper(2, ("pythonfmu/fmi2.cpp", "pythonfmu/PySlaveInstance.cpp"), "loader.c", (NATIVE,),
               "ehsm-pythonfmu-export.so", "linux64", "3"),
    3: Wrapper(3, ("cppfmu/cppfmu_cs.cpp", "cppfmu/fmi_functions.cpp", "pythonfmu/PySlaveInstance.cpp"), "loader3.c",
               (NATIVE3, NATIVE), "ehsm-pythonfmu3-export.so", "x86_64-linux", "3-2", ("-fvisibility=hidden",)),
}
"""The FMU binary of each FMI version. FMI 3.0 takes the interpreter start-up (``pythonfmu/PyState.hpp``) and the
loader's shared part (``wrapper_open.h``) from ``native/``."""
LIBRARY = WRAPPERS[2].library
ABI = WRAPPERS[2].abi
RUNTIME_PACKAGES = ("numpy", "numba", "llvmlite")
"""What the FMUs import at run time besides the standard library and their bundled packages (``ehsm_physics``,
``ehsm_fmi``, ``pythonfmu``); scipy is used only by the physics' reference solutions, never inside an FMU.
``tests/fmu/test_wrapper.py`` checks this list against the bundled sources' imports."""
RECORD = "ehsm_fmu_site.json"
"""The search-order record in the FMU's ``resources/`` (read by ``ehsm_fmi/fmu_site.py``, which names it too)."""


class WrapperUnavailable(RuntimeError):
    """The wrapper cannot be compiled here (no compiler, no Python headers, no shared libpython); says which."""


@dataclass(frozen=True)
class Toolchain:
    """How the wrapper is compiled for the running interpreter."""

    cxx: list[str]
    include: Path
    libdir: Path
    libpython: str
    """The library's link name, ``python3.11`` for ``-lpython3.11``."""

    def compile_command(self, w: Wrapper, source: str, obj: Path) -> list[str]:
        return [*self.cxx, "-std=c++17", "-O2", "-fPIC", "-pthread", *w.flags, *(f"-I{d}" for d in w.include),
                f"-I{self.include}", f'-DEHSM_WRAPPER_VERSION="ehsm-{w.abi}"', "-c", str(w.include[0] / source),
                "-o", str(obj)]

    def link_command(self, w: Wrapper, objects: list[Path], out: Path) -> list[str]:
        return [*self.cxx, "-shared", "-pthread", *map(str, objects), "-o", str(out), f"-L{self.libdir}",
                f"-l{self.libpython}", f"-Wl,-rpath,{self.libdir}", "-Wl,--no-undefined", "-static-libstdc++",
                "-static-libgcc", "-Wl,--exclude-libs,ALL", "-ldl"]

    def loader_command(self, w: Wrapper, out: Path) -> list[str]:
        version = self.libpython.removeprefix("python")
        return [*self.cxx, "-x", "c", "-std=c11", "-O2", "-fPIC", "-shared", "-pthread",
                *(f"-I{d}" for d in w.include), f'-DEHSM_WRAPPER_VERSION="ehsm-{w.abi}"',
                f'-DEHSM_PYTHON_VERSION="{version}"', f'-DEHSM_LIBPYTHON_DIR="{self.libdir}"',
                str(w.include[0] / w.loader_source), "-o", str(out), "-Wl,--no-undefined", "-ldl"]

    def commands(self, folder: Path, w: Wrapper = WRAPPERS[2]) -> list[list[str]]:
        """The compile commands (one per source and the loader, run in parallel), then the link command, building
        the wrapper ``w`` in ``folder``."""
        objects = [folder / (Path(s).stem + ".o") for s in w.sources]
        return [self.compile_command(w, s, o) for s, o in zip(w.sources, objects)] + \
            [self.loader_command(w, folder / LOADER), self.link_command(w, objects, folder / w.library)]


def toolchain() -> Toolchain:
    """The compiler and Python paths of the running interpreter; WrapperUnavailable says what is missing."""
    if not sys.platform.startswith("linux"):
        raise WrapperUnavailable(f"the wrapper is built on Linux only (this is {sys.platform})")
    cxx = shlex.split(os.environ.get("CXX") or sysconfig.get_config_var("CXX") or "g++")
    if not cxx or shutil.which(cxx[0]) is None:
        raise WrapperUnavailable(f"no C++ compiler {cxx[0] if cxx else '(empty CXX)'!r} on PATH (Debian: apt-get "
                                 f"install g++)")
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").is_file():
        raise WrapperUnavailable(f"no Python headers in {include} (Debian: apt-get install "
                                 f"python{sys.version_info.major}.{sys.version_info.minor}-dev)")
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    ldversion = sysconfig.get_config_var("LDVERSION") or f"{sys.version_info.major}.{sys.version_info.minor}"
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not (libdir / f"libpython{ldversion}.so").exists():
        raise WrapperUnavailable(f"no shared libpython{ldversion}.so in {libdir}: this interpreter was built "
                                 f"without --enable-shared")
    return Toolchain(cxx=cxx, include=include, libdir=libdir, libpython=f"python{ldversion}")


def cache_key(tc: Toolchain, w: Wrapper = WRAPPERS[2]) -> str:
    """Digest of everything the compiled library depends on: sources, compiler command, compiler and Python."""
    h = hashlib.sha256()
    for folder in w.include:
        for path in sorted(p for p in folder.rglob("*") if p.is_file()):
            h.update(path.relative_to(folder.parent).as_posix().encode() + b"\0" + path.read_bytes())
    h.update(repr(tc.commands(Path("OUT"), w)).encode())
    version = subprocess.run([*tc.cxx, "--version"], capture_output=True, text=True).stdout
    h.update(version.encode() + sys.version.encode() + str(sysconfig.get_config_var("SOABI")).encode())
    return h.hexdigest()[:20]


def cache_folder() -> Path:
    root = os.environ.get("EHSM_CACHE_DIR")
    return (Path(root) if root else Path.home() / ".cache" / "ehsm") / "wrapper"


def compiled_wrapper(report: dict | None = None, fmi: int = 2) -> Path:
    """The folder of the compiled wrapper (``WRAPPERS[fmi].library``) and loader (LOADER) for the running
    interpreter, from the cache or compiled now (``report``: filled with ``cached`` and ``seconds``). Raise
    WrapperUnavailable when it cannot be compiled here."""
    import time

    w = WRAPPERS[fmi]
    tc = toolchain()
    target = cache_folder() / cache_key(tc, w) / w.library
    if report is not None:
        report.update(cached=target.is_file(), seconds=0.0, path=str(target.parent))
    if target.is_file():
        return target.parent
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError:  # a read-only cache: compile for this process only (a temporary folder, left for the FMUs)
        target = Path(tempfile.mkdtemp(prefix="ehsm_wrapper_")) / cache_key(tc, w) / w.library
        target.parent.mkdir(parents=True)
        if report is not None:
            report["path"] = str(target.parent)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix=".build-", dir=target.parent) as tmp:
        *compiles, link = tc.commands(Path(tmp), w)
        procs = [subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) for c in compiles]
        outputs = [(proc.communicate()[0], proc.returncode) for proc in procs]
        if not any(rc for _, rc in outputs):
            proc = subprocess.run(link, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            outputs.append((proc.stdout, proc.returncode))
        failed = [text for text, rc in outputs if rc]
        if failed:
            raise WrapperUnavailable("compiling the FMU wrapper failed:\n" + failed[0][-3000:])
        os.replace(Path(tmp) / LOADER, target.parent / LOADER)
        os.replace(Path(tmp) / w.library, target)  # last: its presence marks the folder complete
    if report is not None:
        report["seconds"] = time.perf_counter() - t0
    return target.parent


def site_record(self_contained: bool = False, fmi: int = 2) -> dict:
    """What ``ehsm_fmi/fmu_site.py`` reads in the FMU: the build's Python, site-packages and package versions."""
    from importlib.metadata import version

    folders = []
    for p in sys.path:
        if p and p.rstrip("/").endswith(("site-packages", "dist-packages")) and Path(p).is_dir() \
                and p not in folders:
            folders.append(p)
    return {"format": 1, "python": list(sys.version_info[:2]), "python_version": sys.version.split()[0],
            "site_packages": folders, "requires": {name: version(name) for name in RUNTIME_PACKAGES},
            "self_contained": self_contained, "wrapper": f"ehsm-{WRAPPERS[fmi].abi}"}


VENDOR_COMPRESSLEVEL = 1
"""Deflate level of the vendored packages: level 6 makes the 179 MB ``libllvmlite.so`` 10 % smaller than level 1
at 2.6 times the compression time (measured on this project's build machine)."""

_pyc_cache: dict[Path, bytes] = {}


def unchecked_pyc(source: Path) -> bytes:
    """The byte code of ``source`` as an unchecked-hash ``.pyc`` (PEP 552): valid whatever the extracted file's
    modification time, so that a fresh extraction imports without compiling (and a read-only one at all)."""
    import py_compile

    if source not in _pyc_cache:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "x.pyc"
            py_compile.compile(str(source), cfile=str(out), dfile=source.name, doraise=True,
                               invalidation_mode=py_compile.PycInvalidationMode.UNCHECKED_HASH)
            _pyc_cache[source] = out.read_bytes()
    return _pyc_cache[source]


def install(fmu: Path, binary: Path, record: dict, vendor: dict[str, Path] | None = None, fmi: int = 2) -> None:
    """Rewrite ``fmu`` with the loader and the wrapper of the folder ``binary`` (:func:`compiled_wrapper` of the
    same ``fmi``) as its Linux binaries, the site record, and (self-contained) the ``vendor``
    folders (name -> folder, copied under ``resources/site-packages/<name>`` with unchecked-hash byte code beside
    every module, the installed caches left out)."""
    fmu = Path(fmu)
    platform, library = WRAPPERS[fmi].platform, WRAPPERS[fmi].library
    tmp = fmu.with_name(fmu.name + ".tmp")
    tag = sys.implementation.cache_tag
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED, compresslevel=6) as dst:
        binaries = [n for n in src.namelist() if n.startswith(f"binaries/{platform}/") and n.endswith(".so")
                    and n != f"binaries/{platform}/{library}"]
        if len(binaries) != 1:
            raise RuntimeError(f"{fmu}: expected one binaries/{platform}/*.so, found {binaries}")
        for info in src.infolist():
            if info.filename == binaries[0]:
                dst.write(Path(binary) / LOADER, binaries[0])
                dst.write(Path(binary) / library, f"binaries/{platform}/{library}")
            elif info.filename not in (f"resources/{RECORD}", f"binaries/{platform}/{library}"):
                dst.writestr(info, src.read(info))
        dst.writestr(f"resources/{RECORD}", json.dumps(record, indent=1) + "\n")
        for name, folder in (vendor or {}).items():
            for path in sorted(Path(folder).rglob("*")):
                if not path.is_file() or "__pycache__" in path.parts:
                    continue
                arc = f"resources/site-packages/{name}/{path.relative_to(folder).as_posix()}"
                dst.write(path, arc, compresslevel=VENDOR_COMPRESSLEVEL)
                if path.suffix == ".py":
                    pyc = f"{arc.rsplit('/', 1)[0]}/__pycache__/{path.stem}.{tag}.pyc"
                    dst.writestr(pyc, unchecked_pyc(path), compress_type=zipfile.ZIP_DEFLATED,
                                 compresslevel=VENDOR_COMPRESSLEVEL)
    os.replace(tmp, fmu)

