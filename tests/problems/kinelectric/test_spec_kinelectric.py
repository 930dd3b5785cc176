"""examples/kinelectric-startup.toml against the built-in problem kinelectric-startup: same systems, same numbers.

A short run (0.05 s at the 16 kHz control rate) of each gear model, through the spec and through the problem,
compared channel by channel and on the problem's headline figures (the spec writes its numbers so that they are
the problem's doubles; the tolerance 1e-9 is the task's, the runs agree exactly)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from problems.kinelectric import startup_problem
from workbench.cli import main
from workbench.results import Results
from workbench.spec import load_spec, run_summary

SPEC = Path(__file__).resolve().parents[3] / "examples" / "kinelectric-startup.toml"
T_END, FS = 0.05, 16e3
RTOL = 1e-9


@pytest.fixture(scope="module")
def problems():
    return load_spec(SPEC), startup_problem()


def assert_same(a: Results, b: Results) -> None:
    assert a.channels == b.channels
    for c in b.channels:
        scale = max(float(np.max(np.abs(b[c]))), 1e-300)
        assert float(np.max(np.abs(a[c] - b[c]))) <= RTOL * scale, c
    assert a.units == b.units


def test_the_spec_builds_the_problems_systems(problems):
    spec, built = problems
    assert spec.cases == ("ideal", "dynamic")
    for case in spec.cases:
        s, b = spec.system(case), built.system(case)
        assert s.x_names == b.x_names and s.u_names == b.u_names and s.y_names == b.y_names
        assert s.p_names == b.p_names
        assert np.array_equal(s.parameters(), b.parameters())  # every default, bit for bit
        assert s.derived == b.derived  # the IM speed PI gains follow the same inertias
        p = {"sun.J": 0.04, "ring.J": 0.02}
        assert s.derived_values(s.parameters(p)) == pytest.approx(b.derived_values(b.parameters(p)), rel=1e-15)
    assert spec.solver() == built.solver()  # Sampled(16 kHz) around RK4 with h = 12.5 us
    assert spec.spec.cases["dynamic"].channels == built.recorded_channels("dynamic")


@pytest.mark.parametrize("case", ["ideal", "dynamic"])
def test_spec_run_equals_the_built_in_run(problems, case):
    spec, built = problems
    a = spec.run(case, t_end=T_END, fs=FS)
    b = built.run(case, t_end=T_END, fs=FS)
    assert_same(a, b)
    sa, sb = built.run_summary(a), built.run_summary(b)
    for key, value in sb.items():
        if key in ("wall_time_s", "realtime_factor", "recording_s"):  # timings
            continue
        if isinstance(value, float):
            assert sa[key] == pytest.approx(value, rel=RTOL, abs=1e-12), key
        else:
            assert sa[key] == value, key
    ga, gb = run_summary(a), run_summary(b)
    ga.pop("stats")
    gb.pop("stats")
    assert ga == gb


def test_cli_run_of_the_spec_matches_the_problem(tmp_path, problems):
    _, built = problems
    out = tmp_path / "spec"
    argv = ["run", str(SPEC), "--case", "ideal", "--t-end", str(T_END), "--fs", "16000", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    b = built.run("ideal", t_end=T_END, fs=FS)
    a = Results.load(out / "results.h5", group="ideal")
    assert_same(a, b)
    assert summary["ideal"]["speed_rpm_at_end"]["sun.speed"] == pytest.approx(
        built.run_summary(b)["sun_speed_rpm_at_end"], rel=RTOL
    )
    assert (out / "README.md").exists() and (out / "signals_ideal.png").exists()


def test_cli_refuses_a_grid_off_the_control_rate_before_making_the_folder(tmp_path, capsys):
    out = tmp_path / "x"
    assert main(["run", str(SPEC), "--fs", "20000", "--t-end", "0.01", "--out", str(out), "--quiet"]) == 2
    assert (
        "--fs: output rate 20000.0 Hz must be a whole multiple of the control rate 16000.0 Hz"
        in capsys.readouterr().err
    )
    assert not out.exists()
    assert main(["run", str(SPEC), "--t-end", "0.01003125", "--fs", "32000", "--out", str(out), "--quiet"]) == 2
    assert "--t-end: must be a whole number of control periods" in capsys.readouterr().err
    assert not out.exists()


def test_check_reports_the_spec_errors_of_broken_copies(tmp_path, capsys):
    text = SPEC.read_text().replace('bandwidth = "1884.9555921538758 rad/s"', 'bandwidth = "300 Hz"')
    bad = tmp_path / "broken.toml"
    bad.write_text(text)
    assert main(["check", str(bad)]) == 2
    at = next(i + 1 for i, line in enumerate(text.splitlines()) if 'bandwidth = "300 Hz"' in line)
    expected = f'{bad}:{at}: data.pmsm_control.bandwidth: expected a speed in rad/s, got "300 Hz" (a frequency)'
    assert capsys.readouterr().err.splitlines() == [expected]  # and nothing that follows from it
    text = SPEC.read_text().replace('sampled = { rate = "16 kHz" }', "")
    bad.write_text(text)
    assert main(["check", str(bad)]) == 2
    at = next(i + 1 for i, line in enumerate(text.splitlines()) if line.startswith("solver = "))
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(
        f"{bad}:{at}: run.solver: 'rk4' integrates a continuous system, but the system has digital"
    )
