"""Errors raised by the workbench.

Every error names the field that is wrong and what was expected, so that a user
can fix the input without reading the source.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


class WorkbenchError(Exception):
    """Base class of all workbench errors."""


class InputError(WorkbenchError, ValueError):
    """A user input (parameter, signal name, table, option) is invalid.

    Parameters
    ----------
    field : str
        Name of the offending field, e.g. ``"sun.J"`` or ``"t_end"``.
    message : str
        What is wrong and what is expected.
    """

    def __init__(self, field: str, message: str):
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


class SolverError(WorkbenchError, RuntimeError):
    """A transient run failed part-way.

    Attributes
    ----------
    t_reached : float
        Last time (s) up to which the solution was computed and kept.
    partial : Results or None
        The channels computed up to ``t_reached`` (may be ``None`` if the run
        failed on its first step).
    """

    def __init__(self, message: str, t_reached: float, partial=None):
        self.t_reached = t_reached
        self.partial = partial
        super().__init__(f"{message} (solution kept up to t = {t_reached:.6g} s)")


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by an interrupt (Ctrl-C, or SIGTERM through the CLI); still a KeyboardInterrupt.

    Attributes
    ----------
    t_reached : float
        Last time (s) up to which the solution was computed and kept.
    partial : Results or None
        The channels computed up to ``t_reached``.
    """

    saved = None
    """Where a caller saved the partial result, if it did (the CLI sets it)."""

    def __init__(self, t_reached: float, partial=None, signum: int = 2):
        self.t_reached = t_reached
        self.partial = partial
        self.signum = signum
        """The signal that stopped the run (2: SIGINT, 15: SIGTERM)."""
        super().__init__(f"interrupted at t = {t_reached:.6g} s (solution kept up to there)")


def unknown_name(kind: str, name: str, valid) -> InputError:
    """An :class:`InputError` for an unknown name that lists the valid ones."""
    valid = sorted(valid)
    if not valid:
        return InputError(name, f"unknown {kind} '{name}'; there are no {kind}s here")
    shown = ", ".join(valid[:60]) + (" ..." if len(valid) > 60 else "")
    return InputError(name, f"unknown {kind} '{name}'; valid {kind}s are: {shown}")


@contextmanager
def reading(path, what: str) -> Iterator[None]:
    """Turn a failure while reading ``path`` (a ``what``: "PMSM map", ...) into an :class:`InputError` naming
    the file; the workbench's own errors pass through unchanged.

    Any exception counts: numpy, scipy, h5py and the standard library raise a dozen kinds (OSError,
    UnicodeDecodeError, BadZipFile, MatReadError, OverflowError, ...) for damaged or foreign files, and the
    reason is kept in the message."""
    try:
        yield
    except WorkbenchError:
        raise
    except Exception as err:
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise InputError(str(path), f"cannot read it as a {what}: {reason}") from None


def check_magic(path, magic: bytes, what: str) -> None:
    """``path`` must start with ``magic`` (e.g. b"PK\\x03\\x04" for NPZ), else an InputError saying what it is not."""
    with open(Path(path), "rb") as fh:
        head = fh.read(len(magic))
    if head != magic:
        raise InputError(str(path), f"is not a {what} (it does not start like one); was it saved as another format?")
