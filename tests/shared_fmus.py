"""The catalogue's FMUs built once per test session and build configuration (FMI 2.0 or 3.0), shared by every test
directory and pytest-xdist worker through the ``catalogue_fmus`` fixture of tests/conftest.py.

A build lands in ``ROOT/<key>/fmi<N>/<Name>.fmu``, nothing else in that folder (its locks and staging are beside
it); ``key`` is a digest of everything the FMU is built from (the FMU scripts, the bundled packages, the builder and
its native sources, the pythonfmu versions, the interpreter), so a source changed during the session gets a new
folder, never a stale FMU. Each FMU is built under an exclusive lock of its own (``fcntl.flock``: the kernel releases
it if its holder dies) into a private staging folder, passes the build's validation (fmpy's and the project's) and
is moved into place by one rename: no two processes build the same FMU, none reads a half-written one, and two
processes asking for the same list build different FMUs side by side.
Tests of the build itself (tests/install, the self-contained build, the kernel cache, the ``ehsm build`` command)
do not use this: they build what they test.
"""
from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import sys
from importlib.metadata import version
from pathlib import Path

BUILT_FROM = ("ehsm_build",)
"""Packages the FMUs are built by, besides those they bundle (``ehsm_fmi.bundle.BUNDLED``) and their scripts."""
SKIPPED = ("__pycache__", ".pyc", ".nbi", ".nbc")
"""Caches beside the sources: no input of a build."""


def source_key(fmi: int) -> str:
    """Digest of every input of an FMI ``fmi`` build of the catalogue (file names and contents, tool versions)."""
    from ehsm_build.build import FMU_SRC
    from ehsm_build.staging import package_dir
    from ehsm_fmi.bundle import BUNDLED

    digest = hashlib.sha256(f"fmi{fmi} {sys.version} pythonfmu {version('pythonfmu')} "
                            f"pythonfmu3 {version('pythonfmu3')}".encode())
    folders = [Path(FMU_SRC)] + [package_dir(p) for p in (*BUNDLED, *BUILT_FROM)]
    for folder in folders:
        for path in sorted(folder.rglob("*")):
            if path.is_file() and not any(part in SKIPPED or part.endswith(SKIPPED) for part in path.parts):
                digest.update(f"{path.relative_to(folder.parent)}\0".encode() + path.read_bytes() + b"\0")
    return digest.hexdigest()[:20]


def locked(lock_file: Path, wait: bool):
    """``lock_file`` opened and locked exclusively (closing it releases the lock); None if ``wait`` is False and
    another process holds it."""
    f = open(lock_file, "a")
    try:
        fcntl.flock(f, fcntl.LOCK_EX if wait else fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.close()
        return None
    return f


def build_one(name: str, folder: Path, fmi: int) -> bool:
    """Build ``folder/<name>.fmu`` unless it is there (the caller holds its lock); True if it was built now."""
    from ehsm_build.build import FMU_SRC, build_fmu, check_model_description
    from ehsm_build.build3 import build_fmu3, check_model_description3
    from ehsm_build.staging import BuildError

    target = folder / f"{name}.fmu"
    if target.is_file():
        return False
    build, check = (build_fmu, check_model_description) if fmi == 2 else (build_fmu3, check_model_description3)
    staging = folder.parent / "staging" / f"{folder.name}-{name}-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    try:
        path = build(Path(FMU_SRC) / f"{name}.py", staging)
        problems = check(path)
        if problems:
            raise BuildError(f"{name} (FMI {fmi}): " + "; ".join(problems))
        os.replace(path, target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return True


def catalogue_fmus(root: Path, names, fmi: int = 2) -> tuple[dict[str, Path], list[str]]:
    """({name: path} of the catalogue FMUs ``names``, FMI ``fmi``, from the shared builds under ``root``; the
    names this call built). Free FMUs are built first; then it waits for those another process is building."""
    folder = Path(root) / source_key(fmi) / f"fmi{fmi}"
    locks = folder.parent / "locks"
    for made in (folder, locks):
        made.mkdir(parents=True, exist_ok=True)
    pending, built = list(dict.fromkeys(names)), []
    while pending:
        name, lock = pending[0], None
        for candidate in pending:  # a free one first: two processes build different FMUs side by side
            lock = locked(locks / f"{folder.name}-{candidate}", wait=False)
            if lock is not None:
                name = candidate
                break
        with lock or locked(locks / f"{folder.name}-{name}", wait=True):
            if build_one(name, folder, fmi):
                built.append(name)
        pending.remove(name)
    return {name: folder / f"{name}.fmu" for name in names}, built
