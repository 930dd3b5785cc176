"""Ideal against dynamic gear on the same KinelectricDrive start-up (torque sources).

The dynamic gear's meshes are elastic, so its speeds and torques oscillate,
but their means must agree with the rigid gear's (paper Sec. 5: "the basic
course and the steady-state value ... are comparable").
"""

import numpy as np
import pytest

from problems.kinelectric import startup_problem_torque_sources as startup_problem

CHANNELS = ("sun.speed", "ring.speed", "im.torque", "pmsm.torque", "carrier.torque")


def _compare(t_end, window, fs):
    pr = startup_problem()
    runs = {g: pr.run(g, t_end=t_end, fs=fs) for g in ("ideal", "dynamic")}
    for ch in CHANNELS:
        a, b = (np.mean(r[ch][r.t >= t_end - window]) for r in runs.values())
        assert b == pytest.approx(a, rel=5e-3), ch
    return runs, pr


def test_means_agree_over_the_first_second():
    runs, pr = _compare(1.0, 0.5, 2000.0)
    s = pr.run_summary(runs["dynamic"])
    np.testing.assert_allclose(s["planet_load_share"], 1 / 3, rtol=1e-3)  # equal planets, no errors
    assert s["table_clamped_fraction"] == 0.0
    assert s["carrier_torque_Nm_p2p_last_s"] > 1.0  # the elastic gear does oscillate


@pytest.mark.slow
def test_means_agree_over_the_last_second_of_the_full_start_up():
    _compare(7.0, 1.0, 2000.0)
