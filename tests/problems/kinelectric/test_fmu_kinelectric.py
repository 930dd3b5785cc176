"""`workbench fmu` of the KinelectricDrive with torque sources and the dynamic gear, run by FMPy."""

import numpy as np
import pytest

from problems.kinelectric import startup_problem_torque_sources
from workbench.cli import main
from workbench.solvers import IDAS, RK4

fmpy = pytest.importorskip("fmpy")


def test_the_fmu_of_the_dynamic_gear_start_up_matches_the_workbench(tmp_path):
    from fmpy import simulate_fmu

    out = tmp_path / "fmu"
    assert main(["fmu", "kinelectric-startup-torque-sources", "--gear", "dynamic", "--out", str(out)]) == 0
    fmus = list(out.glob("*.fmu"))
    assert len(fmus) == 1
    channels = ["ring.speed", "carrier.torque"]
    run = simulate_fmu(str(fmus[0]), stop_time=0.1, output_interval=1 / 80e3, output=channels)
    problem = startup_problem_torque_sources()
    same_step = problem.run("dynamic", t_end=0.1, solver=RK4(max_step=12.5e-6))
    tight = problem.run("dynamic", t_end=0.1, solver=IDAS(rtol=1e-10, atol=1e-10))
    default = problem.run("dynamic", t_end=0.1)  # what `workbench run ... --t-end 0.1` runs (IDAS, 1e-8)
    for ch in channels:
        span = np.ptp(tight[ch])
        assert np.max(np.abs(run[ch] - same_step[ch])) < 1e-12 * max(span, 1.0)  # the same compiled step
        assert np.max(np.abs(run[ch] - tight[ch])) < 1e-4 * span  # the tight reference (measured: 1.6e-7)
        assert np.max(np.abs(run[ch] - default[ch])) < 1e-4 * span  # the command's run (measured: 2e-6)


def test_the_fmu_of_the_machines_with_digital_control_matches_the_workbench(tmp_path):
    from fmpy import simulate_fmu

    from problems.kinelectric import startup_problem

    out = tmp_path / "fmu"
    assert main(["fmu", "kinelectric-startup", "--gear", "dynamic", "--out", str(out)]) == 0
    fmus = list(out.glob("*.fmu"))
    assert len(fmus) == 1
    channels = ["ring.speed", "carrier.torque"]
    run = simulate_fmu(str(fmus[0]), stop_time=0.1, output_interval=1 / 16e3, output=channels)
    ref = startup_problem().run("dynamic", t_end=0.1)  # what `workbench run kinelectric-startup` runs, 80 kHz
    for ch in channels:
        span = np.ptp(ref[ch])
        assert np.max(np.abs(run[ch] - ref[ch][::5])) < 1e-4 * span  # measured: ~1e-14 (the same steps)
