"""TLM ports as the master sees them: read from an FMU's declarations, checked against its variables.

A port is four variables with fixed roles (the transmission-line convention of Hopsan and of these FMUs): the
C-type side owns the line and publishes the wave ``c`` and the impedance ``Zc``; the Q-type side publishes the
flow ``q`` and the pressure ``p``. A bond joins one C-type port to one Q-type port: four connections, two each
way. The master needs no physics for this, only the roles, and, on the C-type side, the parameters that set the
line's delay (``LineDelay``): the delay must match the round trip of the master's schedule, so the master sets
it (:mod:`ehsm.scenario.bonds`).

Declarations are read from ``VendorAnnotations/Tool[@name="org.ehsm.ports"]`` (FMI 2.0) or
``terminalsAndIcons/terminalsAndIcons.xml`` (FMI 3.0 Terminals); the names and the port vocabulary are
:mod:`ehsm_format`'s, shared with the writer without importing the physics; the format is documented in
:mod:`ehsm_fmi.ports` and docs/fmus.md. :func:`port_problems` lists what is inconsistent with the variables.
"""
from __future__ import annotations

import zipfile
from dataclasses import dataclass, field

from ehsm_format import CONSTRAINTS_TOOL, MEMBERS, TERMINAL_KIND, TOOL  # the writer's vocabulary: one format

KINDS = tuple(kind for kind, _, _ in MEMBERS)
PUBLISHED = {"C": ("c", "Zc"), "Q": ("q", "p")}
UNITS = {kind: unit for kind, unit, _ in MEMBERS}


@dataclass(frozen=True)
class PortInfo:
    """One declared port. ``members`` maps kind (c, Zc, q, p) to variable name; ``delay_steps`` / ``delay``
    name the C-type side's line-delay parameters; ``node`` is (pressure, flow, sign, energy) at the line's internal
    end, for the energy account of the bond (energy: the output holding what the line stores, or ""), or None;
    ``rest`` the parameter holding the line's pressure before t = 0 ("" if the FMU declares none)."""

    name: str
    role: str
    medium: str
    description: str = ""
    members: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    delay_steps: str = ""
    delay: str = ""
    node: tuple[str, str, float, str] | None = None
    rest: str = ""


def _port(el, role: str, medium: str, members: dict, units: dict, extra) -> PortInfo:
    delay = extra.find("LineDelay") if extra is not None else None
    node = extra.find("Node") if extra is not None else None
    rest = extra.find("Rest") if extra is not None else None
    node_t = None
    if node is not None and node.get("pressure") and node.get("flow"):
        try:
            sign = float(node.get("sign", "1"))
        except ValueError:
            sign = float("nan")
        node_t = (node.get("pressure"), node.get("flow"), sign, node.get("energy", ""))
    return PortInfo(el.get("name", ""), role, medium, el.get("description", ""), members, units,
                    delay.get("steps", "") if delay is not None else "",
                    delay.get("fixed", "") if delay is not None else "", node_t,
                    rest.get("pressure", "") if rest is not None else "")


def ports_fmi2(root) -> dict[str, PortInfo]:
    """Ports declared in an FMI 2.0 model description (the parsed root element)."""
    out = {}
    for tool in root.findall("VendorAnnotations/Tool"):
        if tool.get("name") != TOOL:
            continue
        for el in tool.findall("Ports/Port"):
            members, units = {}, {}
            for m in el.findall("Member"):
                members[m.get("kind", "")] = m.get("variable", "")
                units[m.get("kind", "")] = m.get("unit", "")
            out[el.get("name", "")] = _port(el, el.get("role", ""), el.get("medium", ""), members, units, el)
    return out


def ports_fmi3(terminals_xml: bytes) -> dict[str, PortInfo]:
    """Ports declared as FMI 3.0 terminals of kind ``org.ehsm.hydraulic.tlm.C`` / ``.Q``."""
    from ehsm.slaves.archive import parse_xml

    root = parse_xml(terminals_xml, "terminalsAndIcons.xml")
    out = {}
    for el in root.findall("Terminals/Terminal"):
        kind = el.get("terminalKind", "")
        if not kind.startswith(TERMINAL_KIND):
            continue
        members = {m.get("memberName", ""): m.get("variableName", "") for m in el.findall("TerminalMemberVariable")}
        ann = next((a for a in el.findall("Annotations/Annotation") if a.get("type") == TOOL), None)
        port = ann.find("Port") if ann is not None else None
        medium = port.get("medium", "") if port is not None else ""
        out[el.get("name", "")] = _port(el, kind.rsplit(".", 1)[1], medium, members, {}, ann)
    return out


def read_ports(fmu_path, root, fmi3: bool) -> dict[str, PortInfo]:
    """The ports of an FMU: from its parsed model description (FMI 2.0) or its terminals file (FMI 3.0)."""
    if not fmi3:
        return ports_fmi2(root)
    from ehsm.slaves.archive import read_member

    member = "terminalsAndIcons/terminalsAndIcons.xml"
    with zipfile.ZipFile(fmu_path) as zf:
        if member not in zf.namelist():
            return {}
    return ports_fmi3(read_member(fmu_path, member))


def port_problems(info) -> list[str]:
    """What a model's port declarations get wrong against its variables (an empty list when they hold): unknown
    role, members missing, of the wrong causality, type or unit, the same variable in two ports, line-delay
    parameters or a rest pressure that is not a parameter, node variables that are not outputs."""
    problems, used = [], {}
    for name, port in info.ports.items():
        where = f"port {name}"
        if port.role not in PUBLISHED:
            problems.append(f"{where}: role {port.role!r} is not C or Q")
            continue
        if set(port.members) != set(KINDS):
            problems.append(f"{where}: members {sorted(port.members)}; expected exactly {list(KINDS)}")
        for kind, var in port.members.items():
            v = info.variables.get(var)
            want = "output" if kind in PUBLISHED[port.role] else "input"
            if v is None:
                problems.append(f"{where}: member {kind} names no variable ({var!r})")
                continue
            if v.causality != want:
                problems.append(f"{where}: member {kind} ({var}) has causality {v.causality}; a {port.role}-type "
                                f"port's {kind} must be an {want}")
            if v.type != "Real":
                problems.append(f"{where}: member {kind} ({var}) is {v.type}, not Real")
            if kind in UNITS and v.unit != UNITS[kind]:
                problems.append(f"{where}: member {kind} ({var}) has unit {v.unit!r}, expected {UNITS[kind]!r}")
            declared = port.units.get(kind)
            if declared and declared != v.unit:
                problems.append(f"{where}: member {kind} declares unit {declared!r} but {var} has {v.unit!r}")
            if var in used:
                problems.append(f"{where}: {var} is also a member of port {used[var]}")
            used[var] = name
        if port.role == "C":
            for pname in (port.delay_steps, port.delay):
                v = info.variables.get(pname) if pname else None
                if v is None or v.causality != "parameter":
                    problems.append(f"{where}: LineDelay names {pname!r}, which is not a parameter")
        if port.rest:
            v = info.variables.get(port.rest)
            if v is None or v.causality != "parameter":
                problems.append(f"{where}: Rest names {port.rest!r}, which is not a parameter")
        if port.node is not None:
            for var in [*port.node[:2], *([port.node[3]] if port.node[3] else [])]:
                v = info.variables.get(var)
                if v is None or v.causality != "output":
                    problems.append(f"{where}: Node names {var!r}, which is not an output")
            if not port.node[2] in (1.0, -1.0):
                problems.append(f"{where}: Node sign {port.node[2]!r} is not 1 or -1")
    return problems



def read_constraints(root, fmi3: bool) -> list[tuple[str, str]]:
    """(expression, reason) of the parameter constraints an FMU declares (``org.ehsm.constraints``: FMI 2.0
    VendorAnnotations Tool, FMI 3.0 Annotation)."""
    path = "Annotations/Annotation" if fmi3 else "VendorAnnotations/Tool"
    attr = "type" if fmi3 else "name"
    return [(c.get("expression", ""), c.get("reason", "")) for el in root.findall(path)
            if el.get(attr) == CONSTRAINTS_TOOL for c in el.findall("Constraints/Constraint")]
