"""The coupled start-up with both drives: IM with field-oriented speed control, PMSM with torque control,
16 kHz digital control."""

import numpy as np
import pytest

from problems.kinelectric import StartupScenario, startup_problem


@pytest.fixture(scope="module")
def short_run():
    return startup_problem().run("ideal", t_end=0.4, fs=16e3)


def test_pmsm_torque_reaches_10_Nm_at_0p2_s(short_run):
    assert short_run.at("pmsm.torque", 0.2) == pytest.approx(StartupScenario().load_torque, rel=0.02)
    m = short_run.t >= 0.25  # stationary: the torque controller holds the reference (cogging and ripple aside)
    assert np.mean(short_run["pmsm.torque"][m]) == pytest.approx(10.0, rel=0.01)


def test_im_rotor_flux_follows_its_reference(short_run):
    r = short_run
    m = r.t >= 0.15  # after the 0.1 s magnetising ramp
    err = np.abs(r["im.flux"][m] - r["im.flux_ref"][m]) / r["im.flux_ref"][m]
    assert np.max(err) < 0.01


def test_commands_are_held_between_control_samples():
    """At 80 kHz output there are 5 samples a 16 kHz control period: the applied voltage is constant over each."""
    r = startup_problem().run("ideal", t_end=0.01, fs=80e3)
    held = r["pmsm.hold_u_q.value"][1:].reshape(-1, 5)
    assert np.all(np.ptp(held, axis=1) == 0.0) and np.ptp(held[:, 0]) > 0.0


def test_fast_path_agrees_with_the_slow_reference_loop():
    """20 ms of the coupled start-up (dynamic gear): compiled sampled RK4 against CVODES per control period."""
    pr = startup_problem()
    fast = pr.run("dynamic", t_end=0.02, fs=80e3)
    slow = pr.run("dynamic", t_end=0.02, fs=80e3, solver=pr.solver("cvodes", rtol=1e-10, atol=1e-10))
    assert slow.meta["solver"]["inner"]["solver"] == "cvodes"
    for ch, scale in (
        ("sun.speed", 10.0),
        ("pmsm.machine.i_q", 100.0),
        ("im.machine.i_q", 100.0),
        ("gear.rp1.force", 100.0),
        ("carrier.torque", 10.0),
    ):
        np.testing.assert_allclose(fast[ch], slow[ch], atol=2e-4 * scale, err_msg=ch)


@pytest.mark.slow
def test_full_coupled_start_up_matches_the_paper():
    s = startup_problem().run_summary(startup_problem().run("ideal", fs=16e3))
    assert s["sun_speed_rpm_at_end"] == pytest.approx(12000.0, rel=5e-3)
    assert s["ring_speed_rpm_at_end"] == pytest.approx(-2400.0, rel=5e-3)
    assert s["overshoot_pct"] == pytest.approx(4.0, abs=1.0)
    assert s["im_torque_Nm_max"] == pytest.approx(10.5, abs=0.3)
    assert s["pmsm_torque_Nm_at_0p2s"] == pytest.approx(10.0, rel=0.02)
