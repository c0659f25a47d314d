"""System checks of a scenario file: the master's own pre-run validation, presented as findings.

:func:`ehsm.scenario.system.load_system` is the one place that decides whether a scenario can run (causality, types,
units, unconnected inputs, doubly driven inputs, feedthrough cycles the algorithm cannot iterate, ...). This adapter
calls it and turns each of its problems into an error finding and each of its warnings into a warning, with rule
``scenario``, the scenario key as the variable and the line the master's problem names (:mod:`ehsm.scenario.locate`, the
line ``ehsm run`` prints).
"""
from __future__ import annotations

from pathlib import Path

from ehsm.validate.report import Finding, error, info, warning


def check_scenario(path: str | Path) -> tuple[list[Finding], dict | None]:
    """Validate a scenario file as the master does before running it; return findings and a short summary."""
    from ehsm.errors import ScenarioError
    from ehsm.scenario.system import load_system

    path = Path(path)
    try:
        system = load_system(path)
    except ScenarioError as exc:
        return [_finding(error, p) for p in exc.problems] + [_finding(warning, p) for p in exc.warnings], None
    except Exception as exc:  # noqa: BLE001 - a defect of the master must not hide the other files' reports
        return [error("scenario", f"the master's validation failed unexpectedly: {type(exc).__name__}: {exc}",
                      check="system")], None
    findings = [_finding(warning, p) for p in system.warnings]
    loops = getattr(system, "loops", None) or []
    for loop in loops:
        findings.append(info("scenario", "algebraic loop (direct feedthrough cycle): " + " -> ".join(map(str, loop)),
                             check="system"))
    summary = {"title": getattr(system, "title", path.stem),
               "components": {name: str(c.fmu) if getattr(c, "fmu", None) else "in-process model"
                              for name, c in system.components.items()},
               "connections": len(system.connections)}
    if system.experiment is not None:
        e = system.experiment
        summary["experiment"] = {"start": e.start, "stop": e.stop, "step": e.step, "algorithm": e.algorithm}
    return findings, summary


def _finding(make, problem) -> Finding:
    key = problem.key if problem.key not in ("", "-") else None
    return make("scenario", problem.message, variable=key, line=problem.line, check="system")
