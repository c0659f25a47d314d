"""Unit strings of FMUs and scenarios as SI dimension vectors and factors, for the master's connection checks.

Connections are checked by dimension and scale: ``N.m`` and ``J`` are compatible as they are, ``bar`` and ``Pa``
have the same dimension but differ in scale (a declared conversion is needed), ``m`` and ``s`` are incompatible.
``rad`` is kept as its own base dimension (as in FMI's BaseUnit) so that ``rad/s`` and ``1/s`` are not mixed up.
The grammar is the project's one, :func:`ehsm_format.units.parse_unit` (blanks around the string are ignored here);
a unit an FMU defines in its UnitDefinitions is taken from there instead (ehsm.scenario.system).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ehsm_format import units as _grammar

BASE = _grammar.BASE
UnitSyntaxError = _grammar.UnitError
"""The unit string does not follow the grammar or names an unknown symbol."""


@dataclass(frozen=True)
class Dimension:
    """A unit as exponents of the FMI base units, a factor and an offset: value_SI = factor * value + offset."""

    exponents: tuple[int, ...]
    factor: float = 1.0
    offset: float = 0.0

    def same_dimension(self, other: "Dimension") -> bool:
        return self.exponents == other.exponents

    def same_scale(self, other: "Dimension") -> bool:
        return math.isclose(self.factor, other.factor, rel_tol=1e-12) and math.isclose(
            self.offset, other.offset, rel_tol=1e-12, abs_tol=1e-12)


def parse_unit(text: str) -> Dimension:
    """Parse a unit string of the project grammar into a Dimension; raises UnitSyntaxError."""
    u = _grammar.parse_unit(text.strip())
    return Dimension(u.exponents, u.factor, u.offset)


def conversion(src: Dimension, dst: Dimension) -> tuple[float, float]:
    """(factor, offset) with value_dst = factor * value_src + offset for two units of the same dimension."""
    factor = src.factor / dst.factor
    offset = (src.offset - dst.offset) / dst.factor
    return factor, offset
