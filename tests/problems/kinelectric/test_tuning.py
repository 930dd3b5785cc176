"""The KinelectricDrive's active-damping study (slow): the NLP's targets met in the transient re-run."""

import pytest


@pytest.mark.slow
def test_active_damping_study_meets_the_targets(tmp_path):
    from problems.kinelectric.tuning import TuningSettings, study

    s = study(tmp_path, settings=TuningSettings(), print_level=0, log=lambda *_: None)
    assert s["gear_mode_damping_min_after"] >= 0.999 * s["zeta_min"]
    assert s["reduction_dB"] >= 10.0
    assert s["overshoot_pct"] <= 4.0
    assert s["im_current_A_max_after"] <= s["im_current_limit_A"]
    assert s["solve_time_s"] < 120.0
