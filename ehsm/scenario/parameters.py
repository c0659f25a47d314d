"""Parameter values checked before anything runs: against the range each FMU declares (min/max of the model
description) and the relations between parameters it declares (``org.ehsm.constraints``, :mod:`ehsm.slaves.ports`).

Every value reaches a component through the scenario's ``parameters`` (from the file, ``--set``, an SSP parameter
set or a sweep variant) or an event; each is checked when the scenario is read, so a run never starts with a value
the FMU would refuse, and the message names the key, the value, the range and its unit.
"""
from __future__ import annotations

import math

from ehsm_format import evaluate as evaluate_constraint


def _fmt(x: float) -> str:
    return f"{x:g}"


def range_problem(variable, value) -> str | None:
    """A message when ``value`` is outside the variable's declared [min, max], else None."""
    if variable.type not in ("Real", "Integer") or isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    unit = f" {variable.unit}" if variable.unit and variable.unit != "1" else ""
    lo = _fmt(variable.min) if variable.min is not None else "-inf"
    hi = _fmt(variable.max) if variable.max is not None else "inf"
    if not math.isfinite(value):
        return f"{variable.name} = {value!r} is not finite (declared range [{lo}, {hi}]{unit})"
    if (variable.min is not None and value < variable.min) or (variable.max is not None and value > variable.max):
        return f"{variable.name} = {_fmt(value)}{unit} is outside the declared range [{lo}, {hi}]{unit}"
    return None


def constraint_problems(info, given: dict, reported=()) -> tuple[list[tuple[str, list[str]]], list[str]]:
    """(problems, notes): the declared constraints of a model that the parameter values (its start values updated
    by ``given``) violate, each with the parameter names it involves, and constraints that could not be evaluated.
    Constraints on a name in ``reported`` (a value already refused for its range) are not repeated."""
    values = {}
    for name, v in info.variables.items():
        if v.causality == "parameter" and v.type == "Real":
            try:
                values[name] = float(v.start)
            except (TypeError, ValueError):
                continue
    values.update({k: float(x) for k, x in given.items() if isinstance(x, (int, float)) and not isinstance(x, bool)})
    problems, notes = [], []
    for expression, reason in info.constraints:
        try:
            holds = evaluate_constraint(expression, values)
        except (ValueError, ZeroDivisionError, OverflowError) as exc:
            notes.append(f"constraint {expression!r} not checked: {exc}")
            continue
        names = sorted(n for n in values if _mentions(expression, n))
        if not holds and not set(names) & set(reported):
            shown = ", ".join(f"{n} = {_fmt(values[n])}" for n in names)
            problems.append((f"{expression} does not hold ({shown}): {reason}", names))
    return problems, notes


def _mentions(expression: str, name: str) -> bool:
    import re

    return re.search(rf"(?<![\w.]){re.escape(name)}(?![\w])", expression) is not None
