"""The e-axle reference problem: the shuffle three ways, torque split, clunk, energy, anti-jerk (issue's Must show)."""

import json
import math

import pytest

from problems.eaxle.parameters import EaxleParams
from problems.eaxle.study import EaxleTipIn
from workbench.cli import main


def reduced_shuffle_frequency(P: EaxleParams, v: float, wheel_torque: float) -> float:
    """Hand-derived two-inertia shuffle (Hz): everything on the motor side against wheels plus vehicle.

    * J1 (at the cage): rotor and intermediate shaft reflected through their ratios squared, cage, side gears.
    * J2: both wheels and the vehicle's mass as m r².
    * Stiffness: the half-shafts through the open differential (each carries half the cage torque:
      k_cage = 4 / (1/k_L + 1/k_R)) in series with the two tyres. A relaxation tyre is a spring
      C' r²/σ in series with a damper C' r²/v (a Maxwell element, time constant σ/v), with C' the
      tangent slip stiffness of the tanh law at the wheel force; at the shuffle's ω it acts as the
      spring k (ωτ)²/(1 + (ωτ)²), solved for ω by fixed-point iteration.
    Left out: the wheels' inertia between shaft and tyre, the mesh compliance, the damping's effect
    on the frequency, the current loop and the machine's ripple.
    """
    i2 = P.z_stage2[1] / P.z_stage2[0]
    J1 = P.J_rotor * P.ratio**2 + P.J_intermediate * i2**2 + P.J_cage + 2 * P.J_side
    J2 = 2 * P.J_wheel + P.m_vehicle * P.r_wheel**2
    k_cage = 4.0 / (1.0 / P.c_shaft_left + 1.0 / P.c_shaft_right)
    F = wheel_torque / P.r_wheel / 2
    C_tangent = P.C_kappa * (1 - (F / P.F_max) ** 2)  # d/dκ of F_max tanh(C κ / F_max) at force F
    k_tyre = C_tangent * P.r_wheel**2 / P.sigma
    tau = P.sigma / v
    w = math.sqrt(k_cage * (J1 + J2) / (J1 * J2))
    for _ in range(50):
        k_eff = 2 * k_tyre * (w * tau) ** 2 / (1 + (w * tau) ** 2)
        k = 1.0 / (1.0 / k_cage + 1.0 / k_eff)
        w = math.sqrt(k * (J1 + J2) / (J1 * J2))
    return w / (2 * math.pi)


@pytest.fixture(scope="module")
def problem():
    return EaxleTipIn()


def test_linear_shuffle_against_the_hand_derived_two_inertia_model(problem):
    lin = problem.shuffle_mode("tip-in", 0.5)
    res = problem.continuous_run("tip-in", 1.0)
    v = float(res.at("vehicle.speed", 0.5))
    T_wheel = -float(res.at("shaft_left.torque", 0.5) + res.at("shaft_right.torque", 0.5))
    f_hand = reduced_shuffle_frequency(problem.params, v, T_wheel)
    assert 5.0 < lin.frequency_Hz < 15.0
    assert lin.frequency_Hz == pytest.approx(f_hand, rel=0.05)


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    out = tmp_path_factory.mktemp("eaxle")
    assert main(["run", "eaxle-tip-in", "--out", str(out), "--quiet"]) == 0
    text = (out / "summary.json").read_text()
    return json.loads(text, parse_constant=lambda c: pytest.fail(f"summary.json holds {c}: not strict JSON"))


def test_transient_shuffle_matches_the_linearisation(summary):
    assert summary["shuffle_frequency_Hz"] == pytest.approx(summary["shuffle_frequency_linear_Hz"], rel=0.03)


def test_open_differential_splits_equally_in_steady_drive(summary):
    left, right = summary["torque_split_left_right"]
    assert left == pytest.approx(0.5, abs=1e-3) and right == pytest.approx(0.5, abs=1e-3)


def test_energy_balance_closes(summary):
    assert summary["energy_balance_rel"] < 1e-4
    for case in ("tip-in", "tip-out"):
        e = summary["energy"][case]
        assert e["losses_J"] > 0 and e["road_load_work_J"] > 0


def test_torque_reversal_traverses_the_backlash_with_an_impact(summary):
    assert summary["backlash_traversals"] >= 2  # at least one per stage
    # the impact exceeds the steady tooth force of stage 2 at the regen torque (|T| i_stage1 / r_b of its pinion)
    from problems.eaxle.system import stage_geometry

    g2 = stage_geometry(EaxleParams(), 2)
    i1 = 71 / 23
    steady = 100.0 * i1 / (g2.base_radius1 * math.cos(g2.beta_b))
    assert summary["impact_force_N_max"] > steady


def test_anti_jerk_damps_the_shuffle_without_slowing_the_tip_in(summary):
    aj = summary["anti_jerk"]
    assert aj["ipopt_status"] == "Solve_Succeeded"
    assert aj["shuffle_damping_after"] >= aj["zeta_min"] - 1e-6 > aj["shuffle_damping_before"]
    assert aj["reduction_dB"] >= 10.0
    assert aj["rise_time_ratio"] <= 1.5
