"""A spec file as a :class:`~workbench.problem.Problem`: what ``workbench run FILE.toml`` runs.

:class:`SpecProblem` has the problem protocol (``cases``, ``t_end``, ``fs``, ``solvers``,
``solver``, ``run``, ``summary``, ``report``), so the CLI runs a spec through the same
output-folder staging, locking, failure and interrupt handling as a registered problem.
Its summary holds generic figures of each case: the final value of every recorded speed
(rad/s and rpm), the final and the peak absolute value of every recorded torque (N m), and
the run statistics; its report is a README.md with a figure of the speeds and torques.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from workbench.errors import InputError
from workbench.results import Results
from workbench.solvers import BackendOptions, Recording, simulate
from workbench.solvers.sampled import hold_blocks
from workbench.spec.load import INTEGRATORS, Spec, grid_problems, read_spec
from workbench.units import rad_s_to_rpm, same_dimension

if TYPE_CHECKING:  # workbench.scenario reads units through workbench.spec
    from workbench.scenario import Scenario

MAX_LINES = 10
"""Most channels drawn per axis of the report's figure."""


def speed_channels(res: Results) -> list[str]:
    """Recorded channels in rad/s whose name ends in ``speed`` (body speeds, references, machine speeds)."""
    return [c for c in res.channels if c.rsplit(".", 1)[-1].endswith("speed") and _unit_is(res, c, "rad/s")]


def torque_channels(res: Results) -> list[str]:
    """Recorded channels in N m whose last name part holds ``torque``."""
    return [c for c in res.channels if "torque" in c.rsplit(".", 1)[-1] and _unit_is(res, c, "N m")]


def _unit_is(res: Results, channel: str, unit: str) -> bool:
    u = res.units.get(channel, "")
    try:
        return bool(u) and same_dimension(u, unit)
    except Exception:  # an unreadable unit string in a loaded file: not this quantity
        return False


def run_summary(res: Results) -> dict:
    """Generic figures of one run (keys carry their units): final speeds, final and peak torques, statistics."""
    speeds, torques = speed_channels(res), torque_channels(res)
    stats = dict(res.meta.get("stats", {}))
    return {
        "t_end_s": float(res.t[-1]),
        "samples": int(len(res.t)),
        "speed_rad_s_at_end": {c: float(res[c][-1]) for c in speeds},
        "speed_rpm_at_end": {c: float(rad_s_to_rpm(res[c][-1])) for c in speeds},
        "torque_Nm_at_end": {c: float(res[c][-1]) for c in torques},
        "torque_Nm_peak_abs": {c: float(np.max(np.abs(res[c]))) for c in torques},
        "stats": {k: (float(v) if isinstance(v, float | np.floating) else v) for k, v in stats.items()},
    }


class SpecProblem:
    """A validated spec file as a problem (module docstring). Build it with :func:`load_spec`."""

    def __init__(self, spec: Spec):
        self.spec = spec
        self.name = spec.path.stem
        self.description = spec.title
        self.cases = tuple(spec.cases)
        assert spec.run.t_end is not None and spec.run.fs is not None  # checked by read_spec
        self.t_end: float = spec.run.t_end
        self.fs: float = spec.run.fs
        self.solvers = (spec.run.solver, *(s for s in INTEGRATORS if s != spec.run.solver))

    @property
    def default_out(self) -> Path:
        """``reports/<spec file stem>/`` (relative to the working directory, as for registered problems)."""
        return Path("reports") / self.name

    def system(self, case: str | None = None):
        """The system of a case (default the first)."""
        return self.spec.cases[case or self.cases[0]].system

    def check_grid(self, t_end: float | None = None, fs: float | None = None) -> None:
        """Check an output grid given on the command line against the spec's solver before anything runs.

        Raises
        ------
        InputError
            ``--t-end`` or ``--fs``, saying what is wrong (e.g. fs not a whole multiple of the control rate).
        """
        flags = {"t_end": "--t-end", "fs": "--fs"}
        for key, message in grid_problems(
            self.spec.run, self.t_end if t_end is None else t_end, self.fs if fs is None else fs
        ):
            raise InputError(flags[key], message)

    def solver(self, name: str | None = None, **settings) -> BackendOptions:
        """The spec's option set; ``name`` picks another integrator (the spec's settings then do not apply),
        ``settings`` override; inside the sampled-data backend if the spec has ``[run] sampled``."""
        return self.spec.run.options(name, **settings)

    def run(
        self,
        case: str | None = None,
        *,
        t_end: float | None = None,
        fs: float | None = None,
        solver: BackendOptions | None = None,
        params: dict | None = None,
        progress: Callable[[float, float], None] | None = None,
        scenario: Scenario | None = None,
        recording: Recording | None = None,
    ) -> Results:
        """Simulate one case with the spec's scenario, parameters and channels (``params`` add overrides).

        ``scenario``: a scenario file (:class:`~workbench.scenario.Scenario`) whose columns drive external
        inputs of the case's system (:meth:`scenario_inputs`) in place of the spec's ``[scenario]``; inputs
        it does not give keep the spec's. The run then lasts the file's length unless ``t_end`` says otherwise.
        ``recording`` streams the channels to a file as the run goes.
        """
        case = self.cases[0] if case is None else case
        if case not in self.spec.cases:
            raise InputError("case", f"unknown case '{case}' of {self.name}; valid cases are: {', '.join(self.cases)}")
        c = self.spec.cases[case]
        inputs = dict(c.inputs)
        meta: dict[str, object] = {"spec": str(self.spec.path), "case": c.name, "title": self.spec.title}
        if scenario is not None:
            scenario.check_inputs(self.scenario_inputs(case), f"{self.name} (case '{case}')")
            t_end = scenario.t_end if t_end is None else t_end
            scenario.check_t_end(t_end)
            inputs |= scenario.inputs()
            meta["scenario"] = scenario.record()
        return simulate(
            c.system,
            self.t_end if t_end is None else t_end,
            self.fs if fs is None else fs,
            solver=solver or self.solver(),
            params=c.params | (params or {}),
            inputs=inputs,
            x0=c.start or None,
            channels=c.channels,
            progress=progress,
            meta=meta,
            recording=recording,
        )

    def scenario_inputs(self, case: str | None = None) -> dict[str, str]:
        """The inputs a scenario file may drive in a case: its system's external inputs (name → SI unit), but
        the inputs of sample-and-holds (the sampled-data backend drives those)."""
        system = self.system(case)
        held = {f"{h}.held" for h in hold_blocks(system)}
        return {name: system.unit(name) for name in system.u_names if name not in held}

    def summary(self, runs: dict[str, Results]) -> dict:
        """summary.json: per case, :func:`run_summary` (and the scenario file that drove it, if one did)."""
        out = {}
        for case, res in runs.items():
            out[case] = run_summary(res)
            if "scenario" in res.meta:
                out[case]["scenario"] = res.meta["scenario"]
        return out

    def report(self, runs: dict[str, Results], summary: dict, out_dir: Path) -> list[Path]:
        """README.md and one figure per case (speeds in rpm above, torques in N m below)."""
        from workbench.plots.timeseries import figure, plot_channels, save_figure

        out_dir = Path(out_dir)
        written = []
        lines = [f"# {self.spec.title}", ""]
        if self.spec.description:
            lines += [self.spec.description, ""]
        lines += [
            f"Spec file: `{self.spec.path}`. Generated by `workbench run {self.spec.path}`; the results of every case "
            "are in `results.h5` (one group per case), the figures of the tables below in `summary.json`.",
            "",
        ]
        for case, res in runs.items():
            s = summary[case]
            speeds, torques = speed_channels(res), torque_channels(res)
            fig, axes = figure(2, 1)
            if speeds:
                plot_channels(
                    res,
                    {c: c for c in speeds[:MAX_LINES]},
                    ax=axes[0],
                    ylabel="speed in rpm",
                    title=f"{case}: speeds",
                    to_rpm=True,
                )
            if torques:
                plot_channels(
                    res,
                    {c: c for c in torques[:MAX_LINES]},
                    ax=axes[1],
                    ylabel="torque in N m",
                    title=f"{case}: torques",
                )
            png = out_dir / f"signals_{case.replace('/', '_')}.png"
            save_figure(fig, png)
            written.append(png)
            lines += [f"## Case `{case}`", "", f"{s['t_end_s']:g} s at {res.fs:g} Hz, {s['samples']} samples.", ""]
            if "scenario" in s:
                sc = s["scenario"]
                lines += [
                    f"Inputs {', '.join(f'`{n}`' for n in sc['inputs'])} from the scenario file `{sc['path']}` "
                    f"(SHA-256 `{sc['sha256']}`, {sc['t_end_s']:g} s"
                    + (", last values held after it" if sc["hold_last"] else "")
                    + ").",
                    "",
                ]
            lines += [f"![speeds and torques of {case}]({png.name})", ""]
            if speeds or torques:
                lines += ["| channel | at the end | peak abs |", "|---|---|---|"]
                lines += [f"| `{c}` | {s['speed_rpm_at_end'][c]:.6g} rpm | |" for c in speeds]
                lines += [
                    f"| `{c}` | {s['torque_Nm_at_end'][c]:.6g} N m | {s['torque_Nm_peak_abs'][c]:.6g} N m |"
                    for c in torques
                ]
                lines.append("")
        readme = out_dir / "README.md"
        readme.write_text("\n".join(lines))
        return [readme, *written]

    def check_summary(self) -> str:
        """One line for ``workbench check``: components, connections, states and inputs of each case."""
        parts = []
        for name, c in self.spec.cases.items():
            s = c.system
            n_scn = len(c.inputs)
            text = (
                f"{c.components} components, {c.connections} connections, {len(s.x_names)} states, "
                f"{len(s.u_names)} inputs ({n_scn} from the scenario)"
            )
            parts.append(text if len(self.spec.cases) == 1 else f"case {name}: {text}")
        return f"ok: {self.spec.path}: " + "; ".join(parts)


def load_spec(path) -> SpecProblem:
    """Read and validate a spec file and build its systems (:func:`workbench.spec.load.read_spec`).

    Raises
    ------
    SpecError
        One ``file:line: item: message`` line per error; nothing has run.
    """
    return SpecProblem(read_spec(path))
