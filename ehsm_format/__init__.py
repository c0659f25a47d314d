"""The model-description vocabulary both sides of the FMI boundary share, with no dependency: the FMUs write it
(``ehsm_physics`` declares ports and constraints, ``ehsm_fmi`` writes them into the model description) and the
master reads it (``ehsm.slaves.ports``, ``ehsm.scenario.parameters``) without importing anything of the physics.

- the annotation names: :data:`TOOL` (FMI 2.0 ``VendorAnnotations/Tool``, FMI 3.0 terminal annotations),
  :data:`TERMINAL_KIND` (FMI 3.0 terminal kinds), :data:`CONSTRAINTS_TOOL` (declared parameter constraints);
- the TLM port vocabulary: :data:`ROLES`, :data:`MEMBERS`, :data:`MEDIUM`;
- the constraint language: :func:`evaluate`;
- the unit grammar (:mod:`ehsm_format.units`), by which the FMUs write their units and the master reads them;
- the scenario's signal laws (:mod:`ehsm_format.signals`), which the master and the SignalSource FMU evaluate alike.

Bundled into every FMU's ``resources/`` beside ``ehsm_physics`` and ``ehsm_fmi``; the format is documented in
:mod:`ehsm_fmi.ports` and docs/fmus.md.
"""
from __future__ import annotations

import math
from typing import Mapping

TOOL = "org.ehsm.ports"
TERMINAL_KIND = "org.ehsm.hydraulic.tlm."
CONSTRAINTS_TOOL = "org.ehsm.constraints"

ROLES = ("C", "Q")
MEMBERS = (("c", "Pa", "wave variable"), ("Zc", "Pa.s/m3", "characteristic impedance"),
           ("q", "m3/s", "flow from the Q-type side into the C-type side's node"),
           ("p", "Pa", "port pressure the Q-type side solved"))
"""The four variables of a port, by kind: (kind, unit, meaning). ``X_c`` and ``X_Zc`` flow from the C-type to the
Q-type side, ``X_q`` and ``X_p`` back."""
MEDIUM = "hydraulic"

_OPERATORS = {"Add": lambda a, b: a + b, "Sub": lambda a, b: a - b, "Mult": lambda a, b: a * b,
              "Div": lambda a, b: a / b, "Pow": lambda a, b: a ** b}
_COMPARISONS = {"Lt": lambda a, b: a < b, "LtE": lambda a, b: a <= b, "Gt": lambda a, b: a > b,
                "GtE": lambda a, b: a >= b}


def evaluate(expression: str, values: Mapping[str, float]):
    """Value of an arithmetic expression over parameter names: numbers, names, ``pi``, + - * / **, unary minus,
    parentheses and one comparison (< <= > >=). Anything else is a ValueError (the text may come from a model
    description, so it is never given to ``eval``)."""
    import ast

    def walk(node):
        kind = type(node).__name__
        if kind == "Expression":
            return walk(node.body)
        if kind == "Constant" and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return float(node.value)
        if kind == "Name":
            if node.id == "pi":
                return math.pi
            if node.id not in values:
                raise ValueError(f"unknown name {node.id!r} in {expression!r}")
            return float(values[node.id])
        if kind == "BinOp" and type(node.op).__name__ in _OPERATORS:
            return _OPERATORS[type(node.op).__name__](walk(node.left), walk(node.right))
        if kind == "UnaryOp" and type(node.op).__name__ == "USub":
            return -walk(node.operand)
        if kind == "Compare" and len(node.ops) == 1 and type(node.ops[0]).__name__ in _COMPARISONS:
            return _COMPARISONS[type(node.ops[0]).__name__](walk(node.left), walk(node.comparators[0]))
        raise ValueError(f"not allowed in a constraint: {kind} in {expression!r}")

    try:
        tree = ast.parse(expression, mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"not an expression: {expression!r} ({exc.msg})") from None
    return walk(tree)


__all__ = ["TOOL", "TERMINAL_KIND", "CONSTRAINTS_TOOL", "ROLES", "MEMBERS", "MEDIUM", "evaluate"]
