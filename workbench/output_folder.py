"""Where a command writes: checked before any run, one writer at a time, files replaced together at the end.

:class:`OutputFolder` is what the CLI's commands write through:

* the folder is checked before anything runs (a file in its place, a folder
  that cannot be created or written: an :class:`InputError` naming the option);
* a lock file (``.workbench.lock``, ``flock``) keeps a second command from
  writing into the same folder at the same time;
* files a command writes while it runs (a run streaming its results) go into
  a scratch folder inside it (:attr:`OutputFolder.scratch`), which is never
  committed: a file from there is moved into the staging folder
  (:meth:`OutputFolder.stage`) only when the command has succeeded;
* everything is written into a staging folder inside it and moved into place
  with ``os.replace`` by :meth:`OutputFolder.commit`, so the earlier results,
  summary and report stay complete until the new set is; a command that fails
  or is interrupted leaves no staging folder behind;
* the writing itself goes inside :func:`workbench.interrupts.deferred_signals`.

:func:`strict_json` writes summaries as strict JSON: a NaN or infinite number
becomes ``null`` and is listed under ``"undefined"`` with the reason.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

from workbench.errors import InputError

LOCK_NAME = ".workbench.lock"


class OutputFolder:
    """An output folder for one command (module docstring). Use as a context manager."""

    def __init__(self, path, option: str = "--out"):
        self.path, self.option = Path(path), option
        if self.path.exists() and not self.path.is_dir():
            raise InputError(option, f"{self.path} is a file; expected a folder to write into")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            probe = tempfile.NamedTemporaryFile(dir=self.path, prefix=".probe-")
            probe.close()
        except OSError as err:
            raise InputError(option, f"cannot write into {self.path}: {err.strerror}") from None
        self._lock_fd: int | None = None
        self.staging = self.path  # set on entry
        self.scratch = self.path  # set on entry
        self._committed = False

    def __enter__(self) -> OutputFolder:
        fd = os.open(self.path / LOCK_NAME, os.O_CREAT | os.O_RDWR, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise InputError(
                self.option,
                f"another workbench command is writing into {self.path}; wait for it or choose another folder",
            ) from None
        self._lock_fd = fd
        self.staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=self.path))
        self.scratch = Path(tempfile.mkdtemp(prefix=".scratch-", dir=self.path))
        return self

    def final(self, staged: Path) -> Path:
        """Where a staged file ends up."""
        return self.path / Path(staged).relative_to(self.staging)

    def commit(self) -> list[Path]:
        """Move every staged file into the folder (``os.replace``, one by one); returns their final paths."""
        moved = []
        for src in sorted(p for p in self.staging.rglob("*") if p.is_file()):
            dst = self.final(src)
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dst)
            moved.append(dst)
        self._committed = True
        return moved

    def discard_staged(self) -> None:
        """Remove everything staged so far (a report that failed half-way must not replace the earlier one)."""
        shutil.rmtree(self.staging, ignore_errors=True)
        self.staging.mkdir()

    def stage(self, src: Path, name: str) -> Path:
        """Move a file (e.g. from :attr:`scratch`) into the staging folder as ``name``; returns its staged path."""
        dst = self.staging / name
        os.replace(src, dst)
        return dst

    def __exit__(self, *exc) -> None:
        shutil.rmtree(self.staging, ignore_errors=True)
        shutil.rmtree(self.scratch, ignore_errors=True)
        if self._lock_fd is not None:
            fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
            os.close(self._lock_fd)
            self._lock_fd = None


def strict_json(data: dict) -> str:
    """``data`` as strict JSON (``allow_nan=False``): NaN and infinite numbers become null, and their keys are
    listed under ``"undefined"`` with the reason."""
    undefined: dict[str, str] = {}

    def clean(value, path):
        if isinstance(value, float) and not math.isfinite(value):
            undefined[path] = "not a number (undefined for this run)" if math.isnan(value) else f"infinite ({value})"
            return None
        if isinstance(value, dict):
            return {k: clean(v, f"{path}.{k}" if path else str(k)) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v, f"{path}[{i}]") for i, v in enumerate(value)]
        return value

    out = clean(data, "")
    if undefined:
        out = dict(out) | {"undefined": dict(undefined, **out.get("undefined", {}))}
    return json.dumps(out, indent=2, allow_nan=False) + "\n"
