"""Complete the model description pythonfmu writes into one a strict importer accepts (FMI 2.0).

pythonfmu 0.7.0 writes ScalarVariables without units and a ModelStructure with Outputs only. This adds:
``unit``, ``declaredType``, ``min``/``max`` on every Real; ``UnitDefinitions`` and ``TypeDefinitions``;
``ModelStructure`` Outputs with their ``dependencies`` (the subsystem's feedthrough; empty for state-only outputs)
and ``InitialUnknowns`` (every output: it depends at initialisation on every input and the parameters);
``DefaultExperiment``; start values written exactly; and the generation tool. Child elements are put in the order of the FMI 2.0 schema.
"""
from __future__ import annotations

import math
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import __version__ as PYTHONFMU_VERSION

from . import __version__
from .units import QUANTITIES, parse_unit, type_definitions, unit_definitions

SCHEMA_ORDER = ("ModelExchange", "CoSimulation", "UnitDefinitions", "TypeDefinitions", "LogCategories",
                "DefaultExperiment", "VendorAnnotations", "ModelVariables", "ModelStructure")


def _num(x: float) -> str:
    """Shortest text that reads back as the same double (pythonfmu's %.16g can lose the last bit)."""
    return repr(float(x))


def complete_model_description(slave, root: Element) -> Element:
    cls = slave.subsystem
    meta = slave.variable_meta
    root.set("generationTool", f"ehsm_fmi {__version__} (PythonFMU {PYTHONFMU_VERSION})")
    root.set("numberOfEventIndicators", "0")

    units = set()
    variables = root.find("ModelVariables")
    index_of: dict[str, int] = {}
    for index, sv in enumerate(variables.findall("ScalarVariable"), start=1):
        name = sv.get("name")
        index_of[name] = index
        info = meta[name]
        unit = info["unit"]
        parse_unit(unit)  # raises UnitError naming the unit string
        units.add(unit)
        real = sv.find("Real")
        if real.get("start") is not None:
            real.set("start", _num(slave._getters[int(sv.get("valueReference"))]()))
        if unit in QUANTITIES:
            real.set("declaredType", QUANTITIES[unit][0])
        real.set("unit", unit)
        if math.isfinite(info["lo"]):
            real.set("min", _num(info["lo"]))
        if math.isfinite(info["hi"]):
            real.set("max", _num(info["hi"]))

    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = [v.name for v in cls.outputs]
    feedthrough = {name: tuple(deps) for name, deps in cls.dependencies.items()}
    unknown = sorted(set(feedthrough) - set(outputs))
    unknown_inputs = sorted({d for deps in feedthrough.values() for d in deps} - {v.name for v in cls.inputs})
    if unknown or unknown_inputs:
        raise ValueError(f"{cls.name}: dependencies name unknown outputs {unknown} or inputs {unknown_inputs}")
    params = [index_of[p.name] for p in cls.parameters]
    if outputs:
        out_node = SubElement(structure, "Outputs")
        init_node = SubElement(structure, "InitialUnknowns")
        for name in sorted(outputs, key=index_of.get):
            deps = sorted(index_of[d] for d in feedthrough.get(name, ()))
            SubElement(out_node, "Unknown", index=str(index_of[name]), dependencies=" ".join(map(str, deps)))
            # at initialisation every output may depend on every input: the initial state is computed from the
            # inputs set in initialisation mode (the servo valve's pilot pressures from its supply, for example)
            init_deps = sorted(set(index_of[v.name] for v in cls.inputs) | set(params))
            SubElement(init_node, "Unknown", index=str(index_of[name]),
                       dependencies=" ".join(map(str, init_deps)))

    if root.find("DefaultExperiment") is None:
        SubElement(root, "DefaultExperiment", startTime="0.0", stepSize=_num(slave.step_size))
    root.append(unit_definitions(units))
    types = type_definitions(units)
    if types is not None:
        root.append(types)

    children = list(root)
    for child in children:
        root.remove(child)
    for tag in SCHEMA_ORDER:
        for child in children:
            if child.tag == tag:
                root.append(child)
    return root
