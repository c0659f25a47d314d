"""TLM port declarations (:mod:`ehsm.slaves.ports`) checked against the FMU's variables, and listed for the summary."""
from __future__ import annotations

from pathlib import Path

from ehsm.validate.report import Finding, error, info


def check_ports(path: str | Path) -> tuple[list[Finding], list[dict]]:
    """Findings on the declared ports (an error per inconsistency) and one summary row per port. An FMU that
    declares no ports gets neither: ports are optional."""
    from ehsm.slaves.ports import port_problems
    from ehsm.slaves.slave import read_model_info

    try:
        model = read_model_info(path)
    except Exception as exc:  # noqa: BLE001 - the static checks report why the description cannot be read
        return [info("ports", f"port declarations not read: {type(exc).__name__}: {exc}", check="ports")], []
    findings = [error("ports", problem, check="ports") for problem in port_problems(model)]
    rows = [{"name": p.name, "role": p.role, "medium": p.medium, "members": dict(p.members),
             "line_delay": {"steps": p.delay_steps, "fixed": p.delay} if p.role == "C" else None,
             "node": list(p.node) if p.node else None, "description": p.description} for p in model.ports.values()]
    return findings, rows


