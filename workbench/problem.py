"""What a named problem is, and how the CLI finds problems.

A problem (a drivetrain with its parameter set and one or more scenarios)
implements :class:`Problem`. Problems register under the entry-point group
``workbench.problems`` (see ``pyproject.toml``), so the engine finds them
without importing the ``problems`` package, and a user's own package can add
problems the same way.

A problem that can be swept (``workbench sweep``, :mod:`workbench.sweep`) also has
``system(case)`` (the :class:`~workbench.system.System` the case runs, so the sweep can check
parameter names and ranges before it starts) and takes ``params`` (overrides by qualified
name) in ``run``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from importlib import metadata
from pathlib import Path
from typing import Protocol

from workbench.errors import InputError, unknown_name
from workbench.results import Results
from workbench.solvers import BackendOptions, Recording

ENTRY_POINT_GROUP = "workbench.problems"


class Problem(Protocol):
    """A named, runnable drivetrain study.

    Attributes
    ----------
    name : str
        The CLI name, e.g. ``"kinelectric-startup"``.
    description : str
        One line for ``workbench list``.
    cases : tuple of str
        The runs of the study (gear models, layouts, ...); the CLI runs all
        of them unless ``--case`` picks some.
    t_end : float
        Default end time, s.
    fs : float
        Default output sampling rate, Hz.
    solvers : tuple of str
        Backend names ``--solver`` may choose (the first is the default).

    Scenarios (optional, ``workbench run ... --scenario FILE.csv``, ``docs/scenarios.md``): a problem
    that takes them has a method ``scenario_inputs(case) -> dict[str, str]``, the inputs a scenario
    may drive in that case (name → declared SI unit), and its ``run`` takes ``scenario=`` (a
    :class:`~workbench.scenario.Scenario`, checked against those inputs; its columns drive them).
    Without ``scenario`` a run is the problem's own. A problem without the method (or returning
    an empty dict) takes no scenario, and the CLI refuses ``--scenario`` for it
    (:func:`scenario_inputs`).
    """

    name: str
    description: str
    cases: tuple[str, ...]
    t_end: float
    fs: float
    solvers: tuple[str, ...]

    def solver(self, name: str | None = None, **settings) -> BackendOptions:
        """The option set a run uses: backend ``name`` (default the problem's) with ``settings`` applied."""

    def run(
        self,
        case: str,
        *,
        t_end: float | None = None,
        fs: float | None = None,
        solver: BackendOptions | None = None,
        progress: Callable[[float, float], None] | None = None,
        recording: Recording | None = None,
    ) -> Results:
        """Simulate one case; with ``recording`` the run streams its channels into that file (and group)
        and returns the result read lazily from it (a problem whose ``run`` takes no ``recording`` is run
        in memory and saved afterwards). A problem that takes scenarios also takes ``scenario=`` (class
        docstring)."""

    def summary(self, runs: dict[str, Results]) -> dict:
        """Headline figures of the runs (JSON-serialisable, SI or stated units in the key): summary.json."""

    def report(self, runs: dict[str, Results], summary: dict, out_dir: Path) -> list[Path]:
        """Write figures and a README for the runs into ``out_dir``; return the files written."""


def choose_solver(defaults: Mapping[str, BackendOptions], name: str | None, problem: str, **settings) -> BackendOptions:
    """One of a problem's option sets (``defaults``, by backend name; the first is the default) with ``settings``.

    Raises
    ------
    InputError
        ``solver`` for a backend the problem does not run; the setting's name
        for a setting the backend does not take (its settings are listed).
    """
    name = next(iter(defaults)) if name is None else name
    if name not in defaults:
        raise InputError("solver", f"problem '{problem}' runs with the solvers {', '.join(defaults)}; got '{name}'")
    base = defaults[name]
    fields = [f.name for f in dataclasses.fields(base)]
    for key in settings:
        if key not in fields:
            raise InputError(
                key, f"option '{key}' does not apply to solver '{name}'; its options are: {', '.join(fields)}"
            )
    return dataclasses.replace(base, **settings) if settings else base


def scenario_inputs(problem, case: str) -> dict[str, str]:
    """The inputs a scenario may drive in ``case`` of ``problem`` (name → SI unit; the class docstring).

    Raises
    ------
    InputError
        ``--scenario`` for a problem (or case) that takes no scenario.
    """
    method = getattr(problem, "scenario_inputs", None)
    accepts = method(case) if callable(method) else {}
    if not accepts:
        raise InputError(
            "--scenario",
            f"problem '{problem.name}'"
            + (f" (case '{case}')" if callable(method) else "")
            + " takes no scenario file; its inputs come from the problem itself",
        )
    return dict(accepts)


def takes_keyword(function: Callable, keyword: str) -> bool:
    """Whether ``function`` (e.g. a problem's ``run``) takes the keyword argument ``keyword``."""
    import inspect

    params = inspect.signature(function).parameters
    return keyword in params or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())


def available_problems() -> dict[str, metadata.EntryPoint]:
    """Registered problems by name."""
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def load_problem(name: str) -> Problem:
    """The problem registered as ``name``.

    Raises
    ------
    InputError
        For an unknown name, listing the registered ones.
    """
    eps = available_problems()
    if name not in eps:
        raise unknown_name("problem", name, eps)
    return eps[name].load()()
