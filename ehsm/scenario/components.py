"""Components: each one an FMU or an in-process slave factory, its parameters checked against its model
description, and the rule on factories.

A scenario may name a factory as ``model = "package.module:function"``: only a :class:`~ehsm.slaves.slave.Slave`
subclass or a function annotated to return one is accepted, so that a scenario file cannot call an arbitrary function;
names given to the Python API (``models``) are taken as they are.
"""
from __future__ import annotations

import copy
import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ehsm.errors import did_you_mean
from ehsm.scenario.parameters import constraint_problems, range_problem
from ehsm.scenario.reader import Reader, check_value_type
from ehsm.scenario.shipped import BUILD_HINT
from ehsm.slaves.slave import ModelInfo, Slave, fmu_slave, read_model_info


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


def read_components(r: Reader, data: dict, base: Path, models: dict) -> dict[str, Component]:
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
            check_value_type(r, key, v.type, value)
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
