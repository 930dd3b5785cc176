"""System assembly: names, wiring, flange nodes, composites, parameters, and every kind of bad input."""

import time

import casadi as ca
import numpy as np
import pytest

from workbench import Block, Composite, Equations, Flange, InputError, Parameter, Port, System, Variable, simulate
from workbench.components.mechanics import (
    Damper,
    Fixed,
    Inertia,
    MotionTarget,
    SpringDamper,
    TorqueActuator,
    TorqueRamp,
)
from workbench.control.basic import Gain, Input


def body_with_source(J=2.0, T=4.0, rise=0.5):
    return System([Inertia("body", J), TorqueRamp("src", T, rise)], [("src.flange", "body.flange")])


def test_names_units_and_defaults():
    sys_ = body_with_source()
    assert sys_.x_names == ["body.angle", "body.speed"]
    assert sys_.p_names == ["body.J", "src.torque", "src.rise_time"]
    assert sys_.u_names == []
    assert sys_.unit("body.speed") == "rad/s" and sys_.unit("src.torque") == "N m"
    np.testing.assert_allclose(sys_.parameters({"body.J": 3.0}), [3.0, 4.0, 0.5])
    assert sys_.parameter("body.J").unit == "kg m^2"
    assert [b.name for b in sys_.bodies] == ["body"]


def test_torques_at_a_node_sum_and_signals_sum_into_a_summing_input():
    sys_ = System(
        [Inertia("body", 1.0), TorqueRamp("a", 1.0, 1e-6), TorqueRamp("b", 2.0, 1e-6)],
        [("a.flange", "body.flange"), ("b.flange", "body.flange")],
    )
    res = simulate(sys_, 1.0, 100.0)
    assert res.at("body.accel", 0.5) == pytest.approx(3.0, rel=1e-9)  # (1 + 2) / 1 after the 1 µs ramps

    class Sum(Block):
        def inputs(self):
            return [Port("u", "N m", many=True)]

        def outputs(self):
            return [Port("y", "N m")]

        def equations(self, s):
            return Equations(out={"y": s.u["u"] + 0 * s.t})

    s2 = System(
        [Inertia("body", 1.0), TorqueRamp("a", 1.0, 1e-6), TorqueRamp("b", 2.0, 1e-6), Sum("sum")],
        [("a.flange", "body.flange"), ("b.flange", "body.flange"), ("a.torque", "sum.u"), ("b.torque", "sum.u")],
    )
    assert simulate(s2, 1.0, 100.0).at("sum.y", 0.5) == pytest.approx(3.0)


def test_chained_outputs_are_substituted():
    sys_ = System(
        [
            Input("cmd", "N m"),
            Gain("g1", 2.0, "N m", "N m"),
            Gain("g2", 3.0, "N m", "N m"),
            TorqueActuator("m"),
            Inertia("body", 1.0),
        ],
        [("cmd.y", "g1.u"), ("g1.y", "g2.u"), ("g2.y", "m.torque_ref"), ("m.flange", "body.flange")],
    )
    res = simulate(sys_, 0.1, 100.0, inputs={"cmd.value": 0.5})
    assert res["g2.y"][-1] == pytest.approx(3.0)
    assert res["body.accel"][-1] == pytest.approx(3.0)


def test_spring_between_two_inertias_makes_two_nodes_and_the_torque_balance():
    J1, J2, c = 0.1, 0.3, 2e3
    sys_ = System(
        [Inertia("a", J1), SpringDamper("shaft", c=c), Inertia("b", J2)],
        [("a.flange", "shaft.a"), ("shaft.b", "b.flange")],
    )
    x = sys_.start_state({"shaft.twist": 1e-3}) / sys_.x_scale
    f = ca.Function("f", [sys_.t, sys_.x, sys_.p], [sys_.ode])(0, x, sys_.p_default)
    d = np.asarray(f).ravel() * sys_.x_scale  # physical derivatives
    i = {n: k for k, n in enumerate(sys_.x_names)}
    assert d[i["a.speed"]] == pytest.approx(c * 1e-3 / J1)  # the spring pulls a forward ...
    assert d[i["b.speed"]] == pytest.approx(-c * 1e-3 / J2)  # ... and b back: action and reaction


def test_two_inertias_on_one_flange_are_one_body():
    sys_ = System(
        [Inertia("rotor", 0.2), Inertia("flywheel", 0.3), TorqueRamp("m", 1.0, 1e-6)],
        [("rotor.flange", "flywheel.flange"), ("m.flange", "rotor.flange")],
    )
    assert sys_.x_names == ["rotor.angle", "rotor.speed"]
    res = simulate(sys_, 1.0, 100.0)
    assert res.at("rotor.accel", 0.5) == pytest.approx(1.0 / 0.5) == res.at("flywheel.accel", 0.5)
    np.testing.assert_allclose(res["flywheel.speed"], res["rotor.speed"])


def test_motion_source_reaction_is_the_torque_balance():
    sys_ = System(
        [MotionTarget("drive", J=0.5, speed=10.0), TorqueRamp("load", -3.0, 1e-6)], [("load.flange", "drive.flange")]
    )
    res = simulate(sys_, 0.2, 100.0)
    assert res["drive.speed"][-1] == 10.0
    assert res.at("drive.torque", 0.1) == pytest.approx(3.0)  # holds the load: J * 0 - (-3)
    assert res.at("drive.power_in", 0.1) == pytest.approx(30.0)


def test_algebraic_loop_is_named_at_once():
    t0 = time.perf_counter()
    with pytest.raises(InputError, match=r"algebraic loop through \['g1.u', 'g2.u', 'g1.u'\]") as e:
        System([Gain("g1", 1.0), Gain("g2", 1.0)], [("g1.y", "g2.u"), ("g2.y", "g1.u")])
    assert e.value.field == "connections"
    assert time.perf_counter() - t0 < 5.0  # named, not searched for

    class Accelerometer(Block):  # feeds its measured acceleration back as torque: a loop through the node
        def flanges(self):
            return [Flange("f")]

        def equations(self, s):
            return Equations(torque={"f": s.flange("f").accel})

    with pytest.raises(InputError, match="algebraic loop through.*acc.f.accel"):
        System([Inertia("b", 1.0), Accelerometer("acc")], [("acc.f", "b.flange")])


def test_unknown_signal_names_list_valid_ones():
    with pytest.raises(InputError, match="unknown signal 'body.sped'.*body.speed"):
        System([Inertia("body", 1.0), Gain("g", 1.0, unit_in="rad/s")], [("body.sped", "g.u")])
    with pytest.raises(InputError, match="unknown input 'g.v'.*g.u"):
        System([Inertia("body", 1.0), Gain("g", 1.0, unit_in="rad/s")], [("body.speed", "g.v")])


def test_unconnected_input_is_an_error_unless_declared_external():
    with pytest.raises(InputError, match="1 input.s. not connected: m.torque_ref") as e:
        System([Inertia("body", 1.0), TorqueActuator("m")], [("m.flange", "body.flange")])
    assert e.value.field == "m.torque_ref"
    sys_ = System([Inertia("body", 1.0), TorqueActuator("m")], [("m.flange", "body.flange")], external=["m.torque_ref"])
    assert sys_.u_names == ["m.torque_ref"]
    with pytest.raises(InputError, match="unknown input 'm.torque'"):
        System([Inertia("body", 1.0), TorqueActuator("m")], [("m.flange", "body.flange")], external=["m.torque"])


def test_unit_mismatch_on_a_connection_names_both_ends():
    with pytest.raises(InputError, match="unit mismatch: 'body.speed' is in rad/s, 'g.u' expects Hz") as e:
        System([Inertia("body", 1.0), Gain("g", 1.0, unit_in="Hz")], [("body.speed", "g.u")])
    assert e.value.field == "body.speed -> g.u"
    System(
        [Inertia("body", 1.0), Gain("g", 1.0, unit_in="rad/s", unit_out="1/s")], [("body.speed", "g.u")]
    )  # same unit
    with pytest.raises(InputError, match="not a flange"):
        System([Inertia("a", 1.0), Gain("g", 1.0, unit_in="rad/s")], [("a.flange", "g.u")])


def test_a_connection_listed_twice_is_an_error():
    conns = [("a.flange", "src.flange"), ("a.flange", "src.flange")]
    with pytest.raises(InputError, match="connection listed twice"):
        System([Inertia("a", 1.0), TorqueRamp("src", 1.0, 1.0)], conns)
    with pytest.raises(InputError, match="connection listed twice"):
        System(
            [Inertia("a", 1.0), TorqueRamp("src", 1.0, 1.0)], [("a.flange", "src.flange"), ("src.flange", "a.flange")]
        )


def test_nodes_without_inertia_and_two_motion_sources_are_errors():
    with pytest.raises(InputError, match="no inertia and no motion source") as e:
        System(
            [SpringDamper("s", c=1.0), TorqueRamp("m", 1.0, 1.0), Inertia("b", 1.0)],
            [("m.flange", "s.a"), ("s.b", "b.flange")],
        )
    assert "m.flange" in e.value.field and "s.a" in e.value.field
    with pytest.raises(InputError, match="two motion sources"):
        System([Fixed("g1"), Fixed("g2")], [("g1.flange", "g2.flange")])


def test_a_constant_output_is_fine():
    class Constant(Block):
        def outputs(self):
            return [Port("y", "N m")]

        def equations(self, s):
            return Equations(out={"y": 2.0})

    sys_ = System(
        [Constant("c"), TorqueActuator("m"), Inertia("b", 1.0)], [("c.y", "m.torque_ref"), ("m.flange", "b.flange")]
    )
    assert simulate(sys_, 0.1, 10.0)["b.accel"][-1] == pytest.approx(2.0)


def test_two_composites_of_one_kind_share_a_system():
    class TwoPieceShaft(Composite):
        def __init__(self, name, c):
            super().__init__(name)
            self.parts = [
                SpringDamper(f"{name}.half1", c=2 * c),
                Inertia(f"{name}.mid", 1e-3),
                SpringDamper(f"{name}.half2", c=2 * c),
            ]

        def members(self):
            return self.parts

        def flanges(self):
            return [Flange("a"), Flange("b")]

        def outputs(self):
            return [Port("torque", "N m")]

        def connections(self):
            n = self.name
            return [
                (f"{n}.a", f"{n}.half1.a"),
                (f"{n}.half1.b", f"{n}.mid.flange"),
                (f"{n}.mid.flange", f"{n}.half2.a"),
                (f"{n}.half2.b", f"{n}.b"),
                (f"{n}.half1.torque", f"{n}.torque"),
            ]

    sys_ = System(
        [
            Inertia("hub", 1.0),
            TwoPieceShaft("left", 1e3),
            TwoPieceShaft("right", 2e3),
            Inertia("wl", 0.1),
            Inertia("wr", 0.1),
        ],
        [("hub.flange", "left.a"), ("hub.flange", "right.a"), ("left.b", "wl.flange"), ("right.b", "wr.flange")],
    )
    assert {"left.half1.twist", "right.half1.twist", "left.mid.speed", "right.mid.speed"} <= set(sys_.x_names)
    assert "left.torque" in sys_.y_names and "right.torque" in sys_.y_names
    with pytest.raises(InputError, match="must be named 'x.<local>'"):

        class Bad(TwoPieceShaft):
            def members(self):
                return [Inertia("elsewhere", 1.0)]

        System([Bad("x", 1.0)])


def test_unknown_and_out_of_range_parameters():
    sys_ = System([Inertia("body", 1.0)])
    with pytest.raises(InputError, match="unknown parameter 'body.j'.*body.J") as e:
        sys_.parameters({"body.j": 1.0})
    assert e.value.field == "body.j"
    with pytest.raises(InputError, match="outside the allowed range") as e:
        sys_.parameters({"body.J": -1.0})
    assert e.value.field == "body.J"
    with pytest.raises(InputError, match="unknown parameter"):
        Inertia("body", 1.0).value("K")


def test_derived_parameters_follow_their_sources_and_refuse_an_override():
    class Loop(Block):
        def parameters(self):
            return [Parameter("kp", 1.0, "N m s/rad")]

        def outputs(self):
            return [Port("kp_out", "N m s/rad")]

        def equations(self, s):
            return Equations(out={"kp_out": s.p["kp"] + 0 * s.t})

    sys_ = System([Inertia("body", 2.0), Loop("ctrl")], derived={"ctrl.kp": lambda P: 3.0 * P["body.J"]})
    assert "ctrl.kp" not in sys_.p_names and sys_.derived == {"ctrl.kp": ("body.J",)}
    r = simulate(sys_, 0.1, 10.0, params={"body.J": 5.0})
    assert r["ctrl.kp_out"][-1] == pytest.approx(15.0)
    assert r.meta["derived_parameters"]["ctrl.kp"] == {"value": 15.0, "derived_from": ["body.J"]}
    with pytest.raises(InputError, match="is derived from body.J at run time") as e:
        sys_.parameters({"ctrl.kp": 1.0})
    assert e.value.field == "ctrl.kp"


def test_a_build_time_constant_refuses_a_run_time_override():
    class Tabled(Block):
        def parameters(self):
            return [Parameter("n_points", 64, "1", build_time=True)]

        def equations(self, s):
            return Equations()

    sys_ = System([Tabled("t")])
    with pytest.raises(InputError, match="build-time constant") as e:
        sys_.parameters({"t.n_points": 32})
    assert e.value.field == "t.n_points"


def test_start_value_from_a_parameter_follows_it():
    class Cap(Block):
        def states(self):
            return [Variable("u", "V", "U0", 10.0)]

        def parameters(self):
            return [Parameter("U0", 48.0, "V")]

        def equations(self, s):
            return Equations(ode={"u": 0 * s.x["u"]})

    r = simulate(System([Cap("c")]), 0.1, 10.0, params={"c.U0": 400.0})
    assert r["c.u"][0] == 400.0


def test_negative_inertia_is_an_error():
    with pytest.raises(InputError, match="moment of inertia must be > 0") as e:
        Inertia("sun", -0.1)
    assert e.value.field == "sun.J"


def test_duplicate_block_names_and_bad_block_name():
    with pytest.raises(InputError, match="unique"):
        System([Inertia("a", 1.0), Inertia("a", 1.0)])
    with pytest.raises(InputError, match="empty dotted parts"):
        Inertia("a..b", 1.0)
    assert System([Inertia("gear.sp1", 1.0)]).x_names == ["gear.sp1.angle", "gear.sp1.speed"]


def test_one_source_input_rejects_two():
    with pytest.raises(InputError, match="takes one source"):
        System(
            [Gain("g", 1.0, unit_in="rad/s"), Inertia("a", 1.0), Inertia("b", 1.0)],
            [("a.speed", "g.u"), ("b.speed", "g.u")],
        )


def test_alg_count_must_match():
    class Bad(Block):
        def algebraics(self):
            return [Variable("z", "1")]

        def equations(self, s):
            return Equations()

    with pytest.raises(InputError, match="algebraic"):
        System([Bad("bad")])


def test_ode_form_eliminates_linear_algebraics():
    class Lin(Block):
        def states(self):
            return [Variable("x", "1", 1.0)]

        def algebraics(self):
            return [Variable("z", "1")]

        def equations(self, s):
            return Equations(ode={"x": -s.z["z"]}, alg={"r": s.z["z"] - 2 * s.x["x"]})

    sys_ = System([Lin("lin")])
    f = ca.Function("f", [sys_.x], [sys_.ode_dae["ode"]])
    assert float(f(1.5)) == pytest.approx(-3.0)


def test_a_brake_to_ground_is_a_viscous_load():
    sys_ = System(
        [Inertia("w", 0.5, angle_scale=1.0, speed_scale=1.0), Damper("brake", 2.0), Fixed("ground")],
        [("brake.a", "w.flange"), ("brake.b", "ground.flange")],
    )
    r = simulate(sys_, 1.0, 100.0, x0={"w.speed": 10.0}, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(r["w.speed"], 10.0 * np.exp(-2.0 / 0.5 * r.t), rtol=1e-7)
    # the brake drags the ground along with -tau = d w_a; the ground holds it with its reaction torque tau
    np.testing.assert_allclose(r["ground.torque"], -2.0 * r["w.speed"], rtol=1e-12)
    np.testing.assert_allclose(r["ground.torque"], r["brake.torque"], rtol=1e-12)


# ----------------------------------------------------------------- review fixes: more bad input


def test_units_with_a_stray_dimensionless_token_are_refused():
    from workbench.units import dimension

    assert dimension("1") == dimension("-") == (0,) * 6
    assert dimension("1/s") == dimension("s^-1") and dimension("(1)/(rad/s)") == dimension("s/rad")
    for bad in ("s-1", "N m-1", "11", "1 s", "m 1"):
        with pytest.raises(InputError, match="dimensionless only alone"):
            dimension(bad)


def test_a_derived_parameter_outside_its_range_is_an_error_naming_its_sources():
    sys_ = System(
        [Inertia("m1", 0.1), Inertia("m2", 0.2), SpringDamper("s", 1e3)],
        [("m1.flange", "s.a"), ("s.b", "m2.flange")],
        derived={"m1.J": lambda P: P["m2.J"] - 1.0},
    )
    with pytest.raises(InputError) as e:
        simulate(sys_, 0.1, 100.0)
    assert e.value.field == "m1.J" and "derived from m2.J" in str(e.value) and "-0.8" in str(e.value)
    assert simulate(sys_, 0.1, 100.0, params={"m2.J": 1.5}).meta["derived_parameters"]["m1.J"]["value"] == 0.5


class Capacitor(Block):
    """dv/dt = -v / tau, starting at the parameter U0 (V)."""

    def states(self):
        return [Variable("v", "V", start="U0")]

    def parameters(self):
        return [Parameter("U0", 5.0, "V"), Parameter("tau", 1.0, "s", 1e-6)]

    def equations(self, s):
        return Equations(ode={"v": -s.x["v"] / s.p["tau"]})


def test_a_start_value_from_a_derived_parameter_follows_the_derivation():
    sys_ = System([Capacitor("c")], derived={"c.U0": lambda P: 2.0 * P["c.tau"]})
    assert sys_.x_start[0] == 2.0
    res = simulate(sys_, 0.01, 100.0, params={"c.tau": 3.0})
    assert res["c.v"][0] == 6.0


def test_an_external_input_that_is_also_connected_is_refused():
    with pytest.raises(InputError) as e:
        System(
            [Inertia("m", 0.1), Gain("g", 1.0, unit_in="rad/s", unit_out="rad/s")],
            [("m.speed", "g.u")],
            external=["g.u"],
        )
    assert e.value.field == "g.u" and "connected to m.speed" in str(e.value)


def test_connections_the_wrong_way_round_say_so():
    with pytest.raises(InputError, match=r"connect signal -> input: \('m.speed', 'g.u'\)"):
        System([Inertia("m", 0.1), Gain("g", 1.0, unit_in="rad/s")], [("g.u", "m.speed")])
    with pytest.raises(InputError, match="'m2.speed' is an output, not an input"):
        System([Inertia("m1", 0.1), Inertia("m2", 0.1)], [("m1.speed", "m2.speed")])


class TwoSpringShaft(Composite):
    """Two springs with a mass between them; exports the first spring's torque (and, if asked, an unwired one)."""

    def __init__(self, name, extra_output=False, wire_torque=True):
        super().__init__(name)
        self.extra, self.wire = extra_output, wire_torque

    def members(self):
        n = self.name
        return [SpringDamper(f"{n}.h1", 2e3), Inertia(f"{n}.mid", 0.01), SpringDamper(f"{n}.h2", 2e3)]

    def flanges(self):
        return [Flange("a"), Flange("b")]

    def outputs(self):
        return [Port("torque", "N m")] + ([Port("unwired", "N m")] if self.extra else [])

    def connections(self):
        n = self.name
        c = [(f"{n}.a", f"{n}.h1.a"), (f"{n}.h1.b", f"{n}.mid.flange"), (f"{n}.mid.flange", f"{n}.h2.a")]
        c.append((f"{n}.h2.b", f"{n}.b"))
        return c + ([(f"{n}.h1.torque", f"{n}.torque")] if self.wire else [])


def test_composite_outputs_need_a_member_source_and_take_no_outside_one():
    conns = [("m1.flange", "sh.a"), ("sh.b", "m2.flange")]
    ends = [Inertia("m1", 0.1), Inertia("m2", 0.2)]
    assert "sh.torque" in System(ends + [TwoSpringShaft("sh")], conns).y_names
    with pytest.raises(InputError) as e:
        System(ends + [TwoSpringShaft("sh", extra_output=True)], conns)
    assert e.value.field == "sh.unwired" and "has no source" in str(e.value)
    drive = [TorqueActuator("ta")]
    outside = conns + [("ta.torque", "sh.torque"), ("ta.flange", "m1.flange")]
    for shaft in (TwoSpringShaft("sh"), TwoSpringShaft("sh", wire_torque=False)):
        with pytest.raises(InputError, match="only its members drive it"):
            System(ends + [shaft] + drive, outside, external=["ta.torque_ref"])


def test_a_connection_can_be_disconnected_in_either_order():
    sys_ = System(
        [Inertia("m1", 0.1), SpringDamper("s", 1e3), Inertia("m2", 0.2), Fixed("g")],
        [("m1.flange", "s.a"), ("s.b", "m2.flange"), ("m2.flange", "g.flange")],
    )
    assert "m2.speed" not in sys_.x_names  # held
    v = sys_.variant(
        disconnect=[("g.flange", "m2.flange")],
        add=[Damper("d", 1.0)],
        connect=[("m2.flange", "d.a"), ("d.b", "g.flange")],
    )
    assert "m2.speed" in v.x_names  # free, braked to ground


def test_a_constraint_with_nothing_left_to_move_is_refused_when_built():
    from workbench.components.planetary import IdealPlanetaryGear

    blocks = [IdealPlanetaryGear("pg", 19, 38, 95, 3), Fixed("s"), Fixed("r"), Fixed("c")]
    with pytest.raises(InputError) as e:
        System(blocks, [("pg.sun", "s.flange"), ("pg.ring", "r.flange"), ("pg.carrier", "c.flange")])
    assert e.value.field == "system" and "structural rank" in str(e.value) and "pg.lambda" in str(e.value)


def test_bad_start_values_name_the_field():
    sys_ = System([Inertia("m", 0.1)])
    with pytest.raises(InputError) as e:
        simulate(sys_, 0.1, 100.0, x0={"m.speed": "fast"})
    assert e.value.field == "m.speed" and "rad/s" in str(e.value)
    for bad in (np.zeros(2), [0.0, 0.0]):
        with pytest.raises(InputError) as e:
            simulate(sys_, 0.1, 100.0, x0=bad)
        assert e.value.field == "x0" and "m.angle" in str(e.value)
    for name, bad in (("m.speed", float("nan")), ("m.angle", float("inf"))):  # not IDA_FIRST_RES_FAIL
        with pytest.raises(InputError) as e:
            simulate(sys_, 0.1, 100.0, x0={name: bad})
        assert e.value.field == name and "must be finite" in str(e.value)


def test_numpy_numbers_are_numbers_and_booleans_are_not():
    sys_ = System([Inertia("m", np.float64(0.1))])
    assert simulate(sys_, np.float64(0.1), np.int64(100)).t[-1] == pytest.approx(0.1)
    with pytest.raises(InputError) as e:
        simulate(sys_, True, 100.0)
    assert e.value.field == "t_end"
    assert Inertia("big", 1e7).name == "big"  # a large rotor (a wind turbine's) is a legal inertia
