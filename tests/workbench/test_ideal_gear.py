"""The ideal planetary constraint, with any member held.

Checks against physics: Willis kinematics, power balance (the constraint does
no work, so the power of all external torques is the rate of kinetic energy),
angular-momentum balance (the held member's reaction torque), the static
torque ratios, massless planets (Modelica's IdealPlanetary), IDAS against
CVODES, and bad tooth numbers.
"""

import numpy as np
import pytest

from workbench import CVODES, IDAS, InputError, System, simulate
from workbench.components.gear_geometry import check_planetary_teeth
from workbench.components.mechanics import Fixed, Inertia, MotionTarget, TorqueRamp
from workbench.components.planetary import IdealPlanetaryGear, planet_names

Z_S, Z_P, Z_R = 19, 38, 95
J_SUN, J_RING, J_CARRIER, J_PLANET, M_PLANET = 32.8e-3, 16.79e-3, 1.03e-3, 0.03e-3, 0.1
PLANETS = [f"gear.{p}" for p in planet_names(3)]


def carrier_held(T_sun=2.0, T_ring=-0.3, **gear):
    """Carrier held, a torque ramp on the sun and one on the ring (both accelerate)."""
    blocks = [
        Inertia("sun", J_SUN),
        Inertia("ring", J_RING),
        MotionTarget("carrier", J_CARRIER),
        IdealPlanetaryGear("gear", Z_S, Z_P, Z_R, 3, J_planet=J_PLANET, m_planet=M_PLANET, **gear),
        TorqueRamp("drive", T_sun, 0.05),
        TorqueRamp("load", T_ring, 0.05),
    ]
    conns = [
        ("sun.flange", "gear.sun"),
        ("ring.flange", "gear.ring"),
        ("carrier.flange", "gear.carrier"),
        ("drive.flange", "sun.flange"),
        ("load.flange", "ring.flange"),
    ]
    return System(blocks, conns)


@pytest.fixture(scope="module")
def run():
    return simulate(carrier_held(), 0.5, 2000.0, rtol=1e-10, atol=1e-10)


def test_willis_kinematics(run):
    r = run
    ws, wr, wc = r["sun.speed"], r["ring.speed"], r["carrier.speed"]
    assert np.max(np.abs(wc)) == 0.0
    scale = np.max(np.abs(ws))
    assert scale > 10.0  # rad/s: it moves
    np.testing.assert_allclose(ws - wc, -Z_R / Z_S * (wr - wc), atol=1e-9 * scale)
    for p in PLANETS:  # r_s (w_s - w_c) + r_p (w_p - w_c) = 0
        np.testing.assert_allclose(r[f"{p}.speed"], -ws * Z_S / Z_P, atol=1e-9 * scale)
    np.testing.assert_allclose(r["gear.willis_residual"], 0.0, atol=1e-9 * scale)


def test_power_balance(run):
    """∫ (T_drive ω_s + T_load ω_r + T_carrier ω_c) dt = ΔE_kin of sun, ring and planets."""
    r = run
    p_ext = r["drive.power"] + r["load.power"] + r["carrier.power_in"]
    work = np.concatenate([[0.0], np.cumsum(0.5 * (p_ext[1:] + p_ext[:-1]) * np.diff(r.t))])
    ekin = (
        r["sun.kinetic_energy"] + r["ring.kinetic_energy"] + 0.5 * J_PLANET * sum(r[f"{p}.speed"] ** 2 for p in PLANETS)
    )
    np.testing.assert_allclose(work, ekin - ekin[0], atol=1e-5 * ekin[-1])
    assert ekin[-1] > 1.0  # J: the run does store energy


def test_carrier_reaction_is_the_angular_momentum_balance(run):
    """T_carrier = d/dt(Σ J ω) − T_drive − T_load (the planets' orbit mass has no effect at ω_c = 0)."""
    r = run
    dL = J_SUN * r["sun.accel"] + J_RING * r["ring.accel"] + sum(J_PLANET * r[f"{p}.accel"] for p in PLANETS)
    np.testing.assert_allclose(r["carrier.torque"], dL - r["drive.torque"] - r["load.torque"], atol=1e-9)


def test_static_torque_balance():
    """Sun held at constant speed, constant ring torque: T_s = T_r z_s / z_r, T_c = −(T_s + T_r)."""
    T_r = 10.0
    blocks = [
        MotionTarget("sun", J_SUN, speed=100.0),
        Inertia("ring", J_RING),
        MotionTarget("carrier", J_CARRIER),
        IdealPlanetaryGear("gear", Z_S, Z_P, Z_R, 3, J_planet=J_PLANET, m_planet=0.1),
        TorqueRamp("load", T_r, 1e-3),
    ]
    conns = [
        ("sun.flange", "gear.sun"),
        ("ring.flange", "gear.ring"),
        ("carrier.flange", "gear.carrier"),
        ("load.flange", "ring.flange"),
    ]
    r = simulate(
        System(blocks, conns),
        0.1,
        1000.0,
        x0={"ring.speed": -20.0, **{f"{p}.speed": -50.0 for p in PLANETS}},
        rtol=1e-10,
        atol=1e-10,
    )
    assert r.at("ring.speed", 0.05) == pytest.approx(-20.0, rel=1e-9)
    assert r.at("sun.torque", 0.05) == pytest.approx(T_r * Z_S / Z_R, rel=1e-6)
    assert r.at("carrier.torque", 0.05) == pytest.approx(-(T_r + T_r * Z_S / Z_R), rel=1e-6)


@pytest.mark.parametrize("held", ["sun", "ring", "carrier"])
def test_any_member_held_with_massless_planets(held):
    """Modelica's IdealPlanetary (J_planet = 0): the Willis relation with any member held; the held member's speed stays 0."""
    free = [m for m in ("sun", "ring", "carrier") if m != held]
    blocks = [IdealPlanetaryGear("gear", Z_S, Z_P, Z_R, 3), Fixed("hold"), TorqueRamp("drive", 1.0, 0.01)]
    blocks += [Inertia(m, 0.01) for m in free]
    conns = [("hold.flange", f"gear.{held}"), ("drive.flange", f"{free[0]}.flange")] + [
        (f"{m}.flange", f"gear.{m}") for m in free
    ]
    sys_ = System(blocks, conns)
    assert not [n for n in sys_.x_names if "planet" in n]
    r = simulate(sys_, 0.2, 1000.0, rtol=1e-10, atol=1e-10)
    w = {m: (r[f"{m}.speed"] if m in free else np.zeros_like(r.t)) for m in ("sun", "ring", "carrier")}
    scale = max(np.max(np.abs(v)) for v in w.values())
    assert scale > 1.0
    np.testing.assert_allclose(w["sun"] - w["carrier"], -Z_R / Z_S * (w["ring"] - w["carrier"]), atol=1e-9 * scale)
    # static torque ratios of a massless gear hold at every instant: T_s : T_r : T_c = 1 : z_r/z_s : -(1 + z_r/z_s)
    T_s = r["gear.sun_torque"][1:]
    np.testing.assert_allclose(r["gear.ring_torque"][1:], Z_R / Z_S * T_s, rtol=1e-9)
    np.testing.assert_allclose(r["gear.carrier_torque"][1:], -(1 + Z_R / Z_S) * T_s, rtol=1e-9)


def test_orbiting_planets_add_their_mass_to_a_free_carrier():
    """Ring held, carrier free: the planets' orbital inertia N m r_c² is part of the carrier's (no algebraic loop)."""
    gear = IdealPlanetaryGear("gear", Z_S, Z_P, Z_R, 3, J_planet=J_PLANET, m_planet=M_PLANET)
    blocks = [Inertia("sun", J_SUN), Fixed("ring"), Inertia("carrier", J_CARRIER), gear, TorqueRamp("drive", 1.0, 1e-4)]
    conns = [
        ("sun.flange", "gear.sun"),
        ("ring.flange", "gear.ring"),
        ("carrier.flange", "gear.carrier"),
        ("drive.flange", "sun.flange"),
    ]
    r = simulate(System(blocks, conns), 0.1, 1000.0, rtol=1e-10, atol=1e-10)
    ratio = 1 + Z_R / Z_S  # ring held: w_s = ratio w_c
    J_eq = (
        J_SUN
        + (J_CARRIER + 3 * M_PLANET * gear.r_carrier**2) / ratio**2
        + 3 * J_PLANET * (Z_S / Z_P - 1 / ratio * (1 + Z_S / Z_P)) ** 2
    )
    # planet spin relative to ground: w_p = w_c - (r_s / r_p)(w_s - w_c)
    assert r.at("sun.accel", 0.05) == pytest.approx(1.0 / J_eq, rel=1e-6)


def test_idas_and_cvodes_agree():
    sys_ = carrier_held()
    a = simulate(sys_, 0.3, 1000.0, solver=IDAS(rtol=1e-9, atol=1e-10))
    b = simulate(sys_, 0.3, 1000.0, solver=CVODES(rtol=1e-9, atol=1e-10))
    for ch, unit_scale in [("sun.speed", 50.0), ("ring.speed", 10.0), ("carrier.torque", 2.0)]:
        np.testing.assert_allclose(a[ch], b[ch], atol=1e-6 * unit_scale, err_msg=ch)


@pytest.mark.parametrize(
    "teeth, field",
    [
        ((19, 38, 96, 3), "z_ring"),
        ((19, 38, 95, 4), "n_planets"),
        ((19.5, 38, 95, 3), "z_sun"),
        ((19, 38, 95, 0), "n_planets"),
    ],
)
def test_tooth_numbers_that_cannot_mesh(teeth, field):
    with pytest.raises(InputError) as e:
        check_planetary_teeth(*teeth)
    assert e.value.field == field
