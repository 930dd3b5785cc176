"""Errors raised by the workbench.

Every error names the field that is wrong and what was expected, so that a user
can fix the input without reading the source.
"""

from __future__ import annotations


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


def unknown_name(kind: str, name: str, valid) -> InputError:
    """An :class:`InputError` for an unknown name that lists the valid ones."""
    valid = sorted(valid)
    if not valid:
        return InputError(name, f"unknown {kind} '{name}'; there are no {kind}s here")
    shown = ", ".join(valid[:60]) + (" ..." if len(valid) > 60 else "")
    return InputError(name, f"unknown {kind} '{name}'; valid {kind}s are: {shown}")
