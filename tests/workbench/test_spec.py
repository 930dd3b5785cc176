"""Spec files (workbench.spec): the two-inertia example against Python and physics, units, the line locator, every
validation error with its file:line, and the CLI's check/run. Engine-level: imports no problems."""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from workbench import System, simulate
from workbench.cli import main
from workbench.components.inverter import DcLink
from workbench.components.mechanics import Damper, Inertia, MotionTarget, SpringDamper, TorqueActuator, TorqueRamp
from workbench.components.planetary import IdealPlanetaryGear
from workbench.results import Results
from workbench.spec import (
    Locator,
    SpecError,
    component_types,
    item_text,
    load_spec,
    parse_quantity,
    parse_unit,
    register_component,
)
from workbench.units import DEG_TO_RAD, dimension, rpm_to_rad_s

ROOT = Path(__file__).resolve().parents[2]
TWO_INERTIA = ROOT / "examples" / "two-inertia.toml"

J1, C, J2 = 0.01, 500.0, 0.5


def write(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text).lstrip("\n"))
    return path


def errors(path: Path) -> list[str]:
    with pytest.raises(SpecError) as info:
        load_spec(path)
    return info.value.lines


def line_of(path: Path, needle: str, nth: int = 1) -> int:
    """1-based line of the nth line holding ``needle`` (the tests' independent locator)."""
    hits = [i + 1 for i, line in enumerate(path.read_text().splitlines()) if needle in line]
    return hits[nth - 1]


# A small valid spec the error tests break one item at a time.
BASE = """
connections = [
    ["drive.flange", "motor.flange"],
    ["motor.flange", "shaft.a"],
    ["shaft.b", "load.flange"],
]

[components.motor]
type = "Inertia"
J = "10 g m^2"

[components.shaft]
type = "SpringDamper"
c = "0.5 kN m/rad"

[components.load]
type = "Inertia"
J = 0.5

[components.drive]
type = "TorqueActuator"

[scenario.inputs."drive.torque_ref"]
points = [[0.0, 0.0], [0.1, 2.0]]
interpolation = "hold"

[run]
t_end = "0.2 s"
fs = "1 kHz"
"""


# ---------------------------------------------------------------------------------------------- the example
def hand_built():
    system = System(
        [Inertia("motor", J=J1), SpringDamper("shaft", c=C, d=0.0), Inertia("load", J=J2), TorqueActuator("drive")],
        [("drive.flange", "motor.flange"), ("motor.flange", "shaft.a"), ("shaft.b", "load.flange")],
        external=["drive.torque_ref"],
    )
    res = simulate(
        system,
        1.0,
        10e3,
        solver="idas",
        rtol=1e-10,
        atol=1e-10,
        inputs={"drive.torque_ref": lambda t: np.where(t >= 0.1, 2.0, 0.0)},
        channels=["*.speed", "shaft.torque", "drive.torque"],
    )
    return system, res


@pytest.fixture(scope="module")
def two_inertia():
    problem = load_spec(TWO_INERTIA)
    return problem, problem.run()


def test_two_inertia_spec_equals_the_hand_built_system(two_inertia):
    problem, res = two_inertia
    system, ref = hand_built()
    spec_system = problem.system()
    assert spec_system.x_names == system.x_names and spec_system.u_names == system.u_names
    assert np.array_equal(spec_system.parameters(), system.parameters())  # "10 g m^2" is 0.01, "0.5 kN m/rad" 500
    assert res.channels == ref.channels
    for c in ref.channels:
        assert np.array_equal(res[c], ref[c]), c  # identical numbers, not just close
    assert res.units == ref.units


def test_two_inertia_shaft_mode_frequency(two_inertia):
    _, res = two_inertia
    f_exact = math.sqrt(C * (J1 + J2) / (J1 * J2)) / (2 * math.pi)
    t, twist = res.t, res["shaft.twist"]
    after = t > 0.15  # the free response about the static twist after the torque step at 0.1 s
    x = twist[after] - 0.5 * (twist[after].max() + twist[after].min())
    tt = t[after]
    k = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]  # upward zero crossings, interpolated
    crossings = tt[k] - x[k] * (tt[k + 1] - tt[k]) / (x[k + 1] - x[k])
    f = (len(crossings) - 1) / (crossings[-1] - crossings[0])
    assert len(crossings) > 20
    assert f == pytest.approx(f_exact, rel=1e-3)


# ---------------------------------------------------------------------------------------------- quantities
@pytest.mark.parametrize(
    "text, si",
    [
        ("10 g m^2", 0.01),
        ("30 uH", 30e-6),
        ("32.80e-3 kg m^2", 32.80e-3),
        ("0.5 kN m/rad", 500.0),
        ("12.5 us", 12.5e-6),
        ("1 N/mm", 1000.0),
        ("2300 rpm/s", rpm_to_rad_s(2300.0)),
        ("20 deg", 20.0 * DEG_TO_RAD),
        ("-300 A", -300.0),
        ("16 kHz", 16000.0),
        ("10 mOhm", 10e-3),
    ],
)
def test_quantities_convert_exactly(text, si):
    q = parse_quantity(text)
    assert q is not None and q.si() == si  # bit for bit, as the Python literal or units.py conversion


def test_quantities_approximately_and_dimensions():
    assert parse_quantity("100 km/h").si() == pytest.approx(100 / 3.6, rel=1e-15)
    assert parse_quantity("1.5 min").si() == 90.0
    assert parse_unit("rpm").dim == parse_unit("rad/s").dim
    assert parse_unit("Hz").dim != parse_unit("rad/s").dim  # the radian is a dimension
    assert parse_unit("N m").dim == parse_unit("J").dim
    assert parse_quantity("in-phase") is None  # a plain string
    assert parse_quantity("3000 rpm").to(parse_unit("rpm")) == 3000.0
    with pytest.raises(Exception, match="write a product with spaces"):
        parse_unit("Nm")
    with pytest.raises(Exception, match="unknown unit symbol 'furlong'"):
        parse_unit("furlong")


# ---------------------------------------------------------------------------------------------- the locator
LOCATOR_TEXT = """\
title = "x"   # a comment with [brackets] and = signs
connections = [
    ["a.flange", "b.flange"],   # first
    # a comment line inside the array
    ["b.x",
     "c.y"],
]

[components.shaft]
type = "SpringDamper"
c = 5
"d" = { value = 1, inner = { deep = [1,
   2] } }

[components]
motor.J = 1
'load'.type = "Inertia"

[params]
"sun.J" = 3
text = \"\"\"multi
line = 5
[not.a.table]\"\"\"
after = 1

[[cases]]
name = "a"
[[cases]]
name = "b"
"""


def test_locator_finds_headers_keys_dotted_keys_inline_tables_and_array_elements():
    loc = Locator(LOCATOR_TEXT)
    line = {i + 1: s for i, s in enumerate(LOCATOR_TEXT.splitlines())}

    def at(path, needle):
        assert needle in line[loc.line(path)], (path, loc.line(path), line[loc.line(path)])

    at(("title",), "title")
    at(("connections",), "connections = [")
    at(("connections", 0), '["a.flange"')
    at(("connections", 1), '["b.x"')
    at(("connections", 1, 1), '"c.y"')
    at(("components", "shaft"), "[components.shaft]")
    at(("components", "shaft", "c"), "c = 5")
    at(("components", "shaft", "d", "inner", "deep", 1), "2] } }")
    at(("components", "shaft", "d", "value"), '"d" = {')
    at(("components", "motor", "J"), "motor.J = 1")
    at(("components", "load", "type"), "'load'.type")
    at(("params", "sun.J"), '"sun.J" = 3')
    at(("params", "after"), "after = 1")
    at(("cases", 1, "name"), 'name = "b"')
    assert not loc.has(("not", "a", "table"))  # inside a multi-line string
    at(("components", "shaft", "nothing", "here"), "[components.shaft]")  # the nearest recorded ancestor
    assert (
        item_text(("scenario", "inputs", "drive.torque_ref", "points", 2))
        == 'scenario.inputs."drive.torque_ref".points[2]'
    )


# ---------------------------------------------------------------------------------------------- validation errors
def test_the_base_spec_is_valid(tmp_path):
    problem = load_spec(write(tmp_path, BASE))
    assert problem.cases == ("spec",)
    assert problem.check_summary().startswith("ok: ")


@pytest.mark.parametrize(
    "old, new, needle, message",
    [
        (
            'type = "TorqueActuator"',
            'type = "TorqueActuatr"',
            "TorqueActuatr",
            "unknown component type 'TorqueActuatr'; known types are: ",
        ),
        (
            'c = "0.5 kN m/rad"',
            'c = "0.5 kN m/rad"\ncc = 3',
            "cc = 3",
            "unknown argument 'cc' of SpringDamper; valid arguments are: c, d, twist_scale",
        ),
        (
            'c = "0.5 kN m/rad"',
            'c = "5 kg"',
            'c = "5 kg"',
            'expected a torsional stiffness in N m/rad, got "5 kg" (a mass)',
        ),
        ('J = "10 g m^2"', 'J = "10 g m"', 'J = "10 g m"', 'expected a moment of inertia in kg m^2, got "10 g m"'),
        (
            'c = "0.5 kN m/rad"',
            'c = "2e12 N m/rad"',
            'c = "2e12',
            "outside the allowed range [0.0, 1000000000000.0] N m/rad",
        ),
        ("J = 0.5", "J = -0.5", "J = -0.5", "moment of inertia must be > 0"),
        ('c = "0.5 kN m/rad"', 'c = "0.5 kN m/parsec"', "parsec", "unknown unit symbol 'parsec'"),
        ('c = "0.5 kN m/rad"', 'c = "500"', 'c = "500"', "a number in quotes"),
        ('c = "0.5 kN m/rad"', "d = 1.0", "[components.shaft]", "SpringDamper needs the argument(s) c"),
    ],
)
def test_component_errors_name_file_line_and_item(tmp_path, old, new, needle, message):
    path = write(tmp_path, BASE.replace(old, new, 1))
    lines = errors(path)
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"{path}:{line_of(path, needle)}: components."), lines
    assert message in lines[0]


def test_unknown_type_lists_the_known_ones(tmp_path):
    path = write(tmp_path, BASE.replace('type = "TorqueActuator"', 'type = "Nope"'))
    (line,) = errors(path)
    assert f"{path}:{line_of(path, 'Nope')}: components.drive.type: unknown component type 'Nope'" in line
    assert "Inertia, " in line and "SpringDamper" in line and "TorqueActuator" in line


def test_unconnected_input_is_found_by_the_system_and_reported_against_the_spec(tmp_path):
    path = write(tmp_path, BASE.split("[scenario")[0] + '[run]\nt_end = "0.2 s"\nfs = "1 kHz"\n')
    (line,) = errors(path)
    assert line.startswith(f"{path}:{line_of(path, '[components.drive]')}: components.drive: drive.torque_ref: ")
    assert "not connected" in line and "[scenario.inputs]" in line


def test_missing_connection_leaves_a_node_without_inertia(tmp_path):
    path = write(tmp_path, BASE.replace('    ["shaft.b", "load.flange"],\n', ""))
    (line,) = errors(path)
    assert line.startswith(f"{path}:{line_of(path, '[components.shaft]')}: components.shaft: shaft.b: ")
    assert "no inertia and no motion source" in line


def test_bad_connection_is_reported_at_its_element(tmp_path):
    path = write(tmp_path, BASE.replace('["shaft.b", "load.flange"]', '["shaft.b", "load.flang"]'))
    (line,) = errors(path)
    assert line.startswith(f"{path}:{line_of(path, 'load.flang')}: connections[2]: ")
    assert "not a flange" in line


@pytest.mark.parametrize(
    "old, new, needle, item, message",
    [
        (
            "points = [[0.0, 0.0], [0.1, 2.0]]",
            "points = [[0.0, 0.0], [0.1, 2.0],\n          [0.05, 1.0]]",
            "[0.05, 1.0]",
            'scenario.inputs."drive.torque_ref".points[2]',
            "time must not decrease: t = 0.05 s after t = 0.1 s",
        ),
        (
            "points = [[0.0, 0.0], [0.1, 2.0]]",
            "points = [[0.0, 0.0], [0.1, nan]]",
            "nan",
            'scenario.inputs."drive.torque_ref".points[1][1]',
            "expected a finite number, got nan",
        ),
        (
            '[scenario.inputs."drive.torque_ref"]',
            '[scenario.inputs."drive.torque_ref"]\n[scenario.inputs."drive.torque_rf"]\nvalue = 1.0',
            "torque_rf",
            'scenario.inputs."drive.torque_rf"',
            "unknown input 'drive.torque_rf'; valid inputs are: drive.torque_ref",
        ),
        (
            "points = [[0.0, 0.0], [0.1, 2.0]]",
            'points = [[0.0, 0.0], [0.1, "2 kg"]]',
            "2 kg",
            'scenario.inputs."drive.torque_ref".points[1][1]',
            "is a torque in N m; the values given are in kg",
        ),
        (
            'interpolation = "hold"',
            'interpolation = "cubic"',
            "cubic",
            'scenario.inputs."drive.torque_ref".interpolation',
            "expected one of linear, hold",
        ),
    ],
)
def test_scenario_errors(tmp_path, old, new, needle, item, message):
    path = write(tmp_path, BASE.replace(old, new, 1))
    lines = errors(path)
    assert any(f"{path}:{line_of(path, needle)}: {item}: " in ln and message in ln for ln in lines), lines


def test_toml_syntax_error_gives_the_line(tmp_path):
    path = write(tmp_path, BASE.replace("J = 0.5", "J = 0.5 0.6"))
    (line,) = errors(path)
    assert line.startswith(f"{path}:{line_of(path, 'J = 0.5 0.6')}: TOML syntax error: ")


def test_params_run_and_reference_errors(tmp_path):
    text = BASE + textwrap.dedent(
        """
        [params]
        "load.J" = "3 N m"
        "load.K" = 1.0
        """
    )
    text = text.replace(
        'fs = "1 kHz"', 'fs = "1 kHz"\nchannels = ["*.speed", "gear.*"]\nsolver_settings = { substeps = 4 }'
    )
    path = write(tmp_path, text)
    lines = errors(path)
    expect = [
        (line_of(path, '"load.J"'), 'params."load.J": expected a moment of inertia in kg m^2, got "3 N m" (a torque)'),
        (line_of(path, '"load.K"'), "params.\"load.K\": unknown parameter 'load.K'; valid parameters are: "),
        (line_of(path, "channels ="), "run.channels[1]: 'gear.*' matches no output of the system"),
        (line_of(path, "substeps"), "run.solver_settings.substeps: option 'substeps' does not apply to solver 'idas'"),
    ]
    for line, text_ in expect:
        assert any(ln.startswith(f"{path}:{line}: ") and text_ in ln for ln in lines), (text_, lines)
    assert [int(ln.split(":")[1]) for ln in lines] == sorted(int(ln.split(":")[1]) for ln in lines)  # sorted by line


def test_start_values_set_x0_and_their_errors(tmp_path):
    good = write(tmp_path, BASE + '\n[start]\n"load.speed" = "60 rpm"\n', "good.toml")
    problem = load_spec(good)
    res = problem.run(problem.cases[0], t_end=0.01)
    assert res["load.speed"][0] == pytest.approx(2 * math.pi)  # 60 rpm as the start value, in rad/s
    text = BASE + '\n[start]\n"load.sped" = 1.0\n"motor.speed" = "3 N m"\n'
    path = write(tmp_path, text)
    lines = errors(path)
    expect = [
        (
            line_of(path, '"load.sped"'),
            "start.\"load.sped\": 'load.sped' is not a state of the system; its states are: ",
        ),
        (line_of(path, '"motor.speed"'), 'start."motor.speed": expected a speed in rad/s, got "3 N m"'),
    ]
    for line, text_ in expect:
        assert any(ln.startswith(f"{path}:{line}: ") and text_ in ln for ln in lines), (text_, lines)


def test_data_objects_factories_and_their_errors(tmp_path):
    text = textwrap.dedent(
        """
        [components.gear]
        type = "IdealPlanetaryGear"
        z_sun = 19
        z_planet = 38
        z_ring = 95
        m_n = "1 mm"
        beta = "20 deg"

        [components.x]
        type = "GearMesh"
        pair = "@pear"
        table = { factory = "iso6336_mesh_stiffness", pair = "@pair", loads_N = [0.0, 100.0], n_angel = 8 }

        [data.pair]
        factory = "gear_pair"
        z1 = 19
        z2 = 38
        m_n = "1 mm"
        alpha_n = "20 deg"
        beta = "20 kg"
        b = "15 mm"

        [data.other]
        factory = "no_such_factory"

        [run]
        t_end = 1
        fs = 10
        """
    )
    path = write(tmp_path, text)
    lines = errors(path)
    expect = [
        (line_of(path, '"@pear"'), "components.x.pair: unknown data object '@pear'; [data] defines: @pair, @other"),
        (
            line_of(path, "n_angel"),
            "components.x.table.n_angel: unknown argument 'n_angel' of factory 'iso6336_mesh_stiffness'",
        ),
        (line_of(path, '"20 kg"'), 'data.pair.beta: expected an angle in rad, got "20 kg" (a mass)'),
        (line_of(path, "no_such_factory"), "data.other.factory: unknown factory 'no_such_factory'; factories are: "),
    ]
    for line, text_ in expect:
        assert any(ln.startswith(f"{path}:{line}: ") and text_ in ln for ln in lines), (text_, lines)


def test_a_shared_data_object_is_built_once_and_used_by_all(tmp_path):
    path = write(
        tmp_path,
        """
        connections = [["a.flange", "mesh.wheel"], ["b.flange", "mesh.planet"], ["c.flange", "mesh.carrier"]]

        [components.mesh]
        type = "GearMesh"
        pair = "@pair"
        table = { factory = "iso6336_mesh_stiffness", pair = "@pair", loads_N = [0.0, 100.0, 500.0], n_angle = 16 }
        backlash = "20 um"
        [components.a]
        type = "Inertia"
        J = 1e-3
        [components.b]
        type = "Inertia"
        J = 1e-5
        [components.c]
        type = "Fixed"

        [data.pair]
        factory = "gear_pair"
        z1 = 19
        z2 = 38
        m_n = "1 mm"
        alpha_n = "20 deg"
        beta = "20 deg"
        b = "15 mm"

        [run]
        t_end = 0.01
        fs = 1000
        """,
    )
    system = load_spec(path).system()
    mesh = system.blocks["mesh"]
    assert mesh.pair.beta == 20.0 * DEG_TO_RAD and mesh.pair.b == 15e-3
    assert system.parameters()[system.p_names.index("mesh.backlash")] == 20e-6


def test_derived_parameters_follow_their_sources(tmp_path):
    text = BASE + textwrap.dedent(
        """
        [define]
        k = "sqrt(shaft.c * load.J)"

        [derived]
        "shaft.d" = "0.02 * k"

        [params]
        "load.J" = "0.25 kg m^2"
        """
    )
    problem = load_spec(write(tmp_path, text))
    system = problem.system()
    assert system.derived["shaft.d"] == ("load.J", "shaft.c")
    p = system.parameters(problem.spec.cases["spec"].params)
    assert system.derived_values(p)["shaft.d"] == pytest.approx(0.02 * math.sqrt(500.0 * 0.25), rel=1e-15)
    bad = write(tmp_path, text.replace('"load.J" = "0.25 kg m^2"', '"shaft.d" = 1.0'), "bad.toml")
    (line,) = errors(bad)
    at = line_of(bad, '"shaft.d" = 1.0')
    assert line.startswith(f'{bad}:{at}: params."shaft.d": is derived from load.J, shaft.c')
    loop = write(tmp_path, text.replace('k = "sqrt(shaft.c * load.J)"', 'k = "sqrt(shaft.c * nosuch.J)"'), "loop.toml")
    (line,) = errors(loop)
    at = line_of(loop, '"shaft.d" = "0.02 * k"')
    assert line.startswith(f'{loop}:{at}: derived."shaft.d": ')
    assert "unknown parameter 'nosuch.J'" in line


def test_scenario_csv_matches_points_and_reports_its_own_lines(tmp_path):
    (tmp_path / "profile.csv").write_text("# torque step\nt [ms], drive.torque_ref [N m]\n0, 0\n100, 2\n")
    csv_spec = write(
        tmp_path,
        BASE.replace(
            '[scenario.inputs."drive.torque_ref"]', '[scenario]\ncsv = "profile.csv"\ninterpolation = "hold"\n[x]'
        ),
    )
    csv_spec.write_text(csv_spec.read_text().split("[x]")[0] + '[run]\nt_end = "0.2 s"\nfs = "1 kHz"\n')
    a = load_spec(csv_spec).run()
    b = load_spec(write(tmp_path, BASE, "points.toml")).run()
    assert np.array_equal(a["drive.torque"], b["drive.torque"]) and np.array_equal(a["load.speed"], b["load.speed"])
    (tmp_path / "profile.csv").write_text("t [s], drive.torque_ref [N m]\n0, 0\n0.1, abc\n0.05, 1\n")
    lines = errors(csv_spec)
    csv_path = tmp_path / "profile.csv"
    assert lines == [
        f"{csv_path}:3: column 'drive.torque_ref': not a number: 'abc'",
        f"{csv_path}:4: time must not decrease: t = 0.05 s after t = 0.1 s",
    ]


def test_cases_replace_components_and_run_separately(tmp_path):
    text = BASE + textwrap.dedent(
        """
        [cases.light]

        [cases.heavy.components.load]
        type = "Inertia"
        J = "2 kg m^2"
        """
    )
    problem = load_spec(write(tmp_path, text))
    assert problem.cases == ("light", "heavy")
    speeds = {c: problem.run(c)["load.speed"][-1] for c in problem.cases}
    assert speeds["light"] > 3 * speeds["heavy"]  # same torque, four times the inertia
    bad = write(tmp_path, text.replace('J = "2 kg m^2"', 'J = "2 kg"'), "bad.toml")
    (line,) = errors(bad)
    at = line_of(bad, 'J = "2 kg"')
    assert line.startswith(f"{bad}:{at}: cases.heavy.components.load.J: expected a moment of inertia")


def test_a_registered_type_is_usable_in_a_spec(tmp_path):
    class Flywheel(Inertia):
        """An Inertia under another type name, registered as a new component type would be."""

    register_component("TestFlywheel", Flywheel, units={"J": "kg m^2"})
    try:
        problem = load_spec(
            write(tmp_path, BASE.replace('type = "Inertia"\nJ = 0.5', 'type = "TestFlywheel"\nJ = 0.5'))
        )
        assert isinstance(problem.system().blocks["load"], Flywheel)
    finally:
        component_types().pop("TestFlywheel")


def test_solver_choice_and_settings(tmp_path):
    problem = load_spec(
        write(tmp_path, BASE.replace('fs = "1 kHz"', 'fs = "1 kHz"\nsolver_settings = { rtol = 1e-9 }'))
    )
    assert problem.solver().rtol == 1e-9
    assert problem.solver("cvodes").rtol == 1e-6  # the spec's settings are the spec solver's
    assert problem.solver(rtol=1e-7).rtol == 1e-7
    with pytest.raises(Exception, match="'rtol' does not apply to solver 'rk4'"):
        problem.solver("rk4", rtol=1e-7)


# ---------------------------------------------------------------------------------------------- the CLI
def test_cli_check_ok_and_errors(tmp_path, capsys):
    assert main(["check", str(TWO_INERTIA)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"ok: {TWO_INERTIA}: 4 components, 3 connections, 5 states, 1 inputs")
    bad = write(tmp_path, BASE.replace('c = "0.5 kN m/rad"', 'c = "5 kg"').replace("J = 0.5", "J = 0.5\nX = 1"))
    assert main(["check", str(bad)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [
        f'{bad}:{line_of(bad, "c = ")}: components.shaft.c: expected a torsional stiffness in N m/rad, got "5 kg" (a mass)',
        f"{bad}:{line_of(bad, 'X = 1')}: components.load.X: unknown argument 'X' of Inertia; valid arguments are: "
        "J, angle_scale, speed_scale, tags",
    ]
    assert main(["check", str(tmp_path / "missing.toml")]) == 2
    assert capsys.readouterr().err.strip() == f"{tmp_path / 'missing.toml'}: no such file"


def test_cli_run_failing_spec_writes_nothing(tmp_path, capsys):
    bad = write(tmp_path, BASE.replace('type = "Inertia"\nJ = 0.5', 'type = "Inertia"\nJ = "0.5 kg"'))
    out = tmp_path / "out"
    assert main(["run", str(bad), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    at = line_of(bad, 'J = "0.5 kg"')
    assert "Traceback" not in err and err.startswith(f"{bad}:{at}: components.load.J: ")
    assert not out.exists()


def test_cli_run_writes_results_summary_and_report(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["run", str(TWO_INERTIA), "--out", str(out), "--quiet", "--t-end", "0.5", "--fs", "2000"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    s = summary["two-inertia"]
    assert s["t_end_s"] == 0.5 and s["samples"] == 1001
    assert set(s["speed_rad_s_at_end"]) == {"motor.speed", "load.speed"}
    assert s["torque_Nm_peak_abs"]["drive.torque"] == 2.0
    # the rigid-body motion: 2 N m on J1 + J2 for 0.4 s
    mean_speed = (J1 * s["speed_rad_s_at_end"]["motor.speed"] + J2 * s["speed_rad_s_at_end"]["load.speed"]) / (J1 + J2)
    assert mean_speed == pytest.approx(2.0 * 0.4 / (J1 + J2), rel=1e-6)
    res = Results.load(out / "results.h5", group="two-inertia")
    assert res["load.speed"][-1] == s["speed_rad_s_at_end"]["load.speed"]
    readme = (out / "README.md").read_text()
    assert "signals_two-inertia.png" in readme and (out / "signals_two-inertia.png").exists()
    assert str(out / "summary.json") in capsys.readouterr().out
    assert main(["run", str(TWO_INERTIA), "--out", str(out), "--quiet", "--case", "other"]) == 2
    assert "'other' is not a case of two-inertia; valid cases are: two-inertia" in capsys.readouterr().err
    assert main(["run", str(TWO_INERTIA), "--out", str(out), "--quiet", "--step", "1e-4", "--solver", "rk4"]) == 0
    assert main(["run", str(TWO_INERTIA), "--out", str(out), "--quiet", "--rtol", "1e-6", "--solver", "rk4"]) == 2
    assert "--rtol: does not apply to solver 'rk4'" in capsys.readouterr().err


def test_registry_units_agree_with_the_blocks_own_parameter_units():
    blocks = [
        Inertia("a", 1.0),
        MotionTarget("b", 1.0, 2.0),
        TorqueRamp("c", 1.0, 0.1),
        SpringDamper("d", 1.0, 0.1),
        Damper("e", 0.1),
        IdealPlanetaryGear("f", 19, 38, 95, 3, J_planet=1e-5, m_planet=0.1),
        DcLink("g", 48.0, 0.1, 1e-3),
    ]
    checked = 0
    for b in blocks:
        units = component_types()[type(b).__name__].units
        for prm in b.parameters():
            if prm.name in units:
                assert dimension(units[prm.name]) == dimension(prm.unit), (type(b).__name__, prm.name)
                checked += 1
    assert checked >= 12
