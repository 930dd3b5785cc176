"""The KinelectricDrive start-up with torque sources for the machines: the paper's speeds, IDAS against CVODES,
and the compiled RK4 path against a tight IDAS run on the dynamic gear."""

import numpy as np
import pytest

from problems.kinelectric import StartupScenario
from problems.kinelectric import startup_problem_torque_sources as startup_problem
from workbench import CVODES, IDAS, RK4, simulate


def test_idas_and_cvodes_agree():
    pr = startup_problem()
    opts = dict(rtol=1e-9, atol=1e-10)
    a = pr.run("ideal", t_end=0.6, fs=1000.0, solver=IDAS(**opts))
    b = pr.run("ideal", t_end=0.6, fs=1000.0, solver=CVODES(**opts))
    for ch, unit_scale in [("sun.speed", 150.0), ("ring.speed", 30.0), ("carrier.torque", 13.0), ("im.torque", 10.5)]:
        np.testing.assert_allclose(a[ch], b[ch], atol=1e-6 * unit_scale, err_msg=ch)


def test_full_startup_reaches_paper_speeds():
    """7 s start-up: 12,000 rpm on the sun, −2400 rpm on the ring (ratio −5), each within 0.5 %."""
    pr = startup_problem()
    s = pr.run_summary(pr.run("ideal", fs=1000.0))
    assert s["sun_speed_rpm_at_end"] == pytest.approx(12000.0, rel=5e-3)
    assert s["ring_speed_rpm_at_end"] == pytest.approx(-2400.0, rel=5e-3)
    assert s["speed_ratio_at_end"] == pytest.approx(-5.0, rel=1e-9)
    assert s["im_torque_Nm_max"] == pytest.approx(StartupScenario().im_torque_max, rel=1e-6)
    assert s["pmsm_torque_Nm_at_0p2s"] == pytest.approx(10.0, rel=1e-9)


def test_dynamic_start_up_rk4_matches_idas():
    """First 0.3 s of the dynamic-gear start-up: carrier torque and a mesh force against a tight IDAS run."""
    pr = startup_problem()
    ref = pr.run("dynamic", t_end=0.3, fs=20e3, solver=IDAS(rtol=1e-9, atol=1e-9))
    fx = simulate(pr.system("dynamic"), 0.3, 20e3, solver=RK4(substeps=4, chunk=2000))
    rms = np.sqrt(np.mean((fx["carrier.torque"] - ref["carrier.torque"]) ** 2))
    assert rms < 1e-3 * np.sqrt(np.mean(ref["carrier.torque"] ** 2))
    assert np.max(np.abs(fx["gear.sp1.force"] - ref["gear.sp1.force"])) < 0.05  # N, of about 80 N


def test_the_speed_loop_follows_an_inertia_override():
    """The speed PI's gains are derived from the inertias: a heavier sun keeps the designed loop (no stale gain)."""
    pr = startup_problem()
    sys_ = pr.system("ideal")
    r = pr.run("ideal", t_end=0.01, fs=1000.0, params={"sun.J": 2 * pr.drive.J_sun})
    kp = r.meta["derived_parameters"]["im_speed_ctrl.kp"]["value"]
    J_eq = 2 * pr.drive.J_sun + pr.drive.J_ring * (19 / 95) ** 2 + 3 * pr.drive.J_planet * (19 / 38) ** 2
    sc = pr.scenario
    assert kp == pytest.approx(2 * sc.speed_loop_zeta * sc.speed_loop_omega_n * J_eq, rel=1e-12)
    assert "im_speed_ctrl.kp" not in sys_.p_names
