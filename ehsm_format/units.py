"""The project's unit grammar: unit strings as exponents of the FMI base units and a factor (and an offset).

Syntax (the project's standard): symbols joined with ``.``, at most one ``/``, an integer exponent written right
after a symbol (``m3``, ``s-1``), parentheses allowed around the part after ``/``; ``1`` is dimensionless.
Everything after the ``/`` is the denominator: ``W/m2.K`` reads W/(m2.K). A symbol is an exact unit name
(``Pa``, ``min``, ``mol``, ``cd``) or a decimal prefix followed by one (``mA``, ``mm``, ``kPa``, ``us``); exact names
win, so ``min`` is the minute and ``cd`` the candela. ``degC`` (offset 273.15 K) stands only on its own.

:func:`parse_unit` returns a :class:`Unit`: the exponents of the FMI base units kg m s A K mol cd rad and the factor
to them (value in base units = factor * value in the unit + offset). The radian is kept as a base unit, as FMI
allows, so that rad/s and 1/s stay distinguishable.

Shared vocabulary, so here and not in either side: the FMUs write their units with it (``ehsm_fmi.units``, the
``UnitDefinitions``) and the master reads the unit strings of any FMU and scenario with it (``ehsm.units``).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache

BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

# name -> (factor, exponents over BASE)
_UNITS: dict[str, tuple[float, tuple[int, ...]]] = {
    "kg": (1.0, (1, 0, 0, 0, 0, 0, 0, 0)),
    "g": (1e-3, (1, 0, 0, 0, 0, 0, 0, 0)),
    "m": (1.0, (0, 1, 0, 0, 0, 0, 0, 0)),
    "s": (1.0, (0, 0, 1, 0, 0, 0, 0, 0)),
    "A": (1.0, (0, 0, 0, 1, 0, 0, 0, 0)),
    "K": (1.0, (0, 0, 0, 0, 1, 0, 0, 0)),
    "mol": (1.0, (0, 0, 0, 0, 0, 1, 0, 0)),
    "cd": (1.0, (0, 0, 0, 0, 0, 0, 1, 0)),
    "rad": (1.0, (0, 0, 0, 0, 0, 0, 0, 1)),
    "deg": (math.pi / 180.0, (0, 0, 0, 0, 0, 0, 0, 1)),
    "rev": (2.0 * math.pi, (0, 0, 0, 0, 0, 0, 0, 1)),
    "N": (1.0, (1, 1, -2, 0, 0, 0, 0, 0)),
    "Pa": (1.0, (1, -1, -2, 0, 0, 0, 0, 0)),
    "bar": (1e5, (1, -1, -2, 0, 0, 0, 0, 0)),
    "J": (1.0, (1, 2, -2, 0, 0, 0, 0, 0)),
    "W": (1.0, (1, 2, -3, 0, 0, 0, 0, 0)),
    "V": (1.0, (1, 2, -3, -1, 0, 0, 0, 0)),
    "Ohm": (1.0, (1, 2, -3, -2, 0, 0, 0, 0)),
    "H": (1.0, (1, 2, -2, -2, 0, 0, 0, 0)),
    "C": (1.0, (0, 0, 1, 1, 0, 0, 0, 0)),
    "Hz": (1.0, (0, 0, -1, 0, 0, 0, 0, 0)),
    "L": (1e-3, (0, 3, 0, 0, 0, 0, 0, 0)),
    "l": (1e-3, (0, 3, 0, 0, 0, 0, 0, 0)),
    "min": (60.0, (0, 0, 1, 0, 0, 0, 0, 0)),
    "h": (3600.0, (0, 0, 1, 0, 0, 0, 0, 0)),
    "rpm": (2.0 * math.pi / 60.0, (0, 0, -1, 0, 0, 0, 0, 1)),
}
_OFFSET_UNITS = {"degC": (1.0, (0, 0, 0, 0, 1, 0, 0, 0), 273.15)}
"""Units with an offset (name -> factor, exponents, offset): not prefixed, powered or combined."""
_PREFIXES = {"p": 1e-12, "n": 1e-9, "u": 1e-6, "\u00b5": 1e-6, "m": 1e-3, "c": 1e-2, "d": 1e-1,
             "k": 1e3, "M": 1e6, "G": 1e9}
_FACTOR = re.compile(r"^([A-Za-z\u00b5]+)(-?\d+)?$")


class UnitError(ValueError):
    """A unit string that does not follow the project's syntax or names an unknown symbol."""


@dataclass(frozen=True)
class Unit:
    """A unit as FMI base-unit exponents and factor."""

    name: str
    factor: float
    exponents: tuple[int, ...]
    offset: float = 0.0

    def base_unit_attributes(self) -> dict[str, str]:
        attrib = {b: str(e) for b, e in zip(BASE, self.exponents) if e}
        if self.factor != 1.0:
            attrib["factor"] = repr(self.factor)
        if self.offset != 0.0:
            attrib["offset"] = repr(self.offset)
        return attrib

    def same_dimension(self, other: "Unit") -> bool:
        return self.exponents == other.exponents


def _symbol(sym: str, text: str) -> tuple[float, tuple[int, ...]]:
    if sym in _UNITS:
        return _UNITS[sym]
    if len(sym) > 1 and sym[0] in _PREFIXES and sym[1:] in _UNITS and sym[1:] not in ("kg",):
        factor, exps = _UNITS[sym[1:]]
        return _PREFIXES[sym[0]] * factor, exps
    if sym in _OFFSET_UNITS:
        raise UnitError(f"unit {text!r}: {sym!r} has an offset and cannot be prefixed, powered or combined")
    raise UnitError(f"unit {text!r}: unknown symbol {sym!r}")


def _product(part: str, text: str) -> tuple[float, list[int]]:
    factor, exps = 1.0, [0] * len(BASE)
    if part == "1":
        return factor, exps
    for item in part.split("."):
        m = _FACTOR.match(item)
        if not m:
            raise UnitError(f"unit {text!r}: cannot read {item!r} (expected a symbol with an optional "
                            f"integer exponent, such as m3 or s-1)")
        power = int(m.group(2)) if m.group(2) else 1
        if power == 0:
            raise UnitError(f"unit {text!r}: exponent 0 in {item!r}")
        f, e = _symbol(m.group(1), text)
        factor *= f ** power
        exps = [a + power * b for a, b in zip(exps, e)]
    return factor, exps


@lru_cache(maxsize=None)
def parse_unit(text: str) -> Unit:
    """Parse a unit string of the project's syntax (see the module docstring)."""
    if not isinstance(text, str) or not text or text != text.strip() or " " in text:
        raise UnitError(f"unit {text!r}: empty or contains blanks")
    if text in _OFFSET_UNITS:
        factor, exps, offset = _OFFSET_UNITS[text]
        return Unit(text, factor, exps, offset)
    if text.count("/") > 1:
        raise UnitError(f"unit {text!r}: more than one '/'")
    num, _, den = text.partition("/")
    if "(" in num or ")" in num:
        raise UnitError(f"unit {text!r}: parentheses are only allowed after '/'")
    if den.startswith("(") and den.endswith(")"):
        den = den[1:-1]
    if "(" in den or ")" in den:
        raise UnitError(f"unit {text!r}: unbalanced parentheses")
    if not num or (_ and not den):
        raise UnitError(f"unit {text!r}: empty numerator or denominator")
    f_num, e_num = _product(num, text)
    f_den, e_den = _product(den, text) if den else (1.0, [0] * len(BASE))
    return Unit(text, f_num / f_den, tuple(a - b for a, b in zip(e_num, e_den)))
