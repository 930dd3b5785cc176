"""Scenario files: external inputs over time from a CSV file (``workbench run ... --scenario FILE.csv``).

The format (``docs/scenarios.md``)::

    # KinelectricDrive duty cycle (synthetic)            free comment lines start with '#'
    # interpolation: linear                              optional directive: 'linear' (default) or 'hold'
    time [s], im.speed_ref [rpm], pmsm.torque_ref [N m] (hold)
    0, 0, 0
    10, 1200, -5
    10, 1200, 5                                          a time given twice: a step at t = 10 s

* The header is the first line that is not blank and not a comment. Its first column is the
  time (``time`` or ``t``, in a unit of time: ``s``, ``ms``, ``min``, ``h``); every other column
  names an input. Every column has its unit in brackets, written as in spec files
  (:mod:`workbench.spec.quantities`: ``rpm``, ``N m``, ``kN m``, ``rad/s``, ``deg``, ...); the
  values are converted to SI as they are read (``1000 rpm`` is ``rpm_to_rad_s(1000.0)`` exactly).
* Interpolation between rows: ``linear`` (default) or ``hold`` (the value of the last row at or
  before the time). The directive ``# interpolation: hold`` above the header sets it for every
  column; ``(linear)`` or ``(hold)`` after a column's unit sets it for that column.
* Times start at 0 and must not decrease. A time given on two consecutive rows is a step: the
  earlier row ends the segment before the step, the later one applies from that time on. A time
  given three times, or twice at t = 0, or a step in a ``hold`` column whose earlier value is
  not the value held before it, would leave a row that never applies, and is an error.
* A run longer than the scenario (``t_end`` after the last time) is an error, unless the
  scenario is read with ``hold_last=True`` (``--hold-last``): then every input keeps its last
  value after the last time.

Every error is an :class:`~workbench.errors.InputError` whose field is ``<file>:<line>`` and whose
message names the column and says what was expected, raised when the file is read (or checked
against the inputs a problem accepts, :meth:`Scenario.check_inputs`), before anything runs.

The functions of :meth:`Scenario.inputs` are vectorised and pointwise: each value depends only on
its own time, so evaluating them on pieces of a time grid gives the same numbers, bit for bit, as
on the whole grid.
"""

from __future__ import annotations

import csv
import hashlib
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from workbench.errors import InputError, reading
from workbench.spec.quantities import QUANTITY_NAMES, Quantity, Unit, describe, dimension_text, name_of, parse_unit
from workbench.units import dimension

INTERPOLATIONS = ("linear", "hold")
"""How values between rows are found: ``linear`` interpolation, or ``hold`` the last row's value."""

TIME_NAMES = ("time", "t")
"""Names the first (time) column may have."""

_HEADER_CELL = re.compile(r"\s*(?P<name>[^\[\]()]*?)\s*(?:\[(?P<unit>[^\[\]]*)\])?\s*(?:\((?P<mode>[^()]*)\))?\s*")
_DIRECTIVE = re.compile(r"\s*#\s*interpolation\s*:(?P<value>.*)", re.IGNORECASE)
_NUMBER = re.compile(r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?")


@dataclass(frozen=True)
class Column:
    """One input column of a scenario: ``name``, the ``unit`` it is written in, its SI unit and interpolation."""

    name: str
    index: int
    """1-based column number in the file (the time is column 1)."""
    unit: str
    """The unit as written in the header."""
    si_unit: str
    """The SI unit of the converted values (``rad/s`` for a column in rpm)."""
    interpolation: str
    values: np.ndarray = field(repr=False)
    """The column's values in SI, one per row."""

    @property
    def label(self) -> str:
        return f"column {self.index} '{self.name}'"


@dataclass(frozen=True)
class Scenario:
    """A scenario file, read and checked (:func:`read_scenario`). All times in s, all values in SI.

    Attributes
    ----------
    path : Path
    sha256 : str
        Hex digest of the file's bytes (goes into result metadata).
    times : ndarray
        The rows' times, s (start at 0, never decreasing).
    table : dict
        Input name → :class:`Column`.
    lines : tuple of int
        The file line of each row (for messages).
    header_line : int
    hold_last : bool
        Whether a run may go on after the last time (inputs then keep their last values).
    """

    path: Path
    sha256: str
    times: np.ndarray = field(repr=False)
    table: dict[str, Column]
    lines: tuple[int, ...] = field(repr=False)
    header_line: int
    hold_last: bool = False

    @property
    def columns(self) -> dict[str, str]:
        """Input name → SI unit of its values."""
        return {name: c.si_unit for name, c in self.table.items()}

    @property
    def t_end(self) -> float:
        """The last time, s (the scenario's length)."""
        return float(self.times[-1])

    def where(self, line: int | None = None) -> str:
        """``<file>:<line>`` (the header's line by default): the field of this scenario's errors."""
        return f"{self.path}:{self.header_line if line is None else line}"

    def check_inputs(self, accepts: Mapping[str, str], what: str = "the run") -> None:
        """Check the columns against the inputs a run accepts (name → declared unit).

        Raises
        ------
        InputError
            At the header line: a column that is not one of ``accepts`` (they are listed), or a column
            whose unit has another dimension than the input's declared unit.
        """
        if not accepts:
            raise InputError(self.where(), f"{what} takes no scenario inputs")
        for name, col in self.table.items():
            if name not in accepts:
                raise InputError(
                    self.where(),
                    f"{col.label}: '{name}' is not an input {what} accepts; valid inputs are: "
                    + ", ".join(f"{n} [{u}]" for n, u in sorted(accepts.items())),
                )
            target = accepts[name]
            if parse_unit(col.unit).dim != dimension(target):
                got = name_of(parse_unit(col.unit).dim)
                raise InputError(
                    self.where(),
                    f"{col.label}: expected {describe(target)}, got the unit '{col.unit}'"
                    + (f" (a {got})" if got else f" ({dimension_text(parse_unit(col.unit).dim)})"),
                )

    def check_t_end(self, t_end: float, field_name: str = "t_end") -> None:
        """A run to ``t_end`` (s) must end at or before the scenario's last time, unless :attr:`hold_last`.

        Raises
        ------
        InputError
            ``field_name`` for a run longer than the scenario.
        """
        if t_end > self.t_end and not self.hold_last:
            raise InputError(
                field_name,
                f"the run ends at {t_end:g} s, after the scenario {self.path} (last time {self.t_end:g} s on line "
                f"{self.lines[-1]}); shorten the run or ask to hold the last values (--hold-last, hold_last=True)",
            )

    def inputs(self) -> dict[str, Callable[[np.ndarray], np.ndarray]]:
        """Input name → ``f(t)``: the input's SI values at the times ``t`` (s, array), vectorised and pointwise.

        ``f`` raises an :class:`InputError` naming the file for a time before 0 or, unless
        :attr:`hold_last`, after the last time.
        """
        return {name: self._function(col) for name, col in self.table.items()}

    def _function(self, col: Column) -> Callable[[np.ndarray], np.ndarray]:
        times, values, hold, scenario = self.times, col.values, col.interpolation == "hold", self

        def f(t):
            t = np.asarray(t, dtype=float)
            if t.size and (np.min(t) < 0.0 or (np.max(t) > times[-1] and not scenario.hold_last)):
                raise InputError(
                    scenario.where(),
                    f"{col.label}: asked for a value at t = {float(np.max(t) if np.max(t) > 0 else np.min(t)):g} s, "
                    f"outside the scenario's 0 to {times[-1]:g} s (hold_last=True keeps the last values after it)",
                )
            k = np.searchsorted(times, t, side="right") - 1  # the last row at or before t (the later of a step)
            if hold or len(times) == 1:
                return values[k]
            last = k >= len(times) - 1
            k = np.minimum(k, len(times) - 2)
            t0, t1, v0, v1 = times[k], times[k + 1], values[k], values[k + 1]
            out = v0 + (v1 - v0) * ((t - t0) / np.where(last, 1.0, t1 - t0))
            return np.where(last, values[-1], out)

        f.__doc__ = f"{col.name} in {col.si_unit} from {self.path} ({col.interpolation})"
        return f

    def record(self) -> dict:
        """JSON metadata of the scenario for results and summaries (path, hash, inputs, length)."""
        return {
            "path": str(self.path),
            "sha256": self.sha256,
            "t_end_s": self.t_end,
            "rows": len(self.times),
            "hold_last": self.hold_last,
            "inputs": {
                n: {"unit": c.unit, "si_unit": c.si_unit, "interpolation": c.interpolation}
                for n, c in self.table.items()
            },
        }


def si_unit_of(unit: Unit) -> str:
    """A readable SI unit for a unit's dimension (``rad/s`` for rpm, ``N m`` for kN m)."""
    for u in QUANTITY_NAMES:
        if dimension(u) == unit.dim:
            return u
    return dimension_text(unit.dim)


def read_scenario(path, *, hold_last: bool = False, accepts: Mapping[str, str] | None = None) -> Scenario:
    """Read and check a scenario CSV file (module docstring); ``accepts`` (name → unit) checks the columns too.

    Raises
    ------
    InputError
        ``<file>:<line>`` for every problem in the file (module docstring), the column named.
    """
    path = Path(path)
    with reading(path, "scenario CSV file"):
        raw = path.read_bytes()
        text = raw.decode("utf-8-sig")
        rows = list(csv.reader(text.splitlines()))
    scenario = _parse(path, hashlib.sha256(raw).hexdigest(), rows, hold_last)
    if accepts is not None:
        scenario.check_inputs(accepts)
    return scenario


def _blank(row: list[str]) -> bool:
    return not any(c.strip() for c in row)


def _comment(row: list[str]) -> bool:
    return bool(row) and row[0].lstrip().startswith("#")


def _parse(path: Path, digest: str, rows: list[list[str]], hold_last: bool) -> Scenario:
    where = f"{path}"
    default, header, header_line = "linear", None, 0
    directive_line = 0
    for n, row in enumerate(rows, start=1):
        if _blank(row):
            continue
        if _comment(row):
            m = _DIRECTIVE.fullmatch(",".join(row))
            if m:
                value = m.group("value").strip()
                if directive_line:
                    raise InputError(
                        f"{where}:{n}", f"interpolation is set twice (first on line {directive_line}); set it once"
                    )
                if value not in INTERPOLATIONS:
                    raise InputError(
                        f"{where}:{n}",
                        f"unknown interpolation {value!r}; expected one of: {', '.join(INTERPOLATIONS)}",
                    )
                default, directive_line = value, n
            continue
        header, header_line = row, n
        break
    if header is None:
        raise InputError(
            where, "holds no header and no rows; expected a header such as 'time [s], <input> [<unit>], ...'"
        )
    head = f"{where}:{header_line}"
    names: list[str] = []
    units: list[Unit] = []
    modes: list[str] = []
    for k, cell in enumerate(header, start=1):
        m = _HEADER_CELL.fullmatch(cell)
        label = f"column {k}"
        if not m or not m.group("name"):
            raise InputError(head, f"{label}: cannot read the header cell {cell.strip()!r}; write 'name [unit]'")
        name = m.group("name")
        label = f"column {k} '{name}'"
        if m.group("unit") is None:
            raise InputError(
                head,
                f"{label}: no unit; write it in brackets: '{name} [{'s' if k == 1 else '<unit>'}]', e.g. [rpm], [N m]",
            )
        try:
            unit = parse_unit(m.group("unit"))
        except InputError as err:
            raise InputError(head, f"{label}: {err.message}") from None
        mode = (m.group("mode") or "").strip()
        if mode and mode not in INTERPOLATIONS:
            raise InputError(
                head, f"{label}: unknown interpolation {mode!r}; expected one of: {', '.join(INTERPOLATIONS)}"
            )
        if k == 1:
            if name not in TIME_NAMES:
                raise InputError(head, f"{label}: the first column is the time: 'time [s]'")
            if unit.dim != dimension("s"):
                raise InputError(head, f"{label}: expected a time in s (or ms, min, h), got the unit '{unit.text}'")
            if mode:
                raise InputError(head, f"{label}: the time column has no interpolation; put ({mode}) after an input")
        elif name in names[1:]:
            raise InputError(head, f"{label}: input '{name}' is also column {names.index(name) + 1}; give it once")
        names.append(name)
        units.append(unit)
        modes.append(mode or default)
    if len(names) < 2:
        raise InputError(head, "no input columns after the time; expected 'time [s], <input> [<unit>], ...'")
    data: list[list[float]] = []
    lines: list[int] = []
    for n, row in enumerate(rows[header_line:], start=header_line + 1):
        if _blank(row):
            continue
        if _comment(row):
            if _DIRECTIVE.fullmatch(",".join(row)):
                raise InputError(f"{where}:{n}", "the interpolation directive must come before the header")
            continue
        if len(row) != len(names):
            raise InputError(
                f"{where}:{n}", f"expected {len(names)} cells (as the header on line {header_line}), got {len(row)}"
            )
        values = []
        for k, (cell, name, unit) in enumerate(zip(row, names, units), start=1):
            values.append(_cell(cell, f"{where}:{n}", f"column {k} '{name}'", unit))
        data.append(values)
        lines.append(n)
    if not data:
        raise InputError(head, "no data rows below the header")
    table = np.array(data)
    times = table[:, 0]
    _check_times(times, lines, where, names[0])
    columns = {
        name: Column(name, k + 1, units[k].text, si_unit_of(units[k]), modes[k], table[:, k].copy())
        for k, name in enumerate(names)
        if k > 0
    }
    for col in columns.values():
        if col.interpolation == "hold":
            _check_hold_steps(times, col, lines, where)
    return Scenario(path, digest, times.copy(), columns, tuple(lines), header_line, hold_last)


def _cell(cell: str, at: str, label: str, unit: Unit) -> float:
    text = cell.strip()
    if not text:
        raise InputError(at, f"{label}: empty cell; expected a number in {unit.text}")
    if not _NUMBER.fullmatch(text):
        try:
            x = float(text)
        except ValueError:
            raise InputError(at, f"{label}: not a number: {text!r}; expected a number in {unit.text}") from None
        if not math.isfinite(x):
            raise InputError(at, f"{label}: expected a finite number in {unit.text}, got {text!r}")
        raise InputError(at, f"{label}: not a plain decimal number: {text!r}; expected e.g. 12.5 or 1.25e1")
    x = Quantity(text, unit).si()
    if not math.isfinite(x):
        raise InputError(at, f"{label}: {text} {unit.text} is not a finite number in SI")
    return x


def _check_times(times: np.ndarray, lines: list[int], where: str, name: str) -> None:
    label = f"column 1 '{name}'"
    if times[0] != 0.0:
        raise InputError(
            f"{where}:{lines[0]}", f"{label}: the first time must be 0 s (the run starts there), got {times[0]:g} s"
        )
    for i in range(1, len(times)):
        if times[i] < times[i - 1]:
            raise InputError(
                f"{where}:{lines[i]}",
                f"{label}: time must not decrease: t = {times[i]:g} s after t = {times[i - 1]:g} s (line {lines[i - 1]})",
            )
        if times[i] == times[i - 1]:
            if i == 1:
                raise InputError(
                    f"{where}:{lines[i]}",
                    f"{label}: t = 0 s is given twice; the row on line {lines[0]} would never apply (give t = 0 once)",
                )
            if i >= 2 and times[i - 2] == times[i]:
                raise InputError(
                    f"{where}:{lines[i]}",
                    f"{label}: t = {times[i]:g} s is given three times (from line {lines[i - 2]}); a step has two rows, "
                    f"the row on line {lines[i - 1]} would never apply",
                )
    if times[-1] <= 0.0:
        raise InputError(f"{where}:{lines[-1]}", f"{label}: the scenario must end after t = 0 s")


def _check_hold_steps(times: np.ndarray, col: Column, lines: list[int], where: str) -> None:
    """In a hold column the earlier row of a step never applies: it must repeat the value held before it or the
    value after it (either says the same step)."""
    v = col.values
    for i in range(2, len(times)):
        if times[i] == times[i - 1] and v[i - 1] != v[i - 2] and v[i - 1] != v[i]:
            raise InputError(
                f"{where}:{lines[i - 1]}",
                f"{col.label} (hold): this value never applies: the value of line {lines[i - 2]} holds until the "
                f"step at t = {times[i]:g} s and line {lines[i]}'s from it; expected the value of line {lines[i - 2]} "
                f"or of line {lines[i]} here (or give the step's time once)",
            )
