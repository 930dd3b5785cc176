"""ASAM MDF4 (``.mf4``) files in and out, through `asammdf <https://asammdf.readthedocs.io>`_.

MDF4 is what test-bench acquisition and NVH tools write. :func:`write_mf4` writes a
:class:`~workbench.results.Results` as one channel group per time grid (a result whose
channels share one grid has one group), every channel with its unit, float64 samples and
float64 time stamps (so a round trip is exact), and the provenance (problem, system,
solver, package versions: the result's metadata as JSON) in the file's header comment.
:func:`read_mf4` reads one channel back by name, with its time stamps and unit.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from workbench.errors import InputError, reading, unknown_name

PROVENANCE_PREFIX = "drivetrain-workbench result: "
"""What the header comment of a file written by :func:`write_mf4` starts with (then the metadata as JSON)."""


def write_mf4(results, path: str | Path) -> Path:
    """Write ``results`` to an MDF 4.10 file; returns the path.

    One channel group per time grid (``Results.time``), each channel with its unit and the
    channel's name; the result's metadata as JSON in the header comment after
    :data:`PROVENANCE_PREFIX`.
    """
    from asammdf import MDF, Signal

    from workbench.results import json_default

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    groups: dict[tuple, list[str]] = {}
    for name in results.channels:
        t = results.time(name)
        key = (len(t), float(t[0]) if len(t) else 0.0, float(t[-1]) if len(t) else 0.0)
        groups.setdefault(key, []).append(name)
    mdf = MDF(version="4.10")
    try:
        for names in groups.values():
            t = np.asarray(results.time(names[0]), dtype=float)
            signals = [
                Signal(np.asarray(results[n], dtype=float), t, name=n, unit=results.units.get(n, ""), comment=n)
                for n in names
            ]
            mdf.append(signals, comment=f"{len(names)} channels at {len(t)} samples")
        mdf.header.comment = PROVENANCE_PREFIX + json.dumps(results.meta, default=json_default)
        mdf.save(path, overwrite=True)
    finally:
        mdf.close()
    return path


def read_mf4(path: str | Path, channel: str) -> tuple[np.ndarray, np.ndarray, str]:
    """One channel of an MDF file: ``(t, x, unit)`` (time stamps in s, the samples as float64, the unit string).

    Raises
    ------
    InputError
        ``path`` for a missing or unreadable file; ``channel`` for a name the file does not
        hold (its channels listed); ``channel`` for a channel that occurs in several groups.
    """
    from asammdf import MDF

    path = Path(path)
    if not path.is_file():
        raise InputError("path", f"no record file '{path}'")
    with reading(path, "MDF file"):
        mdf = MDF(path)
        try:
            names = [n for n in mdf.channels_db if n not in ("time", "t")]
            if channel not in mdf.channels_db:
                raise unknown_name("channel", channel, names)
            if len(mdf.channels_db[channel]) > 1:
                raise InputError(channel, f"occurs in {len(mdf.channels_db[channel])} channel groups of {path}")
            sig = mdf.get(channel)
            t = np.asarray(sig.timestamps, dtype=float)
            x = np.asarray(sig.samples, dtype=float)
            unit = str(sig.unit or "")
        finally:
            mdf.close()
    return t, x, unit


def mf4_provenance(path: str | Path) -> dict | None:
    """The metadata :func:`write_mf4` put into the file's header comment, or None for another file."""
    from asammdf import MDF

    with reading(Path(path), "MDF file"):
        mdf = MDF(path)
        try:
            text = str(mdf.header.comment or "")
        finally:
            mdf.close()
    found = re.search(re.escape(PROVENANCE_PREFIX) + r"(.*?)(</TX>|$)", text, re.S)
    if not found:
        return None
    body = found.group(1)
    for entity, char in (("&lt;", "<"), ("&gt;", ">"), ("&quot;", '"'), ("&apos;", "'"), ("&amp;", "&")):
        body = body.replace(entity, char)
    return json.loads(body)
