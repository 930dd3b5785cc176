"""MDF4 and MAT in and out: exact round trips of every channel, provenance, and clear errors for bad records."""

import numpy as np
import pytest
import scipy.io
from builders import two_inertia_shaft

from linearize.identification import load_record
from workbench import InputError, Results
from workbench.mdf import mf4_provenance, read_mf4
from workbench.solvers import RK4, Recording, simulate


def run(tmp_path, **rec):
    system = two_inertia_shaft()
    torque = {"motor.torque_ref": lambda t: np.sin(40.0 * t) + (t > 0.1)}
    recording = Recording(tmp_path / "run.h5", **rec) if rec else None
    return simulate(
        system, 0.5, 2000.0, solver=RK4(max_step=1e-4), inputs=torque, meta={"problem": "mdf test"}, recording=recording
    )


def test_hdf5_to_mf4_to_load_record_is_exact_on_every_channel(tmp_path):
    res = run(tmp_path, group="case")  # streamed, read lazily
    path = res.to_mf4(tmp_path / "run.mf4")
    for c in res.channels:
        t, x = load_record(path, c)
        np.testing.assert_allclose(t, res.time(c), rtol=0, atol=1e-12)
        np.testing.assert_allclose(x, res[c], rtol=1e-12, atol=1e-12 * (1 + np.max(np.abs(res[c]))))
        assert read_mf4(path, c)[2] == res.units[c]
    prov = mf4_provenance(path)
    assert prov["problem"] == "mdf test" and prov["system"] == "two-inertia"
    assert "versions" in prov and prov["solver"]["solver"] == "rk4"


def test_channels_at_two_rates_go_to_two_groups(tmp_path):
    res = run(tmp_path, rates={"*": 500.0, "l.speed": 2000.0})
    path = res.to_mf4(tmp_path / "rates.mf4")
    t_fast, x_fast = load_record(path, "l.speed")
    t_slow, x_slow = load_record(path, "m.speed")
    assert len(t_fast) == 1001 and len(t_slow) == 251
    np.testing.assert_array_equal(x_slow, res["m.speed"])
    t_h5, x_h5 = load_record(tmp_path / "run.h5", "m.speed")  # the streamed file itself, at its stored rate
    np.testing.assert_array_equal(t_h5, t_slow)
    np.testing.assert_array_equal(x_h5, x_slow)


def test_a_record_with_a_unit_is_checked_and_converted(tmp_path):
    res = run(tmp_path)
    path = res.to_mf4(tmp_path / "u.mf4")
    _, w = load_record(path, "l.speed", unit="rad/s")
    _, n = load_record(path, "l.speed", unit="rpm")
    np.testing.assert_allclose(n, w * 60.0 / (2.0 * np.pi), rtol=1e-15)
    with pytest.raises(InputError, match="not a unit of 'N m'"):
        load_record(path, "l.speed", unit="N m")
    with pytest.raises(InputError, match="unknown channel 'l.sped'"):
        load_record(path, "l.sped")


def test_a_non_uniform_time_axis_is_refused_unless_resampled(tmp_path):
    from asammdf import MDF, Signal

    t = np.sort(np.concatenate([np.linspace(0, 1, 101), [0.505]]))
    mdf = MDF(version="4.10")
    mdf.append([Signal(2.0 * t, t, name="bench.torque", unit="N m")])
    mdf.save(tmp_path / "bench.mf4", overwrite=True)
    with pytest.raises(InputError, match="not uniform.*pass fs"):
        load_record(tmp_path / "bench.mf4", "bench.torque")
    tt, x = load_record(tmp_path / "bench.mf4", "bench.torque", fs=50.0, unit="kN m")
    np.testing.assert_allclose(tt, np.arange(51) / 50.0, atol=1e-15)
    np.testing.assert_allclose(x, 2.0 * tt / 1000.0, rtol=1e-12)  # linear in t: interpolation is exact


def test_mat_round_trip_and_a_mat_record_from_elsewhere(tmp_path):
    res = run(tmp_path)
    back = Results.from_mat(res.to_mat(tmp_path / "own.mat"))
    assert back.channels == res.channels
    for c in res.channels:
        np.testing.assert_allclose(back[c], res[c], rtol=1e-12, atol=1e-300)
        assert back.units[c] == res.units[c]
    t = np.linspace(0.0, 1.0, 11)
    scipy.io.savemat(tmp_path / "bench.mat", {"time_s": t, "Tq": 3.0 * t, "n": np.ones(5)})
    rec = Results.from_mat(tmp_path / "bench.mat", time="time_s", channels={"Tq": "N m"})
    np.testing.assert_array_equal(rec["Tq"], 3.0 * t)
    assert rec.units["Tq"] == "N m"
    tt, x = load_record(tmp_path / "bench.mat", "Tq", time_column="time_s")
    np.testing.assert_array_equal(x, 3.0 * t)
    with pytest.raises(InputError, match="gives no unit"):
        load_record(tmp_path / "bench.mat", "Tq", time_column="time_s", unit="N m")
    with pytest.raises(InputError, match="unknown channel variable 'Tx'"):
        Results.from_mat(tmp_path / "bench.mat", time="time_s", channels=["Tx"])
    with pytest.raises(InputError, match="shape"):
        Results.from_mat(tmp_path / "bench.mat", time="time_s", channels=["n"])
    _, own = load_record(tmp_path / "own.mat", "l.speed", unit="rpm")  # the workbench's own MAT gives units
    np.testing.assert_allclose(own, res["l.speed"] * 60 / (2 * np.pi), rtol=1e-12)
