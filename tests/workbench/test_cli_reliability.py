"""The CLI never loses a result: a failed, interrupted or concurrent command, or a full disk, leaves the earlier
results intact and keeps what was computed."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import h5py
import pytest

from workbench import System, cli, simulate
from workbench.block import Block, Equations, Variable
from workbench.components.mechanics import Inertia, TorqueRamp
from workbench.problem import choose_solver
from workbench.solvers import IDAS


class BlowUp(Block):
    """dx/dt = x², x(0) = 1: x = 1/(1 - t) leaves every bound at t = 1 s."""

    def states(self):
        return [Variable("x", "1", 1.0)]

    def equations(self, s):
        return Equations(ode={"x": s.x["x"] ** 2})


class TwoCases:
    name, description, cases, solvers = "two-cases", "one good case, one that fails", ("good", "bad"), ("idas",)
    t_end, fs = 2.0, 100.0
    reported = False

    def solver(self, name=None, **settings):
        return choose_solver({"idas": IDAS()}, name, self.name, **settings)

    def run(self, case, *, t_end=None, fs=None, solver=None, progress=None):
        if case == "good":
            sys_ = System([Inertia("b", 1.0), TorqueRamp("src", 1.0, 0.1)], [("src.flange", "b.flange")])
        else:
            sys_ = System([BlowUp("u")])
        return simulate(sys_, t_end or self.t_end, fs or self.fs, solver=solver, progress=progress)

    def summary(self, runs):
        return {c: float(r.t[-1]) for c, r in runs.items()}

    def report(self, runs, summary, out_dir):
        (out_dir / "README.md").write_text(f"cases: {sorted(runs)}\n")
        return [out_dir / "README.md"]


ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


def test_a_failed_case_keeps_the_finished_ones_and_the_partial_run(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "load_problem", lambda name: TwoCases())
    (tmp_path / "results.h5").write_text("an earlier invocation's results")
    code = cli.main(["run", "two-cases", "--out", str(tmp_path), "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert "case 'bad' failed" in err and "kept up to t = 0.99" in err and "results-failed.h5" in err
    assert (tmp_path / "results.h5").read_text() == "an earlier invocation's results"  # untouched
    with h5py.File(tmp_path / "results-failed.h5", "r") as f:
        assert set(f) == {"good", "bad"}
        assert f["good"]["t"][-1] == pytest.approx(2.0)
        assert f["bad"]["t"][-1] == pytest.approx(0.99)


def test_a_good_run_replaces_the_set_and_leaves_no_staging(tmp_path, monkeypatch):
    monkeypatch.setattr(cli, "load_problem", lambda name: TwoCases())
    assert cli.main(["run", "two-cases", "--case", "good", "--out", str(tmp_path), "--quiet"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [".workbench.lock", "README.md", "results.h5", "summary.json"]


def test_a_second_command_into_a_busy_folder_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "load_problem", lambda name: TwoCases())
    with cli.OutputFolder(tmp_path):  # another command holds the folder
        code = cli.main(["run", "two-cases", "--case", "good", "--out", str(tmp_path), "--quiet"])
    assert code == 2 and "another workbench command is writing into" in capsys.readouterr().err
    assert not (tmp_path / "results.h5").exists()


def test_an_output_path_that_is_a_file_is_refused_before_running(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "load_problem", lambda name: TwoCases())
    target = tmp_path / "a-file"
    target.write_text("x")
    assert cli.main(["run", "two-cases", "--out", str(target), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("error: --out:") and "is a file" in err


def test_a_full_disk_is_an_error_and_the_earlier_set_stays(tmp_path, monkeypatch, capsys):
    mnt = tmp_path / "small"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)], capture_output=True).returncode:
        pytest.skip("cannot mount a small tmpfs here")
    try:
        (mnt / "results.h5").write_text("earlier")
        monkeypatch.setattr(cli, "load_problem", lambda name: TwoCases())
        monkeypatch.setattr(TwoCases, "fs", 2000.0)  # ~0.2 MB of results: more than the disk holds
        assert cli.main(["run", "two-cases", "--case", "good", "--out", str(mnt), "--quiet"]) == 2
        assert "not enough space in" in capsys.readouterr().err
        assert (mnt / "results.h5").read_text() == "earlier"
        assert sorted(p.name for p in mnt.iterdir()) == [".workbench.lock", "results.h5"]
    finally:
        subprocess.run(["umount", str(mnt)])


SLOW_RUN = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, {here!r})
    from test_cli_reliability import TwoCases
    from workbench import cli

    class Slow(TwoCases):
        cases = ("good", "slow")
        def run(self, case, *, t_end=None, fs=None, solver=None, progress=None):
            if case == "slow":
                said = []
                def integrating(t, t_end):
                    if not said:
                        said.append(print("integrating", flush=True))
                return super().run("good", t_end=20000.0, fs=200.0, solver=solver, progress=integrating)
            return super().run(case, t_end=t_end, fs=fs, solver=solver, progress=progress)

    cli.load_problem = lambda name: Slow()
    sys.exit(cli.main(["run", "slow", "--out", sys.argv[1], "--quiet"]))
    """
)


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_run_exits_cleanly_and_keeps_what_it_computed(tmp_path, signum, code):
    (tmp_path / "results.h5").write_text("earlier")
    (tmp_path / "summary.json").write_text("{}")
    env = os.environ | {"PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")])}
    proc = subprocess.Popen(
        [sys.executable, "-c", SLOW_RUN.format(here=str(HERE)), str(tmp_path)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout.readline().strip() == "integrating"  # inside the slow case's integration
    time.sleep(0.5)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"interrupted by {signal.Signals(signum).name} at t = "), err
    assert (tmp_path / "results.h5").read_text() == "earlier" and (tmp_path / "summary.json").read_text() == "{}"
    with h5py.File(tmp_path / "results-interrupted.h5", "r") as f:
        assert set(f) == {"good", "slow"}
        assert 0.0 < f["slow"]["t"][-1] < 20000.0  # the part computed before the interrupt
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".staging")]


def test_signals_are_held_back_while_files_are_written():
    from workbench.interrupts import deferred_signals

    done = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_signals():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
            done.append("the block ran to its end")
    assert done == ["the block ran to its end"]
