"""examples/eaxle.toml builds the same e-axle as the Python problem: both cases match the built-in runs."""

from pathlib import Path

import numpy as np
import pytest

from problems.eaxle.study import EaxleTipIn
from workbench.cli import main
from workbench.spec import load_spec

SPEC = Path(__file__).resolve().parents[3] / "examples" / "eaxle.toml"
TUNED_K = 76.27045135011927
"""The gain the spec's anti-jerk case sets (reports/eaxle-tip-in/summary.json)."""


def test_the_spec_says_the_tuned_gain_the_problem_tunes():
    # within the tuning's own convergence tolerance (linearize.modal_tuning: tol = 1e-4 on the trust-region
    # step); rounding in the runs it linearises (e.g. merged subexpressions) moves K in the 8th digit
    assert EaxleTipIn().anti_jerk_gain()["K"] == pytest.approx(TUNED_K, rel=1e-4)


@pytest.mark.parametrize("case, K", [("tip-out", 0.0), ("tip-out-anti-jerk", TUNED_K)])
def test_spec_cases_match_the_built_in_problem(case, K):
    spec_run = load_spec(SPEC).run(case, t_end=1.2)  # through the tip-in and the torque reversal (clunk)
    built_in = EaxleTipIn().run("tip-out-anti-jerk", t_end=1.2, params={"anti_jerk.K": K})
    assert sorted(spec_run.channels) == sorted(built_in.channels)
    for c in built_in.channels:
        ref = built_in[c]
        # 1e-9 of the channel's range; residual channels (zero up to round-off) get the absolute floor
        tol = 1e-9 * float(np.max(np.abs(ref))) + 1e-9
        assert float(np.max(np.abs(spec_run[c] - ref))) <= tol, c


def test_workbench_run_on_the_spec(tmp_path):
    assert main(["run", str(SPEC), "--case", "tip-out", "--t-end", "0.2", "--out", str(tmp_path), "--quiet"]) == 0
    assert (tmp_path / "summary.json").is_file() and (tmp_path / "results.h5").is_file()
