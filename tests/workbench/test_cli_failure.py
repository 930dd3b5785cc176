"""A run that fails part-way through the CLI keeps what was computed and leaves the earlier results intact."""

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

    def solver(self, name=None, **settings):
        return choose_solver({"idas": IDAS()}, name, self.name, **settings)

    def run(self, case, *, t_end=None, fs=None, solver=None, progress=None):
        if case == "good":
            sys_ = System([Inertia("b", 1.0), TorqueRamp("src", 1.0, 0.1)], [("src.flange", "b.flange")])
        else:
            sys_ = System([BlowUp("u")])
        return simulate(sys_, t_end or self.t_end, fs or self.fs, solver=solver)

    def summary(self, runs):
        return {c: float(r.t[-1]) for c, r in runs.items()}

    def report(self, runs, summary, out_dir):
        return []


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
