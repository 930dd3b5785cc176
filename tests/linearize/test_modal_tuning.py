"""Gain tuning by NLP (linearize.modal_tuning): a known optimum, and infeasibility reported."""

import casadi as ca
import numpy as np
import pytest

from linearize.modal_tuning import TuningFailed, tune_mode_damping
from workbench import InputError

A_PLANT, B_PLANT = 2.0, 5.0  # plant b / (s + a) under PI control: s^2 + (a + b kp) s + b ki


def closed_loop(th):
    kp, ki = th["kp"], th["ki"]
    if isinstance(kp, float):
        return np.array([[-A_PLANT - B_PLANT * kp, B_PLANT], [-ki, 0.0]])
    return ca.vertcat(ca.horzcat(-A_PLANT - B_PLANT * kp, B_PLANT), ca.horzcat(-ki, 0.0))


def start_target(th):
    lam = np.linalg.eigvals(closed_loop(th))
    return lam[np.argmax(lam.imag)]


def test_pi_on_first_order_plant_recovers_the_closed_form_optimum():
    """max ki s.t. zeta >= zeta0, kp <= kp_max: kp* = kp_max, ki* = (a + b kp_max)^2 / (4 zeta0^2 b)."""
    zeta0, kp_max = 0.7, 3.0
    th0 = {"kp": 1.0, "ki": 2.0}
    r = tune_mode_damping(
        [closed_loop],
        th0,
        {"kp": (0.0, kp_max), "ki": (0.0, 100.0)},
        [start_target(th0)],
        zeta_min=zeta0,
        objective=lambda th: -th["ki"] / 10.0,
    )
    assert r.theta["kp"] == pytest.approx(kp_max, rel=1e-2)
    assert r.theta["ki"] == pytest.approx((A_PLANT + B_PLANT * kp_max) ** 2 / (4 * zeta0**2 * B_PLANT), rel=1e-2)
    assert r.zeta[0] == pytest.approx(zeta0, rel=1e-3)
    assert "zeta[0]" in r.active and r.status == "Solve_Succeeded"


def test_infeasible_bounds_are_reported_with_the_violated_constraint():
    th0 = {"kp": 0.0, "ki": 60.0}
    with pytest.raises(TuningFailed) as e:  # zeta = a / (2 sqrt(b ki)) <= 0.06 for kp = 0, ki >= 50
        tune_mode_damping(
            [closed_loop], th0, {"kp": (0.0, 0.0), "ki": (50.0, 100.0)}, [start_target(th0)], zeta_min=0.9
        )
    assert e.value.binding and e.value.binding[0].startswith("zeta[0]")
    assert "IPOPT status" in str(e.value)
    with pytest.raises(InputError) as e:
        tune_mode_damping(
            [closed_loop], th0, {"kp": (1.0, 0.0), "ki": (50.0, 100.0)}, [start_target(th0)], zeta_min=0.5
        )
    assert e.value.field == "bounds.kp"
