"""Static checks of an FMI 2.0 Co-Simulation FMU: the archive, ``modelDescription.xml`` and the binaries' exports.

:func:`check_fmu` extracts the FMU, checks it without running any of its code and returns the findings and the parsed
:class:`FmuModel` (None when the file cannot be read as an FMI 2.0 FMU at all). Rules are sections of the FMI 2.0
standard: 2.2 (schema), 2.2.1 (fmiModelDescription), 2.2.2 (units), 2.2.3 (types), 2.2.5 (default experiment),
2.2.7 (model variables), 2.2.8 (model structure), 2.2.9 (naming convention), 2.3 (distribution), 4.3.1
(CoSimulation element and capability flags) and 2.1.1 / 4.2 (the functions a Co-Simulation binary exports).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ehsm.validate import binary
from ehsm.validate.report import Finding, error, info, warning

TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
BASE_TYPE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}
"""Value references are unique per base type; Enumeration values are accessed with fmi2Get/SetInteger."""

CAUSALITIES = ("parameter", "calculatedParameter", "input", "output", "local", "independent")
VARIABILITIES = ("constant", "fixed", "tunable", "discrete", "continuous")
ALL_INITIAL = frozenset({"exact", "approx", "calculated"})

# FMI 2.0 section 2.2.7, the two tables of causality x variability (cases A..K) and the initial values they allow:
# (causality, variability) -> (case, allowed initial values, default initial). An empty set: initial not allowed.
COMBINATIONS = {
    ("output", "constant"): ("A", {"exact"}, "exact"),
    ("local", "constant"): ("A", {"exact"}, "exact"),
    ("parameter", "fixed"): ("B", {"exact"}, "exact"),
    ("parameter", "tunable"): ("E", {"exact"}, "exact"),
    ("calculatedParameter", "fixed"): ("C", {"calculated", "approx"}, "calculated"),
    ("calculatedParameter", "tunable"): ("F", {"calculated", "approx"}, "calculated"),
    ("local", "fixed"): ("D", {"calculated", "approx"}, "calculated"),
    ("local", "tunable"): ("G", {"calculated", "approx"}, "calculated"),
    ("input", "discrete"): ("H", set(), None),
    ("input", "continuous"): ("H", set(), None),
    ("output", "discrete"): ("I", set(ALL_INITIAL), "calculated"),
    ("local", "discrete"): ("I", set(ALL_INITIAL), "calculated"),
    ("output", "continuous"): ("J", set(ALL_INITIAL), "calculated"),
    ("local", "continuous"): ("J", set(ALL_INITIAL), "calculated"),
    ("independent", "continuous"): ("K", set(), None),
}
# The illegal combinations (a)..(e) of the same table, with the reason the standard gives.
ILLEGAL_REASONS = {
    ("parameter", "constant"): "(a) a constant is not a parameter: use causality output or local",
    ("calculatedParameter", "constant"): "(a) a constant is not a parameter: use causality output or local",
    ("input", "constant"): "(b) an input cannot be constant",
    ("input", "fixed"): "(d) an input is discrete or continuous; a fixed input is a parameter",
    ("input", "tunable"): "(d) an input is discrete or continuous; a tunable input is a parameter",
    ("output", "fixed"): "(e) an output is constant, discrete or continuous; use causality calculatedParameter",
    ("output", "tunable"): "(e) an output is constant, discrete or continuous; use causality calculatedParameter",
    ("parameter", "discrete"): "(f) a parameter is fixed or tunable; a discrete parameter is an input",
    ("parameter", "continuous"): "(f) a parameter is fixed or tunable; a continuous parameter is an input",
    ("calculatedParameter", "discrete"): "(f) a calculatedParameter is fixed or tunable",
    ("calculatedParameter", "continuous"): "(f) a calculatedParameter is fixed or tunable",
}

COSIM_FLAGS = ("needsExecutionTool", "canHandleVariableCommunicationStepSize", "canInterpolateInputs",
               "canRunAsynchronuously", "canBeInstantiatedOnlyOncePerProcess", "canNotUseMemoryManagementFunctions",
               "canGetAndSetFMUstate", "canSerializeFMUstate", "providesDirectionalDerivative")

REQUIRED_FUNCTIONS = (
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate", "fmi2FreeInstance",
    "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
    "fmi2Reset", "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal",
    "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString", "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus",
    "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus")
FLAG_FUNCTIONS = {
    "canGetAndSetFMUstate": ("fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate"),
    "canSerializeFMUstate": ("fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate"),
    "providesDirectionalDerivative": ("fmi2GetDirectionalDerivative",),
}

C_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass
class Variable:
    """One ScalarVariable as declared (attributes as written; ``initial`` resolved to its default)."""

    index: int
    name: str
    value_reference: int | None
    type: str
    causality: str
    variability: str
    initial: str | None
    initial_given: bool
    start: str | None
    attrs: dict
    description: str
    line: int

    @property
    def base_type(self) -> str:
        return BASE_TYPE.get(self.type, self.type)


@dataclass
class FmuModel:
    """What the dynamic checks and the interface summary need from a statically checked FMU."""

    path: Path
    root: Path
    """Folder the FMU was extracted into."""
    fmi_version: str
    model_name: str
    guid: str
    model_identifier: str
    flags: dict[str, bool]
    variables: list[Variable]
    default_experiment: dict[str, float]
    generation_tool: str | None
    description: str | None
    library: Path | None
    """This platform's binary, if present and named after the model identifier."""
    exports: set[str] | None
    """Names the binary for this platform exports, if read."""
    platforms: list[str] = field(default_factory=list)

    def summary(self) -> dict:
        ports = []
        for v in self.variables:
            if v.causality == "local":
                continue
            ports.append({"name": v.name, "causality": v.causality, "variability": v.variability, "type": v.type,
                          "value_reference": v.value_reference, "unit": v.attrs.get("unit"),
                          "start": v.start, "min": v.attrs.get("min"), "max": v.attrs.get("max"),
                          "description": v.description})
        order = {c: k for k, c in enumerate(("input", "output", "parameter", "calculatedParameter", "independent"))}
        ports.sort(key=lambda p: (order.get(p["causality"], 9), p["name"]))
        return {"model_name": self.model_name, "model_identifier": self.model_identifier,
                "fmi_version": self.fmi_version, "guid": self.guid, "generation_tool": self.generation_tool,
                "description": self.description, "default_experiment": self.default_experiment,
                "capabilities": dict(self.flags), "platforms": self.platforms, "ports": ports,
                "locals": sum(v.causality == "local" for v in self.variables)}


def _bool(text: str | None, default: bool = False) -> bool:
    if text is None:
        return default
    return text.strip() in ("true", "1")


def _float(text: str | None) -> float | None:
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        return None


def check_fmu(path: str | Path, workdir: str | Path) -> tuple[list[Finding], FmuModel | None]:
    """Check the FMU at ``path`` (extracted into ``workdir``); return the findings and the parsed model."""
    path = Path(path)
    root = Path(workdir)
    findings: list[Finding] = []
    from ehsm.slaves.archive import ArchiveError, extract_archive, parse_xml

    try:
        extract_archive(path, root)  # members checked first: no absolute paths, '..', links, zip bombs
    except ArchiveError as exc:
        findings.append(error("FMI2 2.3", str(exc), check="archive"))
        return findings, None
    except OSError as exc:
        findings.append(error("FMI2 2.3", f"cannot extract the archive: {exc}", check="archive"))
        return findings, None

    from lxml import etree

    md_path = root / "modelDescription.xml"
    try:
        tree = parse_xml(md_path.read_bytes(), "modelDescription.xml")  # no DTD, no entity expansion
    except ArchiveError as exc:
        cause = exc.__context__ if isinstance(exc.__context__, etree.XMLSyntaxError) else None
        findings.append(error("FMI2 2.2", str(exc), line=getattr(cause, "lineno", None), check="schema"))
        return findings, None
    md = tree.getroot()
    if md.tag != "fmiModelDescription":
        findings.append(error("FMI2 2.2.1", f"the root element is <{md.tag}>, not <fmiModelDescription>",
                              line=md.sourceline, check="version"))
        return findings, None
    version = (md.get("fmiVersion") or "").strip()
    if version != "2.0":
        if version.startswith("1."):
            what = "FMI 1.0"
        elif version.startswith("3."):
            what = "FMI 3.0"
        else:
            what = f'fmiVersion "{version}"'
        findings.append(error("FMI2 2.2.1", f"{what} FMUs are not supported: ehsm validate checks FMI 2.0 "
                                            f'Co-Simulation FMUs only (fmiVersion="{version}")',
                              line=md.sourceline, check="version"))
        return findings, None

    findings += _check_schema(tree)
    model = _read_model(path, root, md, findings)
    if model is None:
        return findings, None
    findings += _check_variables(md, model)
    findings += _check_units_and_types(md, model)
    findings += _check_model_structure(md, model)
    findings += _check_naming(md, model)
    findings += _check_default_experiment(md)
    findings += _check_binaries(model)
    return findings, model


# --- schema -----------------------------------------------------------------------------------------------------
_SCHEMA = None


def _check_schema(tree) -> list[Finding]:
    """Validate against the FMI 2.0 XSD that fmpy ships (section 2.2)."""
    global _SCHEMA
    from lxml import etree

    if _SCHEMA is None:
        import fmpy

        xsd = Path(fmpy.__file__).parent / "schema" / "fmi2" / "fmi2ModelDescription.xsd"
        _SCHEMA = etree.XMLSchema(etree.parse(str(xsd)))
    if _SCHEMA.validate(tree):
        return []
    return [error("FMI2 2.2", f"schema: {e.message}", line=e.line, check="schema") for e in _SCHEMA.error_log]


# --- reading -------------------------------------------------------------------------------------------------------
def _read_model(path: Path, root: Path, md, findings: list[Finding]) -> FmuModel | None:
    cs = md.find("CoSimulation")
    if cs is None:
        me = md.find("ModelExchange") is not None
        findings.append(error("FMI2 4.3.1", "no <CoSimulation> element: " + (
            "this is a Model Exchange FMU; ehsm validate checks Co-Simulation FMUs only" if me else
            "the FMU declares no interface type"), line=md.sourceline, check="cosimulation"))
        return None
    ident = cs.get("modelIdentifier") or ""
    if not C_IDENTIFIER.match(ident):
        findings.append(error("FMI2 4.3.1", f'modelIdentifier "{ident}" is not a valid C identifier (it names the '
                                            "binary and prefixes the functions of a source FMU)",
                              line=cs.sourceline, check="cosimulation"))
    flags = {k: _bool(cs.get(k)) for k in COSIM_FLAGS}
    if _bool(cs.get("canSerializeFMUstate")) and not _bool(cs.get("canGetAndSetFMUstate")):
        findings.append(error("FMI2 4.3.1", "canSerializeFMUstate is true but canGetAndSetFMUstate is false: "
                                            "serialising needs an FMU state to serialise", line=cs.sourceline,
                              check="cosimulation"))
    variables: list[Variable] = []
    mv = md.find("ModelVariables")
    for index, sv in enumerate(mv.findall("ScalarVariable") if mv is not None else [], start=1):
        type_el = next((c for c in sv if c.tag in TYPES), None)
        vtype = type_el.tag if type_el is not None else "?"
        attrs = dict(type_el.attrib) if type_el is not None else {}
        causality = sv.get("causality", "local")
        variability = sv.get("variability", "continuous")
        combo = COMBINATIONS.get((causality, variability))
        given = sv.get("initial")
        initial = given if given is not None else (combo[2] if combo else None)
        vr_text = sv.get("valueReference")
        try:
            vr = int(vr_text) if vr_text is not None else None
        except ValueError:
            vr = None
        variables.append(Variable(index, sv.get("name", ""), vr, vtype, causality, variability, initial,
                                  given is not None, attrs.get("start"), attrs, sv.get("description", ""),
                                  sv.sourceline))
    de = md.find("DefaultExperiment")
    default_experiment = {}
    if de is not None:
        for k in ("startTime", "stopTime", "tolerance", "stepSize"):
            x = _float(de.get(k))
            if x is not None:
                default_experiment[k] = x
    bin_dir = root / "binaries"
    platforms = sorted(p.name for p in bin_dir.iterdir() if p.is_dir()) if bin_dir.is_dir() else []
    return FmuModel(path, root, "2.0", md.get("modelName", ""), md.get("guid", ""), ident, flags, variables,
                    default_experiment, md.get("generationTool"), md.get("description"), None, None, platforms)


# --- model variables (2.2.7) ------------------------------------------------------------------------------------
def _check_variables(md, model: FmuModel) -> list[Finding]:
    out: list[Finding] = []
    rule = "FMI2 2.2.7"
    seen: dict[str, Variable] = {}
    n = len(model.variables)
    independents = []
    for v in model.variables:
        f = dict(variable=v.name, line=v.line, check="variables")
        if v.name in seen:
            out.append(error(rule, f'the name "{v.name}" is not unique (also line {seen[v.name].line})', **f))
        seen.setdefault(v.name, v)
        if v.type == "?":
            continue  # the schema check has reported the missing type element
        if v.causality not in CAUSALITIES or v.variability not in VARIABILITIES:
            continue  # reported by the schema check
        if v.variability == "continuous" and v.type != "Real":
            default = "" if "variability" in _attrs(md, v) else " (the default when variability is not given)"
            out.append(error(rule, f"only Real variables may be continuous; this {v.type} is "
                                   f"continuous{default}: give it variability discrete, fixed or tunable", **f))
            continue
        combo = COMBINATIONS.get((v.causality, v.variability))
        if combo is None:
            reason = ILLEGAL_REASONS.get((v.causality, v.variability),
                                         "(c) an independent variable is continuous")
            out.append(error(rule, f'causality="{v.causality}" with variability="{v.variability}" is not '
                                   f"allowed: {reason}", **f))
            continue
        case, allowed, _ = combo
        if v.initial_given and v.initial not in allowed:
            if not allowed:
                out.append(error(rule, f'initial="{v.initial}" is not allowed for causality="{v.causality}" '
                                       f"(case {case}): inputs and the independent variable have no initial", **f))
            else:
                out.append(error(rule, f'initial="{v.initial}" is not allowed for causality="{v.causality}", '
                                       f'variability="{v.variability}" (case {case}: '
                                       f"{' or '.join(sorted(allowed))})", **f))
            continue
        if v.causality == "independent":
            independents.append(v)
            if v.type != "Real":
                out.append(error(rule, f"the independent variable must be Real, not {v.type}", **f))
            if v.start is not None:
                out.append(error(rule, "the independent variable must not have a start value", **f))
            continue
        needs_start = v.initial in ("exact", "approx") or v.causality == "input"
        if needs_start and v.start is None:
            why = "an input" if v.causality == "input" else f'initial="{v.initial}"'
            out.append(error(rule, f"a start value is required ({why})", **f))
        if v.initial == "calculated" and v.start is not None:
            how = "" if v.initial_given else " (the default initial for this causality and variability)"
            out.append(error(rule, f'a start value ({v.start}) is not allowed with initial="calculated"{how}: the '
                                   "FMU computes this value", **f))
        out += _check_range(v, md, f)
        deriv = v.attrs.get("derivative")
        if deriv is not None:
            try:
                k = int(deriv)
            except ValueError:
                k = 0
            if not 1 <= k <= n:
                out.append(error(rule, f"derivative={deriv} is not the index of a ScalarVariable (1..{n})", **f))
            elif model.variables[k - 1].type != "Real":
                out.append(error(rule, f"derivative={deriv} refers to {model.variables[k - 1].name}, which is not "
                                       "Real", **f))
    if len(independents) > 1:
        out.append(error(rule, "more than one variable has causality independent: "
                               + ", ".join(v.name for v in independents), check="variables"))
    out += _check_aliases(model)
    return out


def _attrs(md, v: Variable) -> dict:
    return dict(md.find("ModelVariables").findall("ScalarVariable")[v.index - 1].attrib)


def _check_range(v: Variable, md, f: dict) -> list[Finding]:
    """min <= start <= max, the declared type's limits applying where the variable gives none."""
    if v.type not in ("Real", "Integer", "Enumeration"):
        return []
    out: list[Finding] = []
    declared = _declared_type(md, v.attrs.get("declaredType"))
    limits = {}
    for k in ("min", "max"):
        text = v.attrs.get(k)
        if text is None and declared is not None:
            text = declared.get(k)
        limits[k] = _float(text)
    lo, hi = limits["min"], limits["max"]
    if lo is not None and hi is not None and lo > hi:
        out.append(error("FMI2 2.2.7", f"min = {lo:g} is greater than max = {hi:g}", **f))
    start = _float(v.start)
    if start is not None:
        if math.isnan(start):
            out.append(error("FMI2 2.2.7", "the start value is NaN", **f))
        elif lo is not None and start < lo:
            out.append(error("FMI2 2.2.7", f"start = {start:g} is below min = {lo:g}", **f))
        elif hi is not None and start > hi:
            out.append(error("FMI2 2.2.7", f"start = {start:g} is above max = {hi:g}", **f))
    if v.type == "Enumeration" and declared is not None and start is not None:
        items = {_float(i.get("value")) for i in declared.iterfind("Item")}
        if start not in items:
            out.append(error("FMI2 2.2.7", f"start = {v.start} is not a value of the enumeration "
                                           f"{v.attrs.get('declaredType')}", **f))
    return out


def _declared_type(md, name: str | None):
    if name is None:
        return None
    for st in md.iterfind("TypeDefinitions/SimpleType"):
        if st.get("name") == name:
            return next((c for c in st if c.tag in TYPES), None)
    return None


def _check_aliases(model: FmuModel) -> list[Finding]:
    """Variables of one base type sharing a value reference are aliases (2.2.7, valueReference)."""
    groups: dict[tuple[str, int], list[Variable]] = {}
    for v in model.variables:
        if v.value_reference is not None and v.type != "?":
            groups.setdefault((v.base_type, v.value_reference), []).append(v)
    out: list[Finding] = []
    for (base, vr), vs in groups.items():
        if len(vs) < 2:
            continue
        names = ", ".join(v.name for v in vs)
        first = vs[0]
        f = dict(variable=vs[1].name, line=vs[1].line, check="aliases")
        constant = {v.variability == "constant" for v in vs}
        if len(constant) > 1:
            out.append(error("FMI2 2.2.7", f"value reference {vr} ({base}) is shared by {names}: a constant may "
                                           "only be an alias of constants", **f))
        with_start = [v.name for v in vs if v.start is not None and v.variability != "constant"]
        if len(with_start) > 1:
            out.append(error("FMI2 2.2.7", f"value reference {vr} ({base}) is shared by {names} (aliases) and "
                                           f"{len(with_start)} of them with variability other than constant give "
                                           f"a start value ({', '.join(with_start)}): at most one may (2.2.7, "
                                           "valueReference)", **f))
        inputs = [v.name for v in vs if v.causality == "input"]
        outputs = [v.name for v in vs if v.causality == "output"]
        if inputs and outputs:
            last = max((v for v in vs if v.causality in ("input", "output")), key=lambda v: v.index)
            out.append(error("FMI2 2.2.7", f"value reference {vr} ({base}) is shared by the input "
                                           f"{', '.join(inputs)} and the output {', '.join(outputs)}: an output "
                                           "is computed by the FMU, an input set by the master, so they cannot be "
                                           "one value (a master setting the input overwrites the output)",
                             variable=last.name, line=last.line, check="aliases"))
        if len(inputs) > 1:
            out.append(warning("FMI2 2.2.7", f"value reference {vr} ({base}) makes the inputs {', '.join(inputs)} "
                                             "aliases: a master can set them to different values", **f))
        if first.type != vs[1].type and {first.type, vs[1].type} != {"Integer", "Enumeration"}:
            out.append(error("FMI2 2.2.7", f"value reference {vr} is shared by variables of different types", **f))
    return out


# --- units and types (2.2.2, 2.2.3) ----------------------------------------------------------------------------
def _check_units_and_types(md, model: FmuModel) -> list[Finding]:
    out: list[Finding] = []
    units: dict[str, set[str]] = {}
    for u in md.iterfind("UnitDefinitions/Unit"):
        name = u.get("name")
        if name in units:
            out.append(error("FMI2 2.2.2", f'the unit "{name}" is defined twice', line=u.sourceline, check="units"))
        units[name] = {d.get("name") for d in u.iterfind("DisplayUnit")}
    types: dict[str, str] = {}
    for st in md.iterfind("TypeDefinitions/SimpleType"):
        name = st.get("name")
        el = next((c for c in st if c.tag in TYPES), None)
        if name in types:
            out.append(error("FMI2 2.2.3", f'the type "{name}" is defined twice', line=st.sourceline,
                             check="types"))
        types[name] = el.tag if el is not None else "?"
        if el is not None and el.tag == "Real":
            out += _check_unit_ref(el.get("unit"), el.get("displayUnit"), units, "FMI2 2.2.3",
                                   dict(variable=f"type {name}", line=st.sourceline, check="types"))
        if el is not None and el.tag == "Enumeration":
            values = [i.get("value") for i in el.iterfind("Item")]
            if len(set(values)) != len(values):
                out.append(error("FMI2 2.2.3", f"the enumeration {name} repeats an item value", line=st.sourceline,
                                 check="types"))
    for v in model.variables:
        f = dict(variable=v.name, line=v.line, check="units")
        dt = v.attrs.get("declaredType")
        if dt is not None:
            if dt not in types:
                out.append(error("FMI2 2.2.3", f'declaredType "{dt}" is not defined in TypeDefinitions', **f))
                continue
            if types[dt] != v.type:
                out.append(error("FMI2 2.2.3", f'declaredType "{dt}" is a {types[dt]} type, the variable a '
                                               f"{v.type}", **f))
                continue
        if v.type == "Enumeration" and dt is None:
            out.append(error("FMI2 2.2.3", "an Enumeration variable needs a declaredType", **f))
        if v.type != "Real":
            continue
        unit = v.attrs.get("unit")
        display = v.attrs.get("displayUnit")
        if unit is None and dt is not None:
            declared = _declared_type(md, dt)
            unit = declared.get("unit") if declared is not None else None
            display = display if display is not None else (declared.get("displayUnit") if declared is not None
                                                            else None)
        out += _check_unit_ref(unit, display, units, "FMI2 2.2.2", f)
    return out


def _check_unit_ref(unit, display, units: dict[str, set[str]], rule: str, f: dict) -> list[Finding]:
    if unit is None:
        if display is not None:
            return [error(rule, f'displayUnit "{display}" is given without a unit', **f)]
        return []
    if unit not in units:
        return [error("FMI2 2.2.2", f'the unit "{unit}" is not defined in UnitDefinitions', **f)]
    if display is not None and display not in units[unit] and display != unit:
        return [error("FMI2 2.2.2", f'the display unit "{display}" is not defined for the unit "{unit}"', **f)]
    return []


# --- model structure (2.2.8) ------------------------------------------------------------------------------------
def _check_model_structure(md, model: FmuModel) -> list[Finding]:
    out: list[Finding] = []
    rule = "FMI2 2.2.8"
    vs = model.variables
    n = len(vs)
    ms = md.find("ModelStructure")
    if ms is None:
        return out  # the schema check reports the missing element

    def unknowns(tag: str) -> list[tuple[object, Variable | None]]:
        res = []
        for u in ms.iterfind(f"{tag}/Unknown"):
            try:
                k = int(u.get("index", ""))
            except ValueError:
                k = 0
            if not 1 <= k <= n:
                out.append(error(rule, f"{tag}: index {u.get('index')} is not a ScalarVariable index (1..{n})",
                                 line=u.sourceline, check="structure"))
                res.append((u, None))
            else:
                res.append((u, vs[k - 1]))
        return res

    outputs = unknowns("Outputs")
    derivatives = unknowns("Derivatives")
    initial = unknowns("InitialUnknowns")

    # Outputs: exactly the variables with causality output, each once, in ascending index order.
    expected_outputs = [v for v in vs if v.causality == "output"]
    listed = [v for _, v in outputs if v is not None]
    _exact_list(out, "Outputs", listed, expected_outputs, 'causality="output"', ms.find("Outputs"), ms)
    for u, v in outputs:
        if v is not None and v.causality != "output":
            out.append(error(rule, f'Outputs lists {v.name}, which has causality="{v.causality}"',
                             variable=v.name, line=u.sourceline, check="structure"))

    # Derivatives: each one a Real with a derivative attribute; the states are what those attributes point at.
    states: list[Variable] = []
    for u, v in derivatives:
        if v is None:
            continue
        target = _float(v.attrs.get("derivative"))
        if v.type != "Real" or target is None:
            out.append(error(rule, f"Derivatives lists {v.name}, which has no derivative attribute",
                             variable=v.name, line=u.sourceline, check="structure"))
        elif 1 <= int(target) <= n:
            states.append(vs[int(target) - 1])

    # InitialUnknowns: outputs with initial approx/calculated, calculated parameters, and states / derivatives with
    # initial approx/calculated; ascending index order, no duplicates.
    expected_init = {v.index: v for v in vs
                     if (v.causality == "output" and v.initial in ("approx", "calculated"))
                     or v.causality == "calculatedParameter"}
    for v in states + [v for _, v in derivatives if v is not None]:
        if v.initial in ("approx", "calculated"):
            expected_init[v.index] = v
    listed_init = [v for _, v in initial if v is not None]
    what = ('outputs with initial approx or calculated, calculatedParameters, and states and derivatives with '
            'initial approx or calculated')
    _exact_list(out, "InitialUnknowns", listed_init, sorted(expected_init.values(), key=lambda v: v.index), what,
                ms.find("InitialUnknowns"), ms)

    # Dependencies: only on knowns. Outputs / Derivatives: inputs, continuous states, the independent variable.
    # InitialUnknowns: inputs, variables with initial exact, the independent variable (and the listed states).
    state_index = {v.index for v in states}
    run_known = {v.index for v in vs if v.causality in ("input", "independent")} | state_index
    init_known = {v.index for v in vs if v.causality in ("input", "independent") or v.initial == "exact"}
    # A dependency of an output or a derivative on a parameter is outside the letter of 2.2.8 but accepted by fmpy
    # and the FMI Library and used by the standard's own examples (BouncingBall's der(v) on g): a note (info), which
    # --strict does not raise (it raises warnings, the defects that are not errors).
    parameters = {v.index for v in vs if v.causality in ("parameter", "calculatedParameter")}
    for tag, items, known, tolerated, desc in (
            ("Outputs", outputs, run_known, parameters,
             "inputs, continuous-time states or the independent variable"),
            ("Derivatives", derivatives, run_known, parameters,
             "inputs, continuous-time states or the independent variable"),
            ("InitialUnknowns", initial, init_known, set(),
             "inputs, variables with initial exact or the independent variable")):
        for u, v in items:
            out += _check_dependencies(u, v, tag, known, tolerated, desc, vs)
    return out


def _exact_list(out: list[Finding], tag: str, listed: list[Variable], expected: list[Variable], what: str,
                element, ms) -> None:
    rule = "FMI2 2.2.8"
    line = element.sourceline if element is not None else ms.sourceline
    names = {v.index for v in listed}
    for v in expected:
        if v.index not in names:
            out.append(error(rule, f"{tag} does not list {v.name} (index {v.index}); it must list exactly the "
                                   f"{what}", variable=v.name, line=line, check="structure"))
    wanted = {v.index for v in expected}
    for v in listed:
        if v.index not in wanted and tag != "Outputs":
            out.append(error(rule, f"{tag} lists {v.name} (index {v.index}), which is not one of the {what}",
                             variable=v.name, line=line, check="structure"))
    indices = [v.index for v in listed]
    dup = sorted({k for k in indices if indices.count(k) > 1})
    if dup:
        out.append(error(rule, f"{tag} lists the indices {dup} more than once", line=line, check="structure"))
    elif indices != sorted(indices):
        out.append(error(rule, f"{tag} is not in ascending index order ({indices})", line=line, check="structure"))


def _check_dependencies(u, v: Variable | None, tag: str, known: set[int], tolerated: set[int], desc: str,
                        vs: list[Variable]) -> list[Finding]:
    rule = "FMI2 2.2.8"
    out: list[Finding] = []
    name = v.name if v is not None else None
    f = dict(variable=name, line=u.sourceline, check="structure")
    deps_text, kinds_text = u.get("dependencies"), u.get("dependenciesKind")
    deps: list[int] = []
    if deps_text is not None:
        try:
            deps = [int(t) for t in deps_text.split()]
        except ValueError:
            return [error(rule, f'{tag}: dependencies="{deps_text}" is not a list of indices', **f)]
    if kinds_text is not None:
        kinds = kinds_text.split()
        if deps_text is None:
            out.append(error(rule, f"{tag}: dependenciesKind is given without dependencies", **f))
        elif len(kinds) != len(deps):
            out.append(error(rule, f"{tag}: {len(deps)} dependencies but {len(kinds)} dependenciesKind", **f))
    if len(set(deps)) != len(deps):
        out.append(error(rule, f"{tag}: dependencies repeat an index ({deps_text})", **f))
    for k in deps:
        if not 1 <= k <= len(vs):
            out.append(error(rule, f"{tag}: dependency {k} is not a ScalarVariable index (1..{len(vs)})", **f))
        elif k in tolerated and k not in known:
            d = vs[k - 1]
            out.append(info(rule, f"{tag}: {name} depends on the {d.causality} {d.name} (index {k}); the standard "
                                  f"lists only {desc} as knowns here, but fmpy and the FMI Library accept "
                                  "parameters and the standard's own examples use them (a note, not a defect)", **f))
        elif k not in known:
            d = vs[k - 1]
            out.append(error(rule, f"{tag}: {name} depends on {d.name} (index {k}, causality {d.causality}, "
                                   f"initial {d.initial}), which is not a known here; dependencies may only be "
                                   f"{desc}", **f))
    return out


# --- naming (2.2.9) and default experiment (2.2.5) ------------------------------------------------------------
def _check_naming(md, model: FmuModel) -> list[Finding]:
    from types import SimpleNamespace

    from fmpy.validation import _validate_variable_names

    desc = SimpleNamespace(variableNamingConvention=md.get("variableNamingConvention", "flat"),
                           modelVariables=[SimpleNamespace(name=v.name, sourceline=v.line) for v in model.variables])
    out = []
    by_line = {v.line: v for v in model.variables}
    for problem in _validate_variable_names(desc):
        m = re.search(r"\(line (\d+)\)", problem)
        line = int(m.group(1)) if m else None
        v = by_line.get(line)
        text = problem.split(". ", 1)[0] if "naming convention" in problem else problem
        out.append(warning("FMI2 2.2.9", text, variable=v.name if v else None, line=line, check="naming"))
    return out


def _check_default_experiment(md) -> list[Finding]:
    de = md.find("DefaultExperiment")
    if de is None:
        return []
    out = []
    f = dict(line=de.sourceline, check="experiment")
    start, stop, step = (_float(de.get(k)) for k in ("startTime", "stopTime", "stepSize"))
    if step is not None and not step > 0:
        out.append(error("FMI2 2.2.5", f"stepSize = {step:g} must be positive", **f))
    if start is not None and stop is not None and stop < start:
        out.append(error("FMI2 2.2.5", f"stopTime = {stop:g} is before startTime = {start:g}", **f))
    tol = _float(de.get("tolerance"))
    if tol is not None and not tol > 0:
        out.append(error("FMI2 2.2.5", f"tolerance = {tol:g} must be positive", **f))
    return out


# --- binaries (2.3, 4.3.1) --------------------------------------------------------------------------------------
def _check_binaries(model: FmuModel) -> list[Finding]:
    out: list[Finding] = []
    here, ext = binary.host_platform()
    ident = model.model_identifier
    bin_dir = model.root / "binaries"
    has_sources = (model.root / "sources").is_dir()
    for plat in model.platforms:
        pext = binary.PLATFORM_EXTENSIONS.get(plat)
        files = sorted(p.name for p in (bin_dir / plat).iterdir() if p.is_file())
        if pext is None:
            out.append(info("FMI2 2.3", f"binaries/{plat}: not a platform folder of FMI 2.0 (win32, win64, linux32, "
                                        "linux64, darwin32, darwin64)", check="binary"))
            continue
        lib = bin_dir / plat / (ident + pext)
        if not lib.is_file():
            others = [f for f in files if f.endswith(pext)]
            sev = error if plat == here else warning
            out.append(sev("FMI2 2.3", f"binaries/{plat}/{ident}{pext} is missing: the binary must be named after "
                                       f"the modelIdentifier \"{ident}\""
                                       + (f" (found {', '.join(others)})" if others else ""), check="binary"))
            continue
        try:
            names, desc = binary.exported_functions(lib)
        except binary.BinaryFormatError as exc:
            out.append(info("FMI2 2.3", f"binaries/{plat}/{lib.name}: exports not read ({exc})", check="binary"))
            continue
        bits = 64 if plat.endswith("64") else 32
        if desc["bits"] != bits or (desc["format"] == "ELF") != plat.startswith("linux") \
                or (desc["format"] == "PE") != plat.startswith("win"):
            out.append(error("FMI2 2.3", f"binaries/{plat}/{lib.name} is a {desc['bits']}-bit {desc['format']} "
                                         f"file ({desc['machine']}), not a {plat} binary", check="binary"))
            continue
        if plat == here:
            model.library = lib
            model.exports = names
        missing = [fn for fn in REQUIRED_FUNCTIONS if fn not in names]
        if missing:
            out.append(error("FMI2 4.2", f"binaries/{plat}/{lib.name} does not export {', '.join(missing)}: a "
                                         "Co-Simulation FMU provides every function of sections 2.1 and 4.2",
                             check="binary"))
        for flag, fns in FLAG_FUNCTIONS.items():
            absent = [fn for fn in fns if fn not in names]
            if not absent:
                continue
            if model.flags.get(flag):
                out.append(error("FMI2 4.3.1", f'{flag}="true" but binaries/{plat}/{lib.name} does not export '
                                               f"{', '.join(absent)}", check="binary"))
            else:
                out.append(info("FMI2 2.1.1", f"binaries/{plat}/{lib.name} does not export {', '.join(absent)} "
                                              f"({flag} is false); importers that load every function (fmpy) "
                                              "refuse it", check="binary"))
    if here not in model.platforms:
        present = ", ".join(model.platforms) or "none"
        if has_sources:
            out.append(warning("FMI2 2.3", f"no binary for this platform ({here}; binaries: {present}); the FMU has "
                                           "sources/ and must be compiled first", check="binary"))
        else:
            out.append(error("FMI2 2.3", f"no binary for this platform ({here}; binaries: {present}) and no "
                                         "sources", check="binary"))
    return out
