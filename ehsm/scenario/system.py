"""The system structure: a scenario file (TOML) read into components, connections, experiment, inputs, events,
recording, plots and bonds, and validated before anything runs.

:func:`load_system` reports every problem at once in a :class:`~ehsm.errors.ScenarioError` (file, key, what was
expected): malformed TOML, missing keys, wrong types, unknown FMUs or variables, causality, type and unit
compatibility, doubly driven inputs, algebraic loops (cycles of direct feedthrough found from the ModelStructure
dependencies) when the chosen algorithm cannot iterate them. Unconnected inputs and other doubtful points are
warnings. The scenario format is documented in ``scenarios/README.md``.
"""
from __future__ import annotations

import copy
import hashlib
import importlib
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from .. import units as U
from ..bonds import (Bond, PortBond, check_bonded_parameters, own_line_delays, own_rest_pressures,
                    read_bonds, read_boundaries)
from ..errors import Problem, ScenarioError, did_you_mean
from ..locate import key_line, key_lines
from ..parameters import constraint_problems, range_problem
from .signals import Constant, Event, Ramp, Signal, Sine, Step, StopCondition, Table
from ..shipped import BUILD_HINT
from ..slave import ModelInfo, Slave, fmu_slave, read_model_info
from ..varref import VarRef

TOP_KEYS = ("title", "description", "experiment", "components", "connections", "inputs", "events", "recording",
            "plots", "bonds", "quality", "sweep")  # [sweep] is read by ehsm.sweep; a single run ignores it


@dataclass
class Component:
    name: str
    info: ModelInfo
    fmu: Path | None = None
    factory: Callable[..., Slave] | None = None
    options: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    step_multiple: int = 1

    def create_slave(self) -> Slave:
        if self.factory is not None:
            return self.factory(self.name, **copy.deepcopy(self.options))
        return fmu_slave(self.name, self.fmu, self.info)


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


@dataclass
class Input:
    target: VarRef
    signal: Signal
    key: str = ""


@dataclass
class Plot:
    title: str
    variables: list[VarRef]
    file: str
    labels: list[str] = field(default_factory=list)
    """Legend entries, one per variable (default: the variable description and the component, ehsm.plotting)."""
    units: list[str] = field(default_factory=list)
    """Display units chosen for the panels of their dimension (default: the model descriptions' display units)."""


@dataclass
class Experiment:
    start: float
    stop: float
    step: float
    algorithm: str
    options: dict
    tolerance: float | None
    stop_when: list[StopCondition]
    call_timeout: float | None = None
    """Abort the run when no FMU call returns for this many seconds (the watchdog of ehsm.execution)."""
    params: Any = None
    """``options`` typed: an instance of the algorithm's ``Options`` (:mod:`ehsm.algorithms`)."""


@dataclass
class Recording:
    variables: list[VarRef]
    decimation: int
    formats: list[str]


@dataclass
class SystemStructure:
    """A validated system. ``loops`` lists the algebraic loops (variables involved); ``warnings`` what to check."""

    path: Path
    sha256: str
    title: str
    experiment: Experiment
    components: dict[str, Component]
    connections: list[Connection]
    inputs: list[Input]
    events: list[Event]
    recording: Recording
    plots: list[Plot]
    bonds: list[Bond]
    quality: dict
    loops: list[list[str]]
    warnings: list[Problem]
    data_files: dict[str, str] = field(default_factory=dict)
    raw: dict = field(default_factory=dict)
    port_bonds: list[PortBond] = field(default_factory=list)
    """The TLM bonds between declared ports (:mod:`ehsm.bonds`), expanded into ``connections``."""
    line_delays: list[str] = field(default_factory=list)
    """What the master set on each component with C-type ports (``line_delay_steps``, ``T_line``) and why."""
    override_keys: dict[str, str] = field(default_factory=dict)
    """The keys the overrides set or created -> the label of the override (``--set KEY=VALUE``, ...)."""
    lines: list[str] = field(default_factory=list)
    """The scenario file's text ([] for an SSP package), for the lines problems name."""
    rest_pressures: list[str] = field(default_factory=list)
    """The pressure every bond's line rests at before t = 0 and the parameters the master wrote it to."""

    def variable(self, ref: VarRef):
        return self.components[ref.component].info.variables[ref.variable]

    def problem(self, key: str, message: str, causes: tuple[str, ...] = ()) -> Problem:
        """A problem found after loading (the run's scale, a branch from a checkpoint), named as
        :func:`load_system` names its own: by the override that set ``key`` or one of ``causes``, else by the file
        and its line."""
        file = str(self.path)
        return _attribute([Problem(file, key, message)], {0: tuple(causes)}, self.override_keys, file, self.lines)[0]


def fmu_dir_overrides(path: str | Path, fmu_dir: str | Path) -> dict[str, str]:
    """Overrides that point every FMU component of the scenario at the FMU file of the same name in ``fmu_dir``
    (``{"components.<name>.fmu": "<fmu_dir>/<file name>"}``): the same scenario on another build, for example the
    FMI 3.0 FMUs of ``ehsm build --fmi 3`` in ``dist/fmi3/``. A scenario that cannot be read gives no override
    (:func:`load_system` reports why)."""
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return {}
    folder = Path(fmu_dir).resolve()
    components = data.get("components")
    if not isinstance(components, dict):
        return {}
    return {f"components.{name}.fmu": str(folder / Path(c["fmu"]).name) for name, c in components.items()
            if isinstance(c, dict) and isinstance(c.get("fmu"), str)}


def override_labels(overrides: dict | None, source: str | dict | None = None) -> dict[str, str]:
    """How problems name each override: ``source`` when it is one label for all (``"[sweep] factors"``), its
    entry when it maps keys to labels (``{"experiment.stop": "--set experiment.stop=0.5"}``), else
    ``override KEY = VALUE``."""
    labels = source if isinstance(source, dict) else {}
    return {k: source if isinstance(source, str) else labels.get(k, f"override {k} = {v!r}")
            for k, v in (overrides or {}).items()}


def _apply_overrides(data: dict, overrides: dict | None, problems: list[Problem], labels: dict[str, str]
                     ) -> dict[str, str]:
    """Apply dotted-key overrides to the scenario data; returns the keys they set or created, each with the label
    of the override (for :func:`_attribute`). An override into a component the scenario does not have (other than
    one that gives the new component its ``fmu`` or ``model``) is refused: it is a misspelt name far more often
    than a new component."""
    touched: dict[str, str] = {}
    comps = data.get("components") if isinstance(data.get("components"), dict) else {}
    created = {d.split(".")[1] for d in overrides or {} if len(d.split(".")) >= 2 and d.startswith("components.")
               and (len(d.split(".")) == 2 or d.split(".")[2] in ("fmu", "model"))}
    for dotted, value in (overrides or {}).items():
        parts = dotted.split(".")
        source = labels[dotted]
        if parts[0] == "components" and len(parts) >= 3 and parts[1] not in comps and parts[1] not in created:
            problems.append(Problem(source, dotted, f"no component '{parts[1]}' in the scenario (components: "
                                    f"{', '.join(comps) or 'none'})" + did_you_mean(parts[1], comps)))
            continue
        node = data
        for k, p in enumerate(parts[:-1]):
            if p not in node:
                touched.setdefault(".".join(parts[:k + 1]), source)
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                problems.append(Problem(source, dotted, f"'{'.'.join(parts[:k + 1])}' is a value, not a table, so "
                                        "it has no key to set"))
                break
            node = nxt
        else:
            node[parts[-1]] = value
            touched[dotted] = source
    return touched


def _attribute(problems: list[Problem], causes: dict[int, tuple[str, ...]], touched: dict[str, str], file: str,
               lines: list[str]) -> list[Problem]:
    """Name the true source of each problem of the scenario file: the overrides that set its key, or a key it
    depends on (``causes``), or below them; else the file, with the key's line."""
    found = key_lines(lines) if lines else {}
    out = []
    for k, p in enumerate(problems):
        if p.file != file:
            out.append(p)
            continue
        labels = []
        for key in (p.key, *causes.get(k, ())):
            for t, label in touched.items():
                if (key == t or key.startswith(t + ".") or key.startswith(t + "[")) and label not in labels:
                    labels.append(label)
        out.append(Problem(", ".join(labels), p.key, p.message) if labels else
                   Problem(p.file, p.key, p.message, key_line(p.key, lines, found)))
    return out


class _Reader:
    """Typed access to TOML tables that records a problem instead of raising."""

    _NAMES = {float: "a number", int: "an integer", str: "a string", bool: "a boolean", list: "an array",
              dict: "a table"}

    def __init__(self, file: str):
        self.file = file
        self.problems: list[Problem] = []
        self.warnings: list[Problem] = []
        self.causes: dict[int, tuple[str, ...]] = {}
        """problem index -> the other keys whose values the problem depends on (for :func:`_attribute`)"""
        self.declared: list[str] | None = None
        """The component names the scenario declares (None: no readable [components] table)."""
        self.unloaded: set[str] = set()
        """Declared components that could not be loaded (their problem is reported once, where they are declared)."""

    def error(self, key: str, message: str, causes: tuple[str, ...] = ()) -> None:
        if causes:
            self.causes[len(self.problems)] = tuple(causes)
        self.problems.append(Problem(self.file, key, message))

    def unresolved(self, comp: str) -> bool:
        """True for a component whose problem is already reported: declared but not loaded, or any component
        when the scenario has no readable [components] table (a reference to it adds no problem of its own)."""
        return self.declared is None or comp in self.unloaded

    def unknown_component(self, key: str, comp: str) -> None:
        """A reference to a component the scenario does not declare (nothing when :meth:`unresolved`)."""
        if not self.unresolved(comp):
            self.error(key, f"unknown component '{comp}' (components: {', '.join(self.declared) or 'none'})"
                       + did_you_mean(comp, self.declared))

    def warn(self, key: str, message: str) -> None:
        self.warnings.append(Problem(self.file, key, message))

    def get(self, table: dict, name: str, typ, where: str, default=..., required: bool = False):
        key = f"{where}.{name}" if where else name
        if name not in table:
            if required or default is ...:
                self.error(key, f"missing key; expected {self._NAMES[typ]}")
                return None
            return default
        value = table[name]
        ok = (isinstance(value, (int, float)) and not isinstance(value, bool)) if typ is float else (
            isinstance(value, int) and not isinstance(value, bool) if typ is int else isinstance(value, typ))
        if not ok:
            self.error(key, f"expected {self._NAMES[typ]}, got {type(value).__name__} {value!r}")
            return None
        return float(value) if typ is float else value

    def unknown_keys(self, table: dict, allowed, where: str) -> None:
        for k in table:
            if k not in allowed:
                self.error(f"{where}.{k}" if where else k,
                           f"unknown key; expected one of: {', '.join(sorted(allowed))}" + did_you_mean(k, allowed))


def _hash_file(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def load_system(path: str | Path, overrides: dict | None = None,
                models: dict[str, Callable[..., Slave]] | None = None,
                override_source: str | dict[str, str] | None = None) -> SystemStructure:
    """Read and validate a scenario. ``overrides`` maps dotted keys (``"experiment.stop"``) to values applied
    before validation, problems they cause name the override as :func:`override_labels` labels it from
    ``override_source``, the others the file and line; ``models`` maps names usable as ``model = "<name>"`` to
    in-process slave factories."""
    path = Path(path)
    file = str(path)
    if not path.is_file():
        raise ScenarioError([Problem(file, "-", "scenario file not found")])
    text = path.read_bytes()
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError([Problem(file, "-", f"not valid TOML: {exc}")]) from None
    return system_from_data(data, path, hashlib.sha256(text).hexdigest(), path.parent, overrides, models,
                            override_source, text.decode("utf-8").splitlines())


def system_from_data(data: dict, path: Path, sha256: str, base: Path, overrides: dict | None = None,
                     models: dict[str, Callable[..., Slave]] | None = None,
                     override_source: str | dict[str, str] | None = None,
                     lines: list[str] | None = None) -> SystemStructure:
    """Validate scenario data (the tables of a scenario file, from TOML or from another format such as an SSP
    package, :mod:`ehsm.ssp.read`) into a system. ``path`` and ``sha256`` identify the source in problems and the
    manifest; relative FMU and table paths are resolved against ``base``; ``lines``, the text of a scenario file,
    gives its problems and warnings their lines."""
    path = Path(path)
    file = str(path)
    r = _Reader(file)
    own_interval = _output_interval(data)
    touched = _apply_overrides(data, overrides, r.problems, override_labels(overrides, override_source))
    raw = copy.deepcopy(data)
    r.unknown_keys(data, TOP_KEYS, "")

    exp = _read_experiment(r, data)
    components = _read_components(r, data, base, models or {})
    data_files: dict[str, str] = {}

    def ref(text: Any, key: str, causalities=None, what="variable") -> VarRef | None:
        if not isinstance(text, str) or "." not in text:
            r.error(key, f"expected a string 'component.variable', got {text!r}")
            return None
        comp, var = text.split(".", 1)
        if comp not in components:
            r.unknown_component(key, comp)
            return None
        info = components[comp].info
        if var not in info.variables:
            r.error(key, f"component '{comp}' ({info.name}) has no variable '{var}'" + did_you_mean(var, info.variables))
            return None
        c = info.variables[var].causality
        if causalities and c not in causalities:
            r.error(key, f"'{text}' has causality {c}; expected {' or '.join(causalities)} for {what}")
            return None
        return VarRef(comp, var)

    connections = _read_connections(r, data, components, ref)
    read_boundaries(r, data, components)
    port_bonds, bonds, bond_connections = read_bonds(
        r, data, components, connections, ref,
        lambda src, dst, kind, key: Connection(VarRef(*src), VarRef(*dst), "Real", 1.0, 0.0, key))
    check_bonded_parameters(r, port_bonds, components)
    connections += bond_connections
    driven: dict[VarRef, str] = {c.dst: c.key for c in connections}
    inputs = _read_inputs(r, data, base, ref, driven, data_files, components)
    events = _read_events(r, data, ref, components, driven)
    rest_notes = own_rest_pressures(r, components, port_bonds, {
        (i.target.component, i.target.variable): i.signal(exp.get("start", 0.0)) for i in inputs})
    stops = []
    for k, cond_text in enumerate(exp.pop("stop_when_raw", [])):
        key = f"experiment.stop_when[{k}]"
        try:
            cond = StopCondition.parse(cond_text) if isinstance(cond_text, str) else None
            if cond is None:
                r.error(key, f"expected a string, got {cond_text!r}")
                continue
        except ValueError as exc:
            r.error(key, f"{exc}: '{cond_text}'")
            continue
        if ref(cond.variable, key) is not None:
            stops.append(cond)
    recording = _read_recording(r, data, components, ref)
    plots = _read_plots(r, data, ref, recording, components)
    quality = data.get("quality", {})
    if not isinstance(quality, dict):
        r.error("quality", "expected a table")
        quality = {}
    r.unknown_keys(quality, ("step_halving",), "quality")
    if not isinstance(quality.get("step_halving", False), bool):
        r.error("quality.step_halving", "expected a boolean")

    pending = _pending_inputs(r, data, components)
    for comp in components.values():
        for name in comp.info.inputs():
            vr = VarRef(comp.name, name)
            if vr not in driven and name not in comp.parameters and vr not in pending:
                r.warn(f"components.{comp.name}", f"input '{name}' is not connected and keeps its start value "
                       f"({comp.info.variables[name].start})")

    loops = _find_loops(components, connections)
    experiment = None
    line_delays: list[str] = []
    if exp.get("ok"):
        from ..algorithms import REGISTRY

        algorithm = REGISTRY[exp["algorithm"]]
        experiment = Experiment(exp["start"], exp["stop"], exp["step"], exp["algorithm"], exp["options"],
                                exp["tolerance"], stops, exp["call_timeout"],
                                algorithm.Options.from_dict(exp["options"]))
        _check_algorithm(r, experiment, algorithm, components, loops)
        if "experiment.step" in touched and "recording.decimation" not in touched and not algorithm.variable_step:
            _keep_output_interval(r, own_interval, experiment.step, recording)
        line_delays = own_line_delays(r, experiment, components, port_bonds, algorithm)
    if r.problems:
        raise ScenarioError(_attribute(r.problems, r.causes, touched, file, lines or []),
                            _attribute(r.warnings, {}, touched, file, lines or []))
    title = data.get("title", path.stem) if isinstance(data.get("title", ""), str) else path.stem
    return SystemStructure(path, sha256, title, experiment, components, connections,
                           inputs, events, recording, plots, bonds, quality, loops,
                           _attribute(r.warnings, {}, touched, file, lines or []), data_files, raw,
                           port_bonds, line_delays, touched, list(lines or []), rest_notes)


def _output_interval(data: dict) -> tuple[float, int] | None:
    """(step, decimation) the scenario file itself gives, before overrides; None if they are not numbers or its
    algorithm has a variable step (its decimation counts the steps taken: no fixed interval)."""
    from ..algorithms import REGISTRY

    exp, rec = data.get("experiment"), data.get("recording", {})
    step = exp.get("step") if isinstance(exp, dict) else None
    name = exp.get("algorithm", "jacobi") if isinstance(exp, dict) else None
    algorithm = REGISTRY.get(name) if isinstance(name, str) else None
    dec = rec.get("decimation", 1) if isinstance(rec, dict) else None
    ok = isinstance(step, (int, float)) and not isinstance(step, bool) and step > 0 and isinstance(dec, int) \
        and not isinstance(dec, bool) and dec >= 1 and algorithm is not None and not algorithm.variable_step
    return (float(step), dec) if ok else None


def _keep_output_interval(r: _Reader, own: tuple[float, int] | None, step: float, recording: Recording) -> None:
    """A step changed by an override keeps the scenario's output interval (its step x decimation): the
    decimation becomes interval / step. An interval shorter than the new step records every step (a warning); one
    that is not a whole number of steps is refused."""
    if own is None:
        return
    interval = own[0] * own[1]
    n = interval / step
    if abs(n - round(n)) <= 1e-6 * max(1.0, n) and round(n) >= 1:
        recording.decimation = int(round(n))
    elif n < 1:
        recording.decimation = 1
        r.warn("recording.decimation", f"the scenario's output interval {interval:.6g} s (experiment.step "
               f"{own[0]:.6g} s x recording.decimation {own[1]}) is shorter than the step {step:.6g} s: every step "
               f"is recorded (an interval of {step:.6g} s)")
    else:
        lo, hi = math.floor(n), math.ceil(n)
        r.error("experiment.step", f"the scenario's output interval {interval:.6g} s (experiment.step {own[0]:.6g} s "
                f"x recording.decimation {own[1]}) is {n:.6g} steps of {step:.6g} s, not a whole number; choose a "
                f"step that divides it (e.g. {interval / lo:.6g} s or {interval / hi:.6g} s), or set "
                f"recording.decimation as well (e.g. {lo}: an interval of {lo * step:.6g} s)")


def _pending_inputs(r: _Reader, data: dict, components: dict[str, Component]) -> set[VarRef]:
    """The inputs that a connection or bond from a component that could not be loaded would drive: not reported
    as unconnected (the component's own problem says what is wrong)."""
    def end(text):
        comp, dot, rest = str(text).strip().partition(".")
        return (comp, rest) if dot else (None, None)

    out = set()
    links = data.get("connections", [])
    for c in links if isinstance(links, list) else []:
        if isinstance(c, str):
            a, _, b = c.partition("->")
        elif isinstance(c, dict):
            a, b = c.get("from", ""), c.get("to", "")
        else:
            continue
        (ca, _), (cb, vb) = end(a), end(b)
        if ca is not None and r.unresolved(ca) and cb in components:
            out.add(VarRef(cb, vb))
    bonds = data.get("bonds", [])
    for b in bonds if isinstance(bonds, list) else []:
        text = b.get("ports") if isinstance(b, dict) else b
        if not isinstance(text, str) or text.count("--") != 1:
            continue
        ends = [end(x) for x in text.split("--")]
        for (ca, _), (cb, pb) in (ends, ends[::-1]):
            port = components[cb].info.ports.get(pb) if cb in components else None
            if ca is not None and r.unresolved(ca) and port is not None:
                out |= {VarRef(cb, m) for m in port.members.values()}
    return out


def _read_experiment(r: _Reader, data: dict) -> dict:
    t = data.get("experiment")
    if not isinstance(t, dict):
        r.error("experiment", "missing table [experiment] with start, stop, step, algorithm" if t is None
                else "expected a table")
        return {}
    r.unknown_keys(t, ("start", "stop", "step", "algorithm", "options", "tolerance", "stop_when", "call_timeout"),
                   "experiment")
    start = r.get(t, "start", float, "experiment", 0.0)
    stop = r.get(t, "stop", float, "experiment", required=True)
    step = r.get(t, "step", float, "experiment", required=True)
    alg = r.get(t, "algorithm", str, "experiment", "jacobi")
    options = r.get(t, "options", dict, "experiment", {})
    tol = r.get(t, "tolerance", float, "experiment", None)
    stop_when = r.get(t, "stop_when", list, "experiment", [])
    call_timeout = r.get(t, "call_timeout", float, "experiment", None)
    if call_timeout is not None and not (math.isfinite(call_timeout) and call_timeout > 0):
        r.error("experiment.call_timeout", f"expected a positive number of seconds, got {call_timeout}")
        call_timeout = None
    ok = None not in (start, stop, step, alg, options) and stop_when is not None
    from ..algorithms import REGISTRY

    if alg is not None and alg not in REGISTRY:
        r.error("experiment.algorithm", f"unknown algorithm '{alg}'; expected one of: {', '.join(REGISTRY)}"
                + did_you_mean(alg, REGISTRY))
        ok = False
    if step is not None and not step > 0:
        r.error("experiment.step", f"expected a positive number, got {step}")
        ok = False
    if ok and not stop > start:
        r.error("experiment.stop", f"must be greater than start ({start}), got {stop}", ("experiment.start",))
        ok = False
    if ok:
        n = (stop - start) / step
        if abs(n - round(n)) > 1e-6 * max(1.0, n):
            r.error("experiment.stop", _steps_problem(start, stop, step), ("experiment.start", "experiment.step"))
            ok = False
    if ok and options is not None:
        allowed = REGISTRY[alg].Options.types()
        for k, v in options.items():
            if k not in allowed:
                r.error(f"experiment.options.{k}", f"not an option of '{alg}'; expected one of: "
                        f"{', '.join(sorted(allowed)) or '(none)'}" + did_you_mean(k, allowed))
                ok = False
            elif r.get(options, k, allowed[k], "experiment.options") is None:
                ok = False
    return {"ok": ok, "start": start, "stop": stop, "step": step, "algorithm": alg, "options": options or {},
            "tolerance": tol, "stop_when_raw": stop_when or [], "call_timeout": call_timeout}


def _steps_problem(start: float, stop: float, step: float) -> str:
    """What to write instead when (stop - start) / step is not a whole number: the nearest stop times on the
    step, and the nearest steps that divide the run."""
    n = (stop - start) / step
    counts = [k for k in (math.floor(n), math.ceil(n)) if k >= 1]
    stops = " or ".join(f"{start + k * step:.9g}" for k in counts)
    steps = " or ".join(f"{(stop - start) / k:.9g}" for k in counts)
    return (f"(stop - start) / step = {n:.9g} is not a whole number of steps; the nearest valid values are stop = "
            f"{stops} (step {step:.9g} kept), or step = {steps} (stop {stop:.9g} kept)")


def _resolve_factory(spec: str, models: dict):
    if spec in models:
        return models[spec]
    if ":" not in spec:
        raise ValueError(f"expected 'package.module:function' or a name given to the Python API, got '{spec}'")
    mod, _, fn = spec.partition(":")
    try:
        factory = getattr(importlib.import_module(mod), fn)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"cannot import '{spec}': {exc}") from None
    if not _is_slave_factory(factory):
        raise ValueError(f"'{spec}' is not a slave factory: expected a Slave subclass or a function annotated to "
                         f"return one (a scenario file may not call arbitrary functions)")
    return factory


def _is_slave_factory(obj) -> bool:
    """A Slave subclass, or a function whose return annotation is one (``def linear(...) -> LinearSlave``)."""
    import inspect
    import typing

    if inspect.isclass(obj):
        return issubclass(obj, Slave)
    if not inspect.isfunction(obj):
        return False
    try:
        ret = typing.get_type_hints(obj).get("return")
    except Exception:  # noqa: BLE001 - an annotation that does not resolve is no declaration
        return False
    return inspect.isclass(ret) and issubclass(ret, Slave)


def _read_components(r: _Reader, data: dict, base: Path, models: dict) -> dict[str, Component]:
    t = data.get("components")
    if not isinstance(t, dict) or not t:
        r.error("components", "missing table [components.<name>] (at least one component with 'fmu' or 'model')")
        return {}
    r.declared = list(t)
    out = {}
    for name, c in t.items():
        where = f"components.{name}"
        if not isinstance(c, dict):
            r.error(where, "expected a table")
            continue
        if "." in name or not name:
            r.error(where, "component names must be non-empty and contain no '.'")
            continue
        r.unknown_keys(c, ("fmu", "model", "options", "parameters", "step_multiple", "dependencies", "ports"), where)
        fmu, model = c.get("fmu"), c.get("model")
        if (fmu is None) == (model is None):
            r.error(where, "expected exactly one of 'fmu' (path to an .fmu) or 'model' (in-process factory)")
            continue
        params = r.get(c, "parameters", dict, where, {})
        mult = r.get(c, "step_multiple", int, where, 1)
        options = r.get(c, "options", dict, where, {})
        if mult is not None and mult < 1:
            r.error(f"{where}.step_multiple", f"expected a positive integer, got {mult}")
        try:
            if fmu is not None:
                if not isinstance(fmu, str):
                    r.error(f"{where}.fmu", "expected a string (path relative to the scenario file)")
                    continue
                fpath = (base / fmu).resolve()
                if not fpath.is_file():
                    r.error(f"{where}.fmu", f"FMU not found: {fpath}; {BUILD_HINT}")
                    continue
                info = read_model_info(fpath)
                comp = Component(name, info, fmu=fpath, parameters=params or {}, step_multiple=mult or 1)
            else:
                if not isinstance(model, str):
                    r.error(f"{where}.model", "expected a string")
                    continue
                factory = _resolve_factory(model, models)
                slave = factory(name, **copy.deepcopy(options or {}))
                comp = Component(name, slave.info, factory=factory, options=options or {}, parameters=params or {},
                                 step_multiple=mult or 1)
        except Exception as exc:  # noqa: BLE001 - an FMU or factory that cannot load is a problem of the scenario
            r.error(f"{where}.{'fmu' if fmu is not None else 'model'}", f"cannot load: {exc}")
            continue
        deps = r.get(c, "dependencies", dict, where, {})
        for out_name, lst in (deps or {}).items():
            key = f"{where}.dependencies.{out_name}"
            v = comp.info.variables.get(out_name)
            if v is None or v.causality != "output":
                r.error(key, f"'{out_name}' is not an output of {comp.info.name}")
            elif not isinstance(lst, list) or any(x not in comp.info.inputs() for x in lst):
                r.error(key, f"expected an array of input names of {comp.info.name} "
                        f"(inputs: {', '.join(comp.info.inputs())})")
            else:
                comp.info.dependencies[out_name] = tuple(lst)
                r.warn(key, "ModelStructure dependencies overridden by the scenario")
        out_of_range: list[str] = []
        for pname, value in (params or {}).items():
            key = f"{where}.parameters.{pname}"
            v = comp.info.variables.get(pname)
            if v is None:
                r.error(key, f"{comp.info.name} has no variable '{pname}'" + did_you_mean(
                    pname, [n for n, x in comp.info.variables.items() if x.causality in ("parameter", "input")]))
                continue
            if v.causality not in ("parameter", "input") or v.variability == "constant":
                r.error(key, f"'{pname}' has causality {v.causality} and variability {v.variability}; only "
                        "parameters and inputs can be given values")
                continue
            _check_value_type(r, key, v.type, value)
            if (problem := range_problem(v, value)) is not None:
                r.error(key, f"{problem} of {comp.info.name}")
                out_of_range.append(pname)
        problems, notes = constraint_problems(comp.info, params or {}, out_of_range)
        for problem, names in problems:
            r.error(f"{where}.parameters", f"{comp.info.name}: {problem}",
                    tuple(f"{where}.parameters.{n}" for n in names))
        for note in notes:
            r.warn(f"{where}.parameters", note)
        out[name] = comp
    r.unloaded = set(t) - set(out)
    return out


def _check_value_type(r: _Reader, key: str, vtype: str, value) -> None:
    ok = {"Real": isinstance(value, (int, float)) and not isinstance(value, bool),
          "Integer": isinstance(value, int) and not isinstance(value, bool),
          "Boolean": isinstance(value, bool)}.get(vtype, False)
    if not ok:
        r.error(key, f"variable is {vtype}; got {type(value).__name__} {value!r}")


def _dimension(info: ModelInfo, unit: str):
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
            if unit and _dimension(comp.info, unit).same_dimension(dim):
                names.append(f"{comp.name}.{n}")
        except U.UnitSyntaxError:
            continue
    return f" (inputs of '{comp.name}' in that quantity: {', '.join(names)})" if names else ""


def _read_connections(r: _Reader, data: dict, components, ref) -> list[Connection]:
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
                r.error(key, f"a conversion (factor, offset) is only possible between Real variables")
        if vs.unit and vd.unit and vs.unit != vd.unit:
            try:
                ds = _dimension(components[src.component].info, vs.unit)
                dd = _dimension(components[dst.component].info, vd.unit)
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


def _num(r: _Reader, t: dict, name: str, key: str, default=...):
    return r.get(t, name, float, key, default)


def _read_inputs(r: _Reader, data, base: Path, ref, driven: dict, data_files: dict, components) -> list[Input]:
    t = data.get("inputs", [])
    if not isinstance(t, list):
        r.error("inputs", "expected an array of tables [[inputs]]")
        return []
    fields = {"constant": ("value",), "step": ("time", "after", "before"),
              "ramp": ("start_time", "stop_time", "start", "stop"),
              "sine": ("amplitude", "frequency", "phase", "offset", "start_time"),
              "table": ("file", "column", "time_column", "interpolation")}
    out = []
    for k, s in enumerate(t):
        key = f"inputs[{k}]"
        if not isinstance(s, dict):
            r.error(key, "expected a table")
            continue
        kind = r.get(s, "signal", str, key, required=True)
        if kind is None:
            continue
        if kind not in fields:
            r.error(f"{key}.signal", f"unknown signal '{kind}'; expected one of: {', '.join(fields)}")
            continue
        r.unknown_keys(s, ("to", "signal") + fields[kind], key)
        target = ref(s.get("to"), f"{key}.to", ("input",), "an input signal")
        sig = None
        if kind == "constant":
            v = _num(r, s, "value", key)
            sig = None if v is None else Constant(v)
        elif kind == "step":
            a = (_num(r, s, "time", key), _num(r, s, "after", key), _num(r, s, "before", key, 0.0))
            sig = None if None in a else Step(*a)
        elif kind == "ramp":
            a = tuple(_num(r, s, n, key) for n in fields["ramp"])
            if None not in a and not a[1] > a[0]:
                r.error(f"{key}.stop_time", f"must be greater than start_time ({a[0]})")
            elif None not in a:
                sig = Ramp(*a)
        elif kind == "sine":
            a = (_num(r, s, "amplitude", key), _num(r, s, "frequency", key), _num(r, s, "phase", key, 0.0),
                 _num(r, s, "offset", key, 0.0), _num(r, s, "start_time", key, 0.0))
            sig = None if None in a else Sine(*a)
        else:
            f = r.get(s, "file", str, key, required=True)
            col = r.get(s, "column", str, key, None)
            tcol = r.get(s, "time_column", str, key, None)
            interp = r.get(s, "interpolation", str, key, "linear")
            if interp is not None and interp not in Table.METHODS:
                r.error(f"{key}.interpolation", f"expected one of: {', '.join(Table.METHODS)}, got '{interp}'")
            elif f is not None:
                p = (base / f).resolve()
                if not p.is_file():
                    r.error(f"{key}.file", f"table file not found: {p}")
                else:
                    try:
                        sig = Table.from_csv(p, col, tcol, interp)
                        data_files[str(p)] = _hash_file(p)
                    except ValueError as exc:
                        r.error(f"{key}.file", f"{p}: {exc}")
        if target is None or sig is None:
            continue
        vt = components[target.component].info.variables[target.variable].type
        if vt != "Real":
            r.error(f"{key}.to", f"signals drive Real inputs; '{target}' is {vt}")
            continue
        if target in driven:
            r.error(f"{key}.to", f"input '{target}' is already driven by {driven[target]}")
            continue
        driven[target] = key
        out.append(Input(target, sig, key))
    return out


def _read_events(r: _Reader, data, ref, components, driven) -> list[Event]:
    t = data.get("events", [])
    if not isinstance(t, list):
        r.error("events", "expected an array of tables [[events]]")
        return []
    out = []
    for k, e in enumerate(t):
        key = f"events[{k}]"
        if not isinstance(e, dict):
            r.error(key, "expected a table")
            continue
        r.unknown_keys(e, ("time", "set"), key)
        time = _num(r, e, "time", key)
        assignments = r.get(e, "set", dict, key, required=True)
        if time is None or assignments is None:
            continue
        done = {}
        for name, value in assignments.items():
            vr = ref(name, f"{key}.set.{name}")
            if vr is None:
                continue
            v = components[vr.component].info.variables[vr.variable]
            ok_param = v.causality == "parameter" and v.variability == "tunable"
            ok_input = v.causality == "input" and vr not in driven
            if not (ok_param or ok_input):
                why = "an input driven by a connection or signal" if v.causality == "input" else (
                    f"causality {v.causality}, variability {v.variability}")
                r.error(f"{key}.set.{name}", f"'{name}' is {why}; during a run only tunable parameters and "
                        "undriven inputs can be changed (FMI 2.0)")
                continue
            _check_value_type(r, f"{key}.set.{name}", v.type, value)
            if (problem := range_problem(v, value)) is not None:
                r.error(f"{key}.set.{name}", problem)
                continue
            done[vr] = value
        out.append(Event(time, done, key))
    out.sort(key=lambda ev: ev.time)
    return out


def _read_recording(r: _Reader, data, components, ref) -> Recording:
    t = data.get("recording", {})
    if not isinstance(t, dict):
        r.error("recording", "expected a table")
        t = {}
    r.unknown_keys(t, ("variables", "decimation", "formats"), "recording")
    names = r.get(t, "variables", list, "recording", None)
    dec = r.get(t, "decimation", int, "recording", 1)
    formats = r.get(t, "formats", list, "recording", ["csv"])
    if dec is not None and dec < 1:
        r.error("recording.decimation", f"expected a positive integer, got {dec}")
    for f in formats or []:
        if f not in ("csv", "mat"):
            r.error("recording.formats", f"unknown format {f!r}; expected 'csv' and/or 'mat'")
    if names is None:
        refs = [VarRef(c.name, o) for c in components.values() for o in c.info.outputs()
                if c.info.variables[o].type in ("Real", "Integer", "Boolean")]
    else:
        refs = []
        for k, n in enumerate(names):
            vr = ref(n, f"recording.variables[{k}]")
            if vr is not None and vr not in refs:
                refs.append(vr)
    return Recording(refs, dec or 1, list(formats or ["csv"]))


def _read_plots(r: _Reader, data, ref, recording: Recording, components) -> list[Plot]:
    t = data.get("plots", [])
    if not isinstance(t, list):
        r.error("plots", "expected an array of tables [[plots]]")
        return []
    out = []
    for k, p in enumerate(t):
        key = f"plots[{k}]"
        if not isinstance(p, dict):
            r.error(key, "expected a table")
            continue
        r.unknown_keys(p, ("title", "variables", "file", "labels", "units"), key)
        names = r.get(p, "variables", list, key, required=True) or []
        refs = [x for j, n in enumerate(names) if (x := ref(n, f"{key}.variables[{j}]")) is not None]
        labels = r.get(p, "labels", list, key, [])
        if labels and (len(labels) != len(names) or not all(isinstance(x, str) for x in labels)):
            r.error(f"{key}.labels", f"expected {len(names)} strings, one per variable, got {labels!r}")
            labels = []
        units = r.get(p, "units", list, key, [])
        for j, u in enumerate(units or []):
            if not isinstance(u, str):
                r.error(f"{key}.units[{j}]", f"expected a unit string such as \"rad\", got {u!r}")
                continue
            declared = {d for x in refs for d in components[x.component].info.display_units.get(
                components[x.component].info.variables[x.variable].unit, ())}
            if u not in {d[0] for d in declared}:
                try:
                    U.parse_unit(u)
                except U.UnitSyntaxError as exc:
                    r.error(f"{key}.units[{j}]", f"{exc}; expected a unit of the grammar in scenarios/README.md or a "
                            f"display unit the FMUs declare ({', '.join(sorted({d[0] for d in declared})) or 'none'})")
        for x in refs:
            if x not in recording.variables:
                recording.variables.append(x)
        title = r.get(p, "title", str, key, ", ".join(map(str, refs)))
        file = r.get(p, "file", str, key, f"plot{k + 1}.png")
        if file is not None and (not file or file != Path(file).name or file in (".", "..") or "\\" in file
                                 or "\x00" in file):
            r.error(f"{key}.file", f"expected a file name inside the output folder (no folder, no '..'), "
                                   f"got {file!r}")
            file = None
        out.append(Plot(title or "", refs, file or f"plot{k + 1}.png", list(labels or []),
                        [u for u in units or [] if isinstance(u, str)]))
    return out


def _find_loops(components: dict[str, Component], connections: list[Connection]) -> list[list[str]]:
    """Cycles of direct feedthrough: strongly connected components (Tarjan) of the graph whose nodes are
    variables and whose edges are connections (output -> input) and ModelStructure dependencies
    (input -> output of the same component)."""
    graph: dict[str, list[str]] = {}
    for c in connections:
        graph.setdefault(str(c.src), []).append(str(c.dst))
    for comp in components.values():
        for o in comp.info.outputs():
            for i in comp.info.feedthrough(o):
                graph.setdefault(f"{comp.name}.{i}", []).append(f"{comp.name}.{o}")
    index, low, stack, on, loops = {}, {}, [], set(), []
    counter = [0]

    def strong(v):
        work = [(v, iter(graph.get(v, ())))]
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        while work:
            node, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(graph.get(w, ()))))
                    break
                if w in on:
                    low[node] = min(low[node], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    scc = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        scc.append(w)
                        if w == node:
                            break
                    if len(scc) > 1:
                        loops.append(sorted(scc))

    for v in list(graph):
        if v not in index:
            strong(v)
    return loops


def _check_algorithm(r: _Reader, exp: Experiment, algorithm, components: dict[str, Component], loops) -> None:
    """What the system asks of the algorithm (loops, step multiples, the stepping order), then the algorithm's own
    checks of its options (``Options.validate``)."""
    from ..algorithms import REGISTRY

    for loop in loops:
        if not algorithm.solves_loops:
            solvers = " or ".join(f'algorithm = "{n}"' for n, c in REGISTRY.items() if c.solves_loops)
            r.error("experiment.algorithm", f"algebraic loop (direct feedthrough cycle) through {', '.join(loop)}: "
                    f"'{exp.algorithm}' cannot solve it; use {solvers}, or break the loop (a "
                    "component output without direct feedthrough, declared in its ModelStructure or in "
                    "[components.<name>.dependencies])")
        else:
            for comp in sorted({v.split(".", 1)[0] for v in loop}):
                if comp in components and not components[comp].info.can_get_set_state:
                    r.error(f"components.{comp}", f"is in an algebraic loop solved by '{exp.algorithm}', which "
                            "rolls back through fmi2Get/SetFMUstate, but canGetAndSetFMUstate is false")
    for name, comp in components.items():
        if comp.step_multiple != 1 and not algorithm.supports_step_multiples:
            multirate = [f"'{n}'" for n, c in REGISTRY.items() if c.supports_step_multiples]
            r.error(f"components.{name}.step_multiple", f"step multiples are supported by "
                    f"{' and '.join(multirate)}, not by '{exp.algorithm}'")
        n = round((exp.stop - exp.start) / exp.step)
        if comp.step_multiple > 1 and n % comp.step_multiple:
            r.error(f"components.{name}.step_multiple", f"the run has {n} steps, not a multiple of "
                    f"{comp.step_multiple}", ("experiment.start", "experiment.stop", "experiment.step"))
    order = exp.options.get("order")
    declared = sorted(r.declared or components)
    if order is not None and sorted(order) != declared:
        r.error("experiment.options.order", f"expected a permutation of the components {declared}")
    for key, message in exp.params.validate(exp, components):
        if not _names_unresolved(r, exp.options, key):
            r.error(key, message)


def _names_unresolved(r: _Reader, options: dict, key: str) -> bool:
    """True for the key of an option entry ``"component.variable"`` (``experiment.options.monitor[0]``) whose
    component could not be loaded: its problem is that component's."""
    m = re.fullmatch(r"experiment\.options\.(\w+)\[(\d+)\]", key)
    values = options.get(m.group(1)) if m else None
    if not isinstance(values, list) or int(m.group(2)) >= len(values):
        return False
    return r.unresolved(str(values[int(m.group(2))]).partition(".")[0])
