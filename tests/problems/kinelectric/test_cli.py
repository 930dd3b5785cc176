"""The command line: list, run (short), and clear errors."""

import json

import pytest

from workbench.cli import main
from workbench.errors import InputError
from workbench.problem import load_problem


def test_list(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "kinelectric-startup " in out and "kinelectric-startup-torque-sources" in out and "planetary-layouts" in out


def test_run_writes_results_summary_and_report(tmp_path, capsys):
    out = tmp_path / "rep"
    assert (
        main(
            [
                "run",
                "kinelectric-startup-torque-sources",
                "--gear",
                "ideal",
                "--t-end",
                "0.3",
                "--fs",
                "2000",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {"ideal", "paper"}  # the paper's values under "paper", same keys
    for key in ("sun_speed_rpm_at_end", "ring_speed_rpm_at_end", "carrier_torque_Nm_mean_last_s", "im_torque_Nm_max"):
        assert isinstance(summary["ideal"][key], float)
    assert (out / "results.h5").exists() and (out / "README.md").exists() and (out / "speeds_ideal.png").exists()
    assert str(out / "summary.json") in capsys.readouterr().out


def test_run_with_machines_and_digital_control(tmp_path):
    out = tmp_path / "mach"
    assert (
        main(
            [
                "run",
                "kinelectric-startup",
                "--gear",
                "ideal",
                "--t-end",
                "0.05",
                "--fs",
                "16000",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ideal"]["t_end_s"] == pytest.approx(0.05)


@pytest.mark.parametrize(
    "argv, text",
    [
        (
            ["run", "no-such-problem"],
            "unknown problem 'no-such-problem'; valid problems are: eaxle-tip-in, kinelectric-startup",
        ),
        (
            ["run", "kinelectric-startup", "--fs", "20000", "--t-end", "0.01", "--quiet"],
            "whole multiple of the control rate",
        ),
        (["run", "kinelectric-startup", "--t-end", "0", "--quiet"], "--t-end: expected a finite number > 0"),
        (["run", "kinelectric-startup", "--fs", "-1", "--quiet"], "--fs: expected a finite number > 0"),
        (
            ["run", "kinelectric-startup", "--gear", "rigid", "--quiet"],
            "--case: 'rigid' is not a case of kinelectric-startup",
        ),
        (["run", "kinelectric-startup", "--rtol", "1e-8", "--quiet"], "--rtol: does not apply to solver 'rk4'"),
        (
            ["run", "kinelectric-startup", "--solver", "rk4", "--atol", "1e-5", "--quiet"],
            "--atol: does not apply to solver 'rk4'",
        ),
        (["run", "kinelectric-startup", "--solver", "euler", "--quiet"], "runs with the solvers rk4, cvodes, idas"),
        (
            ["run", "kinelectric-startup-torque-sources", "--solver", "rk4", "--rtol", "1e-5", "--quiet"],
            "--rtol: does not apply to solver 'rk4'",
        ),
        (["run", "planetary-layouts", "--solver", "rk4", "--quiet"], "runs with the solvers cvodes, idas"),
    ],
)
def test_bad_input_exits_with_a_clear_message(argv, text, capsys, tmp_path):
    assert main(argv + ["--out", str(tmp_path)] if argv[0] == "run" and len(argv) > 2 else argv) == 2
    assert text in capsys.readouterr().err


def test_solver_flags_reach_the_run(tmp_path):
    """--solver/--rtol/--atol/--step reach the problem's run (and its results' metadata)."""
    from workbench.results import Results

    out = tmp_path / "ts"
    assert (
        main(
            [
                "run",
                "kinelectric-startup-torque-sources",
                "--gear",
                "ideal",
                "--t-end",
                "0.05",
                "--fs",
                "1000",
                "--solver",
                "cvodes",
                "--rtol",
                "1e-7",
                "--atol",
                "1e-8",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    solver = Results.load(out / "results.h5", group="ideal").meta["solver"]
    assert solver["solver"] == "cvodes" and solver["rtol"] == 1e-7 and solver["atol"] == 1e-8
    out = tmp_path / "m"
    assert (
        main(
            [
                "run",
                "kinelectric-startup",
                "--gear",
                "ideal",
                "--t-end",
                "0.01",
                "--fs",
                "16000",
                "--step",
                "2e-5",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    solver = Results.load(out / "results.h5", group="ideal").meta["solver"]
    assert solver["solver"] == "sampled" and solver["inner"]["max_step"] == 2e-5


def test_bad_option_leaves_earlier_results_intact(tmp_path):
    out = tmp_path / "keep"
    assert (
        main(
            [
                "run",
                "kinelectric-startup-torque-sources",
                "--gear",
                "ideal",
                "--t-end",
                "0.05",
                "--fs",
                "1000",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    before = (out / "results.h5").read_bytes()
    assert main(["run", "kinelectric-startup-torque-sources", "--t-end", "-1", "--out", str(out), "--quiet"]) == 2
    assert (out / "results.h5").read_bytes() == before


def test_load_problem_unknown_name():
    with pytest.raises(InputError, match="valid problems are"):
        load_problem("kinelectric")
