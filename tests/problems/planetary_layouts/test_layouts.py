"""planetary-layouts: a few layouts through the CLI, their checks against the limits, and the referred inertia."""

import json

import numpy as np
import pytest

from problems.planetary_layouts import CASES, LayoutSet, PlanetaryLayoutsProblem, build
from problems.planetary_layouts.layouts import OUTPUT, referred_inertia
from problems.planetary_layouts.report import verdicts
from workbench.cli import main


def test_there_are_24_layouts_and_each_builds():
    assert len(CASES) == 24 == len(set(CASES))
    s = LayoutSet()
    sys_ = build(s, "ring", "dynamic", 5)
    assert [b.name for b in sys_.bodies if "planet" in b.tags] == [f"gear.planet{k}" for k in range(1, 6)]
    assert "ring.speed" not in sys_.x_names  # held: no state of its own


def test_referred_inertia_of_a_held_carrier():
    """Carrier held, ring out: the sun turns at i0 = -3 times the ring, each planet at z_r/z_p = 3 times."""
    s = LayoutSet()
    want = s.J["ring"] + 9 * s.J["sun"] + 3 * 9 * s.J_planet
    assert referred_inertia(s, "carrier", 3) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("case", ["held-none/ideal/3-planets", "held-ring/ideal/4-planets"])
def test_the_output_settles_with_the_designed_time_constant(case):
    """The brake is sized from the referred inertia for a 20 ms time constant: the simulated output speed must
    approach its final value as exp(-t / 20 ms) after the drive's ramp (with none held the relative motion is
    free, so the carrier sees the Schur complement of the train's mass matrix, not the rigid set)."""
    problem = PlanetaryLayoutsProblem()
    res = problem.run(case)
    w = res[f"{OUTPUT[case.split('/')[0][len('held-') :]]}.speed"]
    gap = w[-1] - w
    window = (res.t >= 0.06) & (res.t <= 0.2)
    slope = np.polyfit(res.t[window], np.log(gap[window]), 1)[0]
    assert -1.0 / slope == pytest.approx(problem.layouts.time_constant, rel=1e-3)


def test_a_few_layouts_through_the_command_line(tmp_path):
    cases = ["held-ring/ideal/4-planets", "held-none/ideal/5-planets", "held-sun/dynamic/3-planets"]
    argv = ["run", "planetary-layouts", "--t-end", "0.3", "--out", str(tmp_path), "--quiet"]
    assert main(argv + [a for c in cases for a in ("--case", c)]) == 0
    layouts = json.loads((tmp_path / "summary.json").read_text())["layouts"]
    assert [(e["held"], e["gear"], e["planets"]) for e in layouts] == [
        ("ring", "ideal", 4),
        ("none", "ideal", 5),
        ("sun", "dynamic", 3),
    ]
    for e in layouts:
        assert all(v for v in verdicts(e).values() if v is not None), e
        assert {"build_s", "run_s", "willis_rel_err", "power_balance_rel", "static_torque_rel_err"} <= set(e)
    assert (tmp_path / "README.md").exists()


@pytest.mark.slow
def test_all_layouts_meet_the_limits(tmp_path):
    assert main(["run", "planetary-layouts", "--out", str(tmp_path), "--quiet"]) == 0
    layouts = json.loads((tmp_path / "summary.json").read_text())["layouts"]
    assert len(layouts) == 24
    for e in layouts:
        assert all(v for v in verdicts(e).values() if v is not None), e
