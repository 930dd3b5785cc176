"""Planning a sweep of the kinelectric start-up, whose cases have different systems (the ideal gear has no
tooth meshes): which cases a pattern sweeps, what is refused, and (one short sweep) what the command says."""

from __future__ import annotations

import json

import pytest

from workbench.errors import InputError
from workbench.sweep import plan_sweep


def test_a_pattern_that_only_the_dynamic_gear_has_sweeps_that_case_and_says_so(tmp_path):
    plan = plan_sweep("kinelectric-startup", ["mesh.*.D=0.02,0.1"], t_end=0.1, out=tmp_path / "s")
    assert plan.cases == ("dynamic",)
    assert plan.cases_left_out == {"ideal": "'mesh.*.D' matches no parameter of case 'ideal'"}
    assert [t.cases for t in plan.tasks] == [("dynamic",), ("dynamic",)]
    assert sorted(plan.tasks[1].params["dynamic"]) == [f"gear.{m}{i}.D" for m in ("rp", "sp") for i in (1, 2, 3)]
    both = plan_sweep("kinelectric-startup", ["sun.J=0.03,0.04"], t_end=0.1, out=tmp_path / "b")
    assert both.cases == ("ideal", "dynamic") and both.cases_left_out == {}


def test_a_named_case_must_match_and_a_pattern_that_matches_nowhere_is_refused(tmp_path):
    with pytest.raises(InputError, match="matches no parameter of case 'ideal'") as e:
        plan_sweep("kinelectric-startup", ["mesh.*.D=0.02"], cases=["ideal", "dynamic"], out=tmp_path / "n")
    assert e.value.field == "--param"
    with pytest.raises(InputError, match="'nosuch.*' matches no parameter of case 'ideal'"):
        plan_sweep("kinelectric-startup", ["nosuch.*=1"], out=tmp_path / "x")
    with pytest.raises(InputError, match="matches no parameter of case 'ideal'"):  # no case has both
        plan_sweep("kinelectric-startup", ["mesh.*.D=0.02", "gear.J_planet=3e-5"], out=tmp_path / "y")


def test_the_command_says_which_case_it_leaves_out_before_it_runs(tmp_path, capsys):
    from workbench.cli import main

    out = tmp_path / "cmd"
    argv = ["sweep", "kinelectric-startup", "--param", "mesh.*.D=0.02,0.1", "--t-end", "0.01", "--workers", "1"]
    assert main([*argv, "--out", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "case 'ideal' left out: 'mesh.*.D' matches no parameter of case 'ideal'" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cases"] == ["dynamic"] and list(summary["cases_left_out"]) == ["ideal"]
    assert [p["status"] for p in summary["points"]] == ["ok", "ok"]
