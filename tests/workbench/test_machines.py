"""Machine models and drive controls: PMSM edq model + current control, IM + FOC, inverter.

Checks against physics and design: the torque law of constant-inductance maps,
the designed current-loop bandwidth, the energy balance of the synthetic
(energy-consistent) maps, the equivalent-circuit torque of the induction
machine, flux orientation under FOC, and bad designs rejected before a run.
"""

import math

import numpy as np
import pytest
from machine_data import TEST_IM, TEST_PMSM

from workbench import IDAS, InputError, System, simulate
from workbench.components.induction import InductionMachine, steady_state_torque
from workbench.components.inverter import AverageInverter, DcLink
from workbench.components.mechanics import Inertia, MotionTarget
from workbench.components.pmsm import PmsmEdq
from workbench.control.im_foc import InductionFoc, InductionFocDesign
from workbench.control.pmsm_control import PmsmCurrentControlDesign, PmsmTorqueControl, pmsm_current_control_law
from workbench.control.references import SpeedRamp
from workbench.maps.pmsm import PmsmMaps, linear_pmsm_maps, synthetic_coenergy, synthetic_pmsm_maps
from workbench.units import rpm_to_rad_s

P, PSI_F, L_D, L_Q, R_S = 10, 8e-3, 40e-6, 70e-6, 10e-3
W_RING = rpm_to_rad_s(-2400.0)
TIGHT = IDAS(rtol=1e-9, atol=1e-9)
U_DC = 48.0


def pmsm_bench(maps, design, speed=W_RING, magnetic_energy=None, method="bspline", R=R_S):
    """PMSM + current control (voltage straight to the machine) on a shaft turning at a constant speed."""
    blocks = [
        MotionTarget("ring", speed=speed),
        PmsmEdq("pmsm", maps, R, method=method, magnetic_energy=magnetic_energy),
        PmsmTorqueControl("ctrl", design),
        DcLink("dc", U_DC),
    ]
    conns = [
        ("ring.flange", "pmsm.rotor"),
        ("pmsm.i_d", "ctrl.i_d"),
        ("pmsm.i_q", "ctrl.i_q"),
        ("pmsm.speed", "ctrl.speed"),
        ("ctrl.u_d", "pmsm.u_d"),
        ("ctrl.u_q", "pmsm.u_q"),
        ("dc.u_dc", "ctrl.u_dc"),
    ]
    return System(blocks, conns, external=["ctrl.torque_ref"])


RAMP, TARGET = rpm_to_rad_s(2300.0), rpm_to_rad_s(12000.0)


def foc_bench(design, frame="flux", inverter=True, t_start=0.15, slope=RAMP, target=TARGET):
    """IM with FOC on a pure inertia, through an average inverter on a DC link (or straight)."""
    machine_frame = "input" if frame == "flux" else "stationary"
    blocks = [
        Inertia("sun", 32.8e-3),
        InductionMachine("im", TEST_IM, frame=machine_frame),
        InductionFoc("foc", design, frame=frame),
        SpeedRamp("ref", slope, target, t_start=t_start),
        DcLink("dc", U_DC),
    ]
    conns = [
        ("sun.flange", "im.rotor"),
        ("im.i_d", "foc.i_d"),
        ("im.i_q", "foc.i_q"),
        ("im.speed", "foc.speed"),
        ("ref.speed", "foc.speed_ref"),
        ("dc.u_dc", "foc.u_dc"),
    ]
    if frame == "flux":
        conns.append(("foc.frame_speed", "im.frame_speed"))
    if inverter:
        blocks.append(AverageInverter("inv"))
        conns += [("foc.u_d", "inv.u_d_ref"), ("foc.u_q", "inv.u_q_ref"), ("inv.ac", "im.ac"), ("dc.dc", "inv.dc")]
    else:
        conns += [("foc.u_d", "im.u_d"), ("foc.u_q", "im.u_q")]
    return System(blocks, conns)


@pytest.fixture(scope="module")
def lin_maps():
    return linear_pmsm_maps(PSI_F, L_D, L_Q, P)


# ----------------------------------------------------------------------------- PMSM
def test_pmsm_linear_maps_steady_torque_mtpa(lin_maps):
    """T = 1.5 p (psi_f i_q + (L_d - L_q) i_d i_q) at the MTPA point, generator at -2400 rpm."""
    des = PmsmCurrentControlDesign.from_maps(lin_maps, R_S, 3000.0, reference="mtpa")
    r = simulate(pmsm_bench(lin_maps, des), 0.02, 10000.0, inputs={"ctrl.torque_ref": 10.0}, solver=TIGHT)
    i_d, i_q, T = r["pmsm.i_d"][-1], r["pmsm.i_q"][-1], r["pmsm.torque"][-1]
    assert T == pytest.approx(1.5 * P * (PSI_F * i_q + (L_D - L_Q) * i_d * i_q), rel=1e-3)
    assert T == pytest.approx(10.0, rel=2e-3)  # MTPA table interpolation
    dL = L_Q - L_D  # analytic MTPA: psi_f i_d + dL (i_q^2 - i_d^2) = 0
    assert i_d == pytest.approx(PSI_F / (2 * dL) - math.sqrt(PSI_F**2 / (4 * dL**2) + i_q**2), rel=1e-2)
    assert i_d < -10.0
    # motor convention: +10 N m on a ring at -2400 rpm brakes it, the machine generates
    assert r["pmsm.power_mech"][-1] == pytest.approx(10.0 * W_RING, rel=2e-3)
    assert r["pmsm.power_el"][-1] < -2000.0
    assert r["ctrl.modulation"][-1] < 1.0


def test_pmsm_current_step_matches_bandwidth(lin_maps):
    """q-current step: 10-90 % rise time ln 9 / omega_c within 10 %, d current decoupled."""
    wc = 2000.0
    des = PmsmCurrentControlDesign(P, R_S, L_D, L_Q, PSI_F, wc)
    t0, dT = 2e-3, 5.0
    fs = 400e3
    r = simulate(
        pmsm_bench(lin_maps, des, speed=rpm_to_rad_s(-1000.0)),
        8e-3,
        fs,
        inputs={"ctrl.torque_ref": lambda t: dT * (t >= t0 - 0.5 / fs)},
        solver=TIGHT,
    )
    iq_final = dT / (1.5 * P * PSI_F)
    iq, t = r["pmsm.i_q"], r.t
    t10 = np.interp(0.1 * iq_final, iq, t)
    t90 = np.interp(0.9 * iq_final, iq, t)
    rise = t90 - t10
    assert rise == pytest.approx(math.log(9.0) / wc, rel=0.10)
    assert iq[-1] == pytest.approx(iq_final, rel=1e-3)
    assert np.max(np.abs(r["pmsm.i_d"])) < 1e-2 * iq_final  # decoupling feed-forward works


def test_pmsm_synthetic_maps_energy_balance():
    """Electrical input = copper loss + magnetic energy change + mechanical work (one revolution)."""
    prm = TEST_PMSM
    maps = synthetic_pmsm_maps(prm)
    des = PmsmCurrentControlDesign.from_maps(maps, prm.R_s, 3000.0, reference="id0")
    sys_ = pmsm_bench(maps, des, magnetic_energy=synthetic_coenergy(prm), R=prm.R_s)
    t_rev = 2 * math.pi / abs(W_RING)  # 25 ms: 60 map periods
    r = simulate(sys_, t_rev, 480e3, inputs={"ctrl.torque_ref": 10.0}, rtol=1e-8, atol=1e-8)
    t = r.t
    E = {k: np.trapezoid(r[f"pmsm.{k}"], t) for k in ("power_el", "copper_loss", "power_mech")}
    dW = r["pmsm.magnetic_energy"][-1] - r["pmsm.magnetic_energy"][0]
    resid = E["power_el"] - E["copper_loss"] - dW - E["power_mech"]
    assert abs(resid) < 5e-3 * abs(E["power_mech"])
    steady = t > 0.005
    # instantaneous balance: catches terms (slotting EMF dpsi/dtheta omega, cogging) whose work
    # averages out over the revolution
    inst = r["pmsm.power_el"] - r["pmsm.copper_loss"] - np.gradient(r["pmsm.magnetic_energy"], t) - r["pmsm.power_mech"]
    assert np.sqrt(np.mean(inst[steady] ** 2)) < 5e-4 * abs(np.mean(r["pmsm.power_mech"][steady]))
    assert np.mean(r["pmsm.torque"][steady]) == pytest.approx(10.0, rel=5e-3)
    assert E["power_mech"] < 0 and E["power_el"] < 0  # generating


def test_pure_control_law_reproduces_block(lin_maps):
    """A sampled implementation calls pmsm_current_control_law with floats: same voltages as the block."""
    des = PmsmCurrentControlDesign(P, R_S, L_D, L_Q, PSI_F, 3000.0)
    r = simulate(pmsm_bench(lin_maps, des), 2e-3, 20000.0, inputs={"ctrl.torque_ref": 8.0}, solver=TIGHT)
    k = 17
    out = pmsm_current_control_law(
        des.gains(),
        r["ctrl.i_d_ref"][k],
        r["ctrl.i_q_ref"][k],
        r["pmsm.i_d"][k],
        r["pmsm.i_q"][k],
        r["ring.speed"][k],
        48.0,
        r["ctrl.x_d"][k],
        r["ctrl.x_q"][k],
    )
    assert isinstance(out["u_q"], float)
    assert out["u_d"] == pytest.approx(r["ctrl.u_d"][k], abs=1e-9)
    assert out["u_q"] == pytest.approx(r["ctrl.u_q"][k], abs=1e-9)


def test_pmsm_through_inverter_feeds_dc_link(lin_maps):
    """Generating PMSM through the average inverter raises the voltage of a resistive DC link; DC power = AC power."""
    des = PmsmCurrentControlDesign(P, R_S, L_D, L_Q, PSI_F, 3000.0)
    blocks = [
        MotionTarget("ring", speed=W_RING),
        PmsmEdq("pmsm", lin_maps, R_S),
        PmsmTorqueControl("ctrl", des),
        AverageInverter("inv"),
        DcLink("dc", 48.0, R_source=0.02, C=5e-3),
    ]
    con = [
        ("ring.flange", "pmsm.rotor"),
        ("pmsm.i_d", "ctrl.i_d"),
        ("pmsm.i_q", "ctrl.i_q"),
        ("pmsm.speed", "ctrl.speed"),
        ("ctrl.u_d", "inv.u_d_ref"),
        ("ctrl.u_q", "inv.u_q_ref"),
        ("inv.ac", "pmsm.ac"),
        ("dc.dc", "inv.dc"),
        ("dc.u_dc", "ctrl.u_dc"),
    ]
    r = simulate(
        System(blocks, con, external=["ctrl.torque_ref"]), 0.05, 2000.0, inputs={"ctrl.torque_ref": 10.0}, solver=TIGHT
    )
    assert r["pmsm.torque"][-1] == pytest.approx(10.0, rel=1e-3)
    assert r["inv.power_dc"][-1] == pytest.approx(r["pmsm.power_el"][-1], rel=1e-9)
    i_dc = r["inv.i_dc"][-1]
    assert i_dc < -40.0
    assert r["dc.u_dc"][-1] == pytest.approx(48.0 - 0.02 * i_dc, rel=1e-4)


# ----------------------------------------------------------------------------- IM
@pytest.mark.parametrize("slip", [0.005, 0.02, 0.05, 0.2, -0.03])
def test_induction_machine_steady_torque(slip):
    """Voltage-fed IM at constant speed: torque at steady state = equivalent-circuit formula (1 %)."""
    prm = TEST_IM
    ws, U = 2 * math.pi * 100.0, 10.0
    wr = ws * (1 - slip)
    sys_ = System(
        [MotionTarget("rotor", speed=wr / prm.pole_pairs), InductionMachine("im", prm)],
        [("rotor.flange", "im.rotor")],
        external=["im.u_d", "im.u_q", "im.frame_speed"],
    )
    r = simulate(sys_, 0.5, 1000.0, inputs={"im.u_d": U, "im.frame_speed": ws}, solver=TIGHT)
    ref = steady_state_torque(prm, U, ws, wr)
    assert r["im.torque"][-1] == pytest.approx(ref["torque"], rel=1e-2)
    assert r["im.torque"][-1] == pytest.approx(r["im.torque"][-20], rel=1e-6)  # steady
    assert r["im.flux"][-1] == pytest.approx(ref["psi_R"], rel=1e-2)
    assert r["im.slip"][-1] == pytest.approx(slip, rel=1e-3)
    assert np.sign(r["im.torque"][-1]) == np.sign(slip)


@pytest.mark.parametrize("frame", ["flux", "stationary"])
def test_foc_holds_rotor_flux_during_speed_ramp(frame):
    """FOC on a pure inertia: magnetise 0.1 s, then ramp 2300 rpm/s; true |psi_R| within 1 % of its reference."""
    des = InductionFocDesign(
        TEST_IM, current_bandwidth=2 * math.pi * 400.0, speed_kp=0.1, speed_ki=0.2, torque_max=10.5
    )
    r = simulate(foc_bench(des, frame), 1.2, 2000.0, rtol=1e-8, atol=1e-8)
    ramp = r.t >= 0.15
    err = np.abs(r["im.flux"][ramp] / r["foc.flux_ref"][ramp] - 1.0)
    assert np.max(err) < 1e-2
    assert r["sun.speed"][-1] > 200.0  # it did accelerate
    np.testing.assert_allclose(r["im.torque"][ramp], r["foc.torque_ref"][ramp], atol=0.05 * 10.5)
    assert np.max(np.abs(r["foc.torque_ref"])) <= 10.5 + 1e-9


def test_foc_torque_limit_and_antiwindup():
    """A ramp the 10.5 N m limit cannot follow: torque saturates, and the speed settles without windup."""
    des = InductionFocDesign(
        TEST_IM, current_bandwidth=2 * math.pi * 400.0, speed_kp=0.5, speed_ki=2.0, torque_max=10.5
    )
    r = simulate(foc_bench(des, inverter=False, slope=600.0, target=150.0), 1.5, 1000.0, rtol=1e-8, atol=1e-8)
    assert np.max(r["foc.torque_ref"]) == pytest.approx(10.5, rel=1e-6)
    assert np.max(r["im.torque"]) < 10.5 * 1.01
    assert np.max(r["sun.speed"]) < 150.0 * 1.15  # back-calculation bounds the overshoot
    assert r["sun.speed"][-1] == pytest.approx(150.0, rel=1e-2)


# ----------------------------------------------------------------------------- bad input
def test_unstable_sampled_current_gains_rejected():
    """omega_c Ts > ~1 with one sample delay at 16 kHz: rejected before any run, naming the gain."""
    PmsmCurrentControlDesign(P, R_S, L_D, L_Q, PSI_F, 8000.0)  # fine
    with pytest.raises(InputError) as e:
        PmsmCurrentControlDesign(P, R_S, L_D, L_Q, PSI_F, 20000.0)
    assert e.value.field == "kp_d"
    with pytest.raises(InputError) as e:
        PmsmCurrentControlDesign(P, R_S, L_D, L_Q, PSI_F, 3000.0, ki_q=-5.0)
    assert e.value.field == "ki_q"
    with pytest.raises(InputError) as e:
        PmsmCurrentControlDesign(P, R_S, L_D, L_Q, PSI_F, 3000.0, kp_q=-1.0, sample_time=None)
    assert e.value.field == "kp_q"
    with pytest.raises(InputError) as e:
        InductionFocDesign(TEST_IM, current_bandwidth=3e4, speed_kp=1.0, speed_ki=1.0, torque_max=10.0)
    assert e.value.field == "kp"


def test_maps_with_nan_rejected(lin_maps):
    psi_d = lin_maps.psi_d.copy()
    psi_d[2, 3, 1] = np.nan
    with pytest.raises(InputError) as e:
        PmsmMaps(lin_maps.i_d, lin_maps.i_q, lin_maps.theta, psi_d, lin_maps.psi_q, lin_maps.T, P)
    assert "psi_d" in e.value.field
