"""Where a run's outputs go: held in memory, or streamed to an HDF5 file as the run goes.

Every backend hands the :class:`Recorder` its output samples block by block, in
order (``buffer`` + ``commit``, or ``write``). The recorder

* checks each block for NaN/inf (``nonfinite="error"`` stops the run at the
  first bad sample with the samples before it kept; ``"warn"`` records where),
* counts how long and how far the table-clamping monitors were active,
* adds the external inputs of those samples, and
* passes the rows to its sink: memory (one preallocated array, the default),
  or a :class:`~workbench.result_file.ResultWriter` when the run was given a
  :class:`Recording` (then a run's memory is bounded by the block size, not by
  its length, and the result is read back lazily from the file).
"""

from __future__ import annotations

import fnmatch
import math
import mmap
import threading
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from workbench.errors import InputError
from workbench.result_file import COMPRESSIONS, ResultWriter
from workbench.results import Results, package_versions
from workbench.system import System

DTYPES = ("float64", "float32")
"""Storage types a recording may use."""


class TableClampWarning(UserWarning):
    """A table input left its grid during a run and was clamped to the grid's edge."""


class RunFailure(Exception):
    """Raised by a backend: ``kept`` output samples are complete; ``message`` says what failed."""

    def __init__(self, message: str, kept: int, detail: str = ""):
        self.message, self.kept, self.detail = message, int(kept), detail
        super().__init__(message)


@dataclass(frozen=True)
class Recording:
    """Stream a run's channels into a file as it goes (``simulate(..., recording=Recording(path))``).

    Attributes
    ----------
    path : str or Path
        HDF5 file. With ``group`` the run goes into that group and the file's
        other groups are kept; without, the file is replaced.
    group : str, optional
        Group of the file (e.g. the case's name).
    rates : dict
        Shell pattern of channel names → stored rate, Hz. A channel stored
        below the run's output rate ``fs`` is filtered and decimated
        (:mod:`workbench.decimation`); ``fs / rate`` must be a whole number.
        Where several patterns match a channel the last one given wins, so
        ``{"*": 1000, "carrier.torque": 16000}`` keeps one channel at 16 kHz.
        A pattern that matches no recorded channel is an error.
    dtype : str
        ``"float64"`` (default) or ``"float32"`` storage (about 7 significant digits).
    compression : str
        ``"gzip"`` (level 1, default), ``"lzf"`` (an h5py filter, larger; on the writing thread, so slower than the
        default gzip on its background threads) or ``"none"``.
    chunk : int
        Samples per HDF5 chunk of a channel.
    threads : int, optional
        Threads that compress gzip chunks (ISA-L's deflate) while the run goes on (default: up to 2, by
        the machine's cores); 0 compresses each chunk on the writing thread as it fills, for processes
        that already keep every core busy (a sweep's workers).
    """

    path: str | Path
    group: str | None = None
    rates: Mapping[str, float] = field(default_factory=dict)
    dtype: str = "float64"
    compression: str = "gzip"
    chunk: int = 16384
    threads: int | None = None

    def __post_init__(self):
        if self.dtype not in DTYPES:
            raise InputError("dtype", f"expected one of {', '.join(DTYPES)}, got {self.dtype!r}")
        if self.compression not in COMPRESSIONS:
            raise InputError("compression", f"expected one of {', '.join(COMPRESSIONS)}, got {self.compression!r}")
        if not (isinstance(self.chunk, int) and not isinstance(self.chunk, bool) and self.chunk >= 1):
            raise InputError("chunk", f"expected a whole number >= 1 of samples, got {self.chunk!r}")
        if self.threads is not None and not (
            isinstance(self.threads, int) and not isinstance(self.threads, bool) and self.threads >= 0
        ):
            raise InputError("threads", f"expected a whole number >= 0 of compression threads, got {self.threads!r}")
        if not isinstance(self.rates, Mapping):
            raise InputError("rates", f"expected a mapping of channel pattern to Hz, got {self.rates!r}")
        for pattern, rate in self.rates.items():
            if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not (math.isfinite(rate) and rate > 0):
                raise InputError(f"rates[{pattern!r}]", f"expected a rate in Hz > 0, got {rate!r}")

    def steps(self, names: list[str], fs: float) -> dict[str, int]:
        """Channel → decimation factor ``fs / rate`` for the channels stored below ``fs`` (Hz).

        Raises
        ------
        InputError
            ``rates[...]`` for a pattern matching no channel, a rate above
            ``fs`` or one that does not divide it.
        """
        out: dict[str, int] = {}
        for pattern, rate in self.rates.items():
            hits = fnmatch.filter(names, pattern)
            if not hits:
                shown = ", ".join(names[:30]) + (", ..." if len(names) > 30 else "")
                raise InputError(f"rates[{pattern!r}]", f"matches no recorded channel; the channels are: {shown}")
            q = fs / rate
            if q < 1 - 1e-9 or abs(q - round(q)) > 1e-9 * q:
                raise InputError(
                    f"rates[{pattern!r}]",
                    f"{rate:g} Hz must divide the output rate {fs:g} Hz by a whole number (fs / rate = {q:g})",
                )
            for n in hits:
                out[n] = int(round(q))
        return {n: q for n, q in out.items() if q > 1}

    def check_space(self, names: list[str], n: int, fs: float) -> None:
        """Refuse a run whose stored channels (``n`` samples at ``fs``, uncompressed) would not fit on the disk
        that holds :attr:`path` (HDF5 does not survive a full disk), saying how much it would need.

        Raises
        ------
        InputError
            ``t_end/fs`` with the size needed and the space free.
        """
        import shutil

        steps = self.steps(names, fs)
        width = 4 if self.dtype == "float32" else 8
        need = sum(width * (-(-n // steps.get(c, 1))) for c in names)
        folder = Path(self.path).resolve().parent
        while not folder.exists():
            folder = folder.parent
        free = shutil.disk_usage(folder).free
        if need > free:
            raise InputError(
                "t_end/fs",
                f"the run would store {need / 2**30:.3g} GiB ({n:,} samples x {len(names)} channels, before "
                f"compression) in {self.path}, where {free / 2**30:.3g} GiB are free; store fewer channels or at lower "
                "rates (rates=..., --store-rate), as float32, or split the run",
            )


SMALL_PAGES_FROM_BYTES = 4 * 2**20
"""Result arrays from this size on are mapped with small pages (:func:`result_array`)."""


def result_array(n: int, ny: int) -> np.ndarray:
    """An uninitialised (n × ny) float64 array, column-major, for a run's record.

    From :data:`SMALL_PAGES_FROM_BYTES` on, where the platform allows it, the memory is an
    anonymous private mapping advised ``MADV_NOHUGEPAGE``. numpy advises its large arrays
    ``MADV_HUGEPAGE``; where the kernel has to compact memory to find huge pages (Linux's
    default ``defrag=madvise``), the first touch of a fresh record then stalls: 1.2-1.5 s for the
    7 s start-up's 0.5 GB record against 0.2 s with small pages, measured on the 2-core machine
    (docs/performance.md). Small pages cost the same every time; huge ones, when free, saved at
    most 0.08 s there. The pages are then faulted in ahead of the run on a background thread
    (:func:`prefault_columns`).
    """
    nbytes = n * ny * 8
    if nbytes < SMALL_PAGES_FROM_BYTES or not hasattr(mmap, "MADV_NOHUGEPAGE"):
        return np.empty((n, ny), order="F")
    try:
        mapped = mmap.mmap(-1, nbytes, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    except OSError:  # no such mapping here (or no memory: then numpy says so)
        return np.empty((n, ny), order="F")
    try:
        mapped.madvise(mmap.MADV_NOHUGEPAGE)
    except OSError:  # a kernel without transparent huge pages: there is nothing to advise
        pass
    out = np.frombuffer(mapped, dtype=np.float64).reshape((n, ny), order="F")
    threading.Thread(target=prefault_columns, args=(mapped, out.ctypes.data, n, ny), daemon=True).start()
    return out


MADV_POPULATE_WRITE = 23
"""Linux's ``madvise`` advice (5.14 on) that faults pages in writable without touching them."""

PREFAULT_ROWS = 65536
"""Rows of every column a record's background prefault maps in per step (:func:`prefault_columns`)."""


def prefault_columns(keep, address: int, n: int, ny: int) -> None:
    """Fault a column-major (n × ny) float64 record's pages in, on this (background) thread.

    The run fills the record row block by row block, every column at once; its first touch of each page
    (a page fault and the kernel's zeroing, 0.15 s for the 7 s start-up's 0.5 GB) then stops the run.
    Here the pages are mapped ahead of it, step by step in the same order (rows ``PREFAULT_ROWS`` at a
    time, every column), with ``MADV_POPULATE_WRITE`` through libc, which releases the GIL; a page the run
    has written already is left as it is. Where the advice is not known (older kernels, other systems)
    it stops at once and the run touches the pages itself. ``keep``: the mapping, alive until done."""
    import ctypes

    try:
        madvise = ctypes.CDLL(None, use_errno=True).madvise
    except (OSError, AttributeError):
        return
    madvise.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int]
    page = mmap.PAGESIZE
    for r0 in range(0, n, PREFAULT_ROWS):
        rows = min(PREFAULT_ROWS, n - r0)
        for c in range(ny):
            start = address + 8 * (c * n + r0)
            lo = start - start % page
            hi = start + 8 * rows
            if madvise(lo, hi - lo, MADV_POPULATE_WRITE) != 0:
                return
    del keep


class MemorySink:
    """All rows in one preallocated array (time × channel, column-major: each channel contiguous, so the
    result's channels are views of it, not copies), the inputs beside it."""

    def __init__(self, n_out: int, ny: int):
        self.Y = result_array(n_out, ny)

    def buffer(self, k: int, m: int) -> np.ndarray:
        return self.Y[k : k + m]

    def commit(self, k: int, m: int, U: np.ndarray) -> None:
        pass  # the rows are in place; the inputs are the setup's


class StreamSink:
    """Rows appended to a :class:`ResultWriter`; a scratch buffer for the backends to fill."""

    def __init__(self, writer: ResultWriter, ny: int):
        self.writer = writer
        self.scratch = np.empty((0, ny))

    def buffer(self, k: int, m: int) -> np.ndarray:
        if self.scratch.shape[0] < m:
            self.scratch = np.empty((m, self.scratch.shape[1]))
        return self.scratch[:m]

    def commit(self, k: int, m: int, U: np.ndarray) -> None:
        self.writer.append(np.hstack([self.scratch[:m], U.T]) if U.size else self.scratch[:m])


class Recorder:
    """The recorded outputs of a run (module docstring); ``done`` rows are complete."""

    def __init__(self, setup, recording: Recording | None = None, nonfinite: str = "error"):
        self.setup = setup
        self.recording = recording
        self.nonfinite_mode = nonfinite
        s = setup.system
        self.names = [s.y_names[j] for j in setup.y_index]
        ny = len(self.names)
        col = {n: i for i, n in enumerate(self.names)}
        self.clamp_names = [n for n in s.clamp_outputs if n in col]
        self.clamp_cols = np.array([col[n] for n in self.clamp_names], dtype=np.intp)
        self.clamp_count = np.zeros(len(self.clamp_names), dtype=np.int64)
        """Samples at which each clamp monitor was > 0."""
        self.clamp_max = np.zeros(len(self.clamp_names))
        """Each clamp monitor's largest value (a block's maximum counts only where it is a number)."""
        self.first_bad: tuple[int, str] | None = None
        self.sink: MemorySink | StreamSink
        if recording is None:
            self.sink = MemorySink(setup.n_out, ny)
        else:
            units = [s.y_signals[j].unit for j in setup.y_index] + [u.unit for u in s.u_signals]
            channels = list(zip(self.names + list(s.u_names), units))
            steps = recording.steps([n for n, _ in channels], setup.fs)
            Path(recording.path).parent.mkdir(parents=True, exist_ok=True)
            writer = ResultWriter(
                recording.path,
                recording.group,
                channels,
                setup.fs,
                steps,
                dtype=recording.dtype,
                chunk=recording.chunk,
                compression=recording.compression,
                threads=recording.threads,
            )
            self.sink = StreamSink(writer, ny)
        self.done = 0
        self.record_s = 0.0
        """Wall time spent recording (checks, inputs, filtering, writing), s."""
        self.write(0, setup.first_outputs()[None, :])

    def buffer(self, k: int, m: int) -> np.ndarray:
        """A writable (m × channels) block for rows k … k+m−1, to fill and then :meth:`commit`."""
        return self.sink.buffer(k, m)

    def write(self, k: int, block: np.ndarray, finite: bool = False) -> None:
        """Copy rows k … k+len(block)−1 in and commit them (checked on ``block`` itself, which is
        contiguous where the buffer's rows are strided). ``finite=True``: the caller has proved every
        value of ``block`` finite (a finite sum of them, made as they were computed), so the NaN check
        is not repeated where the record's type is the block's (elsewhere the record's rows are checked:
        a float32 record can overflow)."""
        m = len(block)
        self.buffer(k, m)[...] = block
        self._commit(k, m, block, proven_finite=finite)

    def commit(self, k: int, m: int) -> None:
        """Rows k … k+m−1 of the buffer are final: check them, record them.

        Raises
        ------
        RunFailure
            With ``nonfinite="error"``, at the first NaN or infinite value; the rows before it are kept.
        """
        self._commit(k, m, None)

    def _commit(self, k: int, m: int, values: np.ndarray | None, proven_finite: bool = False) -> None:
        """:meth:`commit`, the check done on ``values`` where they are the rows' numbers in the rows' type (a
        float32 record can overflow to inf where the float64 values did not), and not at all where they are
        proven finite in that type."""
        if k != self.done:
            raise RuntimeError(f"rows must be committed in order: got row {k}, expected {self.done}")
        if m <= 0:
            return
        rows = self.sink.buffer(k, m)
        same_type = values is not None and values.dtype == rows.dtype
        probe = values if values is not None and same_type else rows  # (spelled out for the type checker)
        # a NaN or an infinity anywhere makes the sum non-finite (finite values that overflow it only cost
        # the exact check): summing is several times cheaper than testing every value
        with np.errstate(invalid="ignore", over="ignore"):
            total = np.sum(probe) if self.first_bad is None and not (proven_finite and same_type) else 0.0
        if not np.isfinite(total):
            bad = ~np.isfinite(rows)
            if bad.any():
                r = int(np.argmax(bad.any(axis=1)))
                self.first_bad = (k + r, self.names[int(np.argmax(bad[r]))])
                if self.nonfinite_mode == "error":
                    self._record(k, r, rows)
                    kept = max(k + r, 1)
                    message = f"output '{self.first_bad[1]}' is not finite (NaN or inf) at t = {(k + r) / self.setup.fs:.6g} s"
                    raise RunFailure(message, kept)
        self._record(k, m, rows)

    def _record(self, k: int, m: int, rows: np.ndarray) -> None:
        if m <= 0:
            return
        t0 = time.perf_counter()
        if len(self.clamp_cols):  # all monitors at once: a Python loop of two reductions each cost more
            v = rows[:m, self.clamp_cols]
            self.clamp_count += np.count_nonzero(v > 0.0, axis=0)
            top = np.max(v, axis=0)
            self.clamp_max = np.where(top > self.clamp_max, top, self.clamp_max)  # NaN > x is False: kept
        self.sink.commit(k, m, self.setup.inputs(k, k + m))
        self.done = k + m
        self.record_s += time.perf_counter() - t0

    def clamping(self, n: int) -> dict:
        """How long and how far each clamp monitor was active over ``n`` samples (see :func:`table_clamping`)."""
        dt = 1.0 / self.setup.fs
        return {
            name: {"fraction": int(c) / n, "duration_s": int(c) * dt, "max": float(top)}
            for name, c, top in zip(self.clamp_names, self.clamp_count, self.clamp_max)
            if c
        }

    def results(
        self, options: dict, stats: dict, wall: float, kept: int | None = None, failed: str | None = None
    ) -> Results:
        """The result of the first ``kept`` samples (all by default; at most the rows done)."""
        s = self.setup
        n = self.done if kept is None else min(kept, self.done)
        if n < self.done and isinstance(self.sink, StreamSink):
            raise RuntimeError(f"a streamed run keeps its {self.done} committed rows, not {n}")
        clamping = self.clamping(n)
        stats = dict(stats) | {"record_s": self.record_s}
        meta = run_meta(s.system, s.p, options, stats, wall, n, s.meta, failed, clamping)
        if self.first_bad is not None and self.nonfinite_mode == "warn":
            meta["nonfinite"] = {"first_channel": self.first_bad[1], "first_time_s": self.first_bad[0] / s.fs}
        if clamping:
            warn_clamping(clamping, {n_: s.system.y_signals[s.system.index("y", n_)].unit for n_ in clamping})
        if isinstance(self.sink, StreamSink):
            rec = self.recording
            assert rec is not None
            self.sink.writer.close(meta)
            return Results.load(rec.path, rec.group)
        data = {name: self.sink.Y[:n, i] for i, name in enumerate(self.names)}  # contiguous views
        units = {name: s.system.y_signals[j].unit for name, j in zip(self.names, s.y_index)}
        U = s.inputs(0, n)
        for i, sig in enumerate(s.system.u_signals):
            data[sig.name] = U[i]
            units[sig.name] = sig.unit
        return Results(s.times(0, n), data, units, meta)

    def abandon(self) -> None:
        """Close a streamed file after an error the run front did not turn into a result."""
        if isinstance(self.sink, StreamSink):
            self.sink.writer.abandon()


STATS_KEYS = ("wall_time_s", "output_samples", "steps", "rhs_evaluations", "integrator_calls", "record_s")
"""Statistics every run reports (``None`` where a backend cannot count one); ``record_s`` is the part of the wall
time spent recording (checks, inputs, filtering, writing a streamed file)."""


def run_meta(
    system: System,
    p,
    solver: dict,
    stats: dict,
    wall: float,
    n: int,
    meta: Mapping | None,
    failed: str | None = None,
    clamping: dict | None = None,
) -> dict:
    """The one metadata layout of a run: system, parameters, solver, stats, versions, derived values, failure."""
    from workbench.solvers.base import derived_values

    full = {k: None for k in STATS_KEYS} | dict(stats) | {"wall_time_s": wall, "output_samples": n}
    m = {
        "system": system.name,
        "parameters": {
            name: {"value": float(p[i]), "unit": s.unit}
            for i, (name, s) in enumerate(zip(system.p_names, system.p_signals))
        },
        "solver": solver,
        "stats": full,
        "versions": package_versions(),
    }
    if system.derived:
        m["derived_parameters"] = derived_values(system, p)
    if failed:
        m["failed"] = failed
    if clamping:
        m["table_clamping"] = clamping
    m.update(meta or {})
    return m


def warn_clamping(clamping: dict, units: Mapping[str, str]) -> None:
    """One :class:`TableClampWarning` naming the worst clamped channel."""
    worst = max(clamping, key=lambda k: clamping[k]["fraction"])
    warnings.warn(
        f"table inputs outside their grid were clamped in {len(clamping)} channel(s); worst {worst}: "
        f"{100 * clamping[worst]['fraction']:.3g} % of the samples ({clamping[worst]['duration_s']:.4g} s), "
        f"by up to {clamping[worst]['max']:.4g} {units.get(worst, '')} (see Results.meta['table_clamping'])",
        TableClampWarning,
        stacklevel=5,
    )
