"""The subsystem models of the EHSM, by the name their FMU carries."""
from __future__ import annotations

import importlib

SUBSYSTEMS = {
    "HPS": ("ehsm_physics.supply", "HydraulicPowerSupply"),
    "HPS2": ("ehsm_physics.supply", "SharedSupply2"),
    "HPS4": ("ehsm_physics.supply", "SharedSupply4"),
    "Throttle": ("ehsm_physics.throttle", "Throttle"),
    "EHSV": ("ehsm_physics.servo_valve", "ServoValve"),
    "BentAxisMotor": ("ehsm_physics.motor", "BentAxisMotor"),
    "PID": ("ehsm_physics.controllers", "PID"),
    "PDPI": ("ehsm_physics.controllers", "PDPI"),
}


def subsystem_class(name: str):
    """The Subsystem class of an FMU name (``KeyError`` lists the known names)."""
    try:
        module, cls = SUBSYSTEMS[name]
    except KeyError:
        raise KeyError(f"unknown subsystem {name!r}; known: {', '.join(SUBSYSTEMS)}") from None
    return getattr(importlib.import_module(module), cls)
