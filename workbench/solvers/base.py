"""What every transient run shares: the output grid, the inputs, the start state, results, stats and failures.

A run (:func:`workbench.solvers.simulate`) is

1. a :class:`RunSetup` made once: the output grid ``0, 1/fs, …, t_end``,
   the parameter vector, the scaled start state, the external inputs on
   the grid (value for sample k held on (t_{k−1}, t_k]) and the recorded
   output channels;
2. a backend that integrates and hands the outputs of every sample, block
   by block, to a :class:`~workbench.solvers.recording.Recorder` (held in
   memory, or streamed to a file);
3. one :class:`~workbench.results.Results` layout, with the same metadata
   and statistics keys for every backend.

The output grid and the inputs are never held whole unless the result is:
``setup.times(k0, k1)`` and ``setup.inputs(k0, k1)`` give a block of them.

A backend that fails raises :class:`RunFailure` with the number of samples
it completed; the front turns that into a
:class:`~workbench.errors.SolverError` that says when and why and carries
the result up to there.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import math
import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from workbench.checks import is_real
from workbench.errors import InputError, unknown_name
from workbench.solvers.recording import Recorder, Recording
from workbench.system import System

InputValue = float | Callable[[np.ndarray], np.ndarray]
"""An external input: a constant, or a function of the time grid (s) giving the value at each sample."""


@dataclass(frozen=True)
class BackendOptions:
    """Base of the backends' option sets; each is a frozen dataclass with its own fields."""

    name = "backend"

    def record(self) -> dict:
        """The settings as stored in a result's metadata."""
        return {"solver": self.name, **dataclasses.asdict(self)}

    def record_at(self, fs: float) -> dict:
        """The settings as stored with a run at the output rate ``fs`` (Hz)."""
        return self.record()

    def run(self, setup: RunSetup, rec: Recorder, progress) -> dict:  # pragma: no cover - abstract
        """Integrate ``setup`` into ``rec``; return the statistics (raise :class:`RunFailure` on failure)."""
        raise NotImplementedError

    def check_setup(self, setup: RunSetup) -> None:
        """Raise :class:`InputError` if this backend cannot run on ``setup``'s grid (checked before anything is
        recorded; default: every grid)."""

    def check_system(self, system: System) -> None:
        """Raise :class:`InputError` if this backend cannot run ``system`` (default: continuous backends)."""
        holds = [n for n, b in system.blocks.items() if getattr(b, "is_sample_hold", False)]
        if holds or system.digital_blocks:
            raise InputError(
                "solver",
                f"'{self.name}' integrates a continuous system, but the system has digital "
                f"controllers {system.digital_blocks} and sample-and-holds {holds}; run it with "
                "solver=Sampled(rate=..., inner=...)",
            )


def positive(field_name: str, value, *, allow_inf: bool = False) -> float:
    """``value`` as a float > 0 (finite unless ``allow_inf``), or an :class:`InputError` naming the field."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(field_name, f"must be a number > 0, got {value!r}") from None
    if not (v > 0 and (allow_inf or math.isfinite(v))):
        raise InputError(field_name, f"must be a {'' if allow_inf else 'finite '}number > 0, got {value!r}")
    return v


def whole(field_name: str, value, low: int = 1) -> int:
    """``value`` as an int >= ``low``, or an :class:`InputError` naming the field."""
    if not is_real(value) or not math.isfinite(value) or int(value) != value or value < low:
        raise InputError(field_name, f"must be a whole number >= {low}, got {value!r}")
    return int(value)


MEMORY_BUDGET_ENV = "WORKBENCH_MEMORY_BUDGET"
"""Environment variable: the largest result a run may hold in memory, in bytes or with a unit (``"8GiB"``)."""


def memory_budget() -> float:
    """The result-size budget in bytes: ``$WORKBENCH_MEMORY_BUDGET``, else half the machine's memory."""
    text = os.environ.get(MEMORY_BUDGET_ENV, "").strip()
    if text:
        units = {"": 1, "B": 1, "KIB": 2**10, "MIB": 2**20, "GIB": 2**30, "TIB": 2**40, "KB": 1e3, "MB": 1e6, "GB": 1e9}
        number = text.rstrip("KMGTiBb ")
        unit = text[len(number) :].strip().upper()
        try:
            value = float(number) * units[unit]
        except (ValueError, KeyError):
            raise InputError(MEMORY_BUDGET_ENV, f"expected bytes or a size such as '8GiB', got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise InputError(MEMORY_BUDGET_ENV, f"expected a size > 0, got {text!r}")
        return value
    try:
        return 0.5 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 8 * 2**30


def sample_count(t_end: float, fs: float) -> int:
    """The number of output intervals ``t_end · fs`` (checked; see :func:`output_grid`)."""
    if not (is_real(t_end) and math.isfinite(t_end) and t_end > 0):
        raise InputError("t_end", f"end time must be a finite number > 0 s, got {t_end!r}")
    if not (is_real(fs) and math.isfinite(fs) and fs > 0):
        raise InputError("fs", f"sampling rate must be a finite number > 0 Hz, got {fs!r}")
    n = float(t_end) * float(fs)
    if not math.isfinite(n):
        raise InputError("t_end/fs", f"t_end · fs = {n!r} samples is not a finite number")
    if round(n) < 1 or abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise InputError(
            "fs", f"t_end · fs = {n!r} must be a whole number of samples >= 1 (t_end = {t_end!r} s, fs = {fs!r} Hz)"
        )
    return int(round(n))


def check_result_size(n_samples: int, n_channels: int, t_end: float, fs: float) -> None:
    """Refuse a run whose result would not fit the memory budget, saying how much it would need."""
    need = 8.0 * (n_samples + 1) * (n_channels + 1)
    budget = memory_budget()
    if need > budget:
        raise InputError(
            "t_end/fs",
            f"the run would hold {need / 2**30:.3g} GiB of results ({n_samples + 1:,} samples x {n_channels} "
            f"channels at t_end = {t_end:g} s, fs = {fs:g} Hz), more than the budget of {budget / 2**30:.3g} GiB; "
            f"record fewer channels, lower fs, split the run, or raise ${MEMORY_BUDGET_ENV}",
        )


def output_grid(t_end: float, fs: float) -> np.ndarray:
    """The output times 0, 1/fs, …, t_end (s); t_end must be a whole number of samples.

    Raises
    ------
    InputError
        ``t_end`` if <= 0 or not finite; ``fs`` if <= 0, or if t_end · fs is
        not (within 1e-9) a whole number >= 1.
    """
    n = sample_count(t_end, fs)
    check_result_size(n, 0, t_end, fs)  # the grid alone must fit
    return np.arange(n + 1) / fs


INPUT_BLOCK = 1 << 16
"""Samples per block when inputs are evaluated (or checked) for a run whose result is not held in memory."""


def inputs_at(system: System, inputs: Mapping[str, InputValue] | None, t_left: np.ndarray) -> np.ndarray:
    """External inputs of the samples whose intervals start at the times ``t_left`` (s), shape (nu, n): each
    input's constant, or its function of time evaluated there; the others their port default.

    Raises
    ------
    InputError
        For an unknown input (the valid ones are listed), a value of the wrong
        shape, or NaN/infinite values (naming the input and the first time).
    """
    n = len(t_left)
    U = np.repeat(system.u_default[:, None], n, axis=1)
    index = {name: i for i, name in enumerate(system.u_names)}
    for name, value in (inputs or {}).items():
        if name not in index:
            raise unknown_name("input", name, index)
        v = value(t_left) if callable(value) else value
        try:
            v = np.broadcast_to(np.asarray(v, dtype=float), (n,))
        except (TypeError, ValueError):
            raise InputError(name, f"expected a number or one value per output sample ({n}), got {value!r}") from None
        bad = ~np.isfinite(v)
        if bad.any():
            raise InputError(name, f"input holds NaN or infinite values (first at t = {t_left[np.argmax(bad)]:.6g} s)")
        U[index[name]] = v
    return U


def input_block(system: System, inputs: Mapping[str, InputValue] | None, k0: int, k1: int, fs: float) -> np.ndarray:
    """External inputs at output samples k0 … k1−1 of the grid k / fs, shape (nu, k1 − k0) (:func:`inputs_at`).

    Column k holds on (t_{k−1}, t_k] and takes its value at the left end
    t_{k−1} (t_0 for k = 0). A function of time is evaluated on the block's
    left ends only, so it must be pointwise (vectorised, each value depending
    on its own time).
    """
    return inputs_at(system, inputs, np.maximum(np.arange(k0, k1) - 1, 0) / fs)


def input_matrix(system: System, inputs: Mapping[str, InputValue] | None, t_grid: np.ndarray) -> np.ndarray:
    """External inputs on the time grid ``t_grid`` (s), shape (nu, n); column k holds on (t_{k−1}, t_k] and
    takes its value at t_{k−1} (:func:`inputs_at`)."""
    t_grid = np.asarray(t_grid, dtype=float)
    return inputs_at(system, inputs, np.concatenate([t_grid[:1], t_grid[:-1]]))


def output_selection(system: System, channels: Iterable[str] | None) -> list[int]:
    """Indices of the outputs to record: all (``None``) or those matching the names or
    shell-style patterns in ``channels`` (``"gear.*.force"``), in the system's order.
    States, algebraic variables and table-clamping monitors are always
    recorded (they make a result a complete operating-point record for
    :mod:`linearize`, and feed the clamping report).

    Raises
    ------
    InputError
        ``channels`` for a name or pattern that matches no output.
    """
    names = system.y_names
    if channels is None:
        return list(range(len(names)))
    if isinstance(channels, str):
        raise InputError("channels", f"expected a list of names or patterns, got the string {channels!r}")
    keep = set(system.clamp_outputs) | set(system.x_names) | set(system.z_names)
    for pat in channels:
        hits = fnmatch.filter(names, pat)
        if not hits:
            raise unknown_name("output channel", pat, names)
        keep.update(hits)
    return [i for i, n in enumerate(names) if n in keep]


@dataclass
class RunSetup:
    """Everything a backend needs for one run (all numbers in the solver's form: x, z scaled).

    The output grid is t_k = k / fs, k = 0 … n_out − 1. ``U`` holds the inputs
    of every sample when the result is kept in memory; a streamed run
    evaluates them block by block (:meth:`inputs`).
    """

    system: System
    fs: float
    n_out: int
    p: np.ndarray
    x0: np.ndarray
    input_values: Mapping[str, InputValue]
    y_index: list[int]
    meta: dict = field(default_factory=dict)
    U: np.ndarray | None = None
    last_block: tuple[int, int, np.ndarray] | None = field(default=None, repr=False)
    """The inputs of the block asked for last (a backend and the recorder both ask for each block)."""

    @property
    def dt(self) -> float:
        """Output step, s."""
        return 1.0 / self.fs

    @property
    def t_end(self) -> float:
        """End time, s."""
        return self.time(self.n_out - 1)

    def time(self, k: int) -> float:
        """Time of output sample k, s."""
        return float(np.float64(k) / self.fs)

    def times(self, k0: int, k1: int) -> np.ndarray:
        """Times of output samples k0 … k1−1, s."""
        return np.arange(k0, k1) / self.fs

    def inputs(self, k0: int, k1: int) -> np.ndarray:
        """External inputs of output samples k0 … k1−1, (nu × (k1 − k0)); see :func:`input_block`."""
        if self.U is not None:
            return self.U[:, k0:k1]
        if self.last_block is None or self.last_block[:2] != (k0, k1):
            self.last_block = (k0, k1, input_block(self.system, self.input_values, k0, k1, self.fs))
        return self.last_block[2]

    def first_input(self) -> np.ndarray:
        """Inputs acting right after t = 0 (those of the first interval)."""
        return self.inputs(1, 2)[:, 0] if self.n_out > 1 else self.inputs(0, 1)[:, 0]

    def first_outputs(self, u0: np.ndarray | None = None) -> np.ndarray:
        """The recorded outputs at t = 0, with consistent algebraic variables."""
        s = self.system
        u0 = self.first_input() if u0 is None else u0
        z0 = s.consistent_z(0.0, self.x0, self.p, u0)
        return np.asarray(s.output_function(0.0, self.x0, z0, self.p, u0)).ravel()[self.y_index]


def make_setup(
    system: System, t_end: float, fs: float, params, inputs, x0, channels, meta, recording: Recording | None = None
) -> RunSetup:
    """Check the arguments of a run and build its :class:`RunSetup` (InputError naming the field).

    A result held in memory must fit the memory budget, and its inputs are
    evaluated once; a streamed one (``recording``) has its inputs checked
    block by block here, before anything runs, and evaluated again as the run goes.
    """
    y_index = output_selection(system, channels)
    n = sample_count(t_end, fs)
    if recording is None:
        check_result_size(n, len(y_index) + len(system.u_names), t_end, fs)
    else:
        recording.check_space([system.y_names[j] for j in y_index] + list(system.u_names), n + 1, fs)
    p = system.parameters(params)
    x = system.start_state(x0, p) / system.x_scale
    inputs = dict(inputs or {})
    fs = float(fs)
    if recording is None:
        U = input_block(system, inputs, 0, n + 1, fs)
    else:
        U = None
        for k0 in range(0, n + 1, INPUT_BLOCK):
            input_block(system, inputs, k0, min(n + 1, k0 + INPUT_BLOCK), fs)
    return RunSetup(system, fs, n + 1, p, x, inputs, y_index, dict(meta or {}), U)


def derived_values(system: System, p: np.ndarray) -> dict:
    """Values of the system's derived parameters at the parameter vector ``p``."""
    import casadi as ca

    def build():
        exprs = []
        for q in system.derived:
            exprs.append(system.derived_expression(q))
        return ca.Function("derived", [system.p], [ca.vertcat(*exprs)])

    vals = np.asarray(system.cached("derived_values", build)(p)).ravel()
    return {q: {"value": float(v), "derived_from": list(system.derived[q])} for q, v in zip(system.derived, vals)}


def evaluate_without_states(setup: RunSetup, rec: Recorder) -> dict:
    """A system with no states: its outputs are functions of time and inputs; evaluated at every sample."""
    s = setup.system
    for k in range(1, setup.n_out):
        u = setup.inputs(k, k + 1)[:, 0]
        z = s.consistent_z(setup.time(k), setup.x0, setup.p, u)
        rec.write(k, np.asarray(s.output_function(setup.time(k), setup.x0, z, setup.p, u)).ravel()[setup.y_index][None])
    return {"integrator_calls": 0, "steps": 0, "rhs_evaluations": 0}


def first_line(e: Exception) -> str:
    """The solver's own verdict from a CasADi error, e.g. 'IDASolve returned "IDA_TOO_MUCH_WORK"'."""
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    for ln in reversed(lines):
        if "returned" in ln or "failed" in ln.lower():
            return ln.split(": ", 1)[-1] if "returned" in ln else ln
    return lines[-1] if lines else type(e).__name__
