"""The mean-load operating point of a vibrating mesh, against a mesh whose force has a closed form."""

import math

import pytest
from builders import flat_table

from linearize import snapshot
from linearize.operating_point import mean_load_snapshot, mean_window
from workbench import InputError, System, simulate
from workbench.components.gear_geometry import GearGeometry
from workbench.components.gear_pair import GearPair
from workbench.components.mechanics import Inertia, MotionTarget

GEO = GearGeometry(z1=23, z2=71, m_n=2.0e-3, alpha_n=math.radians(20.0), beta=math.radians(20.0), b=0.03)
C, OMEGA, OFFSET, TE = 1e8, 30.0, 3e-6, 1e-6  # N/m, rad/s, m, m


def _run(t_end=0.1):
    """Gear 1 turns at OMEGA, gear 2 (1e9 kg m^2) rolls with it, so the deflection stays put and the force is
    exactly C (OFFSET + TE sin(phi)), phi = z1 OMEGA t: a mean load C OFFSET with a mesh-frequency vibration."""
    sys_ = System(
        [
            MotionTarget("g1", speed=OMEGA),
            GearPair("gp", GEO, flat_table(C), D=0.0, transmission_error=True),  # te1 given at run time
            Inertia("g2", 1e9),
        ],
        [("g1.flange", "gp.gear1"), ("gp.gear2", "g2.flange")],
    )
    w2 = -OMEGA * GEO.base_radius1 / GEO.base_radius2
    res = simulate(
        sys_, t_end, 20_000.0, params={"gp.mesh.offset": OFFSET, "gp.mesh.te1": TE}, x0={"g2.speed": w2}, rtol=1e-10
    )
    return sys_, res


def test_mean_load_is_the_mean_force_over_whole_mesh_periods():
    sys_, res = _run()
    f_mesh = GEO.z1 * OMEGA / (2 * math.pi)
    t = 0.0478  # phi = z1 OMEGA t near pi/2 + 10 pi: the instant force is near its peak
    op = mean_load_snapshot(sys_, res, t)
    t0, t1 = op.info["window_s"]
    n = op.info["mesh_periods"]
    assert n == max(1, math.ceil(0.01 * f_mesh))  # one period, at least 10 ms
    assert (t1 - t0) * f_mesh == pytest.approx(n, rel=1e-6)  # whole periods of the analytic mesh frequency
    assert 0.5 * (t0 + t1) == pytest.approx(t, abs=1e-9)  # constant speed: centred in phase is centred in time
    assert op.info["mean_forces"]["gp.mesh.force"] == pytest.approx(C * OFFSET, rel=1e-4)
    # the point carries the mean force (the deflection moved), not the force of the instant
    assert float(sys_.output_function(t, *op.scaled(sys_), op.p, op.u)[sys_.index("y", "gp.force")]) == pytest.approx(
        C * OFFSET, rel=1e-6
    )
    inst = snapshot(sys_, res, t)
    phi = GEO.z1 * OMEGA * t
    assert op.info["instant_forces"]["gp.mesh.force"] == pytest.approx(C * (OFFSET + TE * math.sin(phi)), rel=1e-4)
    assert abs(op.info["instant_forces"]["gp.mesh.force"] - C * OFFSET) > 0.2 * C * TE  # this instant is off the mean
    # a state linear in time averages to its value at the window's centre
    assert op["g2.angle"] == pytest.approx(inst["g2.angle"], abs=1e-9)


def test_window_errors_name_what_is_wrong():
    sys_, res = _run(t_end=0.008)  # shorter than one 9.1 ms mesh period
    with pytest.raises(InputError, match="do not fit") as e:
        mean_load_snapshot(sys_, res, 0.004)
    assert e.value.field == "t"
    with pytest.raises(InputError, match="no such mesh-phase channel"):
        mean_window(res, 0.004, "gp.mesh.nothing")
    with pytest.raises(InputError, match="periods"):
        mean_window(res, 0.004, "gp.mesh.mesh_phase", periods=0)
    with pytest.raises(InputError, match="window_s"):
        mean_load_snapshot(sys_, res, 0.004, window_s=(0.005, 0.006))
    op = mean_load_snapshot(sys_, res, 0.004, window_s=(0.002, 0.006))  # an explicit window needs no periods
    assert op.info["window_s"] == [0.002, 0.006]
