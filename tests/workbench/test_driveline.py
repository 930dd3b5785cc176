"""Driveline components (shaft with backlash and table, gear pairs, differential, losses, profiles) against closed forms."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from workbench import InputError, System, simulate
from workbench.components.differential import Differential
from workbench.components.gear_geometry import GearGeometry as Geometry
from workbench.components.gear_pair import GearPair, IdealGearPair
from workbench.components.losses import Drag, LoadLoss
from workbench.components.mechanics import Damper, Fixed, Inertia, TorquePulse, TorqueRamp
from workbench.components.shaft import Shaft
from workbench.control.references import Profile

TIGHT = {"rtol": 1e-10, "atol": 1e-12}
RIGID = {"solver": "cvodes", **TIGHT}  # the ODE form, multipliers eliminated (IDAS cannot meet atol 1e-12 on them)


def zero_crossing_times(t, y):
    i = np.flatnonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


# ----------------------------------------------------------------- shaft
def two_inertias(shaft, J1=0.01, J2=0.05):
    return System(
        [Inertia("j1", J1), shaft, Inertia("j2", J2)],
        [("j1.flange", "s.a"), ("s.b", "j2.flange")],
    )


def test_shaft_two_inertia_frequency_and_energy():
    J1, J2, c = 0.01, 0.05, 1000.0
    res = simulate(two_inertias(Shaft("s", c, twist0=0.01), J1, J2), 0.5, 20000.0, **TIGHT)
    f_analytic = math.sqrt(c * (J1 + J2) / (J1 * J2)) / (2 * math.pi)  # 55.13 Hz
    tz = zero_crossing_times(res.t, res["s.twist"])
    f_measured = 1.0 / (2 * np.mean(np.diff(tz)))
    assert f_measured == pytest.approx(f_analytic, rel=1e-5)
    energy = res["j1.kinetic_energy"] + res["j2.kinetic_energy"] + res["s.elastic_energy"]
    # no damping: conserved, up to the BDF integrator's own numerical dissipation (5e-7 over 27 periods)
    np.testing.assert_allclose(energy, 0.5 * c * 0.01**2, rtol=2e-6)


def test_shaft_backlash_free_flight_then_elastic_impact():
    J, c, play = 0.01, 1e4, 0.02
    sys_ = two_inertias(Shaft("s", c, backlash=play), J, J)
    res = simulate(sys_, 0.03, 200000.0, x0={"j1.speed": 1.0}, **TIGHT)
    w_rel = res["j2.speed"] - res["j1.speed"]
    contact = res["s.contact"]
    # free flight: the twist falls at 1 rad/s from the middle of the play, so contact starts at t = 0.01 s
    t_on = res.t[np.argmax(contact != 0)]
    assert t_on == pytest.approx(play / 2 / 1.0, abs=1e-5)
    assert contact[np.argmax(contact != 0)] == -1  # the coast side
    # an undamped linear contact lasts half a period of the two-mass spring, π / ω_n, and is elastic
    w_n = math.sqrt(c * 2 * J / J**2)
    on = np.flatnonzero(contact != 0)
    t_off = res.t[on[-1] + 1]
    assert t_off - t_on == pytest.approx(math.pi / w_n, abs=1e-5)
    assert w_rel[-1] == pytest.approx(1.0, rel=1e-6)  # restitution 1 without damping
    assert np.max(np.abs(res["s.torque"])) == pytest.approx(1.0 * math.sqrt(c * J / 2), rel=1e-4)  # c x_max


def test_shaft_torque_twist_table_static_twist_and_energy():
    twist, torque = [-0.1, 0.0, 0.02, 0.05], [-200.0, 0.0, 20.0, 200.0]
    sys_ = System(
        [Fixed("g"), Shaft("s", d=5.0, table=(twist, torque)), Inertia("j", 0.01), TorqueRamp("T", 100.0, 0.01)],
        [("g.flange", "s.a"), ("s.b", "j.flange"), ("T.flange", "j.flange")],
    )
    res = simulate(sys_, 1.0, 1000.0, **TIGHT)
    delta = 0.02 + (100.0 - 20.0) / ((200.0 - 20.0) / 0.03)  # inverse of the table at 100 N m
    assert res["s.twist"][-1] == pytest.approx(delta, rel=1e-8)
    V_ref = quad(lambda x: np.interp(x, twist, torque), 0.0, delta, points=[0.02])[0]
    assert res["s.elastic_energy"][-1] == pytest.approx(V_ref, rel=1e-9)
    assert res["s.stiffness"][-1] == pytest.approx(6000.0)


def test_shaft_refuses_bad_values():
    for kwargs, field in (
        ({"c": -1.0}, "s.c"),
        ({"c": float("nan")}, "s.c"),
        ({"c": 1.0, "backlash": -0.1}, "s.backlash"),
        ({"c": 1.0, "d": float("inf")}, "s.d"),
        ({"table": ([0.0, 1.0], [1.0, 2.0])}, "s.table"),  # not through the origin
        ({"table": ([0.0, 1.0], [0.0, -1.0])}, "s.table"),  # falling
        ({"c": 1.0, "table": ([0.0, 1.0], [0.0, 1.0])}, "s.c"),
    ):
        with pytest.raises(InputError) as e:
            Shaft("s", **kwargs)
        assert e.value.field == field


# ----------------------------------------------------------------- gear pairs
def test_ideal_gear_pair_ratio_and_reflected_inertia():
    z1, z2, J1, J2, T = 20, 50, 0.01, 0.04, 10.0
    sys_ = System(
        [Inertia("g1", J1), IdealGearPair("gp", z1, z2), Inertia("g2", J2), TorqueRamp("T", T, 1e-6)],
        [("g1.flange", "gp.gear1"), ("gp.gear2", "g2.flange"), ("T.flange", "g1.flange")],
    )
    res = simulate(sys_, 0.1, 1000.0, **RIGID)
    a1 = T / (J1 + J2 * (z1 / z2) ** 2)  # the load's inertia reflected through the ratio squared
    assert res["g1.speed"][-1] == pytest.approx(a1 * (0.1 - 0.5e-6), rel=1e-6)
    assert res["g2.speed"][-1] / res["g1.speed"][-1] == pytest.approx(-z1 / z2, rel=1e-9)


def test_ideal_gear_pair_static_torque_ratio():
    z1, z2, T = 17, 53, 10.0
    sys_ = System(
        [Inertia("g1", 0.01), IdealGearPair("gp", z1, z2), Fixed("out"), TorqueRamp("T", T, 1e-3)],
        [("g1.flange", "gp.gear1"), ("gp.gear2", "out.flange"), ("T.flange", "g1.flange")],
    )
    res = simulate(sys_, 0.01, 1000.0, **RIGID)
    # gear 1 pushed in the positive sense turns gear 2 negatively: the mesh puts -T z2/z1 on gear 2,
    # so the ground holding gear 2 applies +T z2/z1
    assert res["out.torque"][-1] == pytest.approx(T * z2 / z1, rel=1e-9)
    assert res["gp.gear2_torque"][-1] == pytest.approx(-T * z2 / z1, rel=1e-9)


def helical_pair():
    return Geometry(z1=23, z2=71, m_n=2.0e-3, alpha_n=math.radians(20.0), beta=math.radians(20.0), b=0.03)


def test_dynamic_gear_pair_static_tooth_force_and_bearing_components():
    geo, T = helical_pair(), 200.0
    sys_ = System(
        [Inertia("g1", 0.002), GearPair("gp", geo, D=0.1), Fixed("out"), TorqueRamp("T", T, 0.01)],
        [("g1.flange", "gp.gear1"), ("gp.gear2", "out.flange"), ("T.flange", "g1.flange")],
    )
    res = simulate(sys_, 0.1, 10000.0, rtol=1e-9, atol=1e-12)
    F_N = T / (geo.base_radius1 * math.cos(geo.beta_b))  # static: the tooth force carries the torque
    assert res["gp.force"][-1] == pytest.approx(F_N, rel=1e-6)
    assert res["gp.F_t"][-1] == pytest.approx(T / geo.pitch_radius1, rel=1e-6)  # cos α_n cos β = cos α_t cos β_b
    assert res["gp.F_r"][-1] == pytest.approx(F_N * math.sin(geo.alpha_n), rel=1e-6)
    assert res["gp.F_a"][-1] == pytest.approx(T / geo.pitch_radius1 * math.tan(geo.beta), rel=1e-6)
    assert res["out.torque"][-1] == pytest.approx(T * geo.z2 / geo.z1, rel=1e-6)
    assert res["gp.contact"][-1] == 1


def test_dynamic_gear_pair_mean_speed_ratio_follows_the_teeth():
    geo = helical_pair()
    sys_ = System(
        [Inertia("g1", 0.002), GearPair("gp", geo), Inertia("g2", 0.02), Damper("load", 0.05), Fixed("ground")],
        [("g1.flange", "gp.gear1"), ("gp.gear2", "g2.flange"), ("g2.flange", "load.a"), ("load.b", "ground.flange")],
    )
    sys_ = sys_.variant(add=[TorqueRamp("T", 20.0, 0.02)], connect=[("T.flange", "g1.flange")])
    res = simulate(sys_, 0.3, 20000.0, rtol=1e-8, atol=1e-10)
    k0 = np.searchsorted(res.t, 0.1)
    ratio = (res["g2.angle"][-1] - res["g2.angle"][k0]) / (res["g1.angle"][-1] - res["g1.angle"][k0])
    assert ratio == pytest.approx(-geo.z1 / geo.z2, rel=1e-6)


def test_gear_pairs_refuse_bad_geometry():
    with pytest.raises(InputError, match="whole number >= 5"):
        IdealGearPair("gp", 4, 50)
    with pytest.raises(InputError, match="external"):
        GearPair("gp", Geometry(z1=20, z2=80, m_n=2e-3, alpha_n=0.35, beta=0.0, b=0.02, internal=True))
    with pytest.raises(InputError, match="gear_geometry.GearGeometry"):
        GearPair("gp", "20/50")


# ----------------------------------------------------------------- differential
def test_open_differential_willis_and_equal_split_with_unequal_loads():
    Jc, JL, JR, Tc = 0.05, 0.5, 2.0, 100.0
    sys_ = System(
        [
            Inertia("cage", Jc),
            Differential("diff"),
            Inertia("left", JL),
            Inertia("right", JR),
            TorqueRamp("T", Tc, 1e-6),
        ],
        [
            ("cage.flange", "diff.cage"),
            ("diff.left", "left.flange"),
            ("diff.right", "right.flange"),
            ("T.flange", "cage.flange"),
        ],
    )
    res = simulate(sys_, 0.2, 1000.0, **RIGID)
    # J_c a_c = T_c − 2λ, J_L a_L = J_R a_R = λ, a_L + a_R = 2 a_c
    lam = 2 * Tc / Jc / (1 / JL + 1 / JR + 4 / Jc)
    t = 0.2 - 0.5e-6
    assert res["left.speed"][-1] == pytest.approx(lam / JL * t, rel=1e-6)
    assert res["right.speed"][-1] == pytest.approx(lam / JR * t, rel=1e-6)
    assert res["diff.left_torque"][-1] == pytest.approx(res["diff.right_torque"][-1], rel=1e-12)
    assert res["left.speed"][-1] + res["right.speed"][-1] == pytest.approx(2 * res["cage.speed"][-1], rel=1e-9)


# ----------------------------------------------------------------- losses
def spinning(loss_block, J=0.1, w0=100.0, t_end=1.0, extra=()):
    sys_ = System([Inertia("j", J), loss_block, *extra], [("j.flange", f"{loss_block.name}.flange")])
    return simulate(sys_, t_end, 1000.0, x0={"j.speed": w0}, **TIGHT)


def test_viscous_and_constant_drag_coast_down():
    res = spinning(Drag("drag", c_v=0.02))
    np.testing.assert_allclose(res["j.speed"], 100.0 * np.exp(-0.02 / 0.1 * res.t), rtol=1e-8)
    res = spinning(Drag("drag", T_c=1.0, w_eps=1e-3))  # decelerates at T_c / J while w >> w_eps
    assert res["j.speed"][-1] == pytest.approx(100.0 - 1.0 / 0.1 * 1.0, rel=1e-8)
    res = spinning(Drag("drag", table=([0.0, 50.0, 200.0], [0.5, 1.0, 4.0]), w_eps=1e-3), t_end=0.2)
    # at 100 rad/s the table gives 1 + 3 (50/150) = 2 N m: the initial deceleration is 20 rad/s²
    assert (res["j.speed"][1] - res["j.speed"][0]) / 1e-3 == pytest.approx(-20.0, rel=1e-3)
    energy = 0.5 * 0.1 * (100.0**2 - res["j.speed"][-1] ** 2)
    dissipated = np.trapezoid(res["drag.power_loss"], res.t)
    assert dissipated == pytest.approx(energy, rel=1e-5)


def test_load_loss_is_one_minus_efficiency_of_the_load():
    ref = Profile("load_ref", [(0.0, 100.0)])
    loss = LoadLoss("mesh_loss", 0.95, w_eps=1e-3)
    sys_ = System(
        [Inertia("j", 0.1), loss, ref], [("j.flange", "mesh_loss.flange"), ("load_ref.value", "mesh_loss.load")]
    )
    res = simulate(sys_, 0.5, 1000.0, x0={"j.speed": 100.0}, **TIGHT)
    assert res["j.speed"][-1] == pytest.approx(100.0 - 0.05 * 100.0 / 0.1 * 0.5, rel=1e-8)
    with pytest.raises(InputError) as e:
        LoadLoss("x", 1.5)
    assert e.value.field == "x.efficiency"


def test_profile_linear_and_hold():
    pts = [(0.1, 0.0), (0.15, 250.0), (0.5, 250.0), (0.6, -50.0)]
    sys_ = System([Profile("lin", pts), Profile("hold", pts, interpolation="hold"), Inertia("j", 1.0)], [])
    res = simulate(sys_, 0.7, 1000.0, solver="cvodes")
    for t, lin, hold in (
        (0.05, 0.0, 0.0),
        (0.125, 125.0, 0.0),
        (0.3, 250.0, 250.0),
        (0.55, 100.0, 250.0),
        (0.7, -50.0, -50.0),
    ):
        k = int(round(t * 1000))
        assert res["lin.value"][k] == pytest.approx(lin, abs=1e-9)
        assert res["hold.value"][k] == pytest.approx(hold, abs=1e-9)
    with pytest.raises(InputError, match="strictly increasing"):
        Profile("p", [(0.0, 1.0), (0.0, 2.0)])


def test_torque_pulses_deliver_their_angular_impulse():
    J, A, w = 0.02, 3.0, 0.5e-3
    sys_ = System([Inertia("j", J), TorquePulse("hammer", [0.01, 0.03], A, w)], [("hammer.flange", "j.flange")])
    res = simulate(sys_, 0.05, 10000.0, rtol=1e-10, atol=1e-12, max_step=2e-5)
    step = 2 * A * w / math.pi / J  # each half-sine's impulse over the inertia, rad/s
    assert res.at("j.speed", 0.02) == pytest.approx(step, rel=1e-6)
    assert res.at("j.speed", 0.049) == pytest.approx(2 * step, rel=1e-6)
    assert res.at("hammer.torque", 0.0102) == pytest.approx(A * math.sin(math.pi * 0.2e-3 / w), rel=1e-9)
    with pytest.raises(InputError, match="at least the width"):
        TorquePulse("h", [0.01, 0.0102], A, w)
    with pytest.raises(InputError, match="width"):
        TorquePulse("h", [0.01], A, 0.0)


def test_a_transmission_error_path_is_built_only_where_asked_for():
    """Without te1, te2 at build (and without transmission_error=True) the mesh has no s(phi) to pay for:
    overriding te1 at run time is refused by name, with the way to build it."""
    geo = helical_pair()

    def pair(**kw):
        return System(
            [Inertia("g1", 0.002), GearPair("gp", geo, D=0.1, **kw), Fixed("out"), TorqueRamp("T", 20.0, 0.01)],
            [("g1.flange", "gp.gear1"), ("gp.gear2", "out.flange"), ("T.flange", "g1.flange")],
        )

    plain = pair()
    with pytest.raises(InputError) as e:
        plain.parameters({"gp.mesh.te1": 1e-6})
    assert e.value.field == "gp.mesh.te1" and "transmission_error=True" in e.value.message
    built = pair(te1=1e-6)  # a transmission error at build: the path is there, te1 may change at run time
    assert built.parameters({"gp.mesh.te1": 2e-6})[built.p_names.index("gp.mesh.te1")] == 2e-6
    assert built.parameters()[built.p_names.index("gp.mesh.te1")] == 1e-6
    assert pair(transmission_error=True).parameters({"gp.mesh.te2": 1e-6}) is not None
    with pytest.raises(InputError) as e:
        pair(te1=1e-6, transmission_error=False)
    assert e.value.field == "gp.mesh.transmission_error"
    with pytest.raises(InputError) as e:
        pair(transmission_error="yes")
    assert e.value.field == "gp.mesh.transmission_error"
