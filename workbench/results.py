"""Results of a transient run: named channels over time, with units and metadata.

``res["sun.speed"]`` is a numpy array over ``res.t`` (s), in the unit
``res.units["sun.speed"]`` (SI). ``res.meta`` holds the problem, the parameter
values, the solver options and statistics, and the package versions.

A result lives in memory, or in a file a run streamed into
(:mod:`workbench.result_file`): then a channel is read when it is asked for,
:meth:`Results.slice` and :meth:`Results.window` read only the part they need,
and a channel stored at a lower rate has its own times (:meth:`Results.time`).

Files: :meth:`Results.save` / :meth:`Results.load` (HDF5 via h5py),
:meth:`Results.to_mat` (MATLAB; dots in names become underscores) and
:meth:`Results.to_csv`.
"""

from __future__ import annotations

import json
import platform
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from workbench.errors import InputError, reading, unknown_name

FORMAT = "drivetrain-workbench results 1"


def package_versions() -> dict[str, str]:
    """Versions of Python and the packages a result depends on."""
    from importlib import metadata

    out = {"python": platform.python_version()}
    for pkg in ("drivetrain-workbench", "casadi", "numpy", "scipy", "control", "h5py"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


class Results:
    """Named channels over time, in memory or read lazily from a result file.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time of the main grid, s (the grid of the channels stored at the
        highest rate; all channels of an in-memory result share it).
    data : mapping
        Channel name → array. A dict for a result in memory; for a result
        read from a streamed file (:meth:`load`) a
        :class:`~workbench.result_file.FileChannels` that reads a channel when
        it is asked for.
    units : dict
        Channel name → SI unit string.
    meta : dict
        JSON-serialisable metadata.

    A channel stored at a lower rate (a streamed run's ``rates``) has its own
    times, :meth:`time`; ``res[name]`` gives its samples.
    """

    def __init__(self, t, data: Mapping[str, np.ndarray], units: Mapping[str, str], meta: dict | None = None):
        from workbench.result_file import FileChannels

        self.units = dict(units)
        self.meta = dict(meta or {})
        self.data = data
        if isinstance(data, FileChannels):
            self._t = None if t is None else np.asarray(t, dtype=float)
            return
        self.data = dict(data)
        self._t = np.asarray(t, dtype=float)
        for name, v in self.data.items():
            if np.shape(v) != self._t.shape:
                raise InputError(name, f"channel has shape {np.shape(v)}, the time grid {self._t.shape}")

    @property
    def t(self) -> np.ndarray:
        if self._t is None:
            files = self.files
            assert files is not None
            main = self.main_channel()
            self._t = files.times(main) if main is not None else np.empty(0)
        return self._t

    @t.setter
    def t(self, value) -> None:
        self._t = np.asarray(value, dtype=float)

    @property
    def files(self):
        """The :class:`~workbench.result_file.FileChannels` a lazily read result reads from, or None."""
        from workbench.result_file import FileChannels

        return self.data if isinstance(self.data, FileChannels) else None

    def main_channel(self) -> str | None:
        """A channel on the main grid (the smallest decimation step), or None without channels."""
        files = self.files
        if files is None:
            return next(iter(self.data), None)
        names = list(files)
        return min(names, key=lambda n: files.grids[n].step) if names else None

    def time(self, name: str) -> np.ndarray:
        """Times of channel ``name``'s samples, s (``t`` unless it is stored at a lower rate)."""
        if name not in self:
            raise unknown_name("channel", name, list(self.data))
        files = self.files
        if files is None or files.grids[name].step == files.grids[self.main_channel() or name].step:
            return self.t
        return files.times(name)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.data[name]
        except KeyError:
            raise unknown_name("channel", name, list(self.data)) from None

    def __contains__(self, name: str) -> bool:
        return name in self.data

    @property
    def channels(self) -> list[str]:
        return list(self.data)

    @property
    def nbytes(self) -> int:
        """Bytes of the channels and the time grid as float64 (for a file-backed result: nothing is read)."""
        files = self.files
        if files is not None:
            return files.nbytes()
        return int(self.t.nbytes + sum(np.asarray(v).nbytes for v in self.data.values()))

    @property
    def fs(self) -> float:
        """Sampling rate of the main grid, Hz."""
        t = self.t
        return (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 else float("nan")

    def at(self, name: str, t: float) -> float:
        """Value of channel ``name`` at time ``t`` (linear interpolation between its samples).

        Raises
        ------
        InputError
            If ``t`` lies outside the result's time span.
        """
        files = self.files
        if files is not None and name in files.grids and name not in files.cached():
            from workbench.result_file import Grid

            g = files.grid(name)  # read the two samples around t only
            first, last = g.first / files.fs, (g.first + g.step * (g.length - 1)) / files.fs
            if not (g.length and first <= t <= last):
                raise InputError("t", f"time {t!r} s is outside the result, which spans [{first:g}, {last:g}] s")
            k = min(max(int((t * files.fs - g.first) // g.step) - 1, 0), max(g.length - 3, 0))
            tt = Grid(g.first + k * g.step, g.step, min(3, g.length - k)).times(files.fs)
            return float(np.interp(t, tt, files.read(name, k, k + len(tt))))
        tt = self.time(name)
        if not tt[0] <= t <= tt[-1]:
            raise InputError("t", f"time {t!r} s is outside the result, which spans [{tt[0]:g}, {tt[-1]:g}] s")
        return float(np.interp(t, tt, self[name]))

    def on_grid_of(self, name: str, other: str) -> np.ndarray:
        """Channel ``name`` on the times of channel ``other``: itself where both share a grid, else linearly
        interpolated (channels stored at different rates, :meth:`time`)."""
        if self.time(name) is self.time(other) or np.array_equal(self.time(name), self.time(other)):
            return self[name]
        return np.interp(self.time(other), self.time(name), self[name])

    def slice(self, name: str, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
        """Times and samples of channel ``name`` with ``t0 <= t <= t1``; a file-backed result reads only those."""
        tt = self.time(name)
        k0, k1 = int(np.searchsorted(tt, t0, "left")), int(np.searchsorted(tt, t1, "right"))
        files = self.files
        if files is not None:
            return tt[k0:k1], files.read(name, k0, k1)
        return tt[k0:k1], np.asarray(self[name])[k0:k1]

    def window(self, t0: float, t1: float) -> Results:
        """The part of the result with ``t0 <= t <= t1`` (file-backed: still lazy, only that part is read)."""
        files = self.files
        if files is not None:
            i0 = int(np.ceil(t0 * files.fs - 1e-9))
            i1 = int(np.floor(t1 * files.fs + 1e-9)) + 1
            while i0 / files.fs < t0:
                i0 += 1
            while i1 > i0 and (i1 - 1) / files.fs > t1:
                i1 -= 1
            return Results(None, files.windowed(max(i0, 0), i1), dict(self.units), dict(self.meta))
        m = (self.t >= t0) & (self.t <= t1)
        return Results(self.t[m], {k: v[m] for k, v in self.data.items()}, dict(self.units), dict(self.meta))

    def check_one_grid(self, names) -> None:
        """Raise :class:`InputError` naming the first of ``names`` stored at another rate than ``t``."""
        files = self.files
        if files is None:
            return
        main = files.grids[self.main_channel() or names[0]].step
        for n in names:
            if n in files.grids and files.grids[n].step != main:
                raise InputError(
                    n,
                    f"is stored at {files.fs / files.grids[n].step:g} Hz, not at the {files.fs / main:g} Hz of t; "
                    "write channels of one rate together (Results.time gives each channel's times)",
                )

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path, group: str | None = None) -> Path:
        """Write the result to an HDF5 file (channels compressed); returns the path.

        With ``group``, the result goes into that group of the file and other
        groups are kept, so several runs (e.g. one per gear model) share one
        file; without, the file is overwritten. A file-backed result is
        copied channel by channel in blocks (its memory stays bounded).
        """
        import h5py

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        if self.files is not None:
            from workbench.result_file import copy_run

            return copy_run(self.files, path, group, self.meta)
        with h5py.File(path, "a" if group else "w") as root:
            if group:
                if group in root:
                    del root[group]
                f = root.create_group(group)
            else:
                f = root
            f.attrs["format"] = FORMAT
            f.attrs["meta"] = json.dumps(self.meta, default=json_default)
            f.attrs["channels"] = json.dumps(list(self.data))  # HDF5 lists members sorted; keep the order
            f.create_dataset("t", data=self.t)
            g = f.create_group("channels")
            for name, v in self.data.items():
                d = g.create_dataset(
                    name.replace("/", "|"), data=v, compression="gzip", compression_opts=1, shuffle=True
                )
                d.attrs["unit"] = self.units.get(name, "")
                d.attrs["name"] = name
        return path

    @classmethod
    def load(cls, path: str | Path, group: str | None = None) -> Results:
        """Read a result written by :meth:`save` or streamed by a run (from ``group`` if given).

        A streamed run's channels are read lazily (a channel when it is asked
        for); a result saved from memory is read whole.

        Raises
        ------
        InputError
            Naming the file: not HDF5, not a workbench result, damaged; an
            unknown group (the groups listed), or no group given for a file
            that holds several runs (a file of one run needs none).
        """
        import h5py

        from workbench.result_file import STREAM_FORMAT, FileChannels

        path = Path(path)
        if not path.is_file():
            raise InputError(str(path), "no such file")
        if not h5py.is_hdf5(path):
            raise InputError(str(path), "is not an HDF5 file, so not a workbench result file")
        formats = (FORMAT, STREAM_FORMAT)
        with reading(path, "workbench result file"), h5py.File(path, "r") as root:
            if group is not None and group not in root:
                raise unknown_name("result group", group, list(root))
            f = root[group] if group else root
            runs = [k for k, v in root.items() if getattr(v, "attrs", {}).get("format") in formats]
            if group is None and f.attrs.get("format") not in formats and len(runs) == 1:
                group, f = runs[0], root[runs[0]]  # the file holds one run: that is the one meant
            elif group is None and f.attrs.get("format") not in formats and runs:
                raise InputError("group", f"{path} holds several runs; pass group= one of: {', '.join(runs)}")
            fmt = f.attrs.get("format")
            if fmt not in formats:
                raise InputError(
                    str(path), f"not a workbench result file (format {fmt!r}, expected one of {formats!r})"
                )
            if fmt == FORMAT:
                t = f["t"][...]
                stored = {str(d.attrs["name"]): d for d in f["channels"].values()}
                data, units = {}, {}
                for name in json.loads(f.attrs["channels"]):
                    data[name] = stored[name][...]
                    units[name] = str(stored[name].attrs["unit"])
                meta = json.loads(f.attrs["meta"])
                return cls(t, data, units, meta)
        with reading(path, "workbench result file"):
            files = FileChannels(path, group)
        return cls(None, files, files.units, files.meta)

    def to_mat(self, path: str | Path) -> Path:
        """Write a MATLAB .mat file: ``t`` and one variable per channel.

        MATLAB names cannot hold dots: ``sun.speed`` becomes ``sun_speed``;
        the struct ``units`` maps the MATLAB names to units and ``channel_names``
        to the original names.
        """
        from scipy.io import savemat

        self.check_one_grid(self.channels)
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        mdict: dict[str, object] = {"t": self.t}
        units: dict[str, str] = {}
        names: dict[str, str] = {}
        for name, v in self.data.items():
            key = matlab_name(name)
            if key in mdict:
                raise InputError(name, f"MATLAB name '{key}' is used by another channel")
            mdict[key] = v
            units[key] = self.units.get(name, "")
            names[key] = name
        mdict["units"] = units
        mdict["channel_names"] = names
        mdict["meta_json"] = json.dumps(self.meta, default=json_default)
        savemat(path, mdict, do_compression=True, long_field_names=True)
        return path

    def to_mf4(self, path: str | Path) -> Path:
        """Write an ASAM MDF 4.10 file (:func:`workbench.mdf.write_mf4`): every channel with its unit, one
        channel group per time grid, the metadata (provenance) in the header comment; returns the path."""
        from workbench.mdf import write_mf4

        return write_mf4(self, path)

    @classmethod
    def from_mat(
        cls, path: str | Path, *, time: str | None = None, channels: dict[str, str] | list[str] | None = None
    ) -> Results:
        """Read a MATLAB file: one written by :meth:`to_mat` (channel names, units and metadata restored), or,
        with ``time`` (the name of its time vector, s) and ``channels`` (variable names, or a mapping of
        variable name to unit; a dotted name is also looked up as :func:`matlab_name` writes it), a
        MAT-file record from elsewhere.

        Raises
        ------
        InputError
            Naming the file if it is not such a file or is damaged; ``time`` or ``channels`` for a variable
            the file does not hold (its variables listed) or one that is not a vector of the time's length.
        """
        if time is not None or channels is not None:
            return cls._foreign_mat(Path(path), time, channels)
        from scipy.io import loadmat

        path = Path(path)
        if not path.is_file():
            raise InputError(str(path), "no such file")
        with reading(path, "MAT file written by Results.to_mat"):
            raw = loadmat(path, squeeze_me=True, struct_as_record=False, chars_as_strings=True)
            for key in ("t", "units", "channel_names", "meta_json"):
                if key not in raw:
                    raise InputError(str(path), f"holds no '{key}': not a file written by Results.to_mat")
            names, units = raw["channel_names"], raw["units"]
            t = np.atleast_1d(np.asarray(raw["t"], dtype=float))
            data, unit_of = {}, {}
            for key in names._fieldnames:
                name = str(getattr(names, key))
                data[name] = np.atleast_1d(np.asarray(raw[key], dtype=float))
                unit_of[name] = str(getattr(units, key)) if not isinstance(getattr(units, key), np.ndarray) else ""
            meta = json.loads(str(raw["meta_json"]))
        return cls(t, data, unit_of, meta)

    @staticmethod
    def is_own_mat(path: str | Path) -> bool:
        """Whether a MAT file was written by :meth:`to_mat` (it holds ``channel_names``); only its header is read."""
        from scipy.io import whosmat

        path = Path(path)
        if not path.is_file():
            raise InputError(str(path), "no such file")
        with reading(path, "MAT file"):
            return any(name == "channel_names" for name, *_ in whosmat(path))

    @classmethod
    def _foreign_mat(cls, path: Path, time: str | None, channels) -> Results:
        from scipy.io import loadmat

        if time is None or not channels:
            raise InputError(
                "time/channels", "a MAT file from elsewhere needs both: the time variable and the channels"
            )
        if not path.is_file():
            raise InputError(str(path), "no such file")
        with reading(path, "MAT file"):
            raw = loadmat(path, squeeze_me=True, struct_as_record=False, chars_as_strings=True)
        variables = [k for k in raw if not k.startswith("__")]
        if time not in raw:
            raise unknown_name("time variable", time, variables)
        t = np.atleast_1d(np.asarray(raw[time], dtype=float))
        units = dict(channels) if isinstance(channels, Mapping) else {c: "" for c in channels}
        data = {}
        for name in units:
            key = name if name in raw else matlab_name(name)  # a dotted name may be stored as MATLAB writes it
            if key not in raw:
                raise unknown_name("channel variable", name, [v for v in variables if v != time])
            try:
                v = np.atleast_1d(np.asarray(raw[key], dtype=float))
            except (TypeError, ValueError):
                raise InputError(name, f"is not a numeric vector in {path}") from None
            if v.shape != t.shape:
                raise InputError(name, f"has shape {v.shape}, the time vector '{time}' {t.shape}")
            data[name] = v
        return cls(t, data, units, {"source": str(path), "format": "MAT record"})

    def to_csv(self, path: str | Path, channels: list[str] | None = None) -> Path:
        """Write selected channels (default: all) as CSV; the header gives ``name [unit]``."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        names = channels or self.channels
        self.check_one_grid(names)
        cols = np.column_stack([self.t] + [self[n] for n in names])
        header = ",".join(["t [s]"] + [f"{n} [{self.units.get(n, '')}]" for n in names])
        np.savetxt(path, cols, delimiter=",", header=header, comments="")
        return path


def matlab_name(name: str) -> str:
    """The MATLAB variable name of a channel (:meth:`Results.to_mat`): dots and other signs become ``_``."""
    key = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    return key if key[:1].isalpha() else f"c_{key}"


def json_default(o):
    """JSON encoding of numpy arrays and scalars and of mappings (the rest as ``str``)."""
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, Mapping):
        return dict(o)
    return str(o)
