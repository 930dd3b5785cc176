"""Parameter studies on Dask: ``workbench sweep <problem|spec.toml> --param NAME=V1,V2,... [...]``.

A sweep runs a problem's cases once per *point* of a parameter grid and gathers chosen
summary figures (*metrics*) over the grid. How it is laid out (docs/sweeps.md has the user's
view):

* **Parameters.** ``--param PATTERN=V1,V2,...`` gives values (plain numbers, in the
  parameter's SI unit) to every system parameter the pattern matches. A pattern is matched
  with :func:`fnmatch.fnmatchcase` (``*`` also matches dots) against each parameter's
  qualified name (``gear.sp1.D``) *and* against its kind-qualified alias
  ``<kind>.<block name>.<local name>`` (``mesh.gear.sp1.D``; the kind is the block class's
  :attr:`~workbench.block.Block.kind`). All the parameters one pattern matches take the same
  value at a point. A pattern must match in every case the sweep runs. Without ``--case``, a
  problem's cases where some pattern matches nothing are left out, where others remain (the
  kinelectric start-up's ideal gear has no meshes to sweep ``mesh.*.D`` on): the command says so
  before it starts and the sweep's summary lists them under ``cases_left_out``; named cases must match.
* **Points.** ``grid`` (default): the Cartesian product of the value lists, the first
  ``--param`` varying slowest; ``zip``: equal-length lists, point i takes the i-th value of each.
* **Checked before any work** (each an :class:`~workbench.errors.InputError` naming the
  flag): the ``--param`` syntax, names and patterns (close names listed), every point's values
  against the declared ranges (``System.parameters`` of each case's system, on the client),
  derived and build-time parameters, the ``--zip`` lengths, ``--workers``, ``--case``,
  ``--t-end``/``--fs``, the output folder and the scheduler's address. ``--metric`` keys are
  summary keys that exist only once a point has run: they are checked against the first
  finished point (or a resumed one), and the sweep stops there if one is unknown.
* **Tasks.** Each point is one Dask task, :func:`run_point`, given a :class:`PointTask`: the
  problem's *name* or the spec file's *path*, the cases, the grid and the parameter values;
  the worker builds the problem (once per worker process, :func:`worker_problem`), runs the
  cases and writes ``points/<NNN>/results.h5`` and ``points/<NNN>/summary.json`` itself, each
  through a temporary file and ``os.replace``. A failure in a point (any exception) is
  recorded in its summary and does not stop the others.
* **Workers of a local cluster.** On Linux they start as forks of the client after its checks
  (:func:`worker_start_method`): they begin with the client's imports and the problem its checks
  built, so each worker's start costs no imports and no rebuilt systems. Dask's
  ``distributed.worker.multiprocessing-method``, where the user's Dask configuration (a file or
  ``DASK_*`` variable) names it, or ``Engine(start_method=...)``, chooses otherwise.
* **Resuming.** A point whose ``summary.json`` says ``ok`` with the same hash (problem or spec
  file contents, cases, t_end, fs, parameter values: :func:`point_hash`) is not run again.
* **Outputs of the sweep.** ``summary.json`` (strict JSON) and ``metrics.nc`` (an xarray
  Dataset in netCDF3 64-bit offset format, written by scipy: one variable per metric, and the
  start-up's summary has some 600, which h5netcdf took 2.3 s to write and as long to read,
  scipy 0.1 s) are staged and replaced whole at the end
  (:class:`~workbench.output_folder.OutputFolder`).

This module is engine code: it imports neither ``problems`` nor ``linearize``; problems are
found through :func:`workbench.problem.load_problem` (entry points).
"""

from __future__ import annotations

import difflib
import fnmatch
import hashlib
import itertools
import json
import math
import os
import signal
import socket
import sys
import tempfile
import threading
import time
import traceback
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from workbench.errors import InputError, WorkbenchError
from workbench.problem import takes_keyword
from workbench.solvers import Recording

ENGINE = "dask"
POINTS_DIR = "points"
CONNECT_TIMEOUT_S = 5.0
"""s: how long ``--scheduler`` may take to answer before the address is reported unreachable."""
WORKER_WAIT_S = 10.0
"""s: how long a cluster reached through ``--scheduler`` may take to show its first worker."""
SPEC_SUFFIX = ".toml"
UMASK = os.umask(0o022)
os.umask(UMASK)  # read the process's umask (setting it back at once)
IN_PROCESS = "in process"
"""A point's compile record when its functions were already compiled in that worker by an earlier point."""


# ---------------------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class Axis:
    """One ``--param``: a pattern, its values and the parameters it matched in each case.

    Attributes
    ----------
    pattern : str
        As given (``"mesh.*.D"``); the name of the axis in the outputs.
    values : tuple of float
        The values, in the parameters' SI unit.
    names : dict
        Case → the qualified parameter names the pattern matched there.
    """

    pattern: str
    values: tuple[float, ...]
    names: dict[str, tuple[str, ...]] = field(default_factory=dict)


def parse_param(text: str) -> tuple[str, tuple[float, ...]]:
    """``"NAME=V1,V2,..."`` → (NAME, values). An :class:`InputError` (``--param``) says what is malformed."""
    example = "expected NAME=V1,V2,... with plain numbers in the parameter's SI unit, e.g. 'shaft.c=500,1000'"
    if not isinstance(text, str) or "=" not in text:
        raise InputError("--param", f"{text!r}: no '='; {example}")
    name, _, rest = text.partition("=")
    name = name.strip()
    if not name or any(c.isspace() for c in name):
        raise InputError("--param", f"{text!r}: the name before '=' is empty or holds spaces; {example}")
    items = [v.strip() for v in rest.split(",")]
    if not rest.strip() or any(not v for v in items):
        raise InputError("--param", f"{text!r}: an empty value in the list; {example}")
    values = []
    for v in items:
        try:
            x = float(v)
        except ValueError:
            raise InputError("--param", f"{text!r}: {v!r} is not a number; {example}") from None
        if not math.isfinite(x):
            raise InputError("--param", f"{text!r}: {v!r} is not a finite number; {example}")
        values.append(x)
    return name, tuple(values)


def kind_alias(system, name: str) -> str | None:
    """The kind-qualified alias ``<kind>.<block>.<local>`` of parameter ``name``, or None (a block without kind)."""
    block, _, _local = name.rpartition(".")
    kind = getattr(type(system.blocks.get(block)), "kind", None)
    return f"{kind}.{name}" if kind else None


def match_parameters(system, pattern: str) -> list[str]:
    """The parameters of ``system`` (free and derived) whose qualified name or kind alias matches ``pattern``."""
    names = list(system.p_names) + [n for n in system.derived if n not in system.p_names]
    out = []
    for n in names:
        alias = kind_alias(system, n)
        if fnmatch.fnmatchcase(n, pattern) or (alias is not None and fnmatch.fnmatchcase(alias, pattern)):
            out.append(n)
    return out


def close_names(system, pattern: str, n: int = 8) -> list[str]:
    """Parameter names and kind aliases near ``pattern`` (wildcards removed for the comparison)."""
    names = list(system.p_names)
    aliases = [a for a in (kind_alias(system, q) for q in names) if a]
    bare = pattern.replace("*", "").replace("?", "").replace("[", "").replace("]", "")
    return difflib.get_close_matches(bare, names + aliases, n=n, cutoff=0.4) or names[:n]


def resolve_axes(params: Sequence[str], systems: Mapping[str, Any]) -> list[Axis]:
    """Parse the ``--param`` texts and match each pattern in each case's system.

    Raises
    ------
    InputError
        ``--param``: malformed; a pattern that matches nothing in a case (close names listed); a derived
        parameter; a parameter two patterns set.
    """
    if not params:
        raise InputError("--param", "give at least one, e.g. --param 'shaft.c=500,1000'")
    axes: list[Axis] = []
    owner: dict[tuple[str, str], str] = {}
    for text in params:
        pattern, values = parse_param(text)
        if any(a.pattern == pattern for a in axes):
            raise InputError("--param", f"{pattern!r} is given twice; give each parameter once with all its values")
        names = {}
        for case, system in systems.items():
            hits = match_parameters(system, pattern)
            if not hits:
                kinds = sorted({k for b in system.blocks.values() if (k := getattr(type(b), "kind", None))})
                raise InputError(
                    "--param",
                    f"{pattern!r} matches no parameter of case '{case}' (patterns are matched against "
                    f"qualified names and '<kind>.<block>.<name>'; kinds here: {', '.join(kinds) or 'none'}); "
                    f"close names: {', '.join(close_names(system, pattern))}"
                    + ("; --case picks the cases to sweep" if len(systems) > 1 else ""),
                )
            derived = [h for h in hits if h in system.derived]
            if derived:
                src = "; ".join(f"{d} from {', '.join(system.derived[d])}" for d in derived)
                raise InputError(
                    "--param",
                    f"{pattern!r} matches derived parameters, which follow others at run time ({src}); "
                    "sweep the parameters they are derived from instead (or narrow the pattern)",
                )
            for h in hits:
                if (case, h) in owner:
                    raise InputError(
                        "--param", f"{h} (case '{case}') is matched by both {owner[case, h]!r} and {pattern!r}"
                    )
                owner[case, h] = pattern
            names[case] = tuple(hits)
        axes.append(Axis(pattern, values, names))
    return axes


def points_of(axes: Sequence[Axis], mode: str) -> list[dict[str, float]]:
    """The points, each {pattern: value}: ``"grid"`` (product, first axis slowest) or ``"zip"``.

    Raises
    ------
    InputError
        ``--zip`` with lists of unequal length; ``--grid`` with a value repeated in one list.
    """
    if mode == "zip":
        lengths = {a.pattern: len(a.values) for a in axes}
        if len(set(lengths.values())) > 1:
            raise InputError(
                "--zip",
                "the value lists must have equal lengths (point i takes the i-th value of each); got "
                + ", ".join(f"{p}: {n}" for p, n in lengths.items()),
            )
        return [dict(zip(lengths, vals)) for vals in zip(*(a.values for a in axes))]
    if mode != "grid":
        raise InputError("mode", f"expected 'grid' or 'zip', got {mode!r}")
    for a in axes:
        if len(set(a.values)) != len(a.values):
            raise InputError("--param", f"{a.pattern!r}: a value is repeated in {list(a.values)}; give each once")
    return [dict(zip((a.pattern for a in axes), vals)) for vals in itertools.product(*(a.values for a in axes))]


def expand(axes: Sequence[Axis], point: Mapping[str, float], case: str) -> dict[str, float]:
    """A point's values by qualified parameter name for one case."""
    return {name: float(point[a.pattern]) for a in axes for name in a.names[case]}


def check_points(axes: Sequence[Axis], points: Sequence[Mapping[str, float]], systems: Mapping[str, Any]) -> None:
    """Every point's values through ``System.parameters`` of every case (ranges, build-time constants and the
    derived parameters' ranges), on the client before anything runs.

    Raises
    ------
    InputError
        ``--param``, naming the pattern, the value and what the system said.
    """
    for case, system in systems.items():
        for i, point in enumerate(points):
            try:
                system.parameters(expand(axes, point, case))
            except InputError as err:
                where = next((a for a in axes if err.field in a.names[case]), None)
                given = f"{where.pattern}={point[where.pattern]:g}" if where else ", ".join(map(str, point.items()))
                raise InputError("--param", f"{given} (point {i}, case '{case}'): {err.field}: {err.message}") from None


# ---------------------------------------------------------------------------------------- the problem
@dataclass(frozen=True)
class ProblemRef:
    """How a worker finds the problem: a registered name, or a spec file's absolute path and the SHA-256 of its
    text (a worker refuses a file that differs, and a changed file is a new problem for the workers' cache)."""

    kind: str  # "problem" or "spec"
    ref: str
    digest: str = ""

    @staticmethod
    def of(text: str) -> ProblemRef:
        if text.endswith(SPEC_SUFFIX):
            path = Path(text).resolve()
            if not path.is_file():
                raise InputError(text, "spec file not found")
            return ProblemRef("spec", str(path), hashlib.sha256(path.read_bytes()).hexdigest())
        return ProblemRef("problem", text)

    def identity(self) -> str:
        """What a point's hash holds of the problem: the name, or the spec's path and the SHA-256 of its text."""
        return f"spec:{self.ref}:{self.digest}" if self.kind == "spec" else f"problem:{self.ref}"

    def load(self):
        """Build the problem (a spec is validated; its errors raise ``SpecError``).

        Raises
        ------
        InputError
            A spec file whose text is not the one the sweep was planned with (another file at that path on a
            worker's machine, or the file changed since).
        """
        if self.kind == "spec":
            from workbench.spec import load_spec

            here = hashlib.sha256(Path(self.ref).read_bytes()).hexdigest()
            if here != self.digest:
                raise InputError(
                    self.ref,
                    f"this spec file (SHA-256 {here[:12]}...) is not the one the sweep was started with "
                    f"({self.digest[:12]}...); workers need the same file at the same path",
                )
            return load_spec(self.ref)
        from workbench.problem import load_problem

        return load_problem(self.ref)


WORKER_PROBLEMS: dict[ProblemRef, object] = {}
"""Problems built in this process, by reference: a worker builds each once and reuses its systems (and the
compiled functions cached on them) for every point it runs."""


def worker_problem(ref: ProblemRef):
    """The problem for ``ref``, built on first use in this process (the client's checks build it there too:
    a serial run of the points and forked workers use that build)."""
    if ref not in WORKER_PROBLEMS:
        WORKER_PROBLEMS[ref] = ref.load()
    return WORKER_PROBLEMS[ref]


def case_system(problem, case: str):
    """``problem.system(case)``, or an InputError saying the problem cannot be swept."""
    if not callable(getattr(problem, "system", None)):
        raise InputError(
            "problem",
            f"{problem.name} has no system(case) method, which the sweep needs to check parameter names and "
            "ranges before it runs; it cannot be swept",
        )
    return problem.system(case)


# ---------------------------------------------------------------------------------------- one point
@dataclass(frozen=True)
class PointTask:
    """Everything a worker needs for one point (picklable: names, paths and numbers).

    Attributes
    ----------
    index : int
        Point number (the folder ``points/<NNN>``).
    folder : str
        Absolute path of the point's folder.
    problem : ProblemRef
    cases : tuple of str
    t_end, fs : float or None
        End time (s) and output rate (Hz); None: the problem's.
    point : dict
        {pattern: value} as the user gave them.
    params : dict
        Case → {qualified parameter name: value}.
    digest : str
        :func:`point_hash` of the above.
    """

    index: int
    folder: str
    problem: ProblemRef
    cases: tuple[str, ...]
    t_end: float | None
    fs: float | None
    point: dict[str, float]
    params: dict[str, dict[str, float]]
    digest: str


def point_hash(identity: str, cases, t_end, fs, params: Mapping[str, Mapping[str, float]]) -> str:
    """SHA-256 of the problem identity, cases, t_end (s), fs (Hz) and parameter values of a point."""
    data = {
        "problem": identity,
        "cases": list(cases),
        "t_end": t_end,
        "fs": fs,
        "params": {c: dict(sorted(p.items())) for c, p in params.items()},
    }
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def write_atomic(path: Path, write) -> None:
    """``write(tmp_path)`` into a temporary file beside ``path``, then ``os.replace`` it into place."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    os.chmod(tmp, 0o666 & ~UMASK)  # mkstemp makes it 0600; the final file gets the usual mode
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def compiled_origins(system, before: set[int]) -> list[str]:
    """``CompiledFunction.origin`` of the compiled functions cached on ``system`` that are not in ``before``
    (ids): what this point compiled (``built``), took from the disk cache (``loaded``) or found in the cache
    but had to rebuild (``rebuilt``)."""
    from workbench.codegen import CompiledFunction

    out = []
    for key in system.cached_keys():
        obj = system.cached(key, lambda: None)
        if isinstance(obj, CompiledFunction) and id(obj) not in before:
            out.append(obj.origin)
    return out


def compiled_ids(system) -> set[int]:
    from workbench.codegen import CompiledFunction

    return {id(o) for k in system.cached_keys() if isinstance(o := system.cached(k, lambda: None), CompiledFunction)}


def run_point(task: PointTask) -> dict:
    """Run one point on a worker (or in this process): every case with the point's parameters, then write
    ``results.h5`` and ``summary.json`` into the point's folder (atomically). Never raises for a failure of
    the point: the outcome says ``status`` ``"ok"`` or ``"failed"`` with the ``error``.

    Returns
    -------
    dict
        The point's summary as written (``status``, ``error``, ``params``, ``parameters``, ``summary``,
        ``wall_s`` in s, ``worker``, ``compiled`` per case, ``hash``).
    """
    t0 = time.perf_counter()
    folder = Path(task.folder)
    out: dict = {
        "index": task.index,
        "params": dict(task.point),
        "parameters": task.params,
        "problem": task.problem.ref,
        "cases": list(task.cases),
        "t_end_s": task.t_end,
        "fs_Hz": task.fs,
        "hash": task.digest,
        "status": "failed",
        "error": None,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "compiled": {},
        "summary": None,
    }
    try:
        problem = worker_problem(task.problem)
        runs = {}
        folder.mkdir(parents=True, exist_ok=True)
        streams = takes_keyword(problem.run, "recording")  # the runs stream into the point's file as they go
        stream = folder / ".results.h5.part"
        stream.unlink(missing_ok=True)
        for case in task.cases:
            system = case_system(problem, case)
            before = compiled_ids(system)
            # compressed on the worker's own thread: the other workers keep the other cores busy (with zlib,
            # background threads made a sweep of 8 points on 2 workers 25 % slower; with ISA-L a 7 s point records in 0.23 s)
            extra = {"recording": Recording(stream, group=case.replace("/", "|"), threads=0)} if streams else {}
            try:
                runs[case] = problem.run(case, t_end=task.t_end, fs=task.fs, params=task.params[case], **extra)
            finally:  # a run that fails has compiled (or loaded) its code too
                new = compiled_origins(system, before)
                out["compiled"][case] = new or [IN_PROCESS]
        out["summary"] = problem.summary(runs)
        if streams:
            os.replace(stream, folder / "results.h5")
        else:

            def save(tmp: Path) -> None:
                for case, res in runs.items():
                    res.save(tmp, group=case.replace("/", "|"))

            write_atomic(folder / "results.h5", save)
        out["status"] = "ok"
    except Exception as err:  # any failure of the point is recorded; the sweep goes on
        out["error"] = f"{type(err).__name__}: {err}"
        if not isinstance(err, WorkbenchError):
            out["traceback"] = traceback.format_exc(limit=8)
    out["wall_s"] = time.perf_counter() - t0
    try:
        from workbench.output_folder import strict_json

        folder.mkdir(parents=True, exist_ok=True)
        if out["status"] != "ok":
            (folder / "results.h5").unlink(missing_ok=True)  # an earlier point's result would not be this one's
            (folder / ".results.h5.part").unlink(missing_ok=True)
        text = strict_json(out)
        write_atomic(folder / "summary.json", lambda tmp: tmp.write_text(text))
    except Exception as err:
        out["status"], out["error"] = "failed", f"writing {folder} failed: {type(err).__name__}: {err}"
    return out


def probe_folder(folder: str, marker: str) -> str | None:
    """On a worker: None if it sees ``marker`` (a file the client wrote beside ``folder``: the output folder is
    the client's) and can write into ``folder`` (created if missing); else the reason."""
    if not Path(marker).is_file():
        return (
            f"{socket.gethostname()} does not see {marker}, which this machine wrote: --out must be on a "
            "filesystem the workers share, at the same path"
        )
    try:
        Path(folder).mkdir(parents=True, exist_ok=True)
        tempfile.NamedTemporaryFile(dir=folder, prefix=".probe-").close()
    except OSError as err:
        return f"{socket.gethostname()}: {err.strerror or err}"
    return None


# ---------------------------------------------------------------------------------------- metrics
def flatten(data, prefix: str = "") -> dict[str, object]:
    """Nested dicts and lists → {dotted key: leaf}; list items as ``key[i]``."""
    out: dict[str, object] = {}
    if isinstance(data, Mapping):
        for k, v in data.items():
            out |= flatten(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(data, (list, tuple)):
        for i, v in enumerate(data):
            out |= flatten(v, f"{prefix}[{i}]")
    else:
        out[prefix] = data
    return out


def is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def numeric_keys(summary) -> list[str]:
    """The flattened keys of a problem summary whose value is a number (or null: undefined for that run)."""
    flat = flatten(summary or {})
    return [k for k, v in flat.items() if (is_number(v) or v is None) and not k.startswith("undefined")]


def resolve_metrics(requested: Sequence[str], summary, cases: Sequence[str]) -> list[str]:
    """The ``--metric`` keys as keys of ``summary`` (a finished point's); with one case the case prefix may be
    left out.

    Raises
    ------
    InputError
        ``--metric``: a key that is not a number in the summary (close keys listed).
    """
    keys = numeric_keys(summary)
    out = []
    for key in requested:
        full = key if key in keys else (f"{cases[0]}.{key}" if len(cases) == 1 else key)
        if full not in keys:
            close = difflib.get_close_matches(key, keys, n=6, cutoff=0.5) or keys[:6]
            raise InputError(
                "--metric",
                f"{key!r} is not a numeric key of the points' summary (checked against the first finished "
                f"point); close keys: {', '.join(close)}",
            )
        out.append(full)
    return out


def point_metrics(summary, keys: Sequence[str]) -> dict[str, float | None]:
    flat = flatten(summary or {})
    out: dict[str, float | None] = {}
    for k in keys:
        v = flat.get(k)
        out[k] = float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None
    return out


def netcdf_text(text: str) -> str:
    """``text`` as netCDF3 stores it: ASCII, other characters as Python escapes (``Δ`` → ``\\u0394``;
    ``text.encode().decode("unicode_escape")`` undoes it). scipy's writer refuses what Latin-1 cannot
    encode, and readers take names as UTF-8."""
    return text.encode("ascii", "backslashreplace").decode("ascii")


def metrics_dataset(
    axes: Sequence[Axis],
    points: Sequence[Mapping[str, float]],
    rows: Sequence[dict],
    mode: str,
    keys: Sequence[str],
    attrs: Mapping[str, object],
):
    """The metrics as an :class:`xarray.Dataset`: dims = the patterns (``grid``) or ``point`` (``zip``);
    failed points and undefined figures NaN; ``ok`` (1/0) per point. Names with ``/`` get ``|``."""
    import numpy as np
    import xarray as xr

    def var_name(k: str) -> str:
        return netcdf_text(k.replace("/", "|"))

    def value(row, k):
        v = row["metrics"].get(k) if row["status"] == "ok" else None
        return np.nan if v is None else float(v)

    names = [*keys, "ok"]
    columns = {
        k: np.array([(1.0 if r["status"] == "ok" else 0.0) if k == "ok" else value(r, k) for r in rows], dtype=float)
        for k in names
    }
    coords: dict[str, object]
    if mode == "grid":
        dims: list[str] = [var_name(a.pattern) for a in axes]
        shape = [len(a.values) for a in axes]
        coords = {d: list(a.values) for d, a in zip(dims, axes)}
        data = {var_name(k): (dims, columns[k].reshape(shape), {"summary_key": netcdf_text(k)}) for k in names}
    else:
        coords = {"point": np.arange(len(points))}
        coords |= {var_name(a.pattern): ("point", [p[a.pattern] for p in points]) for a in axes}
        data = {var_name(k): (["point"], columns[k], {"summary_key": netcdf_text(k)}) for k in names}
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(
        {k: (netcdf_text(v) if isinstance(v, str) else v if isinstance(v, (int, float)) else json.dumps(v))
         for k, v in attrs.items()}
    )  # fmt: skip
    return ds


# ---------------------------------------------------------------------------------------- the sweep
@dataclass
class SweepPlan:
    """A checked sweep: what runs where (built by :func:`plan_sweep` before any work)."""

    problem: ProblemRef
    name: str
    cases: tuple[str, ...]
    t_end: float | None
    fs: float | None
    axes: list[Axis]
    mode: str
    points: list[dict[str, float]]
    tasks: list[PointTask]
    metrics: list[str]
    out: Path
    cases_left_out: dict[str, str] = field(default_factory=dict)
    """Cases of the problem not swept, each with why (only without ``--case``: a pattern matched nothing
    there, where other cases remain)."""


def cases_without_match(params: Sequence[str], systems: Mapping[str, Any]) -> dict[str, str]:
    """The cases in which some ``--param`` pattern matches no parameter, each with the first such pattern."""
    left: dict[str, str] = {}
    for case, system in systems.items():
        for text in params:
            pattern, _ = parse_param(text)
            if not match_parameters(system, pattern):
                left[case] = f"{pattern!r} matches no parameter of case '{case}'"
                break
    return left


def plan_sweep(
    source: str,
    params: Sequence[str],
    *,
    mode: str = "grid",
    cases: Sequence[str] | None = None,
    t_end: float | None = None,
    fs: float | None = None,
    metrics: Sequence[str] = (),
    out: str | Path | None = None,
) -> SweepPlan:
    """Load the problem on the client and check everything that can be checked before a run (module docstring).

    Raises
    ------
    InputError
        Naming the flag (``--param``, ``--case``, ``--zip``, ``--t-end``, ``--fs``, ...).
    SpecError
        A spec file that does not validate.
    """
    ref = ProblemRef.of(source)
    problem = worker_problem(ref)
    chosen = tuple(dict.fromkeys(cases)) if cases else tuple(problem.cases)
    for c in chosen:
        if c not in problem.cases:
            raise InputError(
                "--case", f"'{c}' is not a case of {problem.name}; valid cases are: {', '.join(problem.cases)}"
            )
    for flag, v in (("--t-end", t_end), ("--fs", fs)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise InputError(flag, f"expected a finite number > 0, got {v!r}")
    if hasattr(problem, "check_grid"):
        problem.check_grid(t_end, fs)
    systems = {c: case_system(problem, c) for c in chosen}
    left_out: dict[str, str] = {}
    if not cases and len(systems) > 1 and params:
        left_out = cases_without_match(params, systems)
        if len(left_out) < len(systems):  # (where no case remains, resolve_axes says why with close names)
            chosen = tuple(c for c in chosen if c not in left_out)
            systems = {c: systems[c] for c in chosen}
        else:
            left_out = {}
    axes = resolve_axes(params, systems)
    points = points_of(axes, mode)
    check_points(axes, points, systems)
    out_path = Path(out) if out is not None else Path("reports") / f"sweep-{problem.name}"
    out_path = out_path.resolve()
    identity = ref.identity()
    width = max(3, len(str(len(points) - 1)))
    tasks = []
    for i, pt in enumerate(points):
        per_case = {c: expand(axes, pt, c) for c in chosen}
        tasks.append(
            PointTask(
                index=i,
                folder=str(out_path / POINTS_DIR / f"{i:0{width}d}"),
                problem=ref,
                cases=chosen,
                t_end=t_end,
                fs=fs,
                point=dict(pt),
                params=per_case,
                digest=point_hash(identity, chosen, t_end, fs, per_case),
            )
        )
    return SweepPlan(ref, problem.name, chosen, t_end, fs, axes, mode, points, tasks, list(metrics), out_path, left_out)


def finished(task: PointTask) -> dict | None:
    """The point's earlier summary if it finished ``ok`` with the same hash (and its results file is there)."""
    folder = Path(task.folder)
    try:
        data = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    if data.get("status") == "ok" and data.get("hash") == task.digest and (folder / "results.h5").is_file():
        return data
    return None


@contextmanager
def signals_for_new_workers() -> Iterator[None]:
    """SIGINT ignored and SIGTERM at its default inside the block (main thread only), so worker processes
    started there inherit them: a Ctrl-C in the terminal then stops the sweep through this process (finished
    points kept, the cluster shut down) instead of killing the workers with a traceback each, and a forked
    worker does not inherit the CLI's handler that turns SIGTERM into a stop request (a spawned one would not
    have it either)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {signal.SIGINT: signal.signal(signal.SIGINT, signal.SIG_IGN)}
    previous[signal.SIGTERM] = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


WORKER_PROFILER = "distributed.worker.profile.enabled"
"""Dask setting of the workers' statistical profiler (off on the workers a sweep starts itself)."""

WORKER_MALLOC_TRIM = "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"
"""Dask setting of glibc's ``MALLOC_TRIM_THRESHOLD_`` for the worker processes (None: not set).

Dask sets it to 65536 so that workers return freed memory to the system at once. Setting it also
fixes glibc's mmap threshold at 128 KiB, so every larger array (a run's blocks of outputs, the
record's chunks) is mapped and faulted in anew each time: a start-up point took 9 % longer with it
(docs/sweeps.md). The workers a sweep starts itself run without it."""


START_METHOD = "distributed.worker.multiprocessing-method"
"""Dask setting of how a nanny starts its worker process (``spawn``, ``fork`` or ``forkserver``)."""
START_METHODS = ("spawn", "fork", "forkserver")


def worker_start_method() -> str:
    """How the local cluster of a sweep starts its workers, unless told: Dask's :data:`START_METHOD` where the
    user's Dask configuration names it (a YAML file or a ``DASK_*`` environment variable, or a
    ``dask.config.set`` to other than Dask's default ``spawn``); else ``fork`` on Linux and ``spawn`` elsewhere.

    A forked worker begins as a copy of the client after its checks: with its imports (some 0.8 s of a
    spawned worker's start for the kinelectric start-up) and the problem the checks built (its systems,
    :func:`worker_problem`; each worker compiles or loads the compiled run itself). Dask supports the fork
    start; the client's other threads (Dask's event loop, idle at that moment) do not exist in the fork. Not
    on macOS, where system libraries are not safe to use after a fork.
    """
    import dask

    named = dask.config.get(START_METHOD, default=None, config=dask.config.collect())
    if named is None and dask.config.get(START_METHOD, default="spawn") != "spawn":
        named = dask.config.get(START_METHOD)
    if named is not None:
        return str(named)
    return "fork" if sys.platform.startswith("linux") else "spawn"


class Engine:
    """A Dask client on a local cluster (``workers`` processes, one thread each) or on ``scheduler``.

    ``start_method`` (local cluster only): how the workers start, one of :data:`START_METHODS`; None:
    :func:`worker_start_method`. The one used is :attr:`start_method` (None on a scheduler's cluster).
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None, start_method: str | None = None):
        from dask.distributed import Client, LocalCluster

        check_start_method(start_method, scheduler)
        self.cluster = None
        self.start_method: str | None = None
        if scheduler:
            try:
                self.client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
            except ValueError as err:
                raise InputError(
                    "--scheduler", f"{scheduler!r} is not a scheduler address ({err}); expected tcp://host:port"
                ) from None
            except (OSError, TimeoutError) as err:
                raise InputError(
                    "--scheduler",
                    f"cannot reach a Dask scheduler at {scheduler} within {CONNECT_TIMEOUT_S:g} s "
                    f"({type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}); "
                    "start one with `dask scheduler` and give its tcp://host:port",
                ) from None
            try:
                self.client.wait_for_workers(1, timeout=WORKER_WAIT_S)
            except (TimeoutError, OSError):
                self.client.close()
                raise InputError(
                    "--scheduler",
                    f"the scheduler at {scheduler} has no workers after {WORKER_WAIT_S:g} s; "
                    f"start some with `dask worker {scheduler}`",
                ) from None
            self.address = scheduler
        else:
            import logging

            import dask

            n = 2 if workers is None else workers
            self.start_method = start_method or worker_start_method()
            # the workers inherit the signals' handling: Ctrl-C reaches the whole process group; and they run
            # without the statistical profiler, which samples the task thread's stack every 10 ms on the
            # worker's event loop (the start-up's points took 5 % longer with it), and without Dask's malloc
            # trim setting (9 %, docs/sweeps.md)
            settings = {WORKER_PROFILER: False, WORKER_MALLOC_TRIM: None, START_METHOD: self.start_method}
            with signals_for_new_workers(), dask.config.set(settings):
                self.cluster = LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    # (no dashboard; the scheduler's small HTTP server, health and metrics, on a free local
                    # port instead of Dask's 8787, which a second sweep or the user's own cluster may hold)
                    scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                    silence_logs=logging.CRITICAL,
                )
            self.client = Client(self.cluster)
            self.address = self.cluster.scheduler_address

    @property
    def workers(self) -> int:
        return len(self.client.scheduler_info().get("workers", {}))

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def check_start_method(value: str | None, scheduler: str | None) -> None:
    """``start_method`` is one of :data:`START_METHODS`, and only for the local cluster."""
    if value is None:
        return
    if scheduler:
        raise InputError("start_method", "applies to the local cluster only; a scheduler's workers are its owner's")
    if value not in START_METHODS:
        raise InputError("start_method", f"expected one of {', '.join(START_METHODS)}, got {value!r}")


def check_workers(value: int | None, scheduler: str | None) -> None:
    """``--workers`` is an integer >= 1, and only for the local cluster."""
    if value is None:
        return
    if scheduler:
        raise InputError("--workers", "applies to the local cluster only; with --scheduler the cluster has its own")
    if not isinstance(value, int) or value < 1:
        raise InputError("--workers", f"expected an integer >= 1, got {value!r}")


def run_sweep(plan: SweepPlan, engine: Engine, *, progress: bool = True) -> dict:
    """Run the plan's points that have not finished (resuming), write the sweep's files; return its summary.

    Raises
    ------
    InputError
        ``--out`` not writable by a worker; ``--metric`` unknown (found at the first finished point).
    """
    import dask
    from dask.distributed import wait

    from workbench import interrupts
    from workbench.output_folder import OutputFolder, strict_json

    t0 = time.perf_counter()
    with OutputFolder(plan.out) as folder:
        points_dir = str(plan.out / POINTS_DIR)
        with tempfile.NamedTemporaryFile(dir=plan.out, prefix=".sweep-probe-") as marker:
            bad = {w: r for w, r in engine.client.run(probe_folder, points_dir, marker.name).items() if r}
        if bad:
            raise InputError("--out", f"workers cannot write into {points_dir}: " + "; ".join(bad.values()))
        rows: list[dict | None] = [None] * len(plan.tasks)
        todo = []
        for task in plan.tasks:
            done = finished(task)
            if done is None:
                todo.append(task)
            else:
                rows[task.index] = done | {"skipped": True}
        keys: list[str] | None = None

        def settle_metrics(summary) -> None:
            nonlocal keys
            if keys is None and plan.metrics:
                keys = resolve_metrics(plan.metrics, summary, plan.cases)

        for r in rows:
            if r is not None:
                settle_metrics(r.get("summary"))
                break
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(
                total=len(plan.tasks),
                initial=len(plan.tasks) - len(todo),
                desc=f"sweep {plan.name}",
                unit="point",
                file=sys.stderr,
            )
        futures = {
            engine.client.submit(run_point, t, key=f"point-{t.index}-{t.digest[:12]}", pure=False): t for t in todo
        }
        pending = set(futures)
        try:
            while pending:
                try:
                    done_set, pending = wait(pending, timeout=0.5, return_when="FIRST_COMPLETED")
                except TimeoutError:  # nothing finished within 0.5 s: look for a requested stop, wait on
                    done_set = set()
                interrupts.check()
                for fut in done_set:
                    task = futures[fut]
                    try:
                        row = fut.result()
                    except Exception as err:  # the task itself died (a worker lost, ...)
                        row = {
                            "index": task.index,
                            "params": task.point,
                            "status": "failed",
                            "error": f"{type(err).__name__}: {err}",
                            "summary": None,
                            "wall_s": None,
                        }
                    row["skipped"] = False
                    rows[task.index] = row
                    if row["status"] == "ok":
                        settle_metrics(row["summary"])
                    if bar is not None:
                        bar.update(1)
        except KeyboardInterrupt:
            n = sum(r is not None and r["status"] == "ok" for r in rows)
            print(
                f"sweep stopped: {n} of {len(rows)} points had finished (points running then may finish too) in {points_dir}; "
                "the same command resumes from there",
                file=sys.stderr,
            )
            raise
        finally:
            for fut in pending:
                fut.cancel()
            if bar is not None:
                bar.close()
        assert all(r is not None for r in rows)
        final: list[dict] = [r for r in rows if r is not None]
        if keys is None and plan.metrics:  # no point finished to check them against: as given
            keys = list(plan.metrics)
        if keys is None:  # default: every numeric key of the finished points, in order of first appearance
            keys = list(dict.fromkeys(k for r in final if r["status"] == "ok" for k in numeric_keys(r["summary"])))
        entries = []
        for r in final:
            r["metrics"] = point_metrics(r.get("summary"), keys) if r["status"] == "ok" else {k: None for k in keys}
            entries.append(
                {
                    "params": r["params"],
                    "status": r["status"],
                    "error": r.get("error"),
                    "metrics": r["metrics"],
                    "wall_s": r.get("wall_s"),
                    "skipped": bool(r.get("skipped")),
                    "folder": f"{POINTS_DIR}/{Path(plan.tasks[r['index']].folder).name}",
                    "worker": r.get("worker"),
                    "compiled": r.get("compiled"),
                }
            )
        summary = {
            "engine": ENGINE,
            "workers": engine.workers,
            "scheduler": engine.address,
            "start_method": engine.start_method,
            "problem": plan.problem.ref,
            "cases": list(plan.cases),
            "cases_left_out": dict(plan.cases_left_out),
            "t_end_s": plan.t_end,
            "fs_Hz": plan.fs,
            "mode": plan.mode,
            "axes": {
                a.pattern: {"values": list(a.values), "parameters": {c: list(n) for c, n in a.names.items()}}
                for a in plan.axes
            },
            "metrics": keys,
            "wall_s": time.perf_counter() - t0,
            "points": entries,
        }
        ds = metrics_dataset(
            plan.axes,
            plan.points,
            final,
            plan.mode,
            keys,
            # not "mode": scipy's netCDF writer keeps global attributes as its own attributes (its file mode)
            {"problem": plan.problem.ref, "cases": list(plan.cases), "sweep_mode": plan.mode},
        )
        with interrupts.deferred_signals():
            # xarray takes a distributed lock (round trips to the scheduler) per variable while a Client is the
            # default scheduler: 4.3 s for the start-up's ~600 metrics; the numbers are in memory, no lock is needed
            try:
                with dask.config.set(scheduler="synchronous"):
                    ds.to_netcdf(str(folder.staging / "metrics.nc"), engine="scipy", format="NETCDF3_64BIT")
            except (OSError, ValueError, TypeError, UnicodeError) as err:  # the points' files and summary stay
                summary["metrics_nc_error"] = f"{type(err).__name__}: {err}"
                warnings.warn(
                    f"metrics.nc not written ({summary['metrics_nc_error']}); summary.json has the metrics",
                    stacklevel=2,
                )
            (folder.staging / "summary.json").write_text(strict_json(summary))
            summary["written"] = [str(p) for p in folder.commit()]
    return summary


def sweep(
    source: str,
    params: Sequence[str],
    *,
    mode: str = "grid",
    cases: Iterable[str] | None = None,
    t_end: float | None = None,
    fs: float | None = None,
    metrics: Sequence[str] = (),
    out: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
    notes: Callable[[str], None] | None = None,
    start_method: str | None = None,
) -> dict:
    """Plan (every check first), start the engine and run a sweep; returns the sweep's summary (module
    docstring; ``workbench sweep`` is this with flags). ``notes`` is called with each note on the plan before
    anything runs (a case left out); the summary holds them too. ``start_method``: how a local cluster's
    workers start (:class:`Engine`)."""
    check_workers(workers, scheduler)
    check_start_method(start_method, scheduler)
    plan = plan_sweep(
        source, params, mode=mode, cases=list(cases) if cases else None, t_end=t_end, fs=fs, metrics=metrics, out=out
    )
    from workbench.output_folder import OutputFolder

    OutputFolder(plan.out)  # --out checked (a file, not creatable, not writable) before the engine starts
    if notes is not None:
        for case, why in plan.cases_left_out.items():
            notes(f"case '{case}' left out: {why} (--case names the cases to sweep)")
    engine = Engine(workers, scheduler, start_method)
    try:
        return run_sweep(plan, engine, progress=progress)
    finally:
        engine.close()
