"""Command line: ``workbench list``, ``workbench run <problem>`` and registered commands.

``workbench run kinelectric-startup`` simulates each case of the problem (its
gear models, layouts, ...; ``--case`` picks some) and writes into the output
folder (default ``reports/<problem>/``):

* ``results.h5`` — the recorded channels at the output rate, one HDF5 group per case,
* ``summary.json`` — the problem's headline figures,
* the figures and a ``README.md`` report.

``--solver``, ``--rtol``, ``--atol`` and ``--step`` reach the problem's run;
a setting its solver does not take is refused before anything runs.
"""

from __future__ import annotations

import argparse
import json
import sys
from importlib import metadata
from pathlib import Path

from workbench.errors import InputError, SolverError, WorkbenchError
from workbench.problem import available_problems, load_problem

COMMAND_GROUP = "workbench.commands"
"""Entry-point group of further CLI commands (``register(subparsers)`` functions)."""

SOLVER_FLAGS = {"rtol": "--rtol", "atol": "--atol", "max_step": "--step"}
"""Backend setting → the flag that gives it."""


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


def cmd_run(args) -> int:
    problem = load_problem(args.problem)
    cases = list(dict.fromkeys(args.case)) if args.case else list(problem.cases)
    for c in cases:
        if c not in problem.cases:
            raise InputError(
                "--case", f"'{c}' is not a case of {problem.name}; valid cases are: {', '.join(problem.cases)}"
            )
    solver = solver_from_flags(problem, args)
    out = Path(args.out) if args.out else Path("reports") / problem.name
    out.mkdir(parents=True, exist_ok=True)
    runs = {}
    for c in cases:
        progress = None if args.quiet else progress_bar(f"{problem.name} [{c}]")
        try:
            runs[c] = problem.run(c, t_end=args.t_end, fs=args.fs, solver=solver, progress=progress)
        except SolverError as err:
            kept = save_failed(out, runs, c, err)
            raise WorkbenchError(
                f"case '{c}' failed: {err}; the finished cases and the partial run are in {kept}"
            ) from err
    summary = problem.summary(runs)
    h5 = out / "results.h5"
    if h5.exists():
        h5.unlink()  # one file per invocation: never mix runs of different invocations
    for c, res in runs.items():
        res.save(h5, group=c.replace("/", "|"))
    files = problem.report(runs, summary, out)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {h5}")
    print(f"wrote {out / 'summary.json'}")
    for f in files:
        print(f"wrote {f}")
    return 0


def save_failed(out: Path, runs: dict, case: str, err: SolverError) -> Path:
    """Write the finished runs and the failed one's partial result to ``out/results-failed.h5`` (the earlier
    ``results.h5``, summary and report stay as they were); returns the file."""
    path = out / "results-failed.h5"
    if path.exists():
        path.unlink()
    for c, res in runs.items():
        res.save(path, group=c.replace("/", "|"))
    if err.partial is not None:
        err.partial.save(path, group=case.replace("/", "|"))
    return path


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="workbench", description="Transient simulation and NVH analysis of electric drivetrains."
    )
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the registered problems").set_defaults(func=cmd_list)
    r = sub.add_parser("run", help="simulate a problem and write its results and report")
    r.add_argument("problem", help="problem name (see `workbench list`)")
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
    r.add_argument("--out", default=None, help="output folder (default: reports/<problem>/)")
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
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)
    # further commands (eigen, tune, ...) register under the entry-point group
    # "workbench.commands": a function register(subparsers) that adds its parser
    for ep in sorted(metadata.entry_points(group=COMMAND_GROUP), key=lambda e: e.name):
        ep.load()(sub)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except WorkbenchError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
