"""Unit strings of the physics package as FMI unit definitions (FMI 2.0 section 2.2.2; FMI 3.0 uses the same
``Unit`` / ``BaseUnit`` / ``DisplayUnit`` elements), the display units and quantities offered to tools.

The grammar of the unit strings is the project's one, shared with the master: :mod:`ehsm_format.units`.
"""
from __future__ import annotations

import math
from xml.etree.ElementTree import Element, SubElement

from ehsm_format.units import BASE, Unit, UnitError, parse_unit

__all__ = ["BASE", "Unit", "UnitError", "parse_unit", "DISPLAY_UNITS", "QUANTITIES", "unit_definitions",
           "type_definitions"]

# Display units offered to tools for the common quantities: unit -> ((display name, factor), ...),
# with value_display = factor * value (FMI 2.0 DisplayUnit, offset 0).
DISPLAY_UNITS: dict[str, tuple[tuple[str, float], ...]] = {
    "Pa": (("bar", 1e-5),),
    "A": (("mA", 1e3),),
    "m3/s": (("L/min", 6e4),),
    "rad/s": (("rpm", 60.0 / (2.0 * math.pi)),),
    "rad": (("deg", 180.0 / math.pi),),
    "m": (("mm", 1e3),),
}

# Quantities for TypeDefinitions: unit -> (type name, quantity).
QUANTITIES: dict[str, tuple[str, str]] = {
    "Pa": ("Pressure", "Pressure"),
    "m3/s": ("VolumeFlowRate", "VolumeFlowRate"),
    "Pa.s/m3": ("HydraulicImpedance", "HydraulicImpedance"),
    "rad": ("Angle", "Angle"),
    "rad/s": ("AngularVelocity", "AngularVelocity"),
    "N.m": ("Torque", "Torque"),
    "A": ("Current", "ElectricCurrent"),
    "m": ("Length", "Length"),
    "m/s": ("Velocity", "Velocity"),
    "s": ("Time", "Time"),
    "m3": ("Volume", "Volume"),
    "m2": ("Area", "Area"),
}


def unit_definitions(units) -> Element:
    """A ``UnitDefinitions`` element for the given unit strings (sorted, each once)."""
    node = Element("UnitDefinitions")
    for name in sorted(set(units)):
        unit = parse_unit(name)
        u = SubElement(node, "Unit", name=name)
        SubElement(u, "BaseUnit", unit.base_unit_attributes())
        for display, factor in DISPLAY_UNITS.get(name, ()):
            SubElement(u, "DisplayUnit", name=display, factor=repr(factor))
    return node


def type_definitions(units, fmi_version: str = "2.0") -> Element | None:
    """``TypeDefinitions`` with one type per unit that has a named quantity, or None: a ``SimpleType`` with a
    ``Real`` child for FMI 2.0, a ``Float64Type`` for FMI 3.0."""
    used = sorted(u for u in set(units) if u in QUANTITIES)
    if not used:
        return None
    node = Element("TypeDefinitions")
    for unit in used:
        type_name, quantity = QUANTITIES[unit]
        if fmi_version.startswith("3"):
            SubElement(node, "Float64Type", name=type_name, quantity=quantity, unit=unit)
        else:
            st = SubElement(node, "SimpleType", name=type_name)
            SubElement(st, "Real", quantity=quantity, unit=unit)
    return node
