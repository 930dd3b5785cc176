"""Units: conversions at the edges of the workbench, and the dimension check of connections.

Inside the code everything is SI (rad, rad/s, N m, A, V, Wb, s). rpm and degrees
appear only in user inputs, plots and reports, and are converted here and
nowhere else.

Unit strings are SI symbols joined by spaces (products), ``/`` (one division,
the rest of the string is the denominator unless parenthesised), ``^n``
(powers) and parentheses: ``"N m"``, ``"rad/s^2"``, ``"V/(A s)"``,
``"kg m^2"``, ``"N m s/rad"``; ``"1"`` is dimensionless. :func:`dimension`
reduces a unit to exponents of kg, m, s, A, K and rad, so that ``"N m"`` and
``"J"`` or ``"Hz"`` and ``"1/s"`` are the same dimension. The radian is kept as
a dimension of its own: a signal in rad/s wired to an input in Hz (the 2π
mistake) is an error, not a silent pass.
"""

from __future__ import annotations

import math
import re
from functools import cache

from workbench.errors import InputError

RPM_TO_RAD_S = 2.0 * math.pi / 60.0
"""Multiply a speed in rpm by this to get rad/s."""

RAD_S_TO_RPM = 60.0 / (2.0 * math.pi)
"""Multiply a speed in rad/s by this to get rpm."""

DEG_TO_RAD = math.pi / 180.0
RAD_TO_DEG = 180.0 / math.pi


def rpm_to_rad_s(n_rpm):
    """Speed in rpm → rad/s (works on floats, numpy arrays and CasADi symbols)."""
    return n_rpm * RPM_TO_RAD_S


def rad_s_to_rpm(w_rad_s):
    """Speed in rad/s → rpm."""
    return w_rad_s * RAD_S_TO_RPM


def deg_to_rad(a_deg):
    """Angle in degrees → rad."""
    return a_deg * DEG_TO_RAD


def rad_to_deg(a_rad):
    """Angle in rad → degrees."""
    return a_rad * RAD_TO_DEG


# ----------------------------------------------------------------- dimensions
BASE = ("kg", "m", "s", "A", "K", "rad")
"""The base dimensions a unit is reduced to (SI, with the radian kept apart)."""

DIMENSIONLESS = ("1", "-")
"""Spellings of a dimensionless unit: alone, or ``1`` as the numerator of ``1/...``."""

_SYMBOLS: dict[str, tuple[int, ...]] = {
    "kg": (1, 0, 0, 0, 0, 0),
    "m": (0, 1, 0, 0, 0, 0),
    "s": (0, 0, 1, 0, 0, 0),
    "A": (0, 0, 0, 1, 0, 0),
    "K": (0, 0, 0, 0, 1, 0),
    "rad": (0, 0, 0, 0, 0, 1),
    "Hz": (0, 0, -1, 0, 0, 0),
    "N": (1, 1, -2, 0, 0, 0),
    "J": (1, 2, -2, 0, 0, 0),
    "W": (1, 2, -3, 0, 0, 0),
    "Pa": (1, -1, -2, 0, 0, 0),
    "C": (0, 0, 1, 1, 0, 0),
    "V": (1, 2, -3, -1, 0, 0),
    "Ohm": (1, 2, -3, -2, 0, 0),
    "F": (-1, -2, 4, 2, 0, 0),
    "H": (1, 2, -2, -2, 0, 0),
    "Wb": (1, 2, -2, -1, 0, 0),
    "T": (1, 0, -2, -1, 0, 0),
}
_TOKEN = re.compile(r"\s*(\(|\)|/|\^-?\d+|[A-Za-z]+|1|-|²|³)")


Factor = tuple[int, float, float, tuple[int, ...]]
"""A unit as ``(exp10, num, den, dim)``: the factor ``10**exp10 · num / den`` on SI, and its dimension."""


def _si_symbol(tok: str, unit: str) -> Factor:
    if tok in _SYMBOLS:
        return 0, 1.0, 1.0, _SYMBOLS[tok]
    raise InputError("unit", f"unknown unit symbol '{tok}' in '{unit}'; known symbols are: {', '.join(_SYMBOLS)}")


def parse_factors(unit: str, symbol=_si_symbol, pattern: re.Pattern = _TOKEN) -> Factor:
    """Read a unit string with the grammar of this module; ``symbol(tok, unit)`` gives each symbol's :data:`Factor`.

    The grammar is shared: :func:`dimension` reads SI symbols only, the spec files'
    quantities (:mod:`workbench.spec.quantities`) add prefixes and non-SI units through
    their own ``symbol`` and token ``pattern``.

    Raises
    ------
    InputError
        ``unit`` for a malformed string (and whatever ``symbol`` raises for an unknown one).
    """
    text = unit.strip()
    tokens, pos = [], 0
    while pos < len(text):
        m = pattern.match(text, pos)
        if not m:
            raise InputError(
                "unit", f"cannot read unit '{unit}' at '{text[pos:]}'; write SI symbols with spaces, / and ^n"
            )
        tokens.append(m.group(1))
        pos = m.end()
        while pos < len(text) and text[pos] == " ":
            pos += 1
    value, rest = _product(tokens, 0, unit, symbol)
    if rest != len(tokens):
        raise InputError("unit", f"cannot read unit '{unit}': unexpected '{tokens[rest]}'")
    return value


@cache
def dimension(unit: str) -> tuple[int, ...]:
    """Exponents of (kg, m, s, A, K, rad) of a unit string.

    Raises
    ------
    InputError
        ``unit`` for a symbol the workbench does not know or a malformed
        string, naming the known symbols.
    """
    if not isinstance(unit, str) or not unit.strip():
        raise InputError("unit", f"expected a unit string such as 'N m' or '1', got {unit!r}")
    return parse_factors(unit)[3]


def _product(tokens, i, unit, symbol) -> tuple[Factor, int]:
    """A product of factors, optionally followed by ``/`` and a denominator product."""
    e, num, den, dim = 0, 1.0, 1.0, [0] * len(BASE)
    sign, start = 1, i
    while i < len(tokens) and tokens[i] != ")":
        tok = tokens[i]
        if tok in DIMENSIONLESS and i == start and (i + 1 == len(tokens) or tokens[i + 1] in ("/", ")")):
            i += 1  # "1", "1/s", "(1)": a dimensionless numerator standing alone
            continue
        if tok == "/":
            if sign < 0:
                raise InputError("unit", f"unit '{unit}' has two '/'; parenthesise the denominator, e.g. 'V/(A s)'")
            sign, i = -1, i + 1
            continue
        if tok == "(":
            inner, i = _product(tokens, i + 1, unit, symbol)
            if i >= len(tokens) or tokens[i] != ")":
                raise InputError("unit", f"unit '{unit}' has an unclosed '('")
            i += 1
        elif tok in DIMENSIONLESS:
            raise InputError(
                "unit",
                f"cannot read unit '{unit}': '{tok}' means dimensionless only alone or as '1/...'; "
                "write negative powers as ^-n, e.g. 's^-1'",
            )
        elif tok.startswith("^") or tok in ("²", "³"):
            raise InputError("unit", f"cannot read unit '{unit}': unexpected '{tok}'")
        else:
            inner, i = symbol(tok, unit), i + 1
        power = 1
        if i < len(tokens) and (tokens[i].startswith("^") or tokens[i] in ("²", "³")):
            power = {"²": 2, "³": 3}.get(tokens[i]) or int(tokens[i][1:])
            i += 1
        pe, pn, pd, pdim = inner
        p = sign * power
        e += pe * p
        if p > 0:
            num, den = num * pn**p, den * pd**p
        else:
            num, den = num * pd ** (-p), den * pn ** (-p)
        dim = [a + p * b for a, b in zip(dim, pdim)]
    return (e, num, den, tuple(dim)), i


def same_dimension(a: str, b: str) -> bool:
    """Whether two unit strings have the same dimension (``"N m"`` and ``"J"`` do)."""
    return dimension(a) == dimension(b)
