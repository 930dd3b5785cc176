"""kinelectric-startup driven by a scenario file: the sun follows the file's speed reference, the PMSM its torque;
without a scenario the system is the paper's; the CLI checks the file before it makes the output folder."""

import json

import numpy as np
import pytest

from problems.kinelectric import startup_problem
from problems.kinelectric.startup import startup_problem_torque_sources
from workbench.cli import main
from workbench.errors import InputError
from workbench.scenario import read_scenario
from workbench.units import rad_s_to_rpm, rpm_to_rad_s

SCENARIO = """# test: hold 0 rpm while the IM magnetises, ramp at 1000 rpm/s to 400 rpm, hold
time [s], im.speed_ref [rpm], pmsm.torque_ref [N m] (hold)
0, 0, 2
0.2, 0, 2
0.6, 400, -2
2.5, 400, -2
"""


@pytest.fixture(scope="module")
def problem():
    return startup_problem()


def test_without_a_scenario_the_system_is_the_papers(problem):
    system = problem.system("ideal")
    assert not {"im.speed_ref", "pmsm.torque_ref"} & set(system.u_names)  # both references come from their blocks
    assert system.signal_sources("im.speed_ref") == ["speed_ref.speed"]
    assert problem.system("ideal") is system  # cached
    driven = problem.system("ideal", frozenset(problem.scenario_inputs("ideal")))
    assert driven is not system and sorted(driven.u_names) == sorted(
        [*system.u_names, "im.speed_ref", "pmsm.torque_ref"]
    )
    assert not any(n.startswith(("speed_ref.", "pmsm_ref.")) for n in driven.y_names)
    assert {n: driven.unit(n) for n in problem.scenario_inputs("ideal")} == problem.scenario_inputs("ideal")
    assert problem.system("ideal", frozenset(["pmsm.torque_ref"])).signal_sources("im.speed_ref") == ["speed_ref.speed"]


def test_sun_follows_the_scenarios_speed_reference(problem, tmp_path):
    path = tmp_path / "s.csv"
    path.write_text(SCENARIO)
    sc = read_scenario(path)
    res = problem.run("ideal", fs=16e3, scenario=sc)
    assert res.t[-1] == 2.5  # the run lasts the scenario
    assert res.meta["scenario"]["sha256"] == sc.sha256 and res.meta["scenario"]["path"] == str(path)
    ref = res["im.speed_ref"]
    assert ref[-1] == rpm_to_rad_s(400.0)
    err = rad_s_to_rpm(res["sun.speed"] - ref)
    # the speed loop (omega_n = 2.5 rad/s, zeta = 0.6) lags a ramp by about alpha / omega_n^2 = 17 rad/s = 160 rpm
    # (measured 219 rpm: the ramp ends before the lag settles and the PMSM torque reverses at its end),
    # and settles within a few 1/(zeta omega_n) = 0.67 s after it
    assert np.max(np.abs(err)) < 250.0
    assert np.max(np.abs(err[res.t >= 2.0])) < 50.0  # measured 42 rpm at 2.0 s, decaying
    assert abs(err[-1]) < 10.0  # measured 4.75 rpm at 2.5 s
    # the PMSM follows its held reference: 2 N m, -2 N m from 0.6 s (current loop 300 Hz: settled in 10 ms)
    tq = res["pmsm.torque"]
    for t0, t1, want in ((0.1, 0.6, 2.0), (0.62, 2.5, -2.0)):
        m = (res.t > t0) & (res.t <= t1)
        assert np.max(np.abs(tq[m] - want)) < 0.1
    summary = problem.run_summary(res)
    assert summary["overshoot_pct"] is None and "scenario" in summary["undefined"]["overshoot_pct"]
    assert summary["sun_speed_error_rpm_max_abs"] == pytest.approx(np.max(np.abs(err)))


def test_scenarios_are_checked(problem, tmp_path):
    path = tmp_path / "s.csv"
    path.write_text(SCENARIO.replace("pmsm.torque_ref", "pmsm.torque"))
    with pytest.raises(InputError, match=r"s\.csv:2: column 3 'pmsm.torque': .* valid inputs are: im.speed_ref"):
        problem.run("ideal", scenario=read_scenario(path))
    path.write_text(SCENARIO)
    with pytest.raises(InputError, match="the run ends at 3 s, after the scenario"):
        problem.run("ideal", t_end=3.0, scenario=read_scenario(path))
    with pytest.raises(InputError, match="takes no scenario file"):
        startup_problem_torque_sources().run("ideal", scenario=read_scenario(path))


def test_cli_refuses_before_making_the_folder(tmp_path, capsys):
    path = tmp_path / "s.csv"
    path.write_text(SCENARIO.replace("[N m]", "[rpm]"))
    out = tmp_path / "out"
    assert main(["run", "kinelectric-startup", "--scenario", str(path), "--out", str(out), "--quiet"]) == 2
    assert "column 3 'pmsm.torque_ref': expected a torque in N m, got the unit 'rpm'" in capsys.readouterr().err
    assert main(["run", "planetary-layouts", "--scenario", str(path), "--out", str(out)]) == 2
    assert "--scenario: problem 'planetary-layouts' takes no scenario file" in capsys.readouterr().err
    assert main(["run", "kinelectric-startup", "--hold-last", "--out", str(out)]) == 2
    assert "--hold-last" in capsys.readouterr().err
    path.write_text(SCENARIO)
    assert main(["run", "kinelectric-startup", "--scenario", str(path), "--t-end", "3", "--out", str(out)]) == 2
    assert "--t-end: the run ends at 3 s" in capsys.readouterr().err
    assert not out.exists()


def test_cli_runs_a_scenario(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("time [s], pmsm.torque_ref [N m]\n0, 0\n0.0625, 4\n")
    out = tmp_path / "out"
    code = main(["run", "kinelectric-startup", "--gear", "ideal", "--scenario", str(path), "--fs", "16000"]
                + ["--out", str(out), "--quiet"])  # fmt: skip
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())["ideal"]
    assert summary["t_end_s"] == 0.0625 and summary["scenario"]["sha256"] == read_scenario(path).sha256
    assert "sun_speed_error_rpm_max_abs" not in summary  # the speed reference is the paper's ramp here
    assert "Scenario file" in (out / "README.md").read_text()
