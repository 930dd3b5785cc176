"""One front for every transient run: :func:`simulate` with a backend chosen by ``solver``.

=========  ==========================================================================
solver     backend
=========  ==========================================================================
"idas"     :class:`IDAS`: SUNDIALS IDAS on the DAE (default)
"cvodes"   :class:`CVODES`: SUNDIALS CVODES on the ODE (algebraic variables eliminated)
"rk4"      :class:`RK4`: compiled fixed-step RK4
"sampled"  :class:`Sampled`: digital controllers sampled at a rate, with hold and delay;
           the plant integrated by an inner RK4 (compiled) or CVODES/IDAS (reference)
=========  ==========================================================================

``simulate(system, t_end, fs, solver="rk4", max_step=1e-5)`` or
``simulate(system, t_end, fs, solver=RK4(max_step=1e-5))``: a setting the chosen
backend does not take is an error that lists the ones it does. Every backend
shares the setup (grid, inputs, start state, recorded channels), the result
layout, the statistics keys and the failure path (:mod:`workbench.solvers.base`).
"""

from __future__ import annotations

import dataclasses
import signal
import time
import warnings
from collections.abc import Callable, Iterable, Mapping

from workbench import interrupts
from workbench.errors import InputError, RunInterrupted, SolverError
from workbench.results import Results
from workbench.solvers.base import (
    BackendOptions,
    InputValue,
    RunSetup,
    input_block,
    input_matrix,
    make_setup,
    output_grid,
    output_selection,
)
from workbench.solvers.fixed_step import RK4
from workbench.solvers.recording import STATS_KEYS, Recorder, Recording, RunFailure, TableClampWarning
from workbench.solvers.sampled import Sampled
from workbench.solvers.sundials import CVODES, IDAS, AdaptiveOptions, integrator
from workbench.system import System

SOLVERS: dict[str, type[BackendOptions]] = {"idas": IDAS, "cvodes": CVODES, "rk4": RK4, "sampled": Sampled}
"""Backend name → its option set."""


def solver_options(solver: str = "idas", **settings) -> BackendOptions:
    """The option set of backend ``solver`` with ``settings``.

    Raises
    ------
    InputError
        ``solver`` for an unknown backend; the setting's name for a setting
        the backend does not take (its settings are listed).
    """
    if solver not in SOLVERS:
        raise InputError("solver", f"unknown solver '{solver}'; valid solvers are: {', '.join(SOLVERS)}")
    cls = SOLVERS[solver]
    fields = [f.name for f in dataclasses.fields(cls)]
    for key in settings:
        if key not in fields:
            raise InputError(
                key, f"option '{key}' does not apply to solver '{solver}'; its options are: {', '.join(fields)}"
            )
    return cls(**settings)


def simulate(
    system: System,
    t_end: float,
    fs: float,
    *,
    solver: str | BackendOptions = "idas",
    params: Mapping[str, float] | None = None,
    inputs: Mapping[str, InputValue] | None = None,
    x0: Mapping[str, float] | None = None,
    channels: Iterable[str] | None = None,
    progress: Callable[[float, float], None] | None = None,
    meta: Mapping | None = None,
    nonfinite: str = "error",
    recording: Recording | None = None,
    **settings,
) -> Results:
    """Integrate ``system`` from t = 0 to ``t_end`` and return the recorded outputs at ``fs``.

    Parameters
    ----------
    system : System
    t_end : float
        End time, s (> 0).
    fs : float
        Output sampling rate, Hz (> 0); t_end · fs must be a whole number.
    solver : str or backend options
        ``"idas"`` (default), ``"cvodes"``, ``"rk4"``, ``"sampled"``, or an
        option set (:class:`IDAS`, :class:`CVODES`, :class:`RK4`, :class:`Sampled`).
    params : dict, optional
        Parameter overrides by qualified name, in the parameter's SI unit.
    inputs : dict, optional
        External inputs by name: a constant, or a function of the time grid
        (s, array) giving the value held on (t_{k−1}, t_k] at sample k.
        Inputs not given take their port default.
    x0 : dict, optional
        Start values of states by name (physical units); others take their
        declared start.
    channels : iterable of str, optional
        Outputs to record (names or shell patterns); default all. States,
        algebraic variables and clamp monitors are always recorded.
    progress : callable, optional
        ``progress(t_reached, t_end)`` after every chunk.
    meta : dict, optional
        Extra metadata to store with the result (e.g. the problem name).
    nonfinite : str
        A NaN or infinite recorded output is an error (``"error"``, default:
        a :class:`SolverError` naming the channel and the time, the result
        before it kept) or a warning with ``meta["nonfinite"]`` (``"warn"``).
    recording : Recording, optional
        Stream the channels into an HDF5 file as the run goes (per-channel
        rates, float32, compression: :class:`Recording`); the result is then
        read lazily from the file and the run's memory does not grow with
        ``t_end``. Default: held in memory (within ``$WORKBENCH_MEMORY_BUDGET``).
    **settings
        Settings of the backend named by ``solver`` (e.g. ``rtol=1e-8``).

    Returns
    -------
    Results
        The recorded outputs and every external input, on the grid.

    Raises
    ------
    InputError
        For bad arguments, naming the field; for a setting the backend does
        not take; for a system the backend cannot run.
    SolverError
        If the integration fails or an output is not finite; ``err.partial``
        holds the result up to ``err.t_reached``.
    RunInterrupted
        On Ctrl-C (a KeyboardInterrupt), with ``err.partial`` up to ``err.t_reached``.
    """
    if isinstance(solver, BackendOptions):
        if settings:
            raise InputError(
                next(iter(settings)),
                f"give the settings inside the option set {type(solver).__name__}(...) "
                "or name the solver as a string, not both",
            )
        opts = solver
    elif isinstance(solver, str):
        opts = solver_options(solver, **settings)
    else:
        raise InputError("solver", f"expected a solver name ({', '.join(SOLVERS)}) or an option set, got {solver!r}")
    if nonfinite not in ("error", "warn"):
        raise InputError("nonfinite", f"expected 'error' or 'warn', got {nonfinite!r}")
    opts.check_system(system)
    if recording is not None and not isinstance(recording, Recording):
        raise InputError("recording", f"expected a Recording(path, ...), got {recording!r}")
    setup = make_setup(system, t_end, fs, params, inputs, x0, channels, meta, recording)
    opts.check_setup(setup)  # before the recorder creates (or replaces) a file
    record = opts.record_at(fs)
    rec = Recorder(setup, recording, nonfinite)
    wall0 = time.perf_counter()

    def checked_progress(t_reached: float, t_final: float) -> None:  # a safe point: between chunks
        interrupts.check()
        if progress is not None:
            progress(t_reached, t_final)

    try:
        with interrupts.soft_interrupts():
            stats = opts.run(setup, rec, checked_progress)
    except RunFailure as f:
        partial = rec.results(record, {}, time.perf_counter() - wall0, kept=f.kept, failed=f.detail or f.message)
        raise SolverError(f.message, setup.time(f.kept - 1), partial) from None
    except KeyboardInterrupt as stop:
        kept = rec.done
        partial = rec.results(record, {}, time.perf_counter() - wall0, kept=kept, failed="interrupted")
        signum = stop.signum if isinstance(stop, interrupts.Stop) else signal.SIGINT
        raise RunInterrupted(setup.time(kept - 1), partial, signum) from None
    except BaseException:
        rec.abandon()
        raise
    res = rec.results(record, stats, time.perf_counter() - wall0)
    if rec.first_bad is not None:  # nonfinite="warn"
        k, channel = rec.first_bad
        warnings.warn(f"output '{channel}' is not finite (NaN or inf) from t = {setup.time(k):.6g} s", stacklevel=2)
    return res


__all__ = [
    "simulate",
    "solver_options",
    "SOLVERS",
    "BackendOptions",
    "IDAS",
    "CVODES",
    "RK4",
    "Sampled",
    "AdaptiveOptions",
    "RunSetup",
    "Recorder",
    "RunFailure",
    "InputValue",
    "TableClampWarning",
    "STATS_KEYS",
    "Recording",
    "input_block",
    "input_matrix",
    "make_setup",
    "output_grid",
    "output_selection",
    "integrator",
]
