"""Systems several test modules build: a carrier-held dynamic planetary of the KinelectricDrive's geometry (numbers only)."""

import math

import numpy as np

from workbench import System
from workbench.components.gear_geometry import planetary_pairs
from workbench.components.mechanics import MotionTarget
from workbench.components.planetary import DynamicPlanetaryGear, planet_names
from workbench.maps.mesh_stiffness import MeshStiffnessTable
from workbench.units import deg_to_rad

J_SUN, J_RING, J_CARRIER, J_PLANET, M_PLANET = 32.8e-3, 16.79e-3, 1.03e-3, 0.03e-3, 0.1
SP, RP = planetary_pairs(19, 38, 95, 1e-3, deg_to_rad(20.0), deg_to_rad(20.0), 15e-3)
PLANETS = [f"gear.{p}" for p in planet_names(3)]


def flat_table(c):
    """A mesh-stiffness table of constant stiffness c (N/m)."""
    return MeshStiffnessTable([0.0, math.pi], [0.0, 1e4], np.full((2, 2), c))


def planetary(sun, ring, *, table_sp, table_rp, extra=(), conns=(), **gear_options):
    """Carrier held; ``sun``/``ring`` are body blocks (Inertia or MotionTarget) connected to the gear ``gear``."""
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
    blocks = [sun, ring, MotionTarget("carrier", J_CARRIER), gear, *extra]
    base = [
        (f"{sun.name}.flange", "gear.sun"),
        (f"{ring.name}.flange", "gear.ring"),
        ("carrier.flange", "gear.carrier"),
    ]
    return System(blocks, base + list(conns)), gear


def two_inertia_shaft(k=1e4, name="two-inertia"):
    """A motor inertia (10 g m²) driving a load (20 g m²) through a shaft of stiffness ``k`` (N m/rad, damping
    0.05 N m s/rad), driven by the external torque ``motor.torque_ref``; first mode sqrt(k (1/J1 + 1/J2))."""
    from workbench.components.mechanics import Inertia, TorqueActuator
    from workbench.components.shaft import Shaft

    return System(
        [
            Inertia("m", 0.01, angle_scale=1, speed_scale=1),
            Inertia("l", 0.02, angle_scale=1, speed_scale=1),
            Shaft("shaft", k, 0.05),
            TorqueActuator("motor"),
        ],
        [("motor.flange", "m.flange"), ("m.flange", "shaft.a"), ("shaft.b", "l.flange")],
        external=["motor.torque_ref"],
        name=name,
    )
