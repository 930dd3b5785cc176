"""Mode labels and energy shares come from physics, not from the solver's state scaling.

A PMSM with current control and a speed PI drives a load through a shaft
(an 84 Hz shaft mode, closed form below). Built again with every state's
declared scale multiplied by 1e3 (and by 1e-3), the labels, frequencies and
energy shares must not change: they rest on participation factors and
physical energies (½ J ω², ½ k δ², ½ i·L·i), which do not see the scaling.
"""

import dataclasses
import math

import numpy as np
import pytest

from linearize import ELECTRICAL_POLE, GEAR_MODE, linearize, operating_point
from workbench import System
from workbench.components.inverter import DcLink
from workbench.components.mechanics import Inertia, SpringDamper, TorqueActuator
from workbench.components.pmsm import PmsmEdq
from workbench.control.pi import SpeedPI
from workbench.control.pmsm_control import PmsmCurrentControlDesign, PmsmTorqueControl
from workbench.maps.pmsm import linear_pmsm_maps

J_M, J_L, P, PSI_F, L_D, L_Q, R_S = 2e-3, 6e-3, 4, 0.02, 80e-6, 80e-6, 20e-3
F_SHAFT = 84.0
K_SHAFT = (2 * math.pi * F_SHAFT) ** 2 / (1 / J_M + 1 / J_L)  # two free inertias on a spring: ω² = k (1/J1 + 1/J2)


def rescaled(block, factor):
    """The block with every state scale (its own and its bodies') multiplied by ``factor``."""
    states, bodies = block.states, block.bodies
    block.states = lambda: [dataclasses.replace(v, scale=v.scale * factor) for v in states()]
    block.bodies = lambda: [dataclasses.replace(b, angle_scale=b.angle_scale * factor, speed_scale=b.speed_scale * factor)
                            for b in bodies()]
    return block


def drive(factor=1.0):
    maps = linear_pmsm_maps(PSI_F, L_D, L_Q, P)
    # the controller's model of R differs from the machine's: no exact pole-zero cancellation, so no repeated
    # eigenvalue (whose eigenvectors, and so energy shares, would not be unique)
    design = PmsmCurrentControlDesign(P, 1.5 * R_S, L_D, L_Q, PSI_F, 2 * math.pi * 200.0, sample_time=None)
    blocks = [Inertia("motor", J_M), SpringDamper("shaft", c=K_SHAFT, d=0.01), Inertia("load", J_L),
              PmsmEdq("pmsm", maps, R_S), PmsmTorqueControl("ctrl", design), SpeedPI("speed", 0.02, 0.2, 5.0),
              DcLink("dc", 48.0), TorqueActuator("brake")]
    conns = [("motor.flange", "shaft.a"), ("shaft.b", "load.flange"), ("pmsm.rotor", "motor.flange"),
             ("brake.flange", "load.flange"), ("pmsm.i_d", "ctrl.i_d"), ("pmsm.i_q", "ctrl.i_q"),
             ("pmsm.speed", "ctrl.speed"), ("ctrl.u_d", "pmsm.u_d"), ("ctrl.u_q", "pmsm.u_q"), ("dc.u_dc", "ctrl.u_dc"),
             ("pmsm.speed", "speed.speed"), ("speed.torque", "ctrl.torque_ref")]
    return System([rescaled(b, factor) for b in blocks], conns, external=["speed.reference", "brake.torque_ref"])


def modes(factor):
    sys_ = drive(factor)
    op = operating_point(sys_, u={"speed.reference": 0.0}, x={"motor.speed": 50.0, "load.speed": 50.0})
    return linearize(sys_, op, outputs=[]).modes(wheels=("motor", "load"))


@pytest.fixture(scope="module")
def base():
    return modes(1.0)


@pytest.mark.parametrize("factor", [1e3, 1e-3])
def test_labels_frequencies_and_energies_do_not_depend_on_the_state_scaling(base, factor):
    other = modes(factor)
    assert [m.label for m in other] == [m.label for m in base]
    np.testing.assert_allclose([m.frequency_Hz for m in other], [m.frequency_Hz for m in base], rtol=1e-7, atol=1e-9)
    for a, b in zip(other, base):
        for key, share in b.energy_fractions.items():
            assert a.energy_fractions[key] == pytest.approx(share, abs=1e-6)
        assert a.mechanical_share == pytest.approx(b.mechanical_share, abs=1e-6)


def test_the_shaft_mode_is_found_and_the_current_loop_is_electrical(base):
    shaft = next(m for m in base if m.label == GEAR_MODE)
    assert shaft.frequency_Hz == pytest.approx(F_SHAFT, rel=0.02)  # the controls shift it only slightly
    assert shaft.energy_fractions["kinetic"] + shaft.energy_fractions["elastic"] > 0.99
    assert shaft.elastic_energy_share == {"shaft": pytest.approx(1.0)}
    electrical = [m for m in base if m.label == ELECTRICAL_POLE and m.frequency_Hz > 0]
    assert electrical, "the current loop's poles are electrical/control poles"
    # the fastest pole of the current loop stores its energy in the machine's inductances
    fast = max(electrical, key=lambda m: m.frequency_Hz)
    assert fast.frequency_Hz > 150.0
    assert fast.energy_fractions["magnetic"] > 0.9 and fast.magnetic_energy_share == {"pmsm": pytest.approx(1.0)}
