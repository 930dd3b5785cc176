"""Command line: ``workbench list``, ``workbench run <problem>``, ``workbench check/run FILE.toml``,
``workbench sweep`` (parameter studies on Dask, :mod:`workbench.sweep`) and registered commands.

``workbench run kinelectric-startup`` simulates each case of the problem (its
gear models, layouts, ...; ``--case`` picks some) and writes into the output
folder (default ``reports/<problem>/``):

* ``results.h5`` — the recorded channels at the output rate, one HDF5 group per case,
* ``summary.json`` — the problem's headline figures,
* the figures and a ``README.md`` report.

``--solver``, ``--rtol``, ``--atol`` and ``--step`` reach the problem's run;
a setting its solver does not take is refused before anything runs.

A path ending in ``.toml`` given to ``run`` is a spec file (``docs/spec.md``): it is
validated first (every error ``file:line: item: message``, exit 2, nothing written), then
run as a problem whose cases are the spec's, into ``--out`` (default
``reports/<file stem>/``). ``workbench check FILE.toml`` only validates it.

``--scenario FILE.csv`` drives the problem's inputs from a scenario file
(:mod:`workbench.scenario`, ``docs/scenarios.md``): read and checked against every case
before the folder is made; ``--t-end`` defaults to its length; ``--hold-last`` lets a run go
on after its last time with the last values.

Every option and the output folder are checked before anything runs; files
are written through :class:`~workbench.output_folder.OutputFolder` (staged,
replaced together at the end, one command per folder). A run that fails
writes the finished cases and its partial result to ``results-failed.h5``;
Ctrl-C or SIGTERM to ``results-interrupted.h5`` (exit 130 or 143). In both
cases the earlier ``results.h5``, summary and report stay as they were.
"""

from __future__ import annotations

import argparse
import math
import shutil
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path

from workbench import interrupts
from workbench.errors import InputError, RunInterrupted, SolverError, WorkbenchError
from workbench.output_folder import OutputFolder, strict_json
from workbench.problem import Problem, available_problems, load_problem, scenario_inputs, takes_keyword
from workbench.solvers import Recording

COMMAND_GROUP = "workbench.commands"
"""Entry-point group of further CLI commands (``register(subparsers)`` functions)."""

SOLVER_FLAGS = {"rtol": "--rtol", "atol": "--atol", "max_step": "--step"}
"""Backend setting → the flag that gives it."""
RUN_FLAGS = {"t_end": "--t-end", "fs": "--fs", "t_end/fs": "--t-end/--fs"}
"""Run-front argument → the flag that gives it."""
EXIT_CODES: dict[int, int] = {int(signal.SIGINT): 130, int(signal.SIGTERM): 143}


def check_positive_flags(args, flags: dict[str, str]) -> None:
    """Each given numeric flag is a finite number > 0, or an InputError naming the flag."""
    for key, flag in flags.items():
        value = getattr(args, key, None)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise InputError(flag, f"expected a finite number > 0, got {value!r}")


def progress_bar(label: str):
    """A tqdm bar over simulated time; returns the ``progress(t, t_end)`` callback."""
    from tqdm import tqdm

    bar = None

    def update(t, t_end):
        nonlocal bar
        if bar is None:
            bar = tqdm(
                total=t_end,
                desc=label,
                file=sys.stderr,
                mininterval=0.5,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| t = {n:.2f} of {total:.2f} s [{elapsed}<{remaining}]",
            )
        bar.update(t - bar.n)
        if t >= t_end:
            bar.close()

    return update


def cmd_list(args) -> int:
    for name, ep in sorted(available_problems().items()):
        problem = ep.load()()
        print(
            f"{name:28s} {problem.description}  [cases: {', '.join(problem.cases)}; solvers: {', '.join(problem.solvers)}]"
        )
    return 0


def solver_from_flags(problem, args):
    """The problem's option set from ``--solver/--rtol/--atol/--step``; a setting that does not apply is an error."""
    settings = {key: getattr(args, key) for key in SOLVER_FLAGS if getattr(args, key) is not None}
    try:
        return problem.solver(args.solver, **settings)
    except InputError as e:
        flag = SOLVER_FLAGS.get(e.field, "--solver" if e.field == "solver" else e.field)
        name = args.solver or problem.solvers[0]
        if e.field in SOLVER_FLAGS:
            raise InputError(
                flag,
                f"does not apply to solver '{name}' of {problem.name} ("
                f"{', '.join(f for k, f in SOLVER_FLAGS.items() if k != e.field)} or --solver "
                f"{'/'.join(problem.solvers)} may)",
            ) from None
        raise InputError(flag, str(e).split(": ", 1)[-1]) from None


SPEC_SUFFIX = ".toml"
"""A ``run`` argument ending in this is a spec file, not a problem name."""


def spec_errors(err) -> int:
    """Print a spec's errors, one ``file:line: item: message`` line each, and return the exit code 2."""
    for line in err.lines:
        print(line, file=sys.stderr)
    return 2


def cmd_check(args) -> int:
    from workbench.spec import SpecError, load_spec

    try:
        problem = load_spec(args.file)
    except SpecError as err:
        return spec_errors(err)
    print(problem.check_summary())
    return 0


def cmd_run(args) -> int:
    problem: Problem
    if args.problem.endswith(SPEC_SUFFIX):
        from workbench.spec import SpecError, load_spec

        try:
            spec = load_spec(args.problem)  # validated whole before any folder is made or anything runs
        except SpecError as err:
            return spec_errors(err)
        problem, default_out = spec, spec.default_out
    else:
        problem = load_problem(args.problem)
        default_out = Path("reports") / problem.name
    cases = list(dict.fromkeys(args.case)) if args.case else list(problem.cases)
    for c in cases:
        if c not in problem.cases:
            raise InputError(
                "--case", f"'{c}' is not a case of {problem.name}; valid cases are: {', '.join(problem.cases)}"
            )
    check_positive_flags(args, {"t_end": "--t-end", "fs": "--fs"})
    solver = solver_from_flags(problem, args)
    streams = takes_keyword(problem.run, "recording")
    storage = storage_from_flags(args, problem, streams)
    t_end = args.t_end
    scenario_arg: dict = {}
    if args.scenario is not None:  # read and checked against every case before the folder is made
        from workbench.scenario import read_scenario

        scenario = read_scenario(args.scenario, hold_last=args.hold_last)
        for c in cases:
            scenario.check_inputs(scenario_inputs(problem, c), f"{problem.name} (case '{c}')")
        t_end = scenario.t_end if t_end is None else t_end
        scenario.check_t_end(t_end, "--t-end")
        scenario_arg["scenario"] = scenario
    elif args.hold_last:
        raise InputError("--hold-last", "holds the last values of a scenario file; give one with --scenario FILE.csv")
    if hasattr(problem, "check_grid"):  # a spec checks --t-end/--fs against its control rate before the folder is made
        problem.check_grid(t_end, args.fs)
    with OutputFolder(args.out or default_out) as folder:
        runs = {}
        stream = folder.scratch / "results.h5"  # the runs stream here; staged only when every case has run
        for c in cases:
            progress = None if args.quiet else progress_bar(f"{problem.name} [{c}]")
            extra = dict(scenario_arg)
            if streams:
                extra["recording"] = Recording(stream, group=c.replace("/", "|"), **storage)
            try:
                interrupts.check()  # a stop asked for while the last case was being reported
                runs[c] = problem.run(c, t_end=t_end, fs=args.fs, solver=solver, progress=progress, **extra)
            except SolverError as err:
                kept = save_partial(folder, "results-failed.h5", runs, c, err.partial)
                raise WorkbenchError(
                    f"case '{c}' failed: {err}; the finished cases and the partial run are in {kept}"
                ) from err
            except KeyboardInterrupt as stop:  # in the integration (RunInterrupted, with the partial run) or before
                partial = stop.partial if isinstance(stop, RunInterrupted) else None
                if runs or partial is not None:
                    setattr(stop, "saved", save_partial(folder, "results-interrupted.h5", runs, c, partial))  # noqa: B010
                raise
            except InputError as err:
                raise InputError(RUN_FLAGS.get(err.field, err.field), err.message) from None
        try:
            summary = problem.summary(runs)
            with interrupts.deferred_signals():
                problem.report(runs, summary, folder.staging)
        except (Exception, KeyboardInterrupt) as err:  # the runs are done: keep them, whatever failed after
            folder.discard_staged()
            kept = save_partial(folder, "results-failed.h5", runs, cases[-1], None)
            if isinstance(err, KeyboardInterrupt):
                setattr(err, "saved", kept)  # noqa: B010
                raise
            raise WorkbenchError(
                f"every case ran, but the summary or report failed ({type(err).__name__}: {err}); "
                f"the runs are in {kept}, the earlier summary and report are unchanged"
            ) from err
        with interrupts.deferred_signals(), writing(folder, runs):  # the new set is written whole, or not at all
            (folder.staging / "summary.json").write_text(strict_json(summary))
            if streams:
                folder.stage(stream, "results.h5")
            else:
                h5 = folder.staging / "results.h5"
                for c, res in runs.items():
                    res.save(h5, group=c.replace("/", "|"))
            written = folder.commit()
    for f in written:
        print(f"wrote {f}")
    return 0


REPORT_ALLOWANCE = 16 * 2**20
"""Bytes allowed for a report's figures and text beside the results, when checking the free space."""


@contextmanager
def writing(folder: OutputFolder, runs: dict | None = None) -> Iterator[None]:
    """Check the free space for ``runs`` first (HDF5 does not survive a full disk well), then turn a failed
    write (a full disk, a lost mount) into a WorkbenchError saying where; the earlier files stay."""
    need = REPORT_ALLOWANCE + sum(
        res.nbytes for res in (runs or {}).values() if res is not None and res.files is None
    )  # a streamed run is on disk already
    free = shutil.disk_usage(folder.path).free
    if need > free:
        raise WorkbenchError(
            f"not enough space in {folder.path}: the results need about {need / 2**20:.1f} MiB, "
            f"{free / 2**20:.1f} MiB are free; nothing there was changed"
        )
    try:
        yield
    except OSError as err:
        raise WorkbenchError(
            f"writing into {folder.path} failed ({err.strerror or err}); nothing there was changed"
        ) from None


def save_partial(folder: OutputFolder, name: str, runs: dict, case: str, partial) -> Path:
    """Write the finished runs and the stopped one's partial result to ``name`` in the folder (nothing else
    there changes); returns the file."""
    with interrupts.deferred_signals(), writing(folder, runs | {case: partial}):
        path = folder.staging / name
        streamed = [r.files.path for r in [*runs.values(), partial] if r is not None and r.files is not None]
        if streamed and all(p == folder.scratch / "results.h5" for p in streamed):
            folder.stage(streamed[0], name)  # every run streamed into one file: it is the partial set
        else:
            for c, res in runs.items():
                res.save(path, group=c.replace("/", "|"))
            if partial is not None:
                partial.save(path, group=case.replace("/", "|"))
        folder.commit()
    return folder.path / name


def storage_from_flags(args, problem, streams: bool) -> dict:
    """The :class:`Recording` settings from ``--store-rate``, ``--float32`` and ``--compression`` (checked).

    Raises
    ------
    InputError
        Naming the flag: a malformed ``PATTERN=HZ``, a rate <= 0, or storage
        flags for a problem whose runs cannot stream.
    """
    rates: dict[str, float] = {}
    for item in args.store_rate or []:
        pattern, sep, value = item.partition("=")
        try:
            rate = float(value)
        except ValueError:
            rate = float("nan")
        if not sep or not pattern or not (math.isfinite(rate) and rate > 0):
            raise InputError("--store-rate", f"expected PATTERN=HZ with a rate > 0 (e.g. 'gear.*=1000'), got {item!r}")
        rates[pattern] = rate
    given = bool(rates) or args.float32 or args.compression is not None
    if given and not streams:
        raise InputError(
            "--store-rate/--float32/--compression",
            f"problem {problem.name} does not stream its runs (its run() takes no recording), so these do not apply",
        )
    out: dict = {"rates": rates, "dtype": "float32" if args.float32 else "float64"}
    if args.compression is not None:
        out["compression"] = args.compression
    Recording("check", **out)  # the settings' own checks, before anything runs
    return out


def cmd_sweep(args) -> int:
    from workbench.spec import SpecError
    from workbench.sweep import sweep

    try:
        summary = sweep(
            args.problem,
            args.param or [],
            mode=args.mode,
            cases=args.case,
            t_end=args.t_end,
            fs=args.fs,
            metrics=args.metric or [],
            out=args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.quiet,
            notes=lambda note: print(note, file=sys.stderr),
        )
    except SpecError as err:
        return spec_errors(err)
    failed = [p for p in summary["points"] if p["status"] != "ok"]
    skipped = sum(p["skipped"] for p in summary["points"])
    for p in failed:
        print(f"point {p['folder']} {p['params']} failed: {p['error']}", file=sys.stderr)
    print(
        f"{len(summary['points'])} points ({skipped} resumed, {len(failed)} failed) on {summary['workers']} "
        f"workers in {summary['wall_s']:.1f} s"
    )
    for f in summary["written"]:
        print(f"wrote {f}")
    return 1 if failed else 0


def add_sweep_parser(sub) -> None:
    """``workbench sweep``: a parameter study on Dask (docs/sweeps.md)."""
    s = sub.add_parser(
        "sweep",
        help="run a problem (or spec file) over a grid of parameter values on Dask (docs/sweeps.md)",
        description="Run a problem's cases at every point of a parameter grid, on a local Dask cluster or on "
        "--scheduler; each point's results in OUT/points/<NNN>/, the metrics over the grid in OUT/metrics.nc.",
    )
    s.add_argument("problem", help="problem name (see `workbench list`) or a spec file FILE.toml")
    s.add_argument(
        "--param",
        action="append",
        metavar="NAME=V1,V2,...",
        help="parameter (qualified name or fnmatch pattern, also matched as <kind>.<block>.<name>, e.g. "
        "'mesh.*.D') and its values in SI units; repeat for more axes",
    )
    mode = s.add_mutually_exclusive_group()
    mode.add_argument("--grid", dest="mode", action="store_const", const="grid", help="Cartesian product (default)")
    mode.add_argument("--zip", dest="mode", action="store_const", const="zip", help="point i: the i-th of each list")
    s.set_defaults(mode="grid")
    s.add_argument(
        "--metric",
        action="append",
        metavar="KEY",
        help="summary key to gather, flattened with dots (case.key; with one case the key alone); "
        "repeat; default every number",
    )
    s.add_argument(
        "--case",
        action="append",
        default=None,
        help="run this case only (repeat; default: every case in which each --param matches, the others left out "
        "with a note)",
    )
    s.add_argument("--t-end", type=float, default=None, help="end time in s (default: the problem's)")
    s.add_argument("--fs", type=float, default=None, help="output sampling rate in Hz (default: the problem's)")
    s.add_argument("--workers", type=int, default=None, help="worker processes of the local cluster (default 2)")
    s.add_argument("--scheduler", default=None, help="address of a running Dask scheduler, tcp://host:8786")
    s.add_argument("--out", default=None, help="output folder (default: reports/sweep-<problem>/)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_sweep)


def cmd_fmu(args) -> int:
    """``workbench fmu``: one FMI 2.0 Co-Simulation FMU of a problem's case (workbench/fmu.py)."""
    from workbench.fmu import export_fmu
    from workbench.solvers import RK4, Sampled

    problem: Problem
    if args.problem.endswith(SPEC_SUFFIX):
        from workbench.spec import SpecError, load_spec

        try:
            problem = load_spec(args.problem)
        except SpecError as err:
            return spec_errors(err)
    else:
        problem = load_problem(args.problem)
    case = args.case or problem.cases[0]
    if case not in problem.cases:
        raise InputError(
            "--case", f"'{case}' is not a case of {problem.name}; valid cases are: {', '.join(problem.cases)}"
        )
    if not hasattr(problem, "system"):
        raise InputError("problem", f"{problem.name} does not offer system(case), which an FMU is built from")
    check_positive_flags(args, {"fs": "--fs", "max_step": "--step", "t_end": "--t-end"})
    system = problem.system(case)
    settings = {"max_step": args.max_step} if args.max_step is not None else {}
    solver = problem.solver("rk4", **settings) if "rk4" in problem.solvers else RK4(**settings)
    if isinstance(solver, Sampled):  # digital control: one control period per communication step
        fs = float(args.fs or solver.rate)
    else:
        fs = float(args.fs or problem.fs)
        if not isinstance(solver, RK4):
            solver = RK4(max_step=args.max_step if args.max_step is not None else 1.0 / fs)
    name = "".join(c if c.isalnum() else "_" for c in f"{problem.name}_{case}")
    with OutputFolder(args.out or Path("reports") / "fmu" / name) as folder:
        export_fmu(
            system,
            folder.staging,
            name=name,
            fs=fs,
            solver=solver,
            t_end=float(args.t_end or problem.t_end),
            channels=getattr(problem, "recorded_channels", lambda c: None)(case),
        )
        written = folder.commit()
    for f in written:
        print(f"wrote {f}")
    return 0


def add_fmu_parser(sub) -> None:
    """``workbench fmu``: an FMI 2.0 Co-Simulation FMU of a problem's case."""
    f = sub.add_parser("fmu", help="export a problem's case (or a spec's) as an FMI 2.0 Co-Simulation FMU")
    f.add_argument("problem", help="problem name (see `workbench list`) or a spec file FILE.toml")
    f.add_argument("--case", "--gear", dest="case", default=None, help="the case (default: the problem's first)")
    f.add_argument(
        "--fs",
        type=float,
        default=None,
        help="communication rate in Hz (default: the problem's fs; with digital control its control rate)",
    )
    f.add_argument("--step", dest="max_step", type=float, default=None, help="largest RK4 step in s")
    f.add_argument("--t-end", type=float, default=None, help="the default experiment's stop time in s")
    f.add_argument("--out", default=None, help="output folder (default: reports/fmu/<problem>_<case>/)")
    f.set_defaults(func=cmd_fmu)


BUILT_IN_COMMANDS = frozenset({"list", "run", "sweep", "fmu", "check"})
"""Commands this module defines; the others come from the ``workbench.commands`` entry points."""


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The command line's parser. With ``command`` a built-in one, no entry-point command is loaded, and
    with an entry point's name only that one: their modules import the linearisation and the problems'
    reports (about 2 s, which a sweep or a run paid for nothing); otherwise (help, an unknown command)
    all of them, so that help and errors list every command."""
    ap = argparse.ArgumentParser(
        prog="workbench", description="Transient simulation and NVH analysis of electric drivetrains."
    )
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the registered problems").set_defaults(func=cmd_list)
    r = sub.add_parser("run", help="simulate a problem (or a spec file) and write its results and report")
    r.add_argument("problem", help="problem name (see `workbench list`) or a spec file FILE.toml (docs/spec.md)")
    r.add_argument("--t-end", type=float, default=None, help="end time in s (default: the problem's)")
    r.add_argument("--fs", type=float, default=None, help="output sampling rate in Hz (default: the problem's)")
    r.add_argument(
        "--case",
        "--gear",
        dest="case",
        action="append",
        default=None,
        help="run this case only (repeat; for the kinelectric problems a gear model; default: all)",
    )
    r.add_argument(
        "--out", default=None, help="output folder (default: reports/<problem>/ or reports/<spec file stem>/)"
    )
    r.add_argument("--solver", default=None, help="backend (default: the problem's first; `workbench list` shows them)")
    r.add_argument("--rtol", type=float, default=None, help="relative tolerance (adaptive solvers)")
    r.add_argument("--atol", type=float, default=None, help="absolute tolerance on scaled states (adaptive solvers)")
    r.add_argument(
        "--step",
        dest="max_step",
        type=float,
        default=None,
        help="step in s: the step of rk4, the largest internal step of idas/cvodes",
    )
    r.add_argument(
        "--store-rate",
        action="append",
        default=None,
        metavar="PATTERN=HZ",
        help="store the channels matching PATTERN at HZ (anti-alias filtered, decimated; repeat, the last match "
        "wins), e.g. --store-rate '*=1000' --store-rate 'carrier.torque=16000'",
    )
    r.add_argument("--float32", action="store_true", help="store the channels as float32 (default float64)")
    r.add_argument(
        "--compression", choices=("gzip", "lzf", "none"), default=None, help="compression of results.h5 (default gzip)"
    )
    r.add_argument(
        "--scenario",
        default=None,
        metavar="FILE.csv",
        help="drive the problem's inputs from a scenario file (docs/scenarios.md); --t-end defaults to its length",
    )
    r.add_argument(
        "--hold-last",
        action="store_true",
        help="with --scenario: a run longer than the scenario holds its last values (default: an error)",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)
    add_sweep_parser(sub)
    add_fmu_parser(sub)
    c = sub.add_parser("check", help="validate a spec file without running it")
    c.add_argument("file", help="spec file FILE.toml (docs/spec.md)")
    c.set_defaults(func=cmd_check)
    # further commands (eigen, tune, ...) register under the entry-point group
    # "workbench.commands": a function register(subparsers) that adds its parser
    if command not in BUILT_IN_COMMANDS:
        entry_points = sorted(metadata.entry_points(group=COMMAND_GROUP), key=lambda e: e.name)
        known = {ep.name for ep in entry_points}
        for ep in entry_points:
            if command is None or ep.name == command or command not in known:
                ep.load()(sub)
    return ap


def requested_command(argv: list[str]) -> str | None:
    """The command word of ``argv``, or None where it does not start with one (``-h``: the help lists them all)."""
    return argv[0] if argv and not argv[0].startswith("-") else None


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(requested_command(argv)).parse_args(argv)
    # SIGINT and SIGTERM ask a run to stop at its next chunk (workbench.interrupts); a second one stops at once
    with interrupts.soft_interrupts((signal.SIGINT, signal.SIGTERM)):
        try:
            code = args.func(args)
            late = interrupts.pending()  # a signal held back while the files were written
            if late:
                name = signal.Signals(late).name
                print(
                    f"interrupted by {name} after the command's files were written (they are complete)", file=sys.stderr
                )
                return EXIT_CODES.get(late, 130)
            return code
        except WorkbenchError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        except KeyboardInterrupt as stop:
            signum = getattr(stop, "signum", None) or interrupts.pending() or signal.SIGINT
            where = f" at t = {stop.t_reached:.6g} s" if isinstance(stop, RunInterrupted) else ""
            saved = getattr(stop, "saved", None)
            kept = f"; the finished cases and the partial run are in {saved}" if saved else ""
            name = signal.Signals(signum).name
            print(f"interrupted by {name}{where}{kept}; earlier results are unchanged", file=sys.stderr)
            return EXIT_CODES.get(signum, 130)


if __name__ == "__main__":
    sys.exit(main())
