"""Unit strings of the project standard (``m3/s``, ``N.m/A``, ``m3/(s.Pa)``) as SI dimension vectors and factors.

Connections are checked by dimension and scale: ``N.m`` and ``J`` are compatible as they are, ``bar`` and ``Pa``
have the same dimension but differ in scale (a declared conversion is needed), ``m`` and ``s`` are incompatible.
``rad`` is kept as its own base dimension (as in FMI's BaseUnit) so that ``rad/s`` and ``1/s`` are not mixed up.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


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


def _d(factor: float = 1.0, offset: float = 0.0, **exps: int) -> Dimension:
    return Dimension(tuple(exps.get(b, 0) for b in BASE), factor, offset)


_SYMBOLS: dict[str, Dimension] = {
    "1": _d(), "kg": _d(kg=1), "g": _d(1e-3, kg=1), "m": _d(m=1), "s": _d(s=1), "A": _d(A=1), "K": _d(K=1),
    "mol": _d(mol=1), "cd": _d(cd=1), "rad": _d(rad=1), "deg": _d(math.pi / 180, rad=1),
    "rev": _d(2 * math.pi, rad=1), "rpm": _d(2 * math.pi / 60, rad=1, s=-1), "min": _d(60.0, s=1),
    "h": _d(3600.0, s=1), "Hz": _d(s=-1), "N": _d(kg=1, m=1, s=-2), "Pa": _d(kg=1, m=-1, s=-2),
    "bar": _d(1e5, kg=1, m=-1, s=-2), "J": _d(kg=1, m=2, s=-2), "W": _d(kg=1, m=2, s=-3),
    "V": _d(kg=1, m=2, s=-3, A=-1), "C": _d(s=1, A=1), "Ohm": _d(kg=1, m=2, s=-3, A=-2),
    "H": _d(kg=1, m=2, s=-2, A=-2), "T": _d(kg=1, s=-2, A=-1), "L": _d(1e-3, m=3), "l": _d(1e-3, m=3),
    "degC": _d(1.0, 273.15, K=1),
}
_PREFIXES = {"n": 1e-9, "u": 1e-6, "m": 1e-3, "c": 1e-2, "k": 1e3, "M": 1e6, "G": 1e9}
_FACTOR_RE = re.compile(r"^([A-Za-z]+|1)(-?\d+)?$")


class UnitSyntaxError(ValueError):
    """The unit string does not follow the grammar (symbols joined by '.', one '/', integer exponents)."""


def _symbol(sym: str) -> Dimension:
    if sym in _SYMBOLS:
        return _SYMBOLS[sym]
    if len(sym) > 1 and sym[0] in _PREFIXES and sym[1:] in _SYMBOLS and sym[1:] not in ("1", "degC"):
        base = _SYMBOLS[sym[1:]]
        return Dimension(base.exponents, base.factor * _PREFIXES[sym[0]], 0.0)
    raise UnitSyntaxError(f"unknown unit symbol '{sym}'")


def _product(text: str) -> tuple[list[int], float]:
    exps = [0] * len(BASE)
    factor = 1.0
    for part in text.split("."):
        m = _FACTOR_RE.match(part)
        if not m:
            raise UnitSyntaxError(f"cannot read '{part}'")
        dim = _symbol(m.group(1))
        if dim.offset and (m.group(2) or text != part):
            raise UnitSyntaxError(f"'{m.group(1)}' has an offset and cannot be combined")
        p = int(m.group(2) or 1)
        for k, e in enumerate(dim.exponents):
            exps[k] += p * e
        factor *= dim.factor ** p
    return exps, factor


def parse_unit(text: str) -> Dimension:
    """Parse a unit string of the project grammar into a Dimension; raises UnitSyntaxError."""
    text = text.strip()
    if text in _SYMBOLS and _SYMBOLS[text].offset:
        return _SYMBOLS[text]
    num, _, den = text.partition("/")
    if "/" in den:
        raise UnitSyntaxError(f"more than one '/' in '{text}'")
    if den.startswith("(") and den.endswith(")"):
        den = den[1:-1]
    if "(" in num or "(" in den or ")" in den:
        raise UnitSyntaxError(f"parentheses are only allowed around the whole denominator in '{text}'")
    exps, factor = _product(num)
    if den:
        dexps, dfactor = _product(den)
        exps = [a - b for a, b in zip(exps, dexps)]
        factor /= dfactor
    return Dimension(tuple(exps), factor, 0.0)


def conversion(src: Dimension, dst: Dimension) -> tuple[float, float]:
    """(factor, offset) with value_dst = factor * value_src + offset for two units of the same dimension."""
    factor = src.factor / dst.factor
    offset = (src.offset - dst.offset) / dst.factor
    return factor, offset
