"""Result files written while a run goes, and read back lazily.

Layout of a streamed run (format :data:`STREAM_FORMAT`), one HDF5 group per run:

* group attributes ``format``, ``meta`` (JSON), ``channels`` (JSON list, the
  channel order), ``fs_Hz`` (the run's output rate) and ``samples`` (output
  samples of the run, t = 0 … t_end);
* ``channels/step<q>``: the channels stored every ``q``-th output sample, as
  one 2-D dataset (stored samples × channels) with attributes ``names`` and
  ``units`` (JSON lists, its columns), ``first_index`` and ``step`` = q: stored
  sample k is the run's output sample ``first_index + k · q``, at the time
  ``(first_index + k · q) / fs_Hz`` (the time is not stored, it is exact).
  It is chunked one channel wide (``chunk`` samples × 1) and compressed, so a
  channel is read without touching the others, and a block of the run is
  written in one call. A channel stored at a lower rate (q > 1) was filtered
  (:mod:`workbench.decimation`); ``float32`` storage is the dataset's type.

:class:`ResultWriter` appends blocks of rows as the run delivers them, so a
run's memory is bounded by its block size, not by its length.
:class:`FileChannels` is the read side: a mapping that loads a channel when it
is asked for (and only the index range of a window), keeping a few recently
used channels in a bounded cache.
"""

from __future__ import annotations

import json
import os
from collections import OrderedDict, deque
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from isal import isal_zlib

from workbench.decimation import Decimator
from workbench.errors import InputError, unknown_name

STREAM_FORMAT = "drivetrain-workbench results 2"
"""Format attribute of a streamed result group (time defined by index grids)."""

CACHE_BYTES = 128 * 2**20
"""Bytes of recently read channels a lazily read result keeps in memory."""

COMPRESSION_OPTIONS: dict[str, dict] = {
    "gzip": {"compression": "gzip", "compression_opts": 1, "shuffle": True},
    "lzf": {"compression": "lzf", "shuffle": True},
    "none": {},
}
"""h5py dataset options of each compression a recording may use."""
COMPRESSIONS = tuple(COMPRESSION_OPTIONS)


@dataclass(frozen=True)
class Grid:
    """Where a stored channel's samples sit on the run's output grid: indices first, first+step, … (length)."""

    first: int
    step: int
    length: int

    def times(self, fs: float) -> np.ndarray:
        """The stored samples' times, s (index / fs, exact as the run's own grid)."""
        return np.arange(self.first, self.first + self.step * self.length, self.step)[: self.length] / fs

    def index_range(self, i0: int, i1: int) -> tuple[int, int]:
        """Stored samples k0 <= k < k1 whose run index lies in [i0, i1)."""
        k0 = max(0, -(-(i0 - self.first) // self.step))
        k1 = min(self.length, max(0, -(-(i1 - self.first) // self.step)))
        return k0, max(k0, k1)


class ResultWriter:
    """Append a run's channels to one group of an HDF5 file as the run goes (module docstring).

    Parameters
    ----------
    path, group
        File and group (``None``: the file's root; an existing group of that
        name is replaced, other groups are kept).
    channels : list of (name, unit)
        The channels in the order of the columns :meth:`append` receives.
    fs : float
        The run's output rate, Hz.
    steps : dict
        Channel name → decimation factor (whole number >= 1; default 1).
    dtype : str
        ``"float64"`` or ``"float32"`` storage.
    chunk : int
        Samples per HDF5 chunk.
    compression : str
        One of :data:`COMPRESSIONS`.
    threads : int, optional
        Threads compressing gzip chunks in the background (:class:`DeflateChunks`; default
        :data:`COMPRESS_THREADS`, 0: on the writing thread, as each chunk fills).
    """

    def __init__(
        self,
        path: str | Path,
        group: str | None,
        channels: Sequence[tuple[str, str]],
        fs: float,
        steps: Mapping[str, int] | None = None,
        dtype: str = "float64",
        chunk: int = 16384,
        compression: str = "gzip",
        threads: int | None = None,
    ):
        import h5py

        self.path, self.group, self.fs = Path(path), group, float(fs)
        self.names = [n for n, _ in channels]
        steps = dict(steps or {})
        width = np.dtype(dtype).itemsize
        # every channel's open chunk stays in the chunk cache until it is full, so it is compressed once
        cache = max(2**20, int(1.25 * chunk * width * len(self.names)))
        self.file = h5py.File(self.path, "a", rdcc_nbytes=cache, rdcc_nslots=max(521, 10 * len(self.names) + 1))
        root = self.file
        if group:
            if group in root:
                del root[group]
            self.g = root.create_group(group)
        else:
            for key in list(root):
                del root[key]
            for key in list(root.attrs):
                del root.attrs[key]
            self.g = root
        self.g.attrs["format"] = STREAM_FORMAT
        self.g.attrs["channels"] = json.dumps(self.names)
        self.g.attrs["fs_Hz"] = self.fs
        self.g.attrs["samples"] = 0
        self.g.attrs["meta"] = "{}"
        chans = self.g.create_group("channels")
        opts = COMPRESSION_OPTIONS[compression]
        by_step: dict[int, list[int]] = {}
        for col, name in enumerate(self.names):
            by_step.setdefault(int(steps.get(name, 1)), []).append(col)
        self.groups: list[tuple[np.ndarray, Decimator, h5py.Dataset]] = []
        for q, cols in sorted(by_step.items()):
            d = chans.create_dataset(
                f"step{q}",
                shape=(0, len(cols)),
                maxshape=(None, len(cols)),
                dtype=dtype,
                chunks=(chunk, 1),
                **opts,
            )
            d.attrs["names"] = json.dumps([self.names[c] for c in cols])
            d.attrs["units"] = json.dumps([channels[c][1] for c in cols])
            d.attrs["first_index"], d.attrs["step"] = 0, q
            self.groups.append((np.array(cols), Decimator(q, len(cols)), d))
        n_threads = COMPRESS_THREADS if threads is None else int(threads)
        self.pool: ThreadPoolExecutor | None = None
        if compression == "gzip" and n_threads > 0:
            self.pool = ThreadPoolExecutor(n_threads, "deflate")
        deflate = self.pool if self.pool is not None else InlineDeflate()
        self.sinks: list[DeflateChunks | AppendRows] = [
            DeflateChunks(d, chunk, deflate) if compression == "gzip" else AppendRows(d) for _, _, d in self.groups
        ]
        self.samples = 0

    def append(self, rows: np.ndarray) -> None:
        """Write the next output samples (rows × channels, in the channel order)."""
        rows = np.asarray(rows)
        for (cols, dec, _), sink in zip(self.groups, self.sinks):
            sink.push(dec.push(rows[:, cols]))
        self.samples += len(rows)

    def close(self, meta: Mapping) -> None:
        """Flush the filters' last samples, write the metadata and close the file."""
        from workbench.results import json_default

        try:
            for (_, dec, _), sink in zip(self.groups, self.sinks):
                sink.push(dec.finish())
                sink.finish()
            self.g.attrs["samples"] = self.samples
            self.g.attrs["meta"] = json.dumps(dict(meta), default=json_default)
        finally:
            self._stop_pool()
            self.file.close()

    def abandon(self) -> None:
        """Close the file without finishing (a run that raised past the recorder); the chunks already
        compressed in the background are written."""
        try:
            for sink in self.sinks:
                sink.abandon()
        except Exception:  # pragma: no cover - best effort: the file is closed below in any case
            pass
        try:
            self._stop_pool()
            self.file.close()
        except Exception:  # pragma: no cover - closing after an HDF5 error
            pass

    def _stop_pool(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None


COMPRESS_THREADS = max(1, min(2, os.cpu_count() or 1))
"""Threads that compress a streamed run's chunks while it runs (ISA-L's deflate releases the GIL, the
compiled runs release it too)."""

DEFLATE_LEVEL = COMPRESSION_OPTIONS["gzip"]["compression_opts"]
"""The gzip level the datasets declare (HDF5's deflate filter; what h5py would use to write more)."""

ISAL_LEVEL = 1
"""ISA-L's deflate level of the chunks this writer stores (its levels are 0–3)."""


def shuffle_deflate(column: np.ndarray) -> bytes:
    """One chunk as HDF5's filter pipeline ``shuffle, deflate`` stores it: the elements' bytes regrouped by
    byte position (byte 0 of every element, then byte 1, ...), then a zlib stream.

    The stream is ISA-L's (python-isal, level :data:`ISAL_LEVEL`): a standard zlib stream that HDF5's
    deflate filter, and so every HDF5 reader, inflates. On the start-up's channels it deflates 1.1 GB/s
    where zlib at level 1 does 91 MB/s, in chunks 5 % larger (docs/performance.md)."""
    b = np.ascontiguousarray(column).view(np.uint8).reshape(len(column), column.itemsize)
    return isal_zlib.compress(b.T.tobytes(), ISAL_LEVEL)


class InlineDeflate:
    """The executor of ``threads=0``: every chunk compressed at once on the writing thread."""

    @staticmethod
    def submit(fn, *args) -> Future:
        done: Future = Future()
        try:
            done.set_result(fn(*args))
        except Exception as err:  # kept in the future, raised where the chunk is written, as with a pool
            done.set_exception(err)
        return done


class AppendRows:
    """Rows appended to a dataset through HDF5's own filters, on the writing thread (the counterpart of
    :class:`DeflateChunks` for lzf and no compression)."""

    def __init__(self, d):
        self.d = d

    def push(self, block: np.ndarray) -> None:
        append_rows(self.d, block)

    def finish(self) -> None:
        pass  # every row is written as it comes

    def abandon(self) -> None:
        pass


class DeflateChunks:
    """Rows appended to a gzip + shuffle dataset chunked (chunk × 1), compressed on background threads.

    HDF5 compresses a chunk with zlib on the thread that writes it, one after another: 6 of the 8 s
    of the start-up's dynamic run went there (docs/performance.md). Here every full chunk of every
    column is shuffled and deflated by :func:`shuffle_deflate` (ISA-L) on ``pool`` (a thread pool
    while the run goes on, or :class:`InlineDeflate` on the writing thread), and written in order
    as it comes back with ``write_direct_chunk`` (HDF5's ``H5Dwrite_chunk``): the shuffled bytes in
    a zlib stream, what HDF5's own filters decode, so every reader does (the dataset's filters are
    checked to be exactly those). After each :meth:`push` at most :data:`IN_FLIGHT` chunk rows
    wait, so memory stays bounded. The dataset's extent grows as chunks are written, so a run
    stopped in between holds what was written; :meth:`abandon` writes what is already compressed.
    The last, partial chunk is padded with zeros beyond the extent (never read).
    """

    IN_FLIGHT = 2

    def __init__(self, d, chunk: int, pool: ThreadPoolExecutor | InlineDeflate):
        pipeline = (d.compression, d.compression_opts, d.shuffle, d.fletcher32, d.scaleoffset, d.chunks)
        if pipeline != ("gzip", DEFLATE_LEVEL, True, False, None, (int(chunk), 1)):
            raise ValueError(f"{d.name}: background compression writes shuffle + deflate {DEFLATE_LEVEL} "
                             f"chunks of ({chunk}, 1), the dataset has {pipeline}")  # fmt: skip
        self.d, self.chunk, self.pool = d, int(chunk), pool
        self.dtype = d.dtype
        self.buffer = np.empty((self.chunk, d.shape[1]), dtype=self.dtype, order="F")  # the open chunk row
        self.filled = 0
        self.submitted = 0  # rows handed to the pool
        self.queue: deque[tuple[int, int, list[Future]]] = deque()  # (first row, rows, one future per column)

    def push(self, block: np.ndarray) -> None:
        """Append rows; every full chunk row is submitted for compression."""
        k = 0
        while k < len(block):
            n = min(self.chunk - self.filled, len(block) - k)
            with np.errstate(over="ignore"):  # float32 storage: beyond its range is inf, as HDF5 converts
                self.buffer[self.filled : self.filled + n] = block[k : k + n]
            self.filled += n
            k += n
            if self.filled == self.chunk:
                full, self.buffer, self.filled = self.buffer, np.empty_like(self.buffer), 0  # the pool reads `full`
                self._submit(full, self.chunk)
        self._drain(self.IN_FLIGHT)

    def finish(self) -> None:
        """Submit the partial last chunk (padded) and write everything."""
        if self.filled:
            last, n, self.filled = self.buffer, self.filled, 0
            last[n:] = 0
            self._submit(last, n)
        self._drain(0)

    def abandon(self) -> None:
        """Write the chunk rows whose compression has finished, in order, up to the first that has not."""
        while self.queue and all(f.done() and not f.cancelled() and f.exception() is None for f in self.queue[0][2]):
            self._write_first()

    def _submit(self, columns: np.ndarray, valid: int) -> None:
        # columns: (chunk × channels), column-major, not written again until its futures are done
        futures = [self.pool.submit(shuffle_deflate, columns[:, j]) for j in range(columns.shape[1])]
        self.queue.append((self.submitted, valid, futures))
        self.submitted += valid

    def _drain(self, keep: int) -> None:
        while len(self.queue) > keep:
            self._write_first()

    def _write_first(self) -> None:
        """Write the oldest chunk row (extent first: a chunk is written inside it); dropped only once written."""
        row0, valid, futures = self.queue[0]
        if self.d.shape[0] < row0 + valid:
            self.d.resize((row0 + valid, self.d.shape[1]))
        for j, f in enumerate(futures):
            self.d.id.write_direct_chunk((row0, j), f.result())
        self.queue.popleft()


def append_rows(d, block: np.ndarray) -> None:
    """Append rows to a resizable 2-D dataset."""
    if len(block):
        n = d.shape[0]
        d.resize((n + len(block), d.shape[1]))
        d[n:] = block


def copy_run(files: FileChannels, path: Path, group: str | None, meta: Mapping) -> Path:
    """Write the channels of ``files`` (within its window, as stored: decimated channels stay so) into
    ``group`` of ``path`` in blocks, so memory stays bounded; returns the path."""
    same = path.resolve() == files.path.resolve() and group == files.group
    if same and files.window == (0, files.samples):
        return path  # it is that run already
    if same:
        raise InputError("path", f"cannot write a window of {path} [{group}] over itself; save it elsewhere")
    names = list(files)
    steps = {n: files.grids[n].step for n in names}
    writer = ResultWriter(path, group, [(n, files.units.get(n, "")) for n in names], files.fs, steps)
    try:
        for (cols, _, d), sink in zip(writer.groups, writer.sinks):  # each group's own sink, as a run writes
            members = [names[c] for c in cols]
            g = files.grid(members[0])
            d.attrs["first_index"] = g.first - files.window[0]
            for k0 in range(0, g.length, COPY_BLOCK):
                sink.push(np.column_stack([files.read(n, k0, k0 + COPY_BLOCK) for n in members]))
        writer.groups = [(cols, Decimator(1, len(cols)), d) for cols, _, d in writer.groups]  # nothing to filter
        writer.samples = files.window[1] - files.window[0]
    except BaseException:
        writer.abandon()
        raise
    writer.close(meta)
    return path


COPY_BLOCK = 1 << 20
"""Samples per block when a stored run is copied."""

SMALL_READ_CHUNKS = 4
"""Reads of a channel spanning at most this many chunks go through :class:`FileChannels`' chunk cache."""

CHUNK_CACHE_BYTES = 32 * 2**20
"""Bytes of decoded chunks a lazily read result keeps for its small reads."""


class FileChannels(Mapping):
    """The channels of one stored run, read from the file when asked for (module docstring).

    ``window`` (run indices [i0, i1)) restricts every channel to that part of
    the run; only that part is read.
    """

    def __init__(self, path: Path, group: str | None, window: tuple[int, int] | None = None):
        import h5py

        self.path, self.group = Path(path), group
        with h5py.File(self.path, "r") as root:
            g = root[group] if group else root
            self.fs = float(g.attrs["fs_Hz"])
            self.samples = int(g.attrs["samples"])
            order = json.loads(g.attrs["channels"])
            self.location: dict[str, tuple[str, int]] = {}
            self.units, self.grids = {}, {}
            self.chunk_rows: dict[str, int | None] = {}  # rows per HDF5 chunk of each dataset (None: contiguous)
            for key, d in g["channels"].items():
                self.chunk_rows[key] = int(d.chunks[0]) if d.chunks else None
                first, step = int(d.attrs["first_index"]), int(d.attrs["step"])
                for j, (n, u) in enumerate(zip(json.loads(d.attrs["names"]), json.loads(d.attrs["units"]))):
                    self.location[n] = (key, j)
                    self.units[n] = u
                    self.grids[n] = Grid(first, step, int(d.shape[0]))
            missing = [n for n in order if n not in self.location]
            if missing:
                raise InputError(str(path), f"result group lists channels it does not hold: {missing[:5]}")
            self.meta = json.loads(g.attrs["meta"])
        self.order = order
        self.window = (0, self.samples) if window is None else window
        self._cache: OrderedDict[str, np.ndarray] = OrderedDict()
        self._chunks: OrderedDict[tuple[str, int], np.ndarray] = OrderedDict()

    def windowed(self, i0: int, i1: int) -> FileChannels:
        """The same channels restricted to run indices [i0, i1) (clipped to the present window)."""
        out = FileChannels.__new__(FileChannels)
        out.__dict__.update(self.__dict__)
        out.window = (max(i0, self.window[0]), min(i1, self.window[1]))
        out._cache = OrderedDict()
        return out

    def grid(self, name: str) -> Grid:
        """The channel's index grid inside the window."""
        g = self.grids[name]
        k0, k1 = g.index_range(*self.window)
        return Grid(g.first + k0 * g.step, g.step, k1 - k0)

    def times(self, name: str) -> np.ndarray:
        """Times of the channel's stored samples in the window, s."""
        return self.grid(name).times(self.fs)

    def read(self, name: str, k0: int | None = None, k1: int | None = None) -> np.ndarray:
        """Stored samples k0 … k1 of the channel *within the window* (float64), read from the file.

        A read of at most :data:`SMALL_READ_CHUNKS` chunks goes through a bounded cache of decoded
        chunks (:data:`CHUNK_CACHE_BYTES`): a value at a time and the windows around it, as operating
        points and window means ask for them, open the file and decode each chunk once, not on every
        call (0.6 ms a call for three samples of the start-up's results)."""
        import h5py

        g = self.grids[name]
        w0, w1 = g.index_range(*self.window)
        a = w0 if k0 is None else w0 + k0
        b = w1 if k1 is None else min(w1, w0 + k1)
        key, j = self.location[name]
        rows = self.chunk_rows.get(key)
        if rows is None or b <= a or b - a > SMALL_READ_CHUNKS * rows:
            with h5py.File(self.path, "r") as root:
                grp = root[self.group] if self.group else root
                return np.asarray(grp["channels"][key][a:b, j], dtype=float)
        first, last = a // rows, (b - 1) // rows
        missing = [c for c in range(first, last + 1) if (name, c) not in self._chunks]
        if missing:
            with h5py.File(self.path, "r") as root:
                d = (root[self.group] if self.group else root)["channels"][key]
                for c in missing:
                    self._chunks[(name, c)] = np.asarray(d[c * rows : (c + 1) * rows, j], dtype=float)
        parts = []
        for c in range(first, last + 1):
            self._chunks.move_to_end((name, c))
            parts.append(self._chunks[(name, c)])
        while len(self._chunks) > max(1, CHUNK_CACHE_BYTES // (8 * rows)):
            self._chunks.popitem(last=False)
        block = parts[0] if len(parts) == 1 else np.concatenate(parts)
        return block[a - first * rows : b - first * rows].copy()

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.grids:
            raise KeyError(name)
        if name in self._cache:
            self._cache.move_to_end(name)
            return self._cache[name]
        v = self.read(name)
        v.setflags(write=False)  # a cached channel is shared by every caller
        self._cache[name] = v
        while sum(a.nbytes for a in self._cache.values()) > CACHE_BYTES and len(self._cache) > 1:
            self._cache.popitem(last=False)
        return v

    def __contains__(self, name: object) -> bool:  # Mapping's would read the channel
        return name in self.grids

    def __iter__(self) -> Iterator[str]:
        return iter(self.order)

    def __len__(self) -> int:
        return len(self.order)

    def dtypes_of(self, name: str) -> np.dtype:
        """The storage type of a channel (float64 or float32)."""
        import h5py

        key, _ = self.location[name]
        with h5py.File(self.path, "r") as root:
            grp = root[self.group] if self.group else root
            return grp["channels"][key].dtype

    def cached(self) -> list[str]:
        """The channels held in memory now."""
        return list(self._cache)

    def cached_chunks(self) -> int:
        """Decoded chunks held for small reads now."""
        return len(self._chunks)

    def nbytes(self) -> int:
        """Bytes the channels take when loaded as float64 (nothing is read)."""
        return sum(8 * self.grid(n).length for n in self.order)


def stream_group(path: Path, group: str | None) -> bool:
    """Whether ``group`` of the HDF5 file holds a streamed run (:data:`STREAM_FORMAT`)."""
    import h5py

    with h5py.File(path, "r") as root:
        if group is not None and group not in root:
            raise unknown_name("result group", group, list(root))
        g = root[group] if group else root
        return g.attrs.get("format") == STREAM_FORMAT
