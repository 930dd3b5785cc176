"""Mesh-stiffness law of the KinelectricDrive: ISO 6336 with a free scale and load exponent, and its keying.

The paper's stiffness table (its Fig. 8) is not published. The workbench
generates it from the assumed geometry by ISO 6336-1 method B
(:func:`workbench.maps.mesh_stiffness.generate_mesh_stiffness`)::

    c(φ, F) = scale · c_γα b · shape(φ) · f_low(F; a),   f_low(F; a) = (max(w, w_floor) / w_ref)^a  (w < w_ref), 1 above

with the line load ``w = F cos α_n cos β / b`` (``F`` the normal load per
mesh, ``w`` floored at 1 N/mm, ``w_ref`` = 100 N/mm). The calibration
(:mod:`problems.kinelectric.calibration`) frees two numbers of this law:
``scale`` (``KinelectricDrive.stiffness_scale``, a factor on the whole table,
applied in the mesh element) and the low-load exponent ``a``
(``KinelectricDrive.stiffness_load_exponent``; ISO: 0.25).

Keying (``KinelectricDrive.stiffness_keying``), i.e. which load ``F`` the
table is read at:

* ``"own-load"`` — each mesh's own elastic force (physical; default);
* ``"im-torque"`` — the IM torque through the gain ``1 / (N r_b,sun cos β_b)``:
  the normal force each sun–planet mesh would carry if all of the IM torque
  went through the gear (the paper's likely keying);
* ``"pmsm-torque"`` — the PMSM torque through ``1 / (N r_b,ring cos β_b)``.
"""

from __future__ import annotations

import math

import numpy as np

from workbench.components.gear_geometry import GearGeometry, planetary_pairs
from workbench.errors import InputError
from workbench.maps.mesh_stiffness import (
    ISO_LOAD_EXPONENT,
    MeshStiffnessTable,
    generate_mesh_stiffness,
    low_load_factor,
    tangential_load,
)

LINE_LOAD_FLOOR = 1.0e3
"""Smallest line load of the low-load law, N/m (1 N/mm; the workbench's floor, as in the ISO generator)."""

KEYINGS = ("own-load", "im-torque", "pmsm-torque")
"""Valid ``stiffness_keying`` values."""

KEY_SIGNALS = {"im-torque": ("im.torque", "sun"), "pmsm-torque": ("pmsm.torque", "ring")}
"""Keying → (signal, wheel whose meshes the gain refers to)."""


def check_keying(keying: str) -> str:
    if keying not in KEYINGS:
        raise InputError(
            "stiffness_keying", f"unknown stiffness keying '{keying}'; valid keyings are: {', '.join(KEYINGS)}"
        )
    return keying


def line_load(loads_N, pair) -> np.ndarray:
    """Line load ``w = F cos α_n cos β / b`` (N/m) of a normal load per mesh ``F`` (N)."""
    return tangential_load(loads_N, pair) / pair.b


def load_factor(load_N: float, pair, exponent):
    """``f_low(F; a)`` at one normal load ``F`` (N); ``exponent`` numeric or a CasADi symbol."""
    return low_load_factor(float(line_load(load_N, pair)), LINE_LOAD_FLOOR, exponent)


def mesh_stiffness_table(pair, loads_N, n_angle: int, exponent: float = ISO_LOAD_EXPONENT) -> MeshStiffnessTable:
    """The table ``c_γα b shape(φ) f_low(F; a)`` (N/m) over mesh phase and normal load (scale not applied)."""
    return generate_mesh_stiffness(
        pair, loads_N, n_angle=n_angle, line_load_floor=LINE_LOAD_FLOOR, load_exponent=exponent
    )


def full_load_shape(table: MeshStiffnessTable, pair, exponent: float = ISO_LOAD_EXPONENT):
    """``c_full(φ)`` (N/m): the table's first column divided by its low-load factor (the law is separable)."""
    return table.values[:, 0] / load_factor(table.load[0], pair, exponent)


def key_gain(keying: str, pair_sp, pair_rp, n_planets: int) -> tuple[str, float] | None:
    """``(signal, gain N per N m)`` of a machine-torque keying, None for ``"own-load"``."""
    check_keying(keying)
    if keying == "own-load":
        return None
    signal, wheel = KEY_SIGNALS[keying]
    r_b = pair_sp.base_radius1 if wheel == "sun" else abs(pair_rp.base_radius2)
    return signal, 1.0 / (n_planets * r_b * math.cos(pair_sp.beta_b))


def gear_pairs(drive) -> tuple[GearGeometry, GearGeometry]:
    """Sun–planet and planet–ring geometry of the KinelectricDrive (assumed module, angles, width)."""
    return planetary_pairs(
        drive.z_sun, drive.z_planet, drive.z_ring, drive.m_n, drive.alpha_n, drive.beta, drive.face_width
    )


def stiffness_tables(drive):
    """ISO 6336 mesh-stiffness tables (sun–planet, planet–ring) over mesh phase and normal force.

    Synthetic: the paper's table (its Fig. 8) is not published; these come
    from the assumed geometry by ISO 6336-1 method B with the contact-line
    shape and the low-load law, its exponent ``drive.stiffness_load_exponent``
    (ISO 0.25; calibrated sets differ). ``drive.stiffness_scale`` is applied
    in the mesh elements, not here.
    """
    sp, rp = gear_pairs(drive)
    return tuple(
        mesh_stiffness_table(pair, drive.stiffness_loads, drive.stiffness_angle_points, drive.stiffness_load_exponent)
        for pair in (sp, rp)
    )
