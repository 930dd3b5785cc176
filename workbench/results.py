"""Results of a transient run: named channels on one time grid, with units and metadata.

``res["sun.speed"]`` is a numpy array over ``res.t`` (s), in the unit
``res.units["sun.speed"]`` (SI). ``res.meta`` holds the problem, the parameter
values, the solver options and statistics, and the package versions.

Files: :meth:`Results.save` / :meth:`Results.load` (HDF5 via h5py),
:meth:`Results.to_mat` (MATLAB; dots in names become underscores) and
:meth:`Results.to_csv`.
"""

from __future__ import annotations

import json
import platform
from collections.abc import Mapping
from dataclasses import dataclass, field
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


@dataclass
class Results:
    """Named channels over a common time grid.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time, s.
    data : dict
        Channel name → array of shape (n,).
    units : dict
        Channel name → SI unit string.
    meta : dict
        JSON-serialisable metadata.
    """

    t: np.ndarray
    data: dict[str, np.ndarray]
    units: dict[str, str]
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float)
        for name, v in self.data.items():
            if np.shape(v) != self.t.shape:
                raise InputError(name, f"channel has shape {np.shape(v)}, the time grid {self.t.shape}")

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.data[name]
        except KeyError:
            raise unknown_name("channel", name, self.data) from None

    def __contains__(self, name: str) -> bool:
        return name in self.data

    @property
    def channels(self) -> list[str]:
        return list(self.data)

    @property
    def fs(self) -> float:
        """Sampling rate of the grid, Hz."""
        return (len(self.t) - 1) / (self.t[-1] - self.t[0]) if len(self.t) > 1 else float("nan")

    def at(self, name: str, t: float) -> float:
        """Value of channel ``name`` at time ``t`` (linear interpolation).

        Raises
        ------
        InputError
            If ``t`` lies outside the result's time span.
        """
        if not self.t[0] <= t <= self.t[-1]:
            raise InputError("t", f"time {t!r} s is outside the result, which spans [{self.t[0]:g}, {self.t[-1]:g}] s")
        return float(np.interp(t, self.t, self[name]))

    def window(self, t0: float, t1: float) -> Results:
        """The part of the result with ``t0 <= t <= t1``."""
        m = (self.t >= t0) & (self.t <= t1)
        return Results(self.t[m], {k: v[m] for k, v in self.data.items()}, dict(self.units), dict(self.meta))

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path, group: str | None = None) -> Path:
        """Write the result to an HDF5 file (channels compressed); returns the path.

        With ``group``, the result goes into that group of the file and other
        groups are kept, so several runs (e.g. one per gear model) share one
        file; without, the file is overwritten.
        """
        import h5py

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with h5py.File(path, "a" if group else "w") as root:
            if group:
                if group in root:
                    del root[group]
                f = root.create_group(group)
            else:
                f = root
            f.attrs["format"] = FORMAT
            f.attrs["meta"] = json.dumps(self.meta, default=_json_default)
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
        """Read a result written by :meth:`save` (from ``group`` if given).

        Raises
        ------
        InputError
            Naming the file: not HDF5, not a workbench result, damaged; an
            unknown group (the groups listed), or no group given for a file
            that holds several runs (a file of one run needs none).
        """
        import h5py

        path = Path(path)
        if not path.is_file():
            raise InputError(str(path), "no such file")
        if not h5py.is_hdf5(path):
            raise InputError(str(path), "is not an HDF5 file, so not a workbench result file")
        with reading(path, "workbench result file"), h5py.File(path, "r") as root:
            if group is not None and group not in root:
                raise unknown_name("result group", group, list(root))
            f = root[group] if group else root
            runs = [k for k, v in root.items() if getattr(v, "attrs", {}).get("format") == FORMAT]
            if group is None and f.attrs.get("format") != FORMAT and len(runs) == 1:
                f = root[runs[0]]  # the file holds one run: that is the one meant
            elif group is None and f.attrs.get("format") != FORMAT and runs:
                raise InputError("group", f"{path} holds several runs; pass group= one of: {', '.join(runs)}")
            if f.attrs.get("format") != FORMAT:
                raise InputError(
                    str(path), f"not a workbench result file (format {f.attrs.get('format')!r}, expected {FORMAT!r})"
                )
            t = f["t"][...]
            stored = {str(d.attrs["name"]): d for d in f["channels"].values()}
            data, units = {}, {}
            for name in json.loads(f.attrs["channels"]):
                data[name] = stored[name][...]
                units[name] = str(stored[name].attrs["unit"])
            meta = json.loads(f.attrs["meta"])
        return cls(t, data, units, meta)

    def to_mat(self, path: str | Path) -> Path:
        """Write a MATLAB .mat file: ``t`` and one variable per channel.

        MATLAB names cannot hold dots: ``sun.speed`` becomes ``sun_speed``;
        the struct ``units`` maps the MATLAB names to units and ``channel_names``
        to the original names.
        """
        from scipy.io import savemat

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        mdict: dict[str, object] = {"t": self.t}
        units: dict[str, str] = {}
        names: dict[str, str] = {}
        for name, v in self.data.items():
            key = _matlab_name(name)
            if key in mdict:
                raise InputError(name, f"MATLAB name '{key}' is used by another channel")
            mdict[key] = v
            units[key] = self.units.get(name, "")
            names[key] = name
        mdict["units"] = units
        mdict["channel_names"] = names
        mdict["meta_json"] = json.dumps(self.meta, default=_json_default)
        savemat(path, mdict, do_compression=True, long_field_names=True)
        return path

    @classmethod
    def from_mat(cls, path: str | Path) -> Results:
        """Read a MATLAB file written by :meth:`to_mat` back (channel names, units and metadata restored).

        Raises
        ------
        InputError
            Naming the file if it is not such a file or is damaged.
        """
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

    def to_csv(self, path: str | Path, channels: list[str] | None = None) -> Path:
        """Write selected channels (default: all) as CSV; the header gives ``name [unit]``."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        names = channels or self.channels
        cols = np.column_stack([self.t] + [self[n] for n in names])
        header = ",".join(["t [s]"] + [f"{n} [{self.units.get(n, '')}]" for n in names])
        np.savetxt(path, cols, delimiter=",", header=header, comments="")
        return path


def _matlab_name(name: str) -> str:
    key = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    return key if key[:1].isalpha() else f"c_{key}"


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, Mapping):
        return dict(o)
    return str(o)
