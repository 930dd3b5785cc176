"""``workbench eigen <problem> [options]``: a problem's eigenfrequency study.

Registered as a CLI command through the entry-point group
``workbench.commands`` (pyproject.toml). The study itself is the problem's:
problems register an eigen study under the entry-point group
``workbench.eigen``, a callable returning an :class:`EigenStudy`, so
``linearize`` never imports ``problems`` and knows no problem's options. The
study declares its own command-line options (the times of the operating
points and their defaults among them); ``workbench eigen <problem> --help``
lists them.
"""

from __future__ import annotations

import argparse
from importlib import metadata
from pathlib import Path
from typing import Protocol

from workbench.errors import unknown_name

EIGEN_GROUP = "workbench.eigen"


class EigenStudy(Protocol):
    """What a problem registers under ``workbench.eigen``."""

    name: str

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Add the study's options (``--at``, ``--out``, ...) to ``parser``."""

    def run(self, args: argparse.Namespace) -> list[Path]:
        """Run the study with the parsed options; return the files written."""


def eigen_studies() -> dict:
    return {ep.name: ep for ep in metadata.entry_points(group=EIGEN_GROUP)}


def cmd_eigen(args) -> int:
    studies = eigen_studies()
    if args.problem not in studies:
        raise unknown_name("problem with an eigen study", args.problem, sorted(studies))
    study = studies[args.problem].load()()
    parser = argparse.ArgumentParser(
        prog=f"workbench eigen {args.problem}", description=f"eigenfrequency study of {args.problem}"
    )
    study.add_arguments(parser)
    options = parser.parse_args(args.options)
    for f in study.run(options):
        print(f"wrote {f}")
    return 0


def register(subparsers) -> None:
    """Add ``eigen`` to the ``workbench`` command line."""
    e = subparsers.add_parser(
        "eigen", help="linearise a problem's run at given times and write an eigenfrequency report", add_help=True
    )
    e.add_argument("problem", help="problem with an eigen study (e.g. kinelectric-startup)")
    e.add_argument("options", nargs=argparse.REMAINDER, help="the study's options (workbench eigen <problem> --help)")
    e.set_defaults(func=cmd_eigen)
