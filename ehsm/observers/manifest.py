"""Provenance manifest: what produced a result, enough to reproduce it."""
from __future__ import annotations

import datetime
import platform
import sys
from importlib import metadata


def _version(pkg: str) -> str | None:
    try:
        return metadata.version(pkg)
    except metadata.PackageNotFoundError:
        return None


def build_manifest(system, result, settings: dict, overrides: dict | None = None) -> dict:
    comps = {}
    for name, c in system.components.items():
        comps[name] = {"model": c.info.name, "guid": c.info.guid, "generation_tool": c.info.generation_tool,
                       "source": str(c.fmu) if c.fmu else c.info.source, "sha256": c.info.sha256 or None,
                       "fmi_version": c.info.fmi_version if c.fmu else None,
                       "parameters": c.parameters, "step_multiple": c.step_multiple,
                       "can_get_set_state": c.info.can_get_set_state,
                       "can_variable_step": c.info.can_variable_step}
    return {
        "ehsm_manifest_version": 1,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "scenario": {"path": str(system.path), "sha256": system.sha256, "title": system.title,
                     "data_files": system.data_files, "overrides": overrides or {}},
        "components": comps,
        "master": settings,
        "status": result.status if result else "not run",
        "reason": result.reason if result else "",
        "error": result.error if result else None,
        "final_time": result.time if result else None,
        "steps": result.steps if result else 0,
        "wall_time_s": result.wall_time if result else 0.0,
        "environment": {"python": sys.version.split()[0], "platform": platform.platform(),
                        "machine": platform.machine(),
                        "packages": {p: _version(p) for p in ("ehsm", "numpy", "scipy", "fmpy", "pythonfmu",
                                                              "pythonfmu3", "matplotlib", "numba")}},
    }
