"""Files of PMSM maps: NPZ, MAT and long-format CSV.

Files
-----
* NPZ / MAT: arrays ``i_d``, ``i_q``, ``theta``, ``psi_d``, ``psi_q``, ``T`` and scalars
  ``pole_pairs``, optional ``period`` (all SI; MAT names can be remapped, e.g. to a
  Simscape workspace, with ``names=``; MAT angles may be in degrees, ``theta_unit``).
* CSV: long format, one row per grid point, header row with the columns
  ``i_d_A, i_q_A, theta_rad`` (or ``theta_deg``) ``, psi_d_Wb, psi_q_Wb, T_Nm`` in any
  order; optional leading comment lines ``# pole_pairs = 10`` and
  ``# period_rad = 0.1047...``. The grid is inferred from the distinct axis values and
  must be complete (every combination exactly once). :meth:`PmsmMaps.to_csv` writes
  this layout (i_d slowest, theta fastest).

:func:`read_pmsm_maps` and :func:`write_pmsm_maps` choose the format by the
file suffix (``.npz``, ``.mat``, ``.csv``).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from workbench.errors import InputError, check_magic, reading
from workbench.maps.pmsm.table import PmsmMaps

_CSV_COLUMNS = ("i_d_A", "i_q_A", "psi_d_Wb", "psi_q_Wb", "T_Nm")
FORMATS = (".npz", ".mat", ".csv")
"""File suffixes :func:`read_pmsm_maps` and :func:`write_pmsm_maps` know."""


NPZ_MAGIC = b"PK\x03\x04"
"""The first bytes of an NPZ archive (a zip file)."""


def write_pmsm_maps(maps: PmsmMaps, path, *, theta_unit: str = "rad") -> Path:
    """Write ``maps`` to ``path`` (format by suffix: NPZ, MAT or long-format CSV); returns the path.

    NPZ and MAT hold the arrays of :meth:`PmsmMaps.arrays` (SI); the CSV
    writes the angle in ``theta_unit`` (``"rad"`` or ``"deg"``).
    """
    path = Path(path)
    suffix = _suffix(path)
    if suffix == ".npz":
        np.savez(path, **maps.arrays())
    elif suffix == ".mat":
        import scipy.io

        scipy.io.savemat(path, maps.arrays())
    else:
        _write_csv(maps, path, theta_unit)
    return path


def read_pmsm_maps(
    path, *, pole_pairs=None, period=None, names: dict | None = None, theta_unit: str | None = None
) -> PmsmMaps:
    """Read maps from NPZ, MAT or long-format CSV (format by suffix).

    Parameters
    ----------
    pole_pairs, period : optional
        Override or supply values missing from the file (period in rad).
    names : dict, optional
        MAT only: variable names in the file for the keys ``i_d, i_q, theta,
        psi_d, psi_q, T, pole_pairs, period``, e.g. ``{"i_d": "idVec"}``.
    theta_unit : {"rad", "deg"}, optional
        MAT: unit of the angle axis and period in the file (default rad).
        CSV: unit of a column named plain ``theta`` (``theta_rad`` and
        ``theta_deg`` name their unit themselves).

    Raises
    ------
    InputError
        Naming the file and line, the missing column or key, or the grid
        point that is missing or repeated.
    """
    path = Path(path)
    suffix = _suffix(path)
    if not path.is_file():
        raise InputError(str(path), "no such file")
    if names is not None and suffix != ".mat":
        raise InputError("names", f"variable names apply to MAT files only, not to {suffix}")
    with reading(path, "PMSM map"):
        if suffix == ".npz":
            if theta_unit not in (None, "rad"):
                raise InputError("theta_unit", "NPZ files are in SI (rad); theta_unit does not apply")
            check_magic(path, NPZ_MAGIC, "NPZ archive")
            with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:  # (closed even if the zip is bad)
                data = {k: z[k] for k in z.files}
            return _from_dict(data, str(path), pole_pairs=pole_pairs, period=period)
        if suffix == ".mat":
            return _read_mat(path, names, theta_unit or "rad", pole_pairs, period)
        return _read_csv(path, pole_pairs, period, theta_unit)


def _suffix(path: Path) -> str:
    s = path.suffix.lower()
    if s not in FORMATS:
        raise InputError(str(path), f"unknown PMSM map format '{s}'; known formats are: {', '.join(FORMATS)}")
    return s


def _read_mat(path: Path, names, theta_unit: str, pole_pairs, period) -> PmsmMaps:
    raw = read_mat_variables(path)
    names = dict(names or {})
    data = {}
    for k in ("i_d", "i_q", "theta", "psi_d", "psi_q", "T", "pole_pairs", "period"):
        n = names.get(k, k)
        if n in raw:
            data[k] = raw[n]
    for k in ("i_d", "i_q", "theta"):
        if k in data:
            data[k] = np.asarray(data[k], dtype=float).ravel()
    scale = _theta_scale(theta_unit)
    if "theta" in data:
        data["theta"] = data["theta"] * scale
    if "period" in data:
        data["period"] = float(np.asarray(data["period"]).ravel()[0]) * scale
    return _from_dict(data, str(path), pole_pairs=pole_pairs, period=period)


def read_mat_variables(path: Path) -> dict:
    """The variables of a MAT file: v4-v7 through scipy, v7.3 (HDF5) through h5py (arrays transposed back from
    MATLAB's column-major storage)."""
    import h5py
    import scipy.io

    if not h5py.is_hdf5(path):
        return scipy.io.loadmat(path)
    out = {}
    with h5py.File(path, "r") as f:
        for name, item in f.items():
            if isinstance(item, h5py.Dataset) and not name.startswith("#"):
                value = item[()]
                out[name] = np.asarray(value).T if np.ndim(value) > 1 else np.asarray(value)
    return out


def whole_pole_pairs(value, where: str) -> int:
    """Pole pairs from a file: a whole number >= 1, or an InputError naming where it came from."""
    try:
        v = float(np.asarray(value).ravel()[0])
    except (TypeError, ValueError, IndexError):
        raise InputError(where, f"pole_pairs must be a whole number >= 1, got {value!r}") from None
    if not (math.isfinite(v) and v >= 1 and v == int(v)):
        raise InputError(where, f"pole_pairs must be a whole number >= 1, got {value!r}")
    return int(v)


def _from_dict(data: dict, source: str, *, pole_pairs=None, period=None) -> PmsmMaps:
    for k in ("i_d", "i_q", "theta", "psi_d", "psi_q", "T"):
        if k not in data:
            raise InputError(k, f"missing in {source}")
    if pole_pairs is None:
        if "pole_pairs" not in data:
            raise InputError("pole_pairs", f"missing in {source}; pass pole_pairs=")
        pole_pairs = whole_pole_pairs(data["pole_pairs"], f"{source}: pole_pairs")
    if period is None and "period" in data:
        period = float(np.asarray(data["period"]).ravel()[0])
    return PmsmMaps(
        np.ravel(data["i_d"]),
        np.ravel(data["i_q"]),
        np.ravel(data["theta"]),
        data["psi_d"],
        data["psi_q"],
        data["T"],
        pole_pairs,
        period,
    )


def _write_csv(maps: PmsmMaps, path: Path, theta_unit: str) -> None:
    """Write the long-format CSV layout of the module docstring."""
    scale = _theta_scale(theta_unit)
    path = Path(path)
    I, Q, TH = np.meshgrid(maps.i_d, maps.i_q, maps.theta / scale, indexing="ij")
    cols = [I, Q, TH, maps.psi_d, maps.psi_q, maps.T]
    data = np.column_stack([c.ravel() for c in cols])
    with open(path, "w", newline="") as fh:
        fh.write(f"# workbench PMSM flux/torque map ({maps.shape[0]} x {maps.shape[1]} x {maps.shape[2]})\n")
        fh.write(f"# pole_pairs = {maps.pole_pairs}\n")
        fh.write(f"# period_rad = {maps.period!r}\n")
        fh.write(f"i_d_A,i_q_A,theta_{theta_unit},psi_d_Wb,psi_q_Wb,T_Nm\n")
        np.savetxt(fh, data, delimiter=",", fmt="%.17g")


def _read_csv(path: Path, pole_pairs, period, theta_unit) -> PmsmMaps:
    """Read the long-format CSV layout of the module docstring.

    Parameters
    ----------
    pole_pairs : int, optional
        Required unless the file has a ``# pole_pairs = ...`` comment line.
    period : float, optional
        Map period [rad]; default from ``# period_rad = ...`` or ``2*pi/(6*p)``.
    theta_unit : {"rad", "deg"}, optional
        Unit of the angle column if it is named plain ``theta``; a column named
        ``theta_rad`` / ``theta_deg`` fixes the unit itself.
    """
    meta, header, rows = {}, None, []
    # utf-8-sig: a byte-order mark is not part of the first line; bytes that are not UTF-8 (a Latin-1 comment)
    # become U+FFFD, so a comment reads and a data field holding one is named as non-numeric
    with open(path, newline="", encoding="utf-8-sig", errors="replace") as fh:
        for lineno, line in enumerate(fh, start=1):
            s = line.strip()
            if not s:
                continue
            if s.startswith("#"):
                body = s.lstrip("#").strip()
                if "=" in body:
                    k, _, v = body.partition("=")
                    meta[k.strip()] = (v.strip(), lineno)
                continue
            fields = next(csv.reader([s]))
            if header is None:
                header = [f.strip() for f in fields]
                continue
            if len(fields) != len(header):
                raise InputError(f"{path.name}:{lineno}", f"row has {len(fields)} fields, header has {len(header)}")
            try:
                rows.append([float(f) for f in fields])
            except ValueError:
                raise InputError(f"{path.name}:{lineno}", f"non-numeric value in {fields}") from None
    if header is None or not rows:
        raise InputError(path.name, "no header row or no data rows")
    col = {h: i for i, h in enumerate(header)}
    for c in _CSV_COLUMNS:
        if c not in col:
            raise InputError(c, f"column missing in {path.name}; header is {header}")
    if "theta_rad" in col:
        tcol, scale = col["theta_rad"], 1.0
    elif "theta_deg" in col:
        tcol, scale = col["theta_deg"], math.pi / 180.0
    elif "theta" in col:
        if theta_unit is None:
            raise InputError("theta_unit", "column 'theta' has no unit; pass theta_unit='rad' or 'deg'")
        tcol, scale = col["theta"], _theta_scale(theta_unit)
    else:
        raise InputError("theta_rad", f"angle column (theta_rad or theta_deg) missing in {path.name}")
    A = np.asarray(rows, dtype=float)
    axes_raw = [A[:, col["i_d_A"]], A[:, col["i_q_A"]], A[:, tcol]]
    axes, idx = [], []
    for name, column in zip(("i_d_A", "i_q_A", "theta"), axes_raw):
        if not np.all(np.isfinite(column)):
            raise InputError(name, f"axis column holds NaN or infinite values in {path.name}")
        u, inv = np.unique(column, return_inverse=True)
        axes.append(u)
        idx.append(inv)
    shape = tuple(a.size for a in axes)
    n = int(np.prod(shape))
    flat = np.ravel_multi_index(tuple(idx), shape)
    counts = np.bincount(flat, minlength=n)
    if np.any(counts != 1):
        bad = int(np.argmax(counts != 1))
        i, j, m = np.unravel_index(bad, shape)
        what = "missing" if counts[bad] == 0 else f"given {counts[bad]} times"
        raise InputError(
            path.name,
            f"grid {shape} (i_d x i_q x theta) inferred from the distinct axis values is "
            f"not complete: point i_d={axes[0][i]!r}, i_q={axes[1][j]!r}, "
            f"theta={axes[2][m]!r} is {what}",
        )
    tabs = {}
    for key, c in (("psi_d", "psi_d_Wb"), ("psi_q", "psi_q_Wb"), ("T", "T_Nm")):
        t = np.empty(n)
        t[flat] = A[:, col[c]]
        tabs[key] = t.reshape(shape)
    if pole_pairs is None:
        if "pole_pairs" not in meta:
            raise InputError("pole_pairs", f"not in {path.name}; pass pole_pairs=")
        text, lineno = meta["pole_pairs"]
        pole_pairs = whole_pole_pairs(text.split()[0] if text.split() else text, f"{path.name}:{lineno}")
    if period is None and "period_rad" in meta:
        text, lineno = meta["period_rad"]
        try:
            period = float(text.split()[0])
        except (ValueError, IndexError):
            raise InputError(f"{path.name}:{lineno}", f"period_rad must be a number in rad, got {text!r}") from None
    return PmsmMaps(axes[0], axes[1], axes[2] * scale, tabs["psi_d"], tabs["psi_q"], tabs["T"], pole_pairs, period)


def _theta_scale(unit: str) -> float:
    if unit == "rad":
        return 1.0
    if unit == "deg":
        return math.pi / 180.0
    raise InputError("theta_unit", f"must be 'rad' or 'deg', got {unit!r}")
