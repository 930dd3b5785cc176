"""Reading a spec file: TOML → validated, built systems (one per case), every error with file and line.

:func:`read_spec` parses the file, builds the data objects, the components (one constructor
call per ``[components.<name>]`` table), the scenario, the :class:`~workbench.system.System` of
each case and the run settings, and checks the overrides, channels and grid, collecting every
error it finds. If there is any, it raises :class:`SpecError` with one line per error,
``<file>:<line>: <item>: <message>``; nothing has run and nothing has been written. The
schema is documented in ``docs/spec.md``.
"""

from __future__ import annotations

import csv
import dataclasses
import fnmatch
import math
import re
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from workbench.block import Block
from workbench.errors import InputError, WorkbenchError
from workbench.solvers import SOLVERS, BackendOptions, Sampled
from workbench.solvers.base import sample_count
from workbench.spec.expressions import Expression, parse_expression
from workbench.spec.locate import Locator, item_text
from workbench.spec.quantities import Quantity, describe, dimension_text, name_of, parse_quantity, parse_unit
from workbench.spec.registry import Constructor, component_types, factories
from workbench.system import System
from workbench.units import dimension

TOP_LEVEL: tuple[str, ...] = ("title", "description", "connections", "components", "data", "define", "derived")
TOP_LEVEL += ("params", "start", "scenario", "run", "cases")
"""Keys a spec file may have at its top level."""
CASE_KEYS = ("components", "connections", "define", "derived", "params", "start", "run")
"""What a ``[cases.<name>]`` table may change."""
RUN_KEYS = ("t_end", "fs", "solver", "solver_settings", "sampled", "channels")
INTEGRATORS = ("idas", "cvodes", "rk4")
SAMPLED_KEYS = {"rate": "Hz", "delay": None, "periods_per_call": None}
SETTING_UNITS = {"max_step": "s", "rtol": "1", "atol": "1"}
INTERPOLATIONS = ("linear", "hold")
SCENARIO_KEYS = ("interpolation", "csv", "inputs")
INPUT_KEYS = ("points", "value", "unit", "interpolation")

ItemPath = tuple[str | int, ...]


class SpecError(WorkbenchError):
    """A spec file that does not validate; ``lines`` holds one ``file:line: item: message`` per error."""

    def __init__(self, lines: list[str]):
        self.lines = list(lines)
        super().__init__("\n".join(self.lines))


@dataclass(frozen=True)
class Where:
    """A place in a file other than the spec (a scenario CSV): file name and line."""

    file: str
    line: int


@dataclass
class Issue:
    where: ItemPath | Where
    message: str


class _Located(InputError):
    """An error that already knows its place in the spec (raised from inside callbacks the System calls)."""

    def __init__(self, where: ItemPath | Where, message: str):
        self.where = where
        super().__init__(item_text(where) if isinstance(where, tuple) else where.file, message)


FAILED = object()
"""A value that could not be made (its error is already recorded)."""


@dataclass
class RunSettings:
    """``[run]``: grid, solver and its settings, the sampled-data wrapper, recorded channels."""

    t_end: float | None = None
    fs: float | None = None
    solver: str = "idas"
    settings: dict = field(default_factory=dict)
    sampled: dict | None = None
    channels: list[tuple[str, ItemPath]] | None = None

    def options(self, name: str | None = None, **overrides) -> BackendOptions:
        """The option set: integrator ``name`` (default the spec's; the spec's settings apply only to it) with
        ``overrides``, inside :class:`Sampled` if the spec has ``sampled``."""
        name = self.solver if name is None else name
        if name not in INTEGRATORS:
            raise InputError("solver", f"expected one of {', '.join(INTEGRATORS)}, got '{name}'")
        settings = (dict(self.settings) if name == self.solver else {}) | overrides
        cls = SOLVERS[name]
        fields = [f.name for f in dataclasses.fields(cls)]
        for key in settings:
            if key not in fields:
                raise InputError(
                    key, f"option '{key}' does not apply to solver '{name}'; its options are: {', '.join(fields)}"
                )
        inner = cls(**settings)
        if self.sampled is None:
            return inner
        return Sampled(inner=inner, **self.sampled)  # type: ignore[arg-type]


@dataclass
class Case:
    """One case of a spec, built: its system and what a run of it takes."""

    name: str
    system: System
    components: int
    connections: int
    inputs: dict[str, Callable]
    params: dict[str, float]
    channels: list[str] | None
    start: dict[str, float] = field(default_factory=dict)
    """Start values of states by name (``simulate(x0=...)``), SI."""


@dataclass
class Spec:
    """A validated spec file (module docstring)."""

    path: Path
    title: str
    description: str
    cases: dict[str, Case]
    run: RunSettings


def read_spec(path) -> Spec:
    """Read, validate and build the spec file ``path``.

    Raises
    ------
    SpecError
        With one ``file:line: item: message`` line per error.
    """
    return _Reader(Path(path)).read()


class _Reader:
    def __init__(self, path: Path):
        self.path = path
        self.file = str(path)
        self.issues: list[Issue] = []
        self.data_tables: dict[str, Any] = {}
        self.data_objects: dict[str, Any] = {}
        self.building: list[str] = []
        self.locator: Locator | None = None

    # ------------------------------------------------------------------ errors
    def issue(self, where: ItemPath | Where, message: str) -> object:
        self.issues.append(Issue(where, message))
        return FAILED

    def lines(self) -> list[str]:
        out, seen = [], set()
        for i in sorted(self.issues, key=self._order):
            line = self._format(i)
            if line not in seen:
                seen.add(line)
                out.append(line)
        return out

    def _order(self, i: Issue):
        if isinstance(i.where, Where):
            return (1, i.where.file, i.where.line)
        return (0, "", self.locator.line(i.where) if self.locator else 0)

    def _format(self, i: Issue) -> str:
        if isinstance(i.where, Where):
            return f"{i.where.file}:{i.where.line}: {i.message}"
        line = self.locator.line(i.where) if self.locator else 1
        item = item_text(i.where)
        return f"{self.file}:{line}: {item}: {i.message}" if item else f"{self.file}:{line}: {i.message}"

    def fail_if_any(self) -> None:
        if self.issues:
            raise SpecError(self.lines())

    # ------------------------------------------------------------------ top level
    def read(self) -> Spec:
        try:
            text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise SpecError([f"{self.file}: no such file"]) from None
        except (OSError, UnicodeDecodeError) as err:
            raise SpecError([f"{self.file}: cannot read it as a spec file: {err}"]) from None
        try:
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            msg = str(err)
            m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
            if m:
                reason = msg[: m.start()].strip()
                raise SpecError(
                    [f"{self.file}:{m.group(1)}: TOML syntax error: {reason} (column {m.group(2)})"]
                ) from None
            line = text.count("\n") + 1
            raise SpecError([f"{self.file}:{line}: TOML syntax error: {msg.split(' (at')[0]}"]) from None
        try:
            self.locator = Locator(text)
        except Exception:  # a text tomllib read but the scanner does not: report every error at line 1, no traceback
            self.locator = Locator("")
        for key in doc:
            if key not in TOP_LEVEL:
                self.issue((key,), f"unknown key '{key}'; a spec has: {', '.join(TOP_LEVEL)}")
        title = self._string(doc, "title", self.path.stem)
        description = self._string(doc, "description", "")
        self.data_tables = self._table(doc, ("data",))
        for name in self.data_tables:
            self.data_object(name, ("data", name))
        run = self._run(self._table(doc, ("run",)))
        scenario = self._scenario(self._table(doc, ("scenario",)))
        cases_table = self._table(doc, ("cases",))
        case_names = list(cases_table) or [self.path.stem]
        cases = {}
        for name in case_names:
            patch = cases_table.get(name, {})
            if not isinstance(patch, dict):
                self.issue(("cases", name), "expected a table of what the case changes")
                continue
            for key in patch:
                if key not in CASE_KEYS:
                    self.issue(("cases", name, key), f"a case may change only: {', '.join(CASE_KEYS)}")
            case = self._case(name, doc, patch, ("cases", name) if cases_table else None, scenario, run)
            if case is not None:
                cases[name] = case
        self.fail_if_any()
        return Spec(self.path, title, description, cases, run)

    def _string(self, doc, key, default):
        v = doc.get(key, default)
        if not isinstance(v, str):
            self.issue((key,), f"expected a string, got {v!r}")
            return default
        return v

    def _table(self, doc, path: ItemPath) -> dict:
        v = doc.get(path[-1], {})
        if not isinstance(v, dict):
            self.issue(path, f"expected a table, got {type(v).__name__}")
            return {}
        return v

    # ------------------------------------------------------------------ values
    def value(self, raw, where: ItemPath, unit: str | None, *, is_path: bool = False, given: dict | None = None):
        """A spec value as the Python value a constructor takes (module docstring of workbench.spec).

        ``unit``: the argument's declared unit (None: unknown before the block is built; then a
        quantity is converted to SI and its dimension recorded in ``given`` for the later check)."""
        if isinstance(raw, bool):
            return raw
        if isinstance(raw, int | float):
            if isinstance(raw, float) and math.isnan(raw):
                return self.issue(where, "is not a number (nan)")
            return raw
        if isinstance(raw, str):
            if raw.startswith("@"):
                return self.data_object(raw[1:], where)
            if is_path:
                p = Path(raw)
                return str(p if p.is_absolute() else self.path.parent / p)
            try:
                q = parse_quantity(raw)
            except InputError as err:
                return self.issue(where, err.message)
            if q is None:
                return raw
            if q.unit is None:
                return self.issue(
                    where, f'"{raw}" is a number in quotes; write numbers without quotes (in SI) or with a unit'
                )
            if unit is None:
                if given is not None:
                    given[where[-1] if not isinstance(where[-1], int) else _key_of(where)] = (q, raw)
                return q.si()
            return self.quantity(q, raw, where, unit)
        if isinstance(raw, list):
            sub: dict | None = {} if (given is not None and unit is None) else None
            out = [self.value(v, (*where, i), unit, is_path=is_path, given=sub) for i, v in enumerate(raw)]
            if sub and given is not None:
                given[_key_of(where)] = next(iter(sub.values()))
            return FAILED if any(v is FAILED for v in out) else tuple(out)
        if isinstance(raw, dict):
            if "factory" not in raw:
                return self.issue(
                    where,
                    f'a table here names a factory (factory = "..."); factories are: {", ".join(sorted(factories()))}',
                )
            return self.call_factory(raw, where)
        return self.issue(where, f"cannot use a {type(raw).__name__} here ({raw!r})")

    def quantity(self, q: Quantity, raw: str, where: ItemPath, unit: str) -> object:
        """``q`` in the declared ``unit``, or an error naming both when the dimensions differ."""
        target = parse_unit(unit)
        assert q.unit is not None
        if q.unit.dim != target.dim:
            got = name_of(q.unit.dim)
            return self.issue(
                where,
                f'expected {describe(unit)}, got "{raw}"'
                + (f" ({'an' if got[0] in 'aeiou' else 'a'} {got})" if got else f" ({dimension_text(q.unit.dim)})"),
            )
        return q.to(target)

    def data_object(self, name: str, where: ItemPath):
        if name in self.data_objects:
            return self.data_objects[name]
        if name not in self.data_tables:
            known = ", ".join(f"@{k}" for k in self.data_tables) or "none"
            return self.issue(where, f"unknown data object '@{name}'; [data] defines: {known}")
        if name in self.building:
            return self.issue(
                where, f"data objects refer to each other in a cycle: {' -> '.join([*self.building, name])}"
            )
        table = self.data_tables[name]
        self.building.append(name)
        if not isinstance(table, dict) or "factory" not in table:
            obj = self.issue(("data", name), 'a data object is a table with factory = "..."')
        else:
            obj = self.call_factory(table, ("data", name))
        self.building.pop()
        self.data_objects[name] = obj
        return obj

    def arguments(
        self, ctor: Constructor, table: dict, where: ItemPath, skip: tuple[str, ...], kind: str, skip_name: bool
    ):
        """The keyword arguments of a table, converted; FAILED if any is wrong (errors recorded)."""
        names, required, open_kw = ctor.signature(skip_name)
        kwargs: dict[str, Any] = {}
        given: dict[str, Any] = {}
        ok = True
        for key, raw in table.items():
            if key in skip:
                continue
            if key not in names and not open_kw:
                valid = ", ".join(names) or "none"
                self.issue((*where, key), f"unknown argument '{key}' of {kind}; valid arguments are: {valid}")
                ok = False
                continue
            if key in ctor.mappings and isinstance(raw, dict):
                kwargs[key] = dict(raw)
                continue
            v = self.value(raw, (*where, key), ctor.units.get(key), is_path=key in ctor.paths, given=given)
            if v is FAILED:
                ok = False
            kwargs[key] = v
        missing = [r for r in required if r not in table]
        if missing:
            self.issue(where, f"{kind} needs the argument(s) {', '.join(missing)}")
            ok = False
        return (kwargs, given) if ok else (FAILED, given)

    def call(self, ctor: Constructor, args: tuple, kwargs: dict, table: dict, where: ItemPath, kind: str):
        """Call a constructor; its InputError is reported at the argument it names (else at the table)."""
        try:
            return ctor.make(*args, **kwargs)
        except _Located as err:
            return self.issue(err.where, err.message)
        except InputError as err:
            key = err.field.rsplit(".", 1)[-1]
            if key in table:
                return self.issue((*where, key), err.message)
            return self.issue(where, f"{err.field}: {err.message}")
        except Exception as err:  # a constructor that fails on a wrong kind of argument (no traceback: report it here)
            return self.issue(where, f"{kind} could not be made from these arguments: {type(err).__name__}: {err}")

    def call_factory(self, table: dict, where: ItemPath):
        fname = table.get("factory")
        known = factories()
        if fname not in known:
            return self.issue(
                (*where, "factory"), f"unknown factory {fname!r}; factories are: {', '.join(sorted(known))}"
            )
        ctor = known[fname]
        kwargs, given = self.arguments(ctor, table, where, ("factory",), f"factory '{fname}'", False)
        for key, (_, raw) in given.items():
            self.issue((*where, key), f'has no declared unit; give a plain number in SI, not "{raw}"')
            kwargs = FAILED
        if kwargs is FAILED:
            return FAILED
        return self.call(ctor, (), kwargs, table, where, f"factory '{fname}'")

    # ------------------------------------------------------------------ components
    def component(self, name: str, table, where: ItemPath):
        if not isinstance(table, dict):
            return self.issue(where, 'expected a table with type = "<ComponentType>" and the type\'s arguments')
        types = component_types()
        type_name = table.get("type")
        if type_name is None:
            return self.issue(where, f'missing type = "..."; known types are: {", ".join(sorted(types))}')
        if type_name not in types:
            return self.issue(
                (*where, "type"), f"unknown component type {type_name!r}; known types are: {', '.join(sorted(types))}"
            )
        ctor = types[type_name]
        kwargs, given = self.arguments(ctor, table, where, ("type",), type_name, True)
        if kwargs is FAILED:
            return FAILED
        obj = self.call(ctor, (name,), kwargs, table, where, type_name)
        if obj is FAILED:
            return FAILED
        declared = {p.name: p.unit for p in obj.parameters()} if isinstance(obj, Block) else {}
        bad = False
        for key, (q, raw) in given.items():
            if key in declared:
                if q.unit.dim != dimension(declared[key]):
                    self.quantity(q, raw, (*where, key), declared[key])
                    bad = True
            else:
                self.issue(
                    (*where, key), f'has no declared unit in {type_name}; give a plain number in SI, not "{raw}"'
                )
                bad = True
        return FAILED if bad else obj

    # ------------------------------------------------------------------ scenario
    def _scenario(self, table: dict) -> dict[str, tuple[Callable | None, ItemPath | Where, tuple | None]]:
        """Input name → (function of time, where it is given, dimension of the values' unit or None: SI); the
        function is None for an input whose values have errors (it is still an external input of the system, so
        that it is not also reported as unconnected)."""
        out: dict[str, tuple[Callable | None, ItemPath | Where, tuple | None]] = {}
        for key in table:
            if key not in SCENARIO_KEYS:
                self.issue(("scenario", key), f"unknown key '{key}' of [scenario]; it has: {', '.join(SCENARIO_KEYS)}")
        default = table.get("interpolation", "linear")
        if default not in INTERPOLATIONS:
            self.issue(("scenario", "interpolation"), f"expected one of {', '.join(INTERPOLATIONS)}, got {default!r}")
            default = "linear"
        inputs = table.get("inputs", {})
        if not isinstance(inputs, dict):
            self.issue(
                ("scenario", "inputs"), "expected a table: input name → {points = [[t, value], ...]} or {value = ...}"
            )
            inputs = {}
        for name, spec in inputs.items():
            where: ItemPath = ("scenario", "inputs", name)
            made = self._input(name, spec, where, default)
            out[name] = (None, where, None) if made is None else made
        if "csv" in table:
            for name, made in self._csv(table["csv"], default).items():
                if name in out:
                    self.issue(made[1], f"input '{name}' is also given in [scenario.inputs]; give it once")
                else:
                    out[name] = made
        return out

    def _input(self, name, spec, where: ItemPath, default):
        if not isinstance(spec, dict):
            self.issue(where, "expected a table {points = [[t, value], ...], interpolation = ...} or {value = ...}")
            return None
        for key in spec:
            if key not in INPUT_KEYS:
                self.issue((*where, key), f"unknown key '{key}'; an input has: {', '.join(INPUT_KEYS)}")
        mode = spec.get("interpolation", default)
        if mode not in INTERPOLATIONS:
            self.issue((*where, "interpolation"), f"expected one of {', '.join(INTERPOLATIONS)}, got {mode!r}")
            return None
        unit = None
        if "unit" in spec:
            try:
                unit = parse_unit(spec["unit"]) if isinstance(spec["unit"], str) else None
            except InputError as err:
                self.issue((*where, "unit"), err.message)
                return None
            if unit is None:
                self.issue((*where, "unit"), f"expected a unit string, got {spec['unit']!r}")
                return None
        dims: dict = {} if unit is None else {unit.dim: (*where, "unit")}
        if ("points" in spec) == ("value" in spec):
            self.issue(where, "give either points = [[t, value], ...] or value = ... (a constant)")
            return None
        if "value" in spec:
            v = self._number(spec["value"], (*where, "value"), unit, dims)
            if v is None:
                return None
            return (lambda t, v=v: np.full(np.shape(t), v)), where, _one(dims, self, where)
        pts = spec["points"]
        if not isinstance(pts, list) or not pts:
            self.issue((*where, "points"), "expected a non-empty array of [t, value] pairs")
            return None
        times: list[float] = []
        values: list[float] = []
        ok = True
        for i, p in enumerate(pts):
            pw = (*where, "points", i)
            if not (isinstance(p, list) and len(p) == 2):
                self.issue(pw, f"expected a pair [t, value], got {p!r}")
                ok = False
                continue
            t = self._number(p[0], (*pw, 0), None, {}, time=True)
            v = self._number(p[1], (*pw, 1), unit, dims)
            if t is None or v is None:
                ok = False
                continue
            if times and t < times[-1]:
                self.issue(pw, f"time must not decrease: t = {t!r} s after t = {times[-1]!r} s")
                ok = False
            times.append(t)
            values.append(v)
        if not ok:
            return None
        return profile(np.array(times), np.array(values), mode), where, _one(dims, self, where)

    def _number(self, raw, where: ItemPath, unit, dims: dict, *, time: bool = False):
        """A scenario number: plain (in ``unit`` or SI) or a quantity string; None after an error."""
        if isinstance(raw, bool) or not isinstance(raw, int | float | str):
            self.issue(where, f"expected a number, got {raw!r}")
            return None
        if isinstance(raw, str):
            try:
                q = parse_quantity(raw)
            except InputError as err:
                self.issue(where, err.message)
                return None
            if q is None or q.unit is None:
                self.issue(where, f"expected a number or a number with a unit, got {raw!r}")
                return None
            if time:
                if q.unit.dim != dimension("s"):
                    self.issue(where, f'expected a time in s, got "{raw}"')
                    return None
            else:
                dims.setdefault(q.unit.dim, where)
            v = q.si()
        else:
            v = float(raw) if unit is None else Quantity(repr(float(raw)), unit).si()
        if not math.isfinite(v):
            self.issue(where, f"expected a finite number, got {raw!r}")
            return None
        return v

    def _csv(self, name, default) -> dict:
        where: ItemPath = ("scenario", "csv")
        if not isinstance(name, str):
            self.issue(where, f"expected a file name, got {name!r}")
            return {}
        path = Path(name) if Path(name).is_absolute() else self.path.parent / name
        shown = str(path)
        try:
            with open(path, newline="", encoding="utf-8") as fh:
                rows = [(i + 1, r) for i, r in enumerate(csv.reader(fh))]
        except FileNotFoundError:
            self.issue(where, f"no such file: {shown}")
            return {}
        except (OSError, UnicodeDecodeError, csv.Error) as err:
            self.issue(where, f"cannot read {shown} as CSV: {err}")
            return {}
        rows = [(n, r) for n, r in rows if r and not r[0].lstrip().startswith("#") and any(c.strip() for c in r)]
        if not rows:
            self.issue(where, f"{shown} holds no header and no rows")
            return {}
        head_line, head = rows[0]
        cols: list[tuple[str, Any]] = []
        for c in head:
            m = re.fullmatch(r"\s*([^\[\]]+?)\s*(?:\[(.*)\])?\s*", c)
            if not m:
                self.issue(Where(shown, head_line), f"cannot read the header cell {c!r}; write 'name [unit]'")
                return {}
            try:
                unit = parse_unit(m.group(2)) if m.group(2) else None
            except InputError as err:
                self.issue(Where(shown, head_line), f"column '{m.group(1)}': {err.message}")
                return {}
            cols.append((m.group(1), unit))
        if cols[0][0] not in ("t", "time") or (cols[0][1] is not None and cols[0][1].dim != dimension("s")):
            self.issue(Where(shown, head_line), "the first column is the time: 't [s]'")
            return {}
        data: list[list[float]] = [[] for _ in cols]
        ok = True
        for line, row in rows[1:]:
            if len(row) != len(cols):
                self.issue(Where(shown, line), f"expected {len(cols)} cells, got {len(row)}")
                ok = False
                continue
            for k, (cell, (cname, unit)) in enumerate(zip(row, cols)):
                try:
                    x = float(cell)
                except ValueError:
                    self.issue(Where(shown, line), f"column '{cname}': not a number: {cell.strip()!r}")
                    ok = False
                    continue
                if not math.isfinite(x):
                    self.issue(Where(shown, line), f"column '{cname}': expected a finite number, got {cell.strip()!r}")
                    ok = False
                    continue
                x = Quantity(cell.strip(), unit).si() if unit is not None else x
                if k == 0 and data[0] and x < data[0][-1]:
                    self.issue(Where(shown, line), f"time must not decrease: t = {x!r} s after t = {data[0][-1]!r} s")
                    ok = False
                data[k].append(x)
        if ok and not data[0]:
            ok = bool(self.issue(Where(shown, head_line), "no data rows below the header") is not FAILED)
        if not ok:  # still external inputs of the system, so that they are not also reported as unconnected
            return {cname: (None, Where(shown, head_line), None) for cname, _ in cols[1:]}
        t = np.array(data[0])
        return {
            cname: (
                profile(t, np.array(data[k]), default),
                Where(shown, head_line),
                None if unit is None else (unit.dim, Where(shown, head_line)),
            )
            for k, (cname, unit) in enumerate(cols)
            if k > 0
        }

    # ------------------------------------------------------------------ run
    def _run(self, table: dict) -> RunSettings:
        run = RunSettings()
        for key in table:
            if key not in RUN_KEYS:
                self.issue(("run", key), f"unknown key '{key}' of [run]; it has: {', '.join(RUN_KEYS)}")
        for key, unit in (("t_end", "s"), ("fs", "Hz")):
            if key in table:
                v = self.value(table[key], ("run", key), unit)
                if v is not FAILED and not (
                    isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v > 0
                ):
                    v = self.issue(("run", key), f"expected {describe(unit)} > 0, got {table[key]!r}")
                if v is not FAILED:
                    setattr(run, key, float(v))  # type: ignore[arg-type]
            else:
                self.issue(("run",), f"missing {key} ({describe(unit)})")
        solver = table.get("solver", "idas")
        if solver not in INTEGRATORS:
            hint = (
                "; digital control runs with sampled = { rate = ... } around an integrator"
                if solver == "sampled"
                else ""
            )
            self.issue(("run", "solver"), f"expected one of {', '.join(INTEGRATORS)}, got {solver!r}{hint}")
        else:
            run.solver = solver
            settings = table.get("solver_settings", {})
            if not isinstance(settings, dict):
                self.issue(("run", "solver_settings"), "expected a table of the solver's settings")
                settings = {}
            for key, raw in settings.items():
                v = self.value(
                    raw, ("run", "solver_settings", key), SETTING_UNITS.get(key, "1") if isinstance(raw, str) else None
                )
                if v is not FAILED:
                    run.settings[key] = v
        if "sampled" in table:
            s = table["sampled"]
            if not isinstance(s, dict):
                self.issue(("run", "sampled"), 'expected a table { rate = "16 kHz", delay = 1 }')
            else:
                run.sampled = {}
                for key, raw in s.items():
                    if key not in SAMPLED_KEYS:
                        self.issue(
                            ("run", "sampled", key), f"unknown key '{key}'; sampled has: {', '.join(SAMPLED_KEYS)}"
                        )
                        continue
                    v = self.value(raw, ("run", "sampled", key), SAMPLED_KEYS[key])
                    if v is not FAILED:
                        run.sampled[key] = v
                if "rate" not in s:
                    self.issue(("run", "sampled"), 'missing rate (the controllers\' sampling rate, e.g. "16 kHz")')
        try:
            run.options()
        except InputError as err:
            key = err.field.split(".")[-1]
            where: ItemPath = (
                ("run", "sampled", key) if run.sampled and key in SAMPLED_KEYS else ("run", "solver_settings", key)
            )
            if not self.locator or not self.locator.has(where):
                where = ("run",)
            self.issue(where, err.message)
        run.channels = self._channels(table.get("channels"), ("run", "channels"))
        return run

    def _channels(self, raw, where: ItemPath) -> list[tuple[str, ItemPath]] | None:
        if raw is None:
            return None
        if not isinstance(raw, list) or not all(isinstance(c, str) for c in raw):
            self.issue(where, 'expected an array of channel names or patterns ("*.speed")')
            return None
        return [(c, (*where, i)) for i, c in enumerate(raw)]

    # ------------------------------------------------------------------ cases
    def _merged(self, doc: dict, patch: dict, case_path: ItemPath | None, key: str) -> dict[str, tuple[Any, ItemPath]]:
        """Base table ``key`` with the case's entries replacing or adding (entry → (value, where))."""
        out: dict[str, tuple[Any, ItemPath]] = {k: (v, (key, k)) for k, v in self._table(doc, (key,)).items()}
        if case_path is not None and key in patch:
            t = patch[key]
            if not isinstance(t, dict):
                self.issue((*case_path, key), "expected a table")
            else:
                out |= {k: (v, (*case_path, key, k)) for k, v in t.items()}
        return out

    def _connections(
        self, doc: dict, patch: dict, case_path: ItemPath | None
    ) -> list[tuple[tuple[str, str], ItemPath]]:
        out = []
        sources: list[tuple[Any, ItemPath]] = [(doc.get("connections", []), ("connections",))]
        if case_path is not None and "connections" in patch:
            sources.append((patch["connections"], (*case_path, "connections")))
        for raw, where in sources:
            if not isinstance(raw, list):
                self.issue(where, 'expected an array of pairs ["a.flange", "b.flange"]')
                continue
            for i, c in enumerate(raw):
                if not (isinstance(c, list) and len(c) == 2 and all(isinstance(e, str) for e in c)):
                    self.issue((*where, i), f'expected a pair of names ["a.x", "b.y"], got {c!r}')
                    continue
                out.append(((c[0], c[1]), (*where, i)))
        return out

    def _case(self, name, doc, patch, case_path, scenario, run: RunSettings) -> Case | None:
        n_before = len(self.issues)
        comps = self._merged(doc, patch, case_path, "components")
        if not comps:
            self.issue(("components",), "a spec needs at least one [components.<name>] table")
        blocks, where_of, complete = [], {}, True
        for cname, (table, where) in comps.items():
            obj = self.component(cname, table, where)
            where_of[cname] = where
            if obj is FAILED:
                complete = False  # (its error may be one reported already, e.g. in a data object it uses)
            else:
                blocks.append(obj)
        conns = self._connections(doc, patch, case_path)
        defined = {}
        for k, (text, where) in self._merged(doc, patch, case_path, "define").items():
            e = self._expression(text, where)
            if e is not None:
                defined[k] = e
        derived = {}
        derived_where = {}
        for q, (text, where) in self._merged(doc, patch, case_path, "derived").items():
            e = self._expression(text, where)
            derived_where[q] = where
            if e is not None:
                derived[q] = _derived_function(e, defined, where)
        if len(self.issues) > n_before or not complete:
            return None
        try:
            system = System(
                blocks,
                [c for c, _ in conns],
                external=list(scenario),
                derived=derived,
                name=f"{self.path.stem}/{name}",
            )
        except InputError as err:
            place, message = self._place(err, conns, where_of, scenario, derived_where)
            self.issue(place, message)
            return None
        except Exception as err:  # not expected from System; reported, not a traceback
            self.issue(("components",), f"the system could not be assembled: {type(err).__name__}: {err}")
            return None
        for inp, (_, _, given) in scenario.items():
            unit = system.unit(inp)
            if given is not None and given[0] != dimension(unit):
                self.issue(
                    given[1], f"input '{inp}' is {describe(unit)}; the values given are in {dimension_text(given[0])}"
                )
        params = {}
        for q, (raw, where) in self._merged(doc, patch, case_path, "params").items():
            v = self._param(system, q, raw, where)
            if v is not None:
                params[q] = v
        try:
            system.parameters(params)
        except InputError as err:
            merged_derived = self._merged(doc, patch, case_path, "derived")
            where = merged_derived[err.field][1] if err.field in merged_derived else ("params",)
            self.issue(where, err.message)
        start = {}
        for q, (raw, where) in self._merged(doc, patch, case_path, "start").items():
            v = self._start(system, q, raw, where)
            if v is not None:
                start[q] = v
        channels = run.channels
        if case_path is not None and isinstance(patch.get("run"), dict):
            extra = patch["run"]
            for key in extra:
                if key != "channels":
                    self.issue((*case_path, "run", key), "a case may change only run.channels")
            if "channels" in extra:
                channels = self._channels(extra["channels"], (*case_path, "run", "channels"))
        names = system.y_names
        for pat, where in channels or []:
            if not fnmatch.filter(names, pat):
                shown = ", ".join(names[:30]) + (" ..." if len(names) > 30 else "")
                self.issue(where, f"'{pat}' matches no output of the system; outputs are: {shown}")
        self._check_grid(system, run)
        if len(self.issues) > n_before:
            return None
        return Case(
            name,
            system,
            len(comps),
            len(conns),
            {k: fn for k, (fn, _, _) in scenario.items() if fn is not None},
            params,
            None if channels is None else [c for c, _ in channels],
            start,
        )

    def _expression(self, text, where: ItemPath) -> Expression | None:
        if isinstance(text, int | float) and not isinstance(text, bool):
            text = repr(float(text))
        try:
            return parse_expression(text)
        except InputError as err:
            self.issue(where, err.message)
            return None

    def _param(self, system: System, q: str, raw, where: ItemPath) -> float | None:
        try:
            decl = system.parameter(q)
        except InputError as err:
            self.issue(where, err.message)
            return None
        v = self.value(raw, where, decl.unit)
        if v is FAILED:
            return None
        if isinstance(v, bool) or not isinstance(v, int | float):
            self.issue(where, f"expected {describe(decl.unit)}, got {raw!r}")
            return None
        try:
            system.parameters({q: v})
        except InputError as err:
            self.issue(where, err.message)
            return None
        return float(v)

    def _start(self, system: System, q: str, raw, where: ItemPath) -> float | None:
        """A start value of state ``q`` in its unit (SI if a plain number), checked finite."""
        if q not in system.x_names:
            shown = ", ".join(system.x_names[:30]) + (" ..." if len(system.x_names) > 30 else "")
            self.issue(where, f"'{q}' is not a state of the system; its states are: {shown}")
            return None
        unit = system.unit(q)
        v = self.value(raw, where, unit)
        if v is FAILED:
            return None
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            self.issue(where, f"expected {describe(unit)} (a finite start value), got {raw!r}")
            return None
        return float(v)

    def _check_grid(self, system: System, run: RunSettings) -> None:
        if run.t_end is None or run.fs is None:
            return
        for key, message in grid_problems(run, run.t_end, run.fs):
            self.issue(("run", key), message)
        try:
            opts = run.options()
        except InputError:
            return  # reported with [run]
        try:
            opts.check_system(system)
        except InputError as err:
            self.issue(("run", "sampled") if run.sampled is not None else ("run", "solver"), err.message)

    def _place(
        self, err: InputError, conns, where_of: Mapping[str, ItemPath], scenario, derived_where: Mapping[str, ItemPath]
    ) -> tuple[ItemPath | Where, str]:
        """Where in the spec a System error belongs: the item it comes from (a derived expression), the connection
        it names (or the one that expanded into the wire it names), the scenario input, the component it concerns."""
        if isinstance(err, _Located):
            return err.where, err.message
        field_, message = err.field, err.message
        if field_ in derived_where:
            return derived_where[field_], message
        message = message.replace(
            "declare them external (System(..., external=[...]) or an Input block)", "drive them from [scenario.inputs]"
        )

        def component_of(name: str) -> str | None:
            best = None
            for c in where_of:
                if (name == c or name.startswith(c + ".")) and (best is None or len(c) > len(best)):
                    best = c
            return best

        if " -> " in field_:
            a, b = field_.split(" -> ", 1)
            for (x, y), where in conns:
                if {x, y} == {a, b}:
                    return where, message
            ca_, cb = component_of(a), component_of(b)
            for (x, y), where in conns:
                if {component_of(x), component_of(y)} == {ca_, cb}:
                    return where, f"{field_}: {message}"
        if field_ in scenario:
            return scenario[field_][1], message
        points = [p.strip() for p in field_.split(",")]
        for (x, y), where in conns:
            if x in points or y in points:
                return where, (message if len(points) == 1 and field_ in (x, y) else f"{field_}: {message}")
        comp = component_of(points[0])
        if comp is not None:
            return where_of[comp], f"{field_}: {message}" if field_ != comp else message
        return ("components",) if field_ in ("blocks", "system") else (), f"{field_}: {message}"


def grid_problems(run: RunSettings, t_end: float, fs: float) -> list[tuple[str, str]]:
    """What is wrong with the output grid ``t_end``, ``fs`` for the run's solver: ``(key, message)`` pairs, keys
    ``t_end`` or ``fs`` (a sampled run needs fs a whole multiple of its rate and t_end whole control periods)."""
    try:
        sample_count(t_end, fs)  # checks the grid without building it (a streamed run never holds it)
    except InputError as err:
        return [(err.field if err.field in ("t_end", "fs") else "fs", err.message)]
    if run.sampled is None or "rate" not in run.sampled:
        return []
    rate = float(run.sampled["rate"])
    m, periods = fs / rate, t_end * rate
    if abs(m - round(m)) > 1e-9 or round(m) < 1:
        return [("fs", f"output rate {fs!r} Hz must be a whole multiple of the control rate {rate!r} Hz")]
    if abs(periods - round(periods)) > 1e-9 * max(1.0, periods):
        return [("t_end", f"must be a whole number of control periods (1/{rate:g} s), got {t_end!r} s")]
    return []


def _one(dims: dict, reader: _Reader, where: ItemPath):
    """The (dimension, where first given) of an input's values, None for SI numbers only."""
    if len(dims) > 1:
        reader.issue(
            where, f"values are given in units of different dimensions: {', '.join(dimension_text(d) for d in dims)}"
        )
    return next(iter(dims.items())) if dims else None


def _key_of(where: ItemPath) -> str:
    return next(str(p) for p in reversed(where) if not isinstance(p, int))


def _derived_function(e: Expression, defined: dict, where: ItemPath) -> Callable:
    def f(P):
        try:
            return e(P, defined)
        except InputError as err:
            raise _Located(where, err.message) from None
        except ArithmeticError as err:
            raise _Located(where, f"cannot evaluate '{e.text}': {err}") from None

    return f


def profile(t: np.ndarray, v: np.ndarray, mode: str) -> Callable:
    """``f(time) -> value`` through the points ``(t, v)``: ``"linear"`` interpolation or ``"hold"`` (the value of
    the last point at or before the time); before the first point its value, after the last the last value. At a
    repeated time (a step) the later point applies from that time on."""

    def f(time):
        time = np.asarray(time, dtype=float)
        k = np.searchsorted(t, time, side="right") - 1
        if mode == "hold" or len(t) == 1:
            return v[np.clip(k, 0, len(t) - 1)]
        k = np.clip(k, 0, len(t) - 2)
        t0, t1, v0, v1 = t[k], t[k + 1], v[k], v[k + 1]
        span = np.where(t1 > t0, t1 - t0, 1.0)
        w = np.clip((time - t0) / span, 0.0, 1.0)
        out = v0 + (v1 - v0) * w
        out = np.where(time <= t[0], v[0], out)
        return np.where(time >= t[-1], v[-1], out)

    return f
