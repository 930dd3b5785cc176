"""Mode labels and energy shares come from physics, not from the units or the solver's state scaling.

A PMSM with current control and a speed PI drives a load through a shaft
(an 84 Hz shaft mode, closed form below).

* Built again with every state's declared scale multiplied by 1e3 (and by
  1e-3), the linear model and so its modes must not change (linearize works
  in physical units).
* The labelling rule itself must not depend on the units the states are in:
  the linear model is transformed to other units (x' = T x with a diagonal T
  of random factors 1e-3..1e3, A' = T A T⁻¹, J' = J / s_ω², k' = k / s_δ²,
  H' = T⁻¹ H T⁻¹), and the labels, frequencies and energy shares must stay.
  Participation factors and the physical energies (½ J ω², ½ k δ², ½ i·L·i)
  are invariant under that change; a rule on raw eigenvector entries is not.
"""

import dataclasses
import math

import numpy as np
import pytest

from linearize import ELECTRICAL_POLE, GEAR_MODE, linearize, operating_point
from linearize.drivetrain_modes import drivetrain_modes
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
    block.bodies = lambda: [
        dataclasses.replace(b, angle_scale=b.angle_scale * factor, speed_scale=b.speed_scale * factor) for b in bodies()
    ]
    return block


def drive(factor=1.0):
    maps = linear_pmsm_maps(PSI_F, L_D, L_Q, P)
    # the controller's model of R differs from the machine's: no exact pole-zero cancellation, so no repeated
    # eigenvalue (whose eigenvectors, and so energy shares, would not be unique)
    design = PmsmCurrentControlDesign(P, 1.5 * R_S, L_D, L_Q, PSI_F, 2 * math.pi * 200.0, sample_time=None)
    blocks = [
        Inertia("motor", J_M),
        SpringDamper("shaft", c=K_SHAFT, d=0.01),
        Inertia("load", J_L),
        PmsmEdq("pmsm", maps, R_S),
        PmsmTorqueControl("ctrl", design),
        SpeedPI("speed", 0.02, 0.2, 5.0),
        DcLink("dc", 48.0),
        TorqueActuator("brake"),
    ]
    conns = [
        ("motor.flange", "shaft.a"),
        ("shaft.b", "load.flange"),
        ("pmsm.rotor", "motor.flange"),
        ("brake.flange", "load.flange"),
        ("pmsm.i_d", "ctrl.i_d"),
        ("pmsm.i_q", "ctrl.i_q"),
        ("pmsm.speed", "ctrl.speed"),
        ("ctrl.u_d", "pmsm.u_d"),
        ("ctrl.u_q", "pmsm.u_q"),
        ("dc.u_dc", "ctrl.u_dc"),
        ("pmsm.speed", "speed.speed"),
        ("speed.torque", "ctrl.torque_ref"),
    ]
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


def in_other_units(lm, rng):
    """The linear model with each body's angle and speed, each deflection and each other state in other units."""
    names = list(lm.state_names)
    s = 10.0 ** rng.uniform(-3, 3, len(names))
    for b in lm.bodies:  # one unit change per body keeps its angle and speed consistent (shape normalisation)
        s[names.index(f"{b}.speed")] = s[names.index(f"{b}.angle")]
    T, Ti = np.diag(s), np.diag(1 / s)
    bodies = {b: J / s[names.index(f"{b}.speed")] ** 2 for b, J in lm.bodies.items()}
    elastic = {e: k / s[names.index(lm.elastic_states[e])] ** 2 for e, k in lm.elastic.items()}
    storages = {b: (kind, Ti @ H @ Ti) for b, (kind, H) in lm.storages.items()}
    return dataclasses.replace(
        lm, A=T @ lm.A @ Ti, B=T @ lm.B, C=lm.C @ Ti, bodies=bodies, elastic=elastic, storages=storages
    )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_labelling_rule_does_not_depend_on_the_units_of_the_states(seed):
    sys_ = drive()
    op = operating_point(sys_, u={"speed.reference": 0.0}, x={"motor.speed": 50.0, "load.speed": 50.0})
    lm = linearize(sys_, op, outputs=[])
    ref = drivetrain_modes(lm, wheels=("motor", "load"))
    other = drivetrain_modes(in_other_units(lm, np.random.default_rng(seed)), wheels=("motor", "load"))
    assert [m.label for m in other] == [m.label for m in ref]
    np.testing.assert_allclose([m.frequency_Hz for m in other], [m.frequency_Hz for m in ref], rtol=1e-6, atol=1e-9)
    for a, b in zip(other, ref):
        assert a.mechanical_share == pytest.approx(b.mechanical_share, abs=1e-6)
        for key, share in b.energy_fractions.items():
            assert a.energy_fractions[key] == pytest.approx(share, abs=1e-6)
        if b.energy_fractions.get("kinetic", 0.0) > 1e-9:  # (shares of no kinetic energy at all are noise)
            for body, share in b.kinetic_energy_share.items():
                assert a.kinetic_energy_share[body] == pytest.approx(share, abs=1e-6)


def three_inertia_chain(d1, d2):
    from workbench.components.mechanics import Inertia as I_

    blocks = [
        I_("a", 0.02),
        I_("b", 0.05),
        I_("c", 0.03),
        SpringDamper("s1", c=1e4, d=d1),
        SpringDamper("s2", c=3e4, d=d2),
    ]
    conns = [("a.flange", "s1.a"), ("s1.b", "b.flange"), ("b.flange", "s2.a"), ("s2.b", "c.flange")]
    sys_ = System(blocks, conns)
    return linearize(sys_, operating_point(sys_), outputs=[]).modes(wheels=("a", "b", "c"))


def test_the_gear_mode_does_not_move_with_the_damping():
    """Two free vibrations of a 3-inertia chain both store equal elastic and kinetic energy; which one is the
    gear mode must not depend on where a small damper sits (it is the lowest: the wheels carry all the energy of
    both, no element is a mesh)."""
    picks = set()
    for d1, d2 in [(0.0, 0.0), (0.5, 0.0), (0.0, 0.5), (0.2, 0.3)]:
        modes_ = three_inertia_chain(d1, d2)
        picks.add(round(next(m.frequency_Hz for m in modes_ if m.label == GEAR_MODE), 0))
    # the chain's eigenfrequencies, from det(K - w² M) = 0 of the undamped 3x3 problem
    M = np.diag([0.02, 0.05, 0.03])
    K = np.array([[1e4, -1e4, 0], [-1e4, 4e4, -3e4], [0, -3e4, 3e4]])
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    assert picks == {round(math.sqrt(w2[1]) / (2 * math.pi), 0)}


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
