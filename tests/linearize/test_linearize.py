"""Operating points, linearisation, modes and studies (linearize/operating_point, linear_model, studies).

Checks against closed forms (free-free and geared two-inertia systems), against
the lumped planetary model of linearize.planetary (dynamic gear at rest, frozen
and mesh-averaged stiffness), against finite differences of the nonlinear
DAE and a nonlinear step response, python-control's poles, and bad input.
"""

import math

import control
import numpy as np
import pytest

from linearize import (
    GEAR_MODE,
    OperatingPoint,
    TrimError,
    campbell_crossings,
    frequency_response,
    linearize,
    operating_point,
    planetary_torsional_model,
    snapshot,
    trim,
)
from linearize.planetary import PLANET_MODE
from workbench import IDAS, InputError, System, simulate
from workbench.block import Block, Equations, Flange, Parameter, Port, Variable
from workbench.components.gear_geometry import planetary_pairs
from workbench.components.mechanics import Fixed, Inertia, MotionTarget, SpringDamper, TorqueActuator
from workbench.components.planetary import DynamicPlanetaryGear, IdealPlanetaryGear, planet_names
from workbench.control.pi import SpeedPI
from workbench.maps.mesh_stiffness import MeshStiffnessTable, generate_mesh_stiffness
from workbench.units import deg_to_rad

J_SUN, J_RING, J_CARRIER, J_PLANET, M_PLANET = 32.8e-3, 16.79e-3, 1.03e-3, 0.03e-3, 0.1
SP, RP = planetary_pairs(19, 38, 95, 1e-3, deg_to_rad(20.0), deg_to_rad(20.0), 15e-3)
PLANETS = [f"gear.{p}" for p in planet_names(3)]
WHEELS = ("sun", "ring")

J1, J2, K, C = 0.02, 0.05, 1.0e4, 0.5


def two_inertia():
    b1, b2 = Inertia("b1", J1, angle_scale=1.0, speed_scale=10.0), Inertia("b2", J2, angle_scale=1.0, speed_scale=10.0)
    return System(
        [b1, b2, SpringDamper("spring", c=K, d=C)],
        [("b1.flange", "spring.a"), ("spring.b", "b2.flange")],
        name="two-inertia",
    )


# ----------------------------------------------------------------- closed forms
def test_free_free_two_inertia_matches_closed_form():
    sys_ = two_inertia()
    model = linearize(sys_, operating_point(sys_), inputs=["b1.torque", "spring.c"], outputs=["b1.speed", "b2.speed"])
    J_eff = J1 * J2 / (J1 + J2)
    f0 = math.sqrt(K * (1 / J1 + 1 / J2)) / (2 * math.pi)
    zeta = C / (2 * math.sqrt(K * J_eff))
    modes = model.modes()
    rigid = [m for m in modes if m.label == "rigid-body"]
    osc = [m for m in modes if m.damped_frequency_Hz > 0]
    assert len(rigid) == 1 and len(osc) == 1
    assert rigid[0].kinetic_energy_share["b1"] == pytest.approx(J1 / (J1 + J2), rel=1e-6)
    assert osc[0].frequency_Hz == pytest.approx(f0, rel=1e-3)
    assert osc[0].damping_ratio == pytest.approx(zeta, rel=1e-3)
    # kinetic energy of the relative mode: J1 v1^2 : J2 v2^2 with J1 v1 = -J2 v2, so shares J2 : J1
    assert osc[0].kinetic_energy_share["b1"] == pytest.approx(J2 / (J1 + J2), rel=1e-6)
    assert osc[0].shape["b2.angle"].real == pytest.approx(-J1 / J2, rel=1e-6)
    # B: a torque injected at b1 accelerates b1 by 1/J1; the stiffness c as an input acts on nothing at rest
    i_speed = model.index("state", "b1.speed")
    assert model.B[i_speed, 0] == pytest.approx(1 / J1, rel=1e-12)
    assert np.allclose(model.B[:, 1], 0.0)
    # physical units: d(b1.speed)/dt per rad of twist (b2 - b1) = K / J1
    assert model.A[i_speed, model.index("state", "spring.twist")] == pytest.approx(K / J1, rel=1e-12)
    assert model.elastic == {"spring": pytest.approx(K)} and model.elastic_kinds == {"spring": "shaft"}


def test_geared_two_inertia_matches_referred_inertia():
    """Ideal planetary (carrier held) with a spring from the ring to ground: f = sqrt(k / J_ref,ring) / 2 pi."""
    k = 2.0e4
    sun, ring = (
        Inertia("sun", J_SUN, angle_scale=1.0, speed_scale=10.0),
        Inertia("ring", J_RING, angle_scale=1.0, speed_scale=10.0),
    )
    gear = IdealPlanetaryGear(
        "gear", 19, 38, 95, 3, m_n=1e-3, J_planet=J_PLANET, planet_angle_scale=1.0, planet_speed_scale=10.0
    )
    sys_ = System(
        [sun, ring, MotionTarget("carrier", J_CARRIER), Fixed("ground"), gear, SpringDamper("spring", c=k)],
        [
            ("sun.flange", "gear.sun"),
            ("ring.flange", "gear.ring"),
            ("carrier.flange", "gear.carrier"),
            ("ring.flange", "spring.a"),
            ("spring.b", "ground.flange"),
        ],
    )
    assert sys_.z.numel() == 4  # constraint forces, eliminated by the linearisation
    model = linearize(sys_, operating_point(sys_), outputs=["ring.speed", "gear.sun_torque"])
    J_ref = J_RING + J_SUN * (95 / 19) ** 2 + 3 * J_PLANET * (95 / 38) ** 2
    f0 = math.sqrt(k / J_ref) / (2 * math.pi)
    modes = model.modes(wheels=WHEELS)
    osc = [m for m in modes if m.damped_frequency_Hz > 0]
    assert len(osc) == 1
    assert osc[0].frequency_Hz == pytest.approx(f0, rel=1e-3)
    assert osc[0].damping_ratio == pytest.approx(0.0, abs=1e-9)
    assert osc[0].label == GEAR_MODE
    assert osc[0].kinetic_energy_share["sun"] == pytest.approx(J_SUN * 25 / J_ref, rel=1e-6)
    # the Baumgarte drift of the speed constraints shows as real poles at -kappa
    real = [m for m in modes if m.label == "real pole"]
    assert real and all(m.eigenvalue.real == pytest.approx(-200.0, rel=1e-6) for m in real)


def planetary(table_sp, table_rp, **gear_options):
    gear = DynamicPlanetaryGear(
        "gear",
        SP,
        RP,
        3,
        table_sp,
        table_rp,
        J_planet=J_PLANET,
        m_planet=M_PLANET,
        planet_angle_scale=1.0,
        planet_speed_scale=100.0,
        **gear_options,
    )
    blocks = [
        Inertia("sun", J_SUN, angle_scale=1.0, speed_scale=1.0),
        Inertia("ring", J_RING, angle_scale=1.0, speed_scale=1.0),
        MotionTarget("carrier", J_CARRIER),
        gear,
    ]
    return System(
        blocks, [("sun.flange", "gear.sun"), ("ring.flange", "gear.ring"), ("carrier.flange", "gear.carrier")]
    ), gear


def lumped_frequencies(k_sp, k_rp):
    model = planetary_torsional_model(
        J_sun=J_SUN,
        J_ring=J_RING,
        J_carrier=J_CARRIER,
        J_planet=J_PLANET,
        m_planet=M_PLANET,
        r_b_sun=SP.base_radius1,
        r_b_ring=abs(RP.base_radius2),
        r_b_planet=SP.base_radius2,
        r_carrier=SP.working_centre_distance,
        k_sp=k_sp,
        k_rp=k_rp,
        n_planets=3,
        carrier="fixed",
        beta_b=SP.beta_b,
    )
    return np.array(sorted(m.frequency_Hz for m in model.modes() if m.frequency_Hz > 1.0))


def at_rest(sys_, gear, preload=1e-9):
    """At rest with a tiny preload so that every mesh is in contact (at zero deflection a mesh is in its backlash)."""
    return operating_point(sys_, x={f"{m}.deflection": preload for m in gear.meshes})


def elastic(model):
    modes = model.modes(wheels=WHEELS)
    return modes, np.array(sorted(m.frequency_Hz for m in modes if m.damped_frequency_Hz > 1.0))


def test_dynamic_planetary_at_rest_matches_lumped_model():
    c = 5.0e7
    table = MeshStiffnessTable([0.0, math.pi], [0.0, 1e4], np.full((2, 2), c))
    sys_, gear = planetary(table, table, D=0.0, backlash=0.0)
    model = linearize(sys_, at_rest(sys_, gear), outputs=[])
    modes, f = elastic(model)
    want = lumped_frequencies(c, c)
    assert len(f) == len(want) == 4
    np.testing.assert_allclose(f, want, rtol=1e-3)
    assert sum(m.label == "rigid-body" for m in modes) == 1
    labels = {m.label for m in modes if m.damped_frequency_Hz > 1.0}
    assert labels == {GEAR_MODE, PLANET_MODE}
    gm = model.gear_mode(WHEELS)
    assert gm.frequency_Hz == pytest.approx(want[0], rel=1e-3)
    assert model.meshes["gear.sp1"] == pytest.approx(c, rel=1e-9)  # tangent mesh stiffness
    assert sum(gm.elastic_energy_share.values()) == pytest.approx(1.0)
    assert gm.energy_ratio == pytest.approx(1.0, rel=1e-3)  # undamped: peak elastic = peak kinetic energy


def test_mesh_average_is_the_mean_stiffness_and_frozen_the_local_one():
    """c(φ) = c0 (1 + 0.2 cos φ) on 16 grid points: frozen at φ = 0 sees 1.2 c0, the mesh average c0."""
    c0 = 5.0e7
    phi = 2 * math.pi * np.arange(16) / 16
    table = MeshStiffnessTable(phi, [0.0, 1e4], np.outer(c0 * (1 + 0.2 * np.cos(phi)), [1.0, 1.0]))
    sys_, gear = planetary(table, table, D=0.0, backlash=0.0)
    op = at_rest(sys_, gear)
    _, f_frozen = elastic(linearize(sys_, op, outputs=[], stiffness="frozen"))
    avg = linearize(sys_, op, outputs=[], stiffness="mesh-average", n_average=16)
    _, f_avg = elastic(avg)
    np.testing.assert_allclose(f_frozen, lumped_frequencies(1.2 * c0, 1.2 * c0), rtol=1e-3)
    np.testing.assert_allclose(f_avg, lumped_frequencies(c0, c0), rtol=1e-3)
    assert avg.meshes["gear.rp2"] == pytest.approx(c0, rel=1e-9)


# ----------------------------------------------------------------- against the nonlinear model
def test_jacobian_matches_finite_differences_of_the_dae():
    """Dynamic gear under load with the ISO table (own-load, angle-dependent stiffness): A ('full') vs central differences."""
    loads = (0.0, 10.0, 40.0, 100.0, 300.0, 1000.0)
    sys_, gear = planetary(
        generate_mesh_stiffness(SP, loads, n_angle=32), generate_mesh_stiffness(RP, loads, n_angle=32), D=0.05
    )
    rng = np.random.default_rng(1)
    x = {
        "sun.angle": 0.0123,
        "ring.angle": -0.0031,
        "sun.speed": 10.0,
        "ring.speed": -2.0,
        **{f"{p}.speed": -5.0 + 0.01 * k for k, p in enumerate(PLANETS)},
        **{f"{m}.deflection": 1.0e-6 * (1 + 0.2 * rng.random()) for m in gear.meshes},
    }
    op = operating_point(sys_, 0.0, x=x)
    model = linearize(sys_, op, outputs=[], stiffness="full")

    def f(xphys):
        return np.asarray(sys_.residual_function(0.0, xphys / sys_.x_scale, [], op.p, op.u)[0]).ravel() * sys_.x_scale

    A_fd = np.zeros_like(model.A)
    for j in range(len(op.x)):
        h = 1e-6 * sys_.x_scale[j]
        e = np.zeros(len(op.x))
        e[j] = h
        A_fd[:, j] = (f(op.x + e) - f(op.x - e)) / (2 * h)
    scale = np.max(np.abs(model.A), axis=1, keepdims=True)
    assert np.max(np.abs(model.A - A_fd) / scale) < 1e-4
    frozen = linearize(sys_, op, outputs=[], stiffness="frozen")
    angles = [model.index("state", f"{b}.angle") for b in ("sun", "ring")]
    others = [j for j in range(len(op.x)) if j not in angles]
    np.testing.assert_allclose(frozen.A[:, others], model.A[:, others], rtol=1e-12, atol=0.0)
    assert np.any(model.A[:, angles] != 0) and np.all(frozen.A[:, angles] == 0)


class QuadraticDrag(Block):
    """T = −c_d ω |ω| on the body at its flange (N m)."""

    def __init__(self, name, c_d):
        super().__init__(name, c_d=c_d)

    def flanges(self):
        return [Flange("flange")]

    def parameters(self):
        return [Parameter("c_d", 0.0, "N m s^2/rad^2", 0.0, 1e6)]

    def outputs(self):
        return [Port("torque", "N m")]

    def equations(self, s):
        w = s.flange("flange").speed
        T = -s.p["c_d"] * w * abs(w)
        return Equations(torque={"flange": -T}, out={"torque": T})


def test_trim_and_step_response_match_the_nonlinear_simulation():
    J, w0 = 0.05, 100.0
    body = Inertia("w", J, angle_scale=100.0, speed_scale=100.0)
    sys_ = System(
        [body, SpeedPI("pi", kp=1.4, ki=20.0, torque_max=100.0), QuadraticDrag("drag", 1e-3), TorqueActuator("m")],
        [("w.speed", "pi.speed"), ("pi.torque", "m.torque_ref"), ("m.flange", "w.flange"), ("drag.flange", "w.flange")],
        external=["pi.reference"],
    )
    op = trim(sys_, fixed={"pi.reference": w0}, free=["w.speed", "pi.integral"], guess={"w.speed": 90.0})
    assert op["w.speed"] == pytest.approx(w0, rel=1e-9)
    assert op["pi.integral"] == pytest.approx(1e-3 * w0**2, rel=1e-9)  # integrator carries the drag
    assert op.info["residual_norm"] < 1e-8
    model = linearize(sys_, op, inputs=["pi.reference"], outputs=["w.speed"])
    assert np.allclose(np.sort_complex(model.poles()), np.sort_complex(control.poles(model.to_control())), rtol=1e-9)

    dw, T, fs = 0.05, 0.5, 2000.0
    x0 = {"w.speed": op["w.speed"], "pi.integral": op["pi.integral"]}
    opts = IDAS(rtol=1e-10, atol=1e-10)
    base = simulate(sys_, T, fs, inputs={"pi.reference": w0}, x0=x0, solver=opts)
    step = simulate(sys_, T, fs, inputs={"pi.reference": lambda t: np.where(t >= 0.0, w0 + dw, w0)}, x0=x0, solver=opts)
    nonlinear = (step["w.speed"] - base["w.speed"]) / dw
    lin = control.step_response(model.to_control(), T=base.t).outputs.reshape(-1)
    assert np.max(np.abs(lin)) > 0.5
    assert np.max(np.abs(nonlinear - lin)) < 2e-3 * np.max(np.abs(lin))
    # the drag makes it nonlinear: the linear model about 50 rad/s differs
    op50 = trim(sys_, fixed={"pi.reference": 50.0}, free=["w.speed", "pi.integral"])
    assert not np.allclose(linearize(sys_, op50, inputs=["pi.reference"]).A, model.A)


def test_poles_equal_python_control_and_frequency_response():
    sys_ = two_inertia()
    model = linearize(sys_, operating_point(sys_), inputs=["b1.torque"], outputs=["b1.speed", "b2.angle"])
    ss = model.to_control()
    assert ss.state_labels == ["b1_angle", "b1_speed", "b2_angle", "b2_speed", "spring_twist"]
    np.testing.assert_allclose(np.sort_complex(model.poles()), np.sort_complex(control.poles(ss)), rtol=1e-9, atol=1e-9)
    f = np.array([1.0, 50.0, 112.0, 300.0])
    fr = frequency_response(model, "b1.torque", "b2.angle", f)
    np.testing.assert_allclose(fr.H, model.transfer("b1.torque", "b2.angle", 2j * np.pi * f), rtol=1e-9)
    # analytic: theta2 / T1 = (c s + k) / (s^2 [J1 J2 s^2 + (J1 + J2)(c s + k)])
    s = 2j * np.pi * f
    H = (C * s + K) / (s**2 * (J1 * J2 * s**2 + (J1 + J2) * (C * s + K)))
    np.testing.assert_allclose(fr.H, H, rtol=1e-9)
    assert fr.output_unit == "rad" and fr.input_unit == "N m"


def test_campbell_crossings():
    t = np.linspace(0.0, 1.0, 1001)
    out = campbell_crossings(500.0, [95, 190], lambda tt: 2 * np.pi * 10.0 * tt, t)
    assert out[95.0] == pytest.approx([500.0 / 950.0], rel=1e-9)
    assert out[190.0] == pytest.approx([500.0 / 1900.0], rel=1e-9)


def test_snapshot_of_a_run():
    sys_ = two_inertia()
    r = simulate(sys_, 0.02, 1000.0, x0={"spring.twist": 1e-3})
    op = snapshot(sys_, r, 0.0105)
    assert op["b1.angle"] == pytest.approx(r.at("b1.angle", 0.0105)) and op["b1.angle"] != 0.0
    assert op["spring.c"] == K and op.t == 0.0105
    assert op.x_names == tuple(sys_.x_names)
    np.testing.assert_allclose(op.scaled(sys_)[0], op.x / sys_.x_scale)
    with pytest.raises(AttributeError):
        op.t = 1.0  # frozen
    with pytest.raises(ValueError):
        op.x[0] = 1.0  # read-only


# ----------------------------------------------------------------- bad input
def test_bad_input():
    sys_ = two_inertia()
    r = simulate(sys_, 0.01, 1000.0)
    with pytest.raises(InputError) as e:
        snapshot(sys_, r, 0.5)
    assert e.value.field == "t" and "outside the result" in str(e.value)
    with pytest.raises(InputError) as e:
        linearize(sys_, operating_point(sys_), stiffness="averaged")
    assert e.value.field == "stiffness"
    with pytest.raises(InputError, match="gear meshes.*has none"):
        linearize(sys_, operating_point(sys_), stiffness="mesh-average")
    with pytest.raises(InputError, match="unknown input .*'b3.torque'.*b1.torque"):
        linearize(sys_, operating_point(sys_), inputs=["b3.torque"])

    # trim that cannot converge: a constant torque on a free body has no steady speed
    lone = System([Inertia("b", 1.0), TorqueActuator("m")], [("m.flange", "b.flange")], external=["m.torque_ref"])
    with pytest.raises(TrimError) as e:
        trim(lone, fixed={"m.torque_ref": 2.0}, free=["b.speed"])
    assert e.value.worst_equation == "d/dt b.speed"
    assert e.value.residual_norm > 1e-6 and "residual norm" in str(e.value) and "d/dt b.speed" in str(e.value)
    # ... and a Newton run cut short: the residual it ends with is reported
    dragged = System([Inertia("b", 1.0), QuadraticDrag("drag", 1.0)], [("drag.flange", "b.flange")])
    with pytest.raises(TrimError) as e:
        trim(dragged, fixed={"drag.c_d": 1e-3}, free=["b.speed"], guess={"b.speed": 1.0}, max_iter=2)
    assert e.value.worst_equation == "d/dt b.speed" and e.value.residual_norm > 1e-9
    with pytest.raises(InputError, match="must match"):
        trim(lone, free=["b.speed", "b.angle"], balance=["b.speed"])


class Unconstrained(Block):
    """An algebraic variable its residual involves only through a gain ``g``: with g = 0, dg/dz is singular
    (numerically: the structure, which the system checks when it is built, is regular)."""

    def algebraics(self):
        return [Variable("lam", "N", 0.0, 1.0)]

    def parameters(self):
        return [Parameter("g", 0.0, "rad/(s N)")]

    def inputs(self):
        return [Port("speed", "rad/s")]

    def equations(self, s):
        return Equations(alg={"lost": s.u["speed"] - 1.0 + s.p["g"] * s.z["lam"]})


class NoVariable(Unconstrained):
    def equations(self, s):
        return Equations(alg={"lost": s.u["speed"] - 1.0})


def test_an_algebraic_variable_no_equation_involves_is_named_when_the_system_is_built():
    with pytest.raises(InputError) as e:
        System([Inertia("b", 1.0), NoVariable("bad")], [("b.speed", "bad.speed")])
    assert e.value.field == "system" and "bad.lost" in str(e.value) and "bad.lam" in str(e.value)


def test_singular_algebraic_jacobian_is_named():
    body = Inertia("b", 1.0)
    sys_ = System([body, Unconstrained("bad")], [("b.speed", "bad.speed")])
    op = OperatingPoint(
        0.0, [0.0, 1.0], [0.0], sys_.p_default, sys_.u_default, sys_.x_names, sys_.z_names, sys_.p_names, sys_.u_names
    )
    with pytest.raises(InputError) as e:
        linearize(sys_, op)
    assert e.value.field == "bad.lam" and "bad.lost" in str(e.value) and "singular" in str(e.value)


def shaft_line():
    blocks = [Inertia("a", 1.0), SpringDamper("k", 1e3, 0.5), Inertia("b", 2.0), TorqueActuator("t")]
    conns = [("a.flange", "k.a"), ("k.b", "b.flange"), ("t.flange", "a.flange")]
    return System(blocks, conns, external=["t.torque_ref"])


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"stiffness": "mesh-average", "n_average": 0}, "n_average"),
        ({"outputs": ["a.nope"]}, "a.nope"),
        ({"inputs": ["t.torque_ref", "t.torque_ref"]}, "inputs"),
        ({"stiffness": "avg"}, "stiffness"),
        ({"stiffness": "mesh-average"}, "stiffness"),  # no angle-dependent element: the option does not apply
    ],
)
def test_bad_linearisation_options_name_the_field(kwargs, field):
    sys_ = shaft_line()
    with pytest.raises(InputError) as e:
        linearize(sys_, operating_point(sys_), **kwargs)
    assert e.value.field == field


def test_an_operating_point_of_another_system_is_refused():
    with pytest.raises(InputError, match="does not belong"):
        linearize(shaft_line(), operating_point(System([Inertia("a", 1.0)])))


def test_frozen_and_full_agree_without_angle_dependent_elements():
    """Without a gear mesh nothing depends on a mesh phase, so holding it ('frozen') changes nothing; and the
    two-inertia shaft's mode is sqrt(c (1/J_a + 1/J_b)) (damping 0.5 N m s/rad shifts it by < 1e-4)."""
    sys_ = shaft_line()
    op = operating_point(sys_)
    frozen, full = (linearize(sys_, op, stiffness=k) for k in ("frozen", "full"))
    np.testing.assert_allclose(frozen.A, full.A, rtol=0, atol=1e-12)
    f = max(m.frequency_Hz for m in frozen.modes())
    assert f == pytest.approx(math.sqrt(1e3 * (1 / 1.0 + 1 / 2.0)) / (2 * math.pi), rel=1e-4)
