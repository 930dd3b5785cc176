"""Scenario CSV files (workbench/scenario.py): interpolation against hand-computed values, units, the chunk-pointwise
property, and every refused file with the line and column its message names."""

import re
from pathlib import Path

import numpy as np
import pytest

from workbench import System, simulate
from workbench.components.mechanics import Inertia, TorqueActuator
from workbench.errors import InputError
from workbench.scenario import read_scenario
from workbench.units import rpm_to_rad_s

ACCEPTS = {"im.speed_ref": "rad/s", "pmsm.torque_ref": "N m"}


def write(tmp_path: Path, text: str, name: str = "s.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


GOOD = """# a test scenario
time [s], im.speed_ref [rpm], pmsm.torque_ref [N m] (hold)
0, 0, 2
10, 1200, -4
10, 600, -4
20, 600, 6
"""


def test_linear_hold_and_step_against_hand_values(tmp_path):
    sc = read_scenario(write(tmp_path, GOOD), accepts=ACCEPTS)
    assert sc.columns == {"im.speed_ref": "rad/s", "pmsm.torque_ref": "N m"}
    assert sc.t_end == 20.0
    f = sc.inputs()
    t = np.array([0.0, 2.5, 10.0 - 1e-9, 10.0, 15.0, 20.0])
    w = 2.5 / 10.0  # linear: 1200 rpm * 2.5/10 at 2.5 s
    speed = f["im.speed_ref"](t)
    expected_rpm = [0.0, 1200 * w, None, 600.0, 600.0, 600.0]
    for got, want in zip(speed, expected_rpm):
        if want is not None:
            assert got == pytest.approx(rpm_to_rad_s(want), rel=1e-15)
    assert speed[2] == pytest.approx(rpm_to_rad_s(1200.0), rel=1e-9)  # just before the step: the earlier row
    assert speed[3] == rpm_to_rad_s(600.0)  # at the step time: the later row applies
    # hold: the value of the last row at or before t
    np.testing.assert_array_equal(f["pmsm.torque_ref"](t), [2.0, 2.0, 2.0, -4.0, -4.0, 6.0])


def test_interpolation_directive_and_per_column_override(tmp_path):
    text = "# interpolation: hold\ntime [s], a [N m], b [N m] (linear)\n0, 0, 0\n4, 8, 8\n"
    f = read_scenario(write(tmp_path, text)).inputs()
    np.testing.assert_array_equal(f["a"](np.array([1.0, 3.0, 4.0])), [0.0, 0.0, 8.0])
    np.testing.assert_array_equal(f["b"](np.array([1.0, 3.0, 4.0])), [2.0, 6.0, 8.0])


def test_units_converted_exactly(tmp_path):
    text = "time [min], w [rpm], tq [kN m], a [deg]\n0, 12000, 0.25, 90\n0.5, 3000, 1, 180\n"
    sc = read_scenario(write(tmp_path, text))
    assert sc.t_end == 30.0
    f = sc.inputs()
    assert f["w"](np.array([0.0]))[0] == rpm_to_rad_s(12000.0)  # one multiplication, as the project's conversion
    assert f["w"](np.array([30.0]))[0] == rpm_to_rad_s(3000.0)
    assert f["tq"](np.array([0.0]))[0] == 250.0
    assert f["a"](np.array([30.0]))[0] == np.pi
    assert sc.columns == {"w": "rad/s", "tq": "N m", "a": "rad"}


def test_chunked_evaluation_is_bitwise_the_whole(tmp_path):
    rows = "\n".join(f"{t:g}, {v:.6g}, {u:g}" for t, v, u in [(0, 0, 1), (0.3, 7.5, 1), (0.3, 2, -3), (1.7, 11, 5)])
    sc = read_scenario(write(tmp_path, "t [s], x [rad/s], y [N m] (hold)\n" + rows + "\n"))
    grid = np.arange(170001) / 1e5  # 0 .. 1.7 s
    for f in sc.inputs().values():
        whole = f(grid)
        pieces = np.concatenate([f(c) for c in np.array_split(grid, 7)])
        odd = np.concatenate([f(grid[i : i + 997]) for i in range(0, grid.size, 997)])
        single = np.array([f(grid[i : i + 1])[0] for i in range(0, grid.size, 4999)])
        np.testing.assert_array_equal(whole, pieces)
        np.testing.assert_array_equal(whole, odd)
        np.testing.assert_array_equal(whole[::4999], single)


def test_beyond_the_end_is_refused_unless_held(tmp_path):
    path = write(tmp_path, GOOD)
    sc = read_scenario(path)
    with pytest.raises(InputError, match=r"--t-end: the run ends at 25 s, after the scenario .*line 6"):
        sc.check_t_end(25.0, "--t-end")
    sc.check_t_end(20.0)
    with pytest.raises(InputError, match="outside the scenario's 0 to 20 s"):
        sc.inputs()["im.speed_ref"](np.array([19.0, 21.0]))
    held = read_scenario(path, hold_last=True)
    held.check_t_end(25.0)
    np.testing.assert_array_equal(held.inputs()["pmsm.torque_ref"](np.array([21.0, 1e4])), [6.0, 6.0])
    assert held.inputs()["im.speed_ref"](np.array([30.0]))[0] == rpm_to_rad_s(600.0)


def test_drives_a_run(tmp_path):
    """A torque input from a file: the held torque's impulse gives the flywheel's speed exactly (J w = sum T dt)."""
    system = System(
        [Inertia("load", 0.5), TorqueActuator("drive")],
        [("drive.flange", "load.flange")],
        external=["drive.torque_ref"],
    )
    sc = read_scenario(write(tmp_path, "time [ms], drive.torque_ref [N m] (hold)\n0, 2\n100, -1\n200, -1\n"))
    sc.check_inputs({n: system.unit(n) for n in system.u_names})
    res = simulate(system, sc.t_end, 1000.0, inputs=sc.inputs(), rtol=1e-10, atol=1e-10)
    assert res["load.speed"][-1] == pytest.approx((2.0 * 0.1 - 1.0 * 0.1) / 0.5, rel=1e-7)
    assert res["drive.torque_ref"][100] == 2.0 and res["drive.torque_ref"][101] == -1.0  # held on (t_k-1, t_k]


BAD = [
    ("", None, "holds no header and no rows"),
    ("# only a comment\n\n", None, "holds no header and no rows"),
    ("time [s], im.speed_ref [rpm]\n", 1, "no data rows below the header"),
    ("time [s], im.speed_ref\n0, 1\n", 1, "column 2 'im.speed_ref': no unit; write it in brackets"),
    ("time [s], im.speed_ref [rpmm]\n0, 1\n", 1, "column 2 'im.speed_ref': unknown unit symbol 'rpmm'"),
    ("time [s], im.speed_ref [N-m]\n0, 1\n", 1, "column 2 'im.speed_ref': cannot read unit"),
    ("time [s], pmsm.torque_ref [Nm]\n0, 1\n", 1, "write a product with spaces, e.g. 'N m'"),
    (
        "time [s], im.speed_ref [N m]\n0, 1\n1, 1\n",
        1,
        "column 2 'im.speed_ref': expected a speed in rad/s, got the unit 'N m' \\(a torque\\)",
    ),
    ("time [s], im.speed_ref [Hz]\n0, 1\n1, 1\n", 1, "expected a speed in rad/s, got the unit 'Hz' \\(a frequency\\)"),
    (
        "time [s], pmsm.torq_ref [N m]\n0, 1\n1, 1\n",
        1,
        "column 2 'pmsm.torq_ref': 'pmsm.torq_ref' is not an input .* valid inputs are: "
        "im.speed_ref \\[rad/s\\], pmsm.torque_ref \\[N m\\]",
    ),
    (
        "time [s], im.speed_ref [rpm], im.speed_ref [rpm]\n0, 1, 1\n",
        1,
        "column 3 'im.speed_ref': input 'im.speed_ref' is also column 2",
    ),
    ("speed [rpm], im.speed_ref [rpm]\n0, 1\n", 1, "column 1 'speed': the first column is the time"),
    ("time [rpm], im.speed_ref [rpm]\n0, 1\n", 1, "column 1 'time': expected a time in s"),
    ("time [s]\n0\n1\n", 1, "no input columns after the time"),
    (
        "time [s], im.speed_ref [rpm] (cubic)\n0, 1\n",
        1,
        "column 2 'im.speed_ref': unknown interpolation 'cubic'; expected one of: linear, hold",
    ),
    ("# interpolation: spline\ntime [s], im.speed_ref [rpm]\n0, 1\n", 1, "unknown interpolation 'spline'"),
    (
        "# interpolation: hold\n# interpolation: hold\ntime [s], a [rpm]\n0, 1\n",
        2,
        "interpolation is set twice \\(first on line 1\\)",
    ),
    (
        "time [s], a [rpm]\n0, 1\n# interpolation: hold\n1, 2\n",
        3,
        "the interpolation directive must come before the header",
    ),
    ("time [s], im.speed_ref [rpm]\n0.5, 1\n1, 1\n", 2, "column 1 'time': the first time must be 0 s .* got 0.5 s"),
    (
        "time [s], im.speed_ref [rpm]\n0, 1\n2, 1\n\n1, 1\n",
        5,
        "column 1 'time': time must not decrease: t = 1 s after t = 2 s \\(line 3\\)",
    ),
    (
        "time [s], im.speed_ref [rpm]\n0, 1\n0, 2\n1, 1\n",
        3,
        "t = 0 s is given twice; the row on line 2 would never apply",
    ),
    ("time [s], im.speed_ref [rpm]\n0, 1\n1, 1\n1, 2\n1, 3\n", 5, "t = 1 s is given three times \\(from line 3\\)"),
    ("time [s], im.speed_ref [rpm]\n0, 0\n", 2, "the scenario must end after t = 0 s"),
    (
        "time [s], im.speed_ref [rpm]\n0, 1\n1, nan\n",
        3,
        "column 2 'im.speed_ref': expected a finite number in rpm, got 'nan'",
    ),
    ("time [s], im.speed_ref [rpm]\n0, 1\ninf, 1\n", 3, "column 1 'time': expected a finite number in s, got 'inf'"),
    ("time [s], im.speed_ref [rpm]\n0, 1\n1, \n", 3, "column 2 'im.speed_ref': empty cell; expected a number in rpm"),
    (
        "time [s], im.speed_ref [rpm]\n0, 1\n1, abc\n",
        3,
        "column 2 'im.speed_ref': not a number: 'abc'; expected a number in rpm",
    ),
    (
        "time [s], im.speed_ref [rpm]\n0, 1\n1, 1_000\n",
        3,
        "column 2 'im.speed_ref': not a plain decimal number: '1_000'",
    ),
    ("time [s], im.speed_ref [rpm]\n0, 1\n1, 2, 3\n", 3, "expected 2 cells \\(as the header on line 1\\), got 3"),
    (
        "time [s], pmsm.torque_ref [N m] (hold)\n0, 1\n1, 2\n1, 3\n2, 3\n",
        3,
        "column 2 'pmsm.torque_ref' \\(hold\\): this value never applies",
    ),
    ("time [s], pmsm.torque_ref [N m] (hold)\n0, 1\n1, 1\n1, 3\n2, 3\n", None, None),  # a step written right
    ("\ufefftime [s], pmsm.torque_ref [N m]\n0, 1\n1, 2\n", None, None),  # a byte-order mark (spreadsheets) is fine
]


@pytest.mark.parametrize("text, line, message", BAD)
def test_bad_files_name_file_line_and_column(tmp_path, text, line, message):
    path = write(tmp_path, text)
    if message is None:
        read_scenario(path, accepts=ACCEPTS)
        return
    with pytest.raises(InputError) as err:
        read_scenario(path, accepts=ACCEPTS)
    assert err.value.field == (f"{path}:{line}" if line else str(path))
    assert re.search(message, err.value.message), err.value.message


def test_unreadable_file_names_it(tmp_path):
    path = tmp_path / "s.csv"
    path.write_bytes(b"time [s], a [rpm]\n0, \xff\xfe\n")
    with pytest.raises(InputError, match=r"s\.csv: cannot read it as a scenario CSV file"):
        read_scenario(path)
    with pytest.raises(InputError, match="cannot read it as a scenario CSV file"):
        read_scenario(tmp_path / "missing.csv")


def test_run_without_scenario_inputs_is_refused(tmp_path):
    sc = read_scenario(write(tmp_path, GOOD))
    with pytest.raises(InputError, match="takes no scenario inputs"):
        sc.check_inputs({})


def test_shipped_duty_cycle_reads():
    path = Path(__file__).resolve().parents[2] / "examples" / "kinelectric-duty-cycle.csv"
    sc = read_scenario(path, accepts=ACCEPTS)
    assert sc.t_end == 1800.0
    speed = sc.table["im.speed_ref"].values
    torque = sc.table["pmsm.torque_ref"].values
    assert speed.max() == rpm_to_rad_s(12000.0) and speed.min() == 0.0
    slope = np.diff(speed) / np.where(np.diff(sc.times) > 0, np.diff(sc.times), np.inf)
    assert np.max(np.abs(slope)) <= rpm_to_rad_s(2300.0)  # ramps at most 2300 rpm/s
    assert np.max(np.abs(torque)) <= 10.0 and torque.min() < 0 < torque.max()
