"""System checks of a scenario file: the master's own pre-run validation, presented as findings.

:func:`ehsm.system.load_system` is the one place that decides whether a scenario can run (causality, types, units,
unconnected inputs, doubly driven inputs, feedthrough cycles the algorithm cannot iterate, ...). This adapter calls it
and turns each of its problems into an error finding and each of its warnings into a warning, with rule
``scenario``, the scenario key as the variable and, where the key's table or assignment can be found, its line.
"""
from __future__ import annotations

import re
from pathlib import Path

from .report import Finding, error, info, warning


def check_scenario(path: str | Path) -> tuple[list[Finding], dict | None]:
    """Validate a scenario file as the master does before running it; return findings and a short summary."""
    from ehsm.errors import ScenarioError
    from ehsm.system import load_system

    path = Path(path)
    lines = _lines(path)
    try:
        system = load_system(path)
    except ScenarioError as exc:
        return ([_finding(error, p, lines) for p in exc.problems]
                + [_finding(warning, p, lines) for p in exc.warnings]), None
    except Exception as exc:  # noqa: BLE001 - a defect of the master must not hide the other files' reports
        return [error("scenario", f"the master's validation failed unexpectedly: {type(exc).__name__}: {exc}",
                      check="system")], None
    findings = [_finding(warning, p, lines) for p in system.warnings]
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


def _lines(path: Path) -> list[str]:
    try:
        return path.read_text("utf-8", "replace").splitlines()
    except OSError:
        return []


def _finding(make, problem, lines: list[str]) -> Finding:
    key = problem.key if problem.key not in ("", "-") else None
    return make("scenario", problem.message, variable=key, line=_line_of(key, lines), check="system")


def _line_of(key: str | None, lines: list[str]) -> int | None:
    """The line of a dotted key: its ``[table]`` header, or ``name =`` inside the parent table."""
    if not key:
        return None
    key = re.sub(r"\[\d+\]$", "", key)
    parts = key.split(".")
    for k in range(len(parts), 0, -1):
        table = ".".join(parts[:k])
        header = re.compile(r"^\s*\[\[?\s*" + re.escape(table) + r"\s*\]\]?\s*(#.*)?$")
        for n, text in enumerate(lines, start=1):
            if header.match(text):
                if k == len(parts):
                    return n
                name = re.compile(r"^\s*" + re.escape(parts[k]) + r"\s*=")
                for m in range(n, len(lines)):
                    if lines[m].lstrip().startswith("["):
                        break
                    if name.match(lines[m]):
                        return m + 1
                return n
    first = re.compile(r"^\s*" + re.escape(parts[0]) + r"\s*=")
    for n, text in enumerate(lines, start=1):
        if first.match(text):
            return n
    return None
