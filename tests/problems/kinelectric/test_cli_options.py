"""Every documented option of the CLI either applies or is refused in one line naming it, fast."""

import json
import subprocess
import sys
import time

import pytest

from workbench.cli import main
from workbench.results import Results


def strict(text: str):
    """json.loads that refuses NaN and Infinity (what other JSON readers do)."""
    return json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(f"not JSON: {c}")))


def test_a_short_dynamic_run_writes_strict_json(tmp_path):
    out = tmp_path / "d"
    assert (
        main(["run", "kinelectric-startup", "--gear", "dynamic", "--t-end", "0.1", "--out", str(out), "--quiet"]) == 0
    )
    summary = strict((out / "summary.json").read_text())
    assert set(summary) == {"dynamic", "paper"}
    assert summary["dynamic"]["overshoot_pct"] is None  # the run ends long before the ramp does
    assert "ramp" in summary["dynamic"]["undefined"]["overshoot_pct"]
    assert (out / "carrier_torque_zoom.png").exists()  # the gear figures with one gear model only


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["run", "kinelectric-startup", "--t-end", "1e9"], "--t-end/--fs"),
        (["run", "kinelectric-startup", "--fs", "nan"], "--fs"),
        (["run", "kinelectric-startup", "--fs", "-80000"], "--fs"),
        (["run", "kinelectric-startup", "--fs", "1.6e7", "--t-end", "0.01"], "--fs"),
        (["run", "kinelectric-startup", "--out", "{file}"], "--out"),
        (["tune", "kinelectric-active-damping", "--zeta-min", "0"], "--zeta-min"),
        (["tune", "kinelectric-active-damping", "--zeta-min", "-0.5"], "--zeta-min"),
        (["tune", "kinelectric-active-damping", "--zeta-min", "nan"], "--zeta-min"),
        (["eigen", "kinelectric-startup", "--at", "9"], "--at"),
    ],
)
def test_a_bad_option_exits_at_once_with_one_line(tmp_path, argv, flag):
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    argv = [a.format(file=a_file) for a in argv]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "out")]
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "workbench.cli", *argv], capture_output=True, text=True, timeout=60)
    elapsed = time.perf_counter() - t0
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith(f"error: {flag}:"), proc.stderr
    assert "Traceback" not in proc.stderr
    assert elapsed < 10.0, f"{elapsed:.1f} s"
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").glob("*.json"))


def test_solver_settings_reach_the_inner_integrator_of_the_machines_run(tmp_path):
    """`--solver cvodes --rtol 0.1` is the inner integrator of the sampled run: its result differs from the
    default RK4 run's (before, the fixed-step path ignored them and a convergence check saw no change)."""
    common = ["run", "kinelectric-startup", "--gear", "ideal", "--t-end", "0.05", "--fs", "16000", "--quiet"]
    assert main(common + ["--out", str(tmp_path / "rk4")]) == 0
    assert main(common + ["--out", str(tmp_path / "loose"), "--solver", "cvodes", "--rtol", "0.1"]) == 0
    a = Results.load(tmp_path / "rk4" / "results.h5", group="ideal")
    b = Results.load(tmp_path / "loose" / "results.h5", group="ideal")
    assert b.meta["solver"]["inner"] == b.meta["solver"]["inner"] | {"solver": "cvodes", "rtol": 0.1}
    assert a.meta["solver"]["inner"]["solver"] == "rk4"
    assert abs(a["sun.speed"][-1] - b["sun.speed"][-1]) > 0.0


def test_an_eigen_study_runs_with_its_options(tmp_path):
    out = tmp_path / "e"
    argv = ["eigen", "kinelectric-startup", "--at", "0.05", "--t-end", "0.05", "--keying", "im-torque"]
    assert main(argv + ["--stiffness", "frozen", "--out", str(out), "--quiet"]) == 0
    summary = strict((out / "summary.json").read_text())
    assert summary["stiffness_model"] == "frozen" and summary["times_s"] == [0.05]
