"""Quantities with units in spec files: ``"0.01 kg m^2"``, ``"3000 rpm"``, ``"12.5 us"``, converted to SI at the edge.

A quantity is a string: a decimal number, optionally a space, and a unit written as in
:mod:`workbench.units` (SI symbols joined by spaces, one ``/``, ``^n`` powers, parentheses),
extended by

* decimal prefixes on the SI symbols: ``G M k c m u µ n p`` (``mm``, ``kN``, ``mH``, ``uH``,
  ``mOhm``, ``kHz``, ``ms``, ``us``, ``g`` and ``mg`` for grams, ``mrad``);
* units that are not SI: ``rpm`` (2π/60 rad/s), ``deg`` or ``°`` (π/180 rad), ``rev`` (2π rad),
  ``min`` (60 s), ``h`` (3600 s), ``bar`` (1e5 Pa), ``%`` (0.01).

Decimal prefixes are applied exactly (``"30 uH"`` is the double nearest to 30e-6, as the literal
``30e-6`` is), other factors by one multiplication with the constants of :mod:`workbench.units`
(``"2300 rpm/s"`` is ``rpm_to_rad_s(2300.0)``), so a spec reproduces the numbers of a Python
script bit for bit. Dimensions are compared as in :func:`workbench.units.dimension`: ``N m`` and
``J`` agree, ``rad/s`` and ``Hz`` do not (the radian is a dimension of its own).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from functools import cache

from workbench.errors import InputError
from workbench.units import BASE, DEG_TO_RAD, RPM_TO_RAD_S, Factor, dimension, parse_factors

SI_SYMBOLS = ("kg", "m", "s", "A", "K", "rad", "Hz", "N", "J", "W", "Pa", "C", "V", "Ohm", "F", "H", "Wb", "T")
"""Symbols :func:`workbench.units.dimension` knows (factor 1)."""

PREFIXES = {"G": 9, "M": 6, "k": 3, "c": -2, "m": -3, "u": -6, "µ": -6, "n": -9, "p": -12}
"""Decimal prefixes (powers of ten) allowed on :data:`PREFIXED` symbols."""

PREFIXED = ("m", "s", "g", "A", "N", "J", "W", "Pa", "V", "Ohm", "F", "H", "Wb", "T", "Hz", "rad", "C")
"""SI symbols (and the gram) a decimal prefix may stand before."""

OTHER_UNITS: dict[str, tuple[int, float, str]] = {
    "g": (-3, 1.0, "kg"),
    "rpm": (0, RPM_TO_RAD_S, "rad/s"),
    "deg": (0, DEG_TO_RAD, "rad"),
    "°": (0, DEG_TO_RAD, "rad"),
    "rev": (0, 2.0 * math.pi, "rad"),
    "min": (0, 60.0, "s"),
    "h": (0, 3600.0, "s"),
    "bar": (5, 1.0, "Pa"),
    "%": (-2, 1.0, "1"),
}
"""Units beyond SI: symbol → (power of ten, other factor, SI unit)."""

QUANTITY_NAMES = {
    "kg m^2": "moment of inertia",
    "N m/rad": "torsional stiffness",
    "N m s/rad": "torsional damping",
    "N/m": "stiffness",
    "N s/m": "damping",
    "N m": "torque",
    "N": "force",
    "rad/s": "speed",
    "rad/s^2": "angular acceleration",
    "rad": "angle",
    "s": "time",
    "Hz": "frequency",
    "m": "length",
    "kg": "mass",
    "V": "voltage",
    "A": "current",
    "Ohm": "resistance",
    "H": "inductance",
    "Wb": "flux linkage",
    "W": "power",
    "F": "capacitance",
    "1/s": "rate",
    "1": "dimensionless number",
}
"""Names of common dimensions, for messages (\"expected a torque in N m\")."""

_TOKEN = re.compile(r"\s*(\(|\)|/|\^-?\d+|[A-Za-zµ°%]+|1|-|²|³)")
_NUMBER = re.compile(r"\s*([-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)\s*")
_DIMLESS = (0,) * len(BASE)


@dataclass(frozen=True)
class Unit:
    """A unit as a factor on SI: ``10**exp10 · num / den``, and its dimension (exponents of :data:`BASE`)."""

    text: str
    exp10: int
    num: float
    den: float
    dim: tuple[int, ...]

    @property
    def factor(self) -> float:
        return 10.0**self.exp10 * self.num / self.den


def _symbol(tok: str, unit: str) -> Factor:
    if tok in SI_SYMBOLS:
        return 0, 1.0, 1.0, dimension(tok)
    if tok in OTHER_UNITS:
        e, f, si = OTHER_UNITS[tok]
        return e, f, 1.0, dimension(si)
    if len(tok) > 1 and tok[0] in PREFIXES and tok[1:] in PREFIXED:
        e, num, den, dim = _symbol(tok[1:], unit)
        return e + PREFIXES[tok[0]], num, den, dim
    hint = "; write a product with spaces, e.g. 'N m'" if tok in ("Nm", "kNm", "Nmm") else ""
    known = ", ".join((*SI_SYMBOLS, *OTHER_UNITS))
    raise InputError(
        "unit",
        f"unknown unit symbol '{tok}' in '{unit}'{hint}; known symbols are {known}, with prefixes {''.join(PREFIXES)}",
    )


@cache
def parse_unit(unit: str) -> Unit:
    """The :class:`Unit` of a unit string (``"kN m/rad"``, ``"rpm"``, ``"1"``), read by :func:`workbench.units.parse_factors`.

    Raises
    ------
    InputError
        ``unit`` for a symbol that is not known or a malformed string.
    """
    text = unit.strip()
    if not text:
        raise InputError("unit", "empty unit")
    return Unit(text, *parse_factors(text, _symbol, _TOKEN))


def dimension_text(dim: tuple[int, ...]) -> str:
    """A unit string in base symbols for a dimension (``kg m^2 s^-2``), for messages."""
    parts = [f"{s}^{p}" if p != 1 else s for s, p in zip(BASE, dim) if p]
    return " ".join(parts) or "1"


def describe(unit: str) -> str:
    """``"a torque in N m"`` for a declared unit (the quantity's name where it is a common one)."""
    try:
        dim = parse_unit(unit).dim
    except InputError:
        return f"a value in {unit}"
    for u, name in QUANTITY_NAMES.items():
        if dimension(u) == dim:
            article = "an" if name[0] in "aeiou" else "a"
            return f"{article} {name} in {unit}"
    return f"a value in {unit}"


def name_of(dim: tuple[int, ...]) -> str | None:
    """The name of a common dimension (``"mass"``), or None."""
    for u, name in QUANTITY_NAMES.items():
        if dimension(u) == dim:
            return name
    return None


@dataclass(frozen=True)
class Quantity:
    """A number with its unit, as written in a spec (``number`` exactly as written)."""

    number: str
    unit: Unit | None

    def si(self) -> float:
        """The value in SI (the unit's factor applied; decimal prefixes exactly)."""
        return self.to(None)

    def to(self, target: Unit | None) -> float:
        """The value in ``target`` (a unit of the same dimension; None: SI)."""
        e, ratio = 0, 1.0
        if self.unit is not None:
            e, ratio = self.unit.exp10, self.unit.num / self.unit.den
        if target is not None:
            e -= target.exp10
            t = target.num / target.den
            ratio = 1.0 if ratio == t else ratio / t
        x = float(Decimal(self.number).scaleb(e))
        return x if ratio == 1.0 else x * ratio


def parse_quantity(text: str) -> Quantity | None:
    """The :class:`Quantity` a string writes, None if it does not start with a number (then it is a plain string).

    Raises
    ------
    InputError
        ``unit`` for a number followed by a unit that cannot be read.
    """
    m = _NUMBER.match(text)
    if not m:
        return None
    try:
        Decimal(m.group(1))
    except InvalidOperation:  # pragma: no cover - the pattern admits only decimal numbers
        return None
    rest = text[m.end() :].strip()
    return Quantity(m.group(1), parse_unit(rest) if rest else None)


def dimensionless() -> tuple[int, ...]:
    return _DIMLESS
