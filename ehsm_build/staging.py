"""What both FMU builds share (:mod:`ehsm_build.build`, FMI 2.0; :mod:`ehsm_build.build3`, FMI 3.0): the capability
flags, the error they raise, staging the bundled packages and the model-description checks of both FMI versions.

Its own module so that the FMI 3.0 build imports none of the FMI 2.0 one (``ehsm build`` dispatches to
:mod:`ehsm_build.build3`, so an import back would be a cycle).
"""
from __future__ import annotations

import sys
from pathlib import Path

BUNDLED_PACKAGES = ("ehsm_physics", "ehsm_fmi", "ehsm_format")
BUNDLE_IGNORE = ("__pycache__", "*.pyc", "*.nbi", "*.nbc", "fmu_src")
"""Left out of the bundled packages: caches, and the FMU scripts (package data of ehsm_fmi, not run in an FMU)."""
BUILD_OPTIONS = dict(
    canGetAndSetFMUstate=True,
    canSerializeFMUstate=True,
    needsExecutionTool=False,
    canHandleVariableCommunicationStepSize=True,
    canInterpolateInputs=False,
    canBeInstantiatedOnlyOncePerProcess=False,
)
"""The FMI 2.0 capability flags every FMU is built with (the FMI 3.0 build renames them)."""


class BuildError(RuntimeError):
    """An FMU could not be built or failed its validation."""


def make_importable(script: Path, extra_files=()) -> None:
    """Put the folders of the script and of its extra Python files on sys.path (the declaration imports them)."""
    for folder in [str(Path(e).parent) for e in extra_files if Path(e).suffix == ".py"] + [str(Path(script).parent)]:
        if folder not in sys.path:
            sys.path.insert(0, folder)


def stage_bundle(tmp: Path) -> list[Path]:
    """Copy the packages every FMU bundles (BUNDLED_PACKAGES, without caches) into tmp/bundle; the copies."""
    import shutil

    staged = []
    for pkg in BUNDLED_PACKAGES:
        dest = tmp / "bundle" / pkg
        shutil.copytree(package_dir(pkg), dest, ignore=shutil.ignore_patterns(*BUNDLE_IGNORE))
        staged.append(dest)
    return staged


def package_dir(name: str) -> Path:
    """The folder of an importable package (a checkout's or the installation's, whichever this ehsm imports)."""
    import importlib.util

    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        raise BuildError(f"package {name} is not importable from {sys.executable}")
    return Path(list(spec.submodule_search_locations)[0])


def common_problems(path: Path):
    """fmpy's validator, then the checks of both FMI versions fmpy does not make: ``(problems, model
    description)``; the description is None when fmpy's validator already found problems."""
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    problems = [f"fmpy validate: {p}" for p in validate_fmu(str(path))]
    if problems:
        return problems, None
    md = read_model_description(str(path))
    state = "FMUState" if md.fmiVersion.startswith("3") else "FMUstate"
    for v in md.modelVariables:
        if v.causality == "output" and v.initial not in ("calculated", None):
            problems.append(f"output {v.name} has initial={v.initial}")
    if md.coSimulation is None or not md.coSimulation.canGetAndSetFMUstate or \
            not md.coSimulation.canSerializeFMUstate:
        problems.append(f"canGetAndSet{state} / canSerialize{state} not set")
    if md.defaultExperiment is None or md.defaultExperiment.stepSize is None:
        problems.append("no DefaultExperiment stepSize")
    return problems, md


def declared_unitless(model_name: str) -> set[str]:
    """The variables an FMU of the catalogue declares without a unit (unit "": the signal source's values, in the
    unit of whatever input they drive); empty for a model not in the catalogue."""
    from ehsm_fmi.catalog import CatalogueError, catalogue

    try:
        entry = catalogue().get(model_name)
        cls = entry.subsystem() if entry is not None else None
    except (CatalogueError, ImportError):
        return set()
    if cls is None:
        return set()
    return {v.name for v in (*cls.parameters, *cls.inputs, *cls.outputs, *cls.states) if v.unit == ""}

