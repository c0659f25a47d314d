"""Connections between an output and an input: their type, causality and unit checks, and the conversion the master
applies (``to = factor * from + offset``), declared or, with ``convert = true``, found from the units.

A unit is compared by dimension and scale (:mod:`ehsm.units`), taken from the FMU's UnitDefinitions when it
defines it there (:func:`dimension`).
"""
from __future__ import annotations

from dataclasses import dataclass

from ehsm import units as U
from ehsm.scenario.components import Component
from ehsm.scenario.reader import Reader
from ehsm.slaves.slave import ModelInfo
from ehsm.varref import VarRef


@dataclass
class Connection:
    src: VarRef
    dst: VarRef
    vtype: str
    factor: float = 1.0
    offset: float = 0.0
    key: str = ""

    @property
    def converts(self) -> bool:
        return self.factor != 1.0 or self.offset != 0.0


def dimension(info: ModelInfo, unit: str) -> U.Dimension:
    """A unit of a model as SI exponents, factor and offset: from its UnitDefinitions, else the unit grammar
    (raises :class:`~ehsm.units.UnitSyntaxError`)."""
    if unit in info.unit_definitions:
        exps, factor, offset = info.unit_definitions[unit]
        return U.Dimension(tuple(exps), factor, offset)
    return U.parse_unit(unit)


def _same_dimension_inputs(comp: Component, dim) -> str:
    """'; inputs of <comp> in that quantity: a, b' (the likely intended targets), or '' when there is none."""
    names = []
    for n in comp.info.inputs():
        unit = comp.info.variables[n].unit
        try:
            if unit and dimension(comp.info, unit).same_dimension(dim):
                names.append(f"{comp.name}.{n}")
        except U.UnitSyntaxError:
            continue
    return f" (inputs of '{comp.name}' in that quantity: {', '.join(names)})" if names else ""


def read_connections(r: Reader, data: dict, components, ref) -> list[Connection]:
    t = data.get("connections", [])
    if not isinstance(t, list):
        r.error("connections", "expected an array of tables {from, to} or of strings 'a.x -> b.u'")
        return []
    out = []
    seen: dict[VarRef, str] = {}
    for k, c in enumerate(t):
        key = f"connections[{k}]"
        if isinstance(c, str):
            if "->" not in c:
                r.error(key, f"expected 'component.output -> component.input', got '{c}'")
                continue
            a, b = (s.strip() for s in c.split("->", 1))
            c = {"from": a, "to": b}
        if not isinstance(c, dict):
            r.error(key, "expected a table {from = ..., to = ...} or a string 'a.x -> b.u'")
            continue
        r.unknown_keys(c, ("from", "to", "factor", "offset", "convert"), key)
        if "from" not in c or "to" not in c:
            r.error(key, "missing key 'from' or 'to'")
            continue
        src = ref(c["from"], f"{key}.from", ("output",), "the source of a connection")
        dst = ref(c["to"], f"{key}.to", ("input",), "the target of a connection")
        factor = r.get(c, "factor", float, key, None)
        offset = r.get(c, "offset", float, key, None)
        convert = r.get(c, "convert", bool, key, False)
        if src is None or dst is None:
            continue
        if dst in seen:
            r.error(f"{key}.to", f"input '{dst}' is already driven by {seen[dst]}")
            continue
        seen[dst] = key
        vs, vd = components[src.component].info.variables[src.variable], \
            components[dst.component].info.variables[dst.variable]
        if vs.type != vd.type or vs.type not in ("Real", "Integer", "Boolean"):
            r.error(key, f"type mismatch: '{src}' is {vs.type}, '{dst}' is {vd.type}; expected the same type "
                    "(Real, Integer or Boolean)")
            continue
        f, o = 1.0, 0.0
        declared = factor is not None or offset is not None
        if declared:
            f = 1.0 if factor is None else factor
            o = 0.0 if offset is None else offset
            if vs.type != "Real":
                r.error(key, "a conversion (factor, offset) is only possible between Real variables")
        if vs.unit and vd.unit and vs.unit != vd.unit:
            try:
                ds = dimension(components[src.component].info, vs.unit)
                dd = dimension(components[dst.component].info, vd.unit)
            except U.UnitSyntaxError as exc:
                if not declared:
                    r.error(key, f"cannot compare the units of '{src}' ({vs.unit}) and '{dst}' ({vd.unit}): {exc}, "
                            "and the FMU declares no UnitDefinition for it. If the two values need no conversion, "
                            "add factor = 1.0 to this connection; otherwise give the conversion as factor and offset, "
                            "to = factor * from + offset")
                ds = dd = None
            if ds is not None:
                if not ds.same_dimension(dd):
                    if declared:
                        r.warn(key, f"units '{vs.unit}' and '{vd.unit}' have different dimensions; "
                               f"using the declared factor {f} and offset {o}")
                    else:
                        r.error(key, f"unit mismatch: '{src}' is in {vs.unit}, '{dst}' in {vd.unit}, a different "
                                f"quantity{_same_dimension_inputs(components[dst.component], ds)}; if the link is "
                                "intended all the same, give its conversion as factor and offset, "
                                "to = factor * from + offset")
                elif not ds.same_scale(dd) and not declared:
                    if convert:
                        f, o = U.conversion(ds, dd)
                    else:
                        af, ao = U.conversion(ds, dd)
                        r.error(key, f"unit mismatch: '{src}' is in {vs.unit}, '{dst}' in {vd.unit}; set "
                                f"convert = true (factor {af:.9g}, offset {ao:.9g}) on this connection and the master "
                                "converts")
        elif convert and not declared:
            r.warn(key, "convert = true but no unit conversion is needed")
        out.append(Connection(src, dst, vs.type, f, o, key))
    return out
