"""The PMSM drive at constant speed: orders 60 and 120 of its torque come out of the run's data.

The synthetic maps put 0.035 N m at order 60 and 0.024 N m at order 120 (0.5 %
ripple in all at 10 N m); with torque control at 16 kHz the run must show
them at those orders, and nothing comparable at other orders.
"""

import numpy as np
import pytest

from problems.kinelectric.drives import DriveSettings, pmsm_maps
from workbench import Sampled, System, simulate
from workbench.components.drives import PmsmDrive
from workbench.components.inverter import DcLink
from workbench.components.mechanics import MotionTarget
from workbench.control.pmsm_control import PmsmCurrentControlDesign
from workbench.control.references import TorqueReference
from workbench.maps.pmsm import torque_spectrum
from workbench.signals import dominant_orders, order_spectrum


@pytest.fixture(scope="module")
def run():
    settings = DriveSettings()
    maps = pmsm_maps(settings)
    design = PmsmCurrentControlDesign.from_maps(maps, settings.pmsm_R_s, settings.pmsm_current_bandwidth)
    w = -2400 * 2 * np.pi / 60  # the ring at -2400 rpm
    blocks = [
        MotionTarget("ring", 16.79e-3, speed=w),
        TorqueReference("ref", 10.0, 0.01),
        PmsmDrive("pmsm", maps, settings.pmsm_R_s, design, digital=True, method="linear"),
        DcLink("dc", 48.0),
    ]
    c = [("ref.torque", "pmsm.torque_ref"), ("ring.flange", "pmsm.shaft"), ("dc.dc", "pmsm.dc")]
    return simulate(System(blocks, c), 0.3, 80e3, solver=Sampled(rate=settings.control_rate)), maps


def test_orders_60_and_120_in_the_pmsm_torque(run):
    r, maps = run
    m = r.t >= 0.05  # after the torque ramp and the current loop's settling: 10 revolutions at -2400 rpm
    orders, amps = dominant_orders(r.t[m], r["pmsm.torque"][m], r["ring.angle"][m], n=2, min_order=5.0)
    assert sorted(round(o) for o in orders) == [60, 120]
    spec = order_spectrum(r.t[m], r["pmsm.torque"][m], r["ring.angle"][m])
    ref = torque_spectrum(maps, 0.0, float(np.mean(r["pmsm.machine.i_q"][m])))
    for order in (60, 120):
        want = ref[1][np.argmin(np.abs(ref[0] - order))]
        assert spec.at(order) == pytest.approx(want, rel=0.15)  # the current control's own ripple aside
    assert np.mean(r["pmsm.torque"][m]) == pytest.approx(10.0, rel=0.01)
