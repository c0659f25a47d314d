"""Declarative parameters: name, value, unit, description, provenance and allowed range in one place.

Every subsystem declares its parameters once as a :class:`ParameterSet`. The set resolves user overrides
by name, validates every value against its declared range and raises :class:`ParameterError` naming the
parameter, the value and the allowed range. FMU wrappers and documentation read the same declaration.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Iterable, Mapping

from ehsm_format import evaluate  # the constraint language, shared with the master

PROVENANCES = ("paper", "catalogue", "derived", "chosen")


class ParameterError(ValueError):
    """A parameter value is unknown, not a finite number, or outside its allowed range."""


@dataclass(frozen=True)
class Param:
    """One physical parameter.

    ``lo``/``hi`` bound the allowed range; ``lo_open``/``hi_open`` make a bound strict (for example a volume
    must be > 0, a pressure may be >= 0). ``tunable`` marks parameters that may change during a run.
    """

    name: str
    value: float
    unit: str
    description: str
    provenance: str
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    tunable: bool = False
    note: str = ""

    def __post_init__(self) -> None:
        if self.provenance not in PROVENANCES:
            raise ValueError(f"parameter {self.name}: provenance {self.provenance!r} not in {PROVENANCES}")
        problem = self.check(self.value)
        if problem:
            raise ValueError(f"default of {problem}")

    @property
    def range_text(self) -> str:
        left = "(" if self.lo_open else "["
        right = ")" if self.hi_open else "]"
        return f"{left}{self.lo:g}, {self.hi:g}{right} {self.unit}".rstrip()

    def check(self, value: object) -> str | None:
        """Return a message if ``value`` is not allowed, else None."""
        try:
            v = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            return f"{self.name} = {value!r}: not a number (allowed {self.range_text})"
        if not math.isfinite(v):
            return f"{self.name} = {v!r}: not finite (allowed {self.range_text})"
        below = v <= self.lo if self.lo_open else v < self.lo
        above = v >= self.hi if self.hi_open else v > self.hi
        if below or above:
            return f"{self.name} = {v:g}: outside the allowed range {self.range_text}"
        return None


@dataclass(frozen=True)
class Constraint:
    """A relation between parameters that every valid set satisfies, declared as data so that the FMUs can publish
    it in their model description and a master can check a parameter set before anything runs. ``expression`` is
    a comparison in the language of :func:`evaluate`; ``reason`` says why it must hold."""

    expression: str
    reason: str

    def names(self) -> list[str]:
        import ast

        return sorted({n.id for n in ast.walk(ast.parse(self.expression, mode="eval"))
                       if isinstance(n, ast.Name) and n.id != "pi"})

    def problem(self, values: Mapping[str, float]) -> str | None:
        """A message naming the values involved when the constraint does not hold, else None."""
        if evaluate(self.expression, values):
            return None
        given = ", ".join(f"{n} = {values[n]:g}" for n in self.names())
        return f"{self.expression} does not hold ({given}): {self.reason}"


def positive(name: str, value: float, unit: str, description: str, provenance: str, **kw) -> Param:
    """A parameter that must be strictly positive (volumes, moduli, areas, masses)."""
    return Param(name, value, unit, description, provenance, lo=0.0, lo_open=True, **kw)


def nonnegative(name: str, value: float, unit: str, description: str, provenance: str, **kw) -> Param:
    """A parameter that must be >= 0 (damping, leakage conductance, pressure setting)."""
    return Param(name, value, unit, description, provenance, lo=0.0, **kw)


class ParameterSet:
    """The ordered parameters of one subsystem."""

    def __init__(self, subsystem: str, params: Iterable[Param]):
        self.subsystem = subsystem
        self.params: tuple[Param, ...] = tuple(params)
        names = [p.name for p in self.params]
        duplicated = sorted({n for n in names if names.count(n) > 1})
        if duplicated:
            raise ValueError(f"{subsystem}: duplicated parameter names {duplicated}")
        self._by_name = {p.name: p for p in self.params}

    def __iter__(self):
        return iter(self.params)

    def __len__(self) -> int:
        return len(self.params)

    def __getitem__(self, name: str) -> Param:
        return self._by_name[name]

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    def defaults(self) -> dict[str, float]:
        return {p.name: p.value for p in self.params}

    def resolve(self, overrides: Mapping[str, object] | None = None) -> Mapping[str, float]:
        """Defaults updated by ``overrides``; every problem reported at once in one ParameterError."""
        overrides = dict(overrides or {})
        problems = []
        unknown = sorted(set(overrides) - set(self._by_name))
        for name in unknown:
            problems.append(f"{name}: unknown parameter of {self.subsystem} (known: {', '.join(self.names())})")
        values = self.defaults()
        for name, value in overrides.items():
            if name in unknown:
                continue
            problem = self._by_name[name].check(value)
            if problem:
                problems.append(problem)
            else:
                values[name] = float(value)  # type: ignore[arg-type]
        if problems:
            raise ParameterError(f"{self.subsystem}: " + "; ".join(problems))
        return MappingProxyType(values)

    def table(self) -> list[tuple[str, str, str, str, str, str]]:
        """Rows (name, value, unit, range, provenance, description) for documentation."""
        return [
            (p.name, f"{p.value:.6g}", p.unit, p.range_text, p.provenance,
             p.description + (f" ({p.note})" if p.note else ""))
            for p in self.params
        ]
