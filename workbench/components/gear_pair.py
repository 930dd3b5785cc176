"""Parallel-axis external gear pairs (spur or helical): the rigid constraint and the dynamic mesh.

Gear 1 (flange ``gear1``, ``z1`` teeth) meshes with gear 2 (``gear2``, ``z2``)
on fixed axes. The pair turns them in opposite senses::

    w2 = −(z1 / z2) w1,      T2 = −(z2 / z1) T1  (static, lossless)

with ``T1`` the torque gear 1 receives from its shaft and ``T2`` the torque
gear 2 passes on to its load (both in the one positive sense of rotation).

* :class:`IdealGearPair`: the rolling condition ``r1 w1 + r2 w2 = 0`` (pitch
  radii) imposed with a Lagrange multiplier (the tangential tooth force at
  the pitch circle), on acceleration level with Baumgarte stabilisation, as
  :class:`~workbench.components.planetary.IdealPlanetaryGear` does.
* :class:`GearPair`: the planetary's gear-mesh force element
  (:class:`~workbench.components.mesh.GearMesh`: mesh-phase- and
  load-dependent stiffness from the ISO 6336 generator, damping factor,
  backlash and contact loss, helical force decomposition) with its carrier
  on the housing (a :class:`~workbench.components.mechanics.Fixed` member):
  a fixed-axis pair is a planetary mesh whose carrier does not turn. The
  housing's reaction torque is ``<name>.housing.torque``.

Bearing reactions of :class:`GearPair`: ``F_t``, ``F_r``, ``F_a`` (N) are the
tooth force on gear 2 (tangential in gear 2's sense of rotation, radial
away from gear 1, axial); gear 1 receives the opposite force. Each gear's
bearings carry the force on that gear.
"""

from __future__ import annotations

import math

from workbench.block import Block, Equations, Flange, Port, Symbols, Variable
from workbench.checks import is_positive
from workbench.components import gear_geometry
from workbench.components.constraints import speed_constraints
from workbench.components.mechanics import Fixed
from workbench.components.mesh import GearMesh
from workbench.composite import Composite
from workbench.errors import InputError
from workbench.maps.mesh_stiffness import MeshStiffnessTable, generate_mesh_stiffness


def check_external_pair(field: str, geometry) -> None:
    """Refuse anything but an external :class:`~workbench.components.gear_geometry.GearGeometry`."""
    if not isinstance(geometry, gear_geometry.GearGeometry):
        raise InputError(field, f"expected a gear_geometry.GearGeometry, got {type(geometry).__name__}")
    if geometry.internal:
        raise InputError(field, "a parallel-axis gear pair here is external (internal pairs belong to a planetary)")


def speed_ratio(z1: int, z2: int) -> float:
    """``w2 / w1 = −z1 / z2`` of an external pair (−)."""
    return -z1 / z2


class IdealGearPair(Block):
    """Rigid external gear pair: ``r1 w1 + r2 w2 = 0`` with a Lagrange multiplier.

    The multiplier ``force`` (N) is the tangential force at the pitch
    circles; the gears receive ``r1 F`` and ``r2 F`` (generalised torques
    ``Gᵀ F`` with ``G = [r1, r2]``, so the constraint does no work). Imposed as
    ``G a + κ G w = 0`` (DAE index 1; drift decays at rate κ).

    Parameters
    ----------
    name : str
    z1, z2 : int
        Tooth numbers (>= 5).
    m_n : float
        Normal module, m.
    beta : float
        Helix angle, rad (transverse module m_n / cos β sets the pitch radii).
    baumgarte : float
        κ, 1/s.
    """

    kind = "gear_pair"

    def __init__(
        self, name: str, z1: int, z2: int, *, m_n: float = 2.0e-3, beta: float = 0.0, baumgarte: float = 200.0
    ):
        for field, z in (("z1", z1), ("z2", z2)):
            if isinstance(z, bool) or int(z) != z or z < 5:
                raise InputError(f"{name}.{field}", f"tooth number must be a whole number >= 5, got {z!r}")
        if not is_positive(m_n):
            raise InputError(f"{name}.m_n", f"normal module must be > 0 m, got {m_n!r}")
        if not 0 <= beta < 1.5:
            raise InputError(f"{name}.beta", f"helix angle must be in [0, 1.5) rad, got {beta!r}")
        self.z1, self.z2 = int(z1), int(z2)
        m_t = m_n / math.cos(beta)
        self.r1, self.r2 = m_t * self.z1 / 2, m_t * self.z2 / 2
        self._kappa = float(baumgarte)
        super().__init__(name)

    @property
    def ratio(self) -> float:
        """``w2 / w1`` (−)."""
        return speed_ratio(self.z1, self.z2)

    def flanges(self):
        return [Flange("gear1", f"gear 1 ({self.z1} teeth)"), Flange("gear2", f"gear 2 ({self.z2} teeth)")]

    def algebraics(self):
        return [Variable("force", "N", 0.0, 1e3, "tangential force at the pitch circles")]

    def outputs(self):
        return [
            Port("gear1_torque", "N m", doc="torque of the pair on gear 1"),
            Port("gear2_torque", "N m", doc="torque of the pair on gear 2"),
            Port("ratio_residual", "rad/s", doc="w2 - ratio w1; zero for an exact solution"),
        ]

    def equations(self, s: Symbols) -> Equations:
        row = ("force", "rolling", {"gear1": self.r1, "gear2": self.r2})
        on, alg = speed_constraints(s, [row], self._kappa, ("gear1", "gear2"))
        w1, w2 = s.flange("gear1").speed, s.flange("gear2").speed
        return Equations(
            alg=alg,
            torque={f: -t for f, t in on.items()},
            out={"gear1_torque": on["gear1"], "gear2_torque": on["gear2"], "ratio_residual": w2 - self.ratio * w1},
        )


class GearPair(Composite):
    """Dynamic external gear pair: the gear-mesh force element on a fixed housing (module docstring).

    Members: ``<name>.mesh`` (:class:`~workbench.components.mesh.GearMesh`,
    gear 1 as its wheel, gear 2 as its planet) and ``<name>.housing``
    (:class:`~workbench.components.mechanics.Fixed`, the mesh's carrier).
    Flanges ``gear1``, ``gear2``. Outputs (from the mesh): ``force`` (normal
    tooth force, N), ``contact`` (+1 drive flank, −1 back flank, 0 in the
    backlash), ``F_t``, ``F_r``, ``F_a`` (N, module docstring), and the mesh's
    energy terms under ``<name>.mesh.*``.

    Parameters
    ----------
    name : str
    geometry : gear_geometry.GearGeometry
        External pair; its ``z1``, ``z2`` are the tooth numbers.
    table : MeshStiffnessTable, optional
        Stiffness over (mesh phase, normal load); default: generated from the
        geometry by ISO 6336-1 method B over ``loads_N``.
    loads_N : sequence of float
        Load axis (normal force per mesh, N) for the generated table.
    D, backlash, scale, phase, own_load_key, energy_outputs, te1, te2, transmission_error
        As :class:`~workbench.components.mesh.GearMesh` (backlash along the
        normal line of action, m; te1, te2 the transmission-error amplitudes, m).
    """

    def __init__(
        self,
        name: str,
        geometry,
        table: MeshStiffnessTable | None = None,
        *,
        loads_N=(0.0, 1e3, 3e3, 1e4, 3e4),
        D: float = 0.05,
        backlash: float = 50e-6,
        scale: float = 1.0,
        phase: float = 0.0,
        own_load_key: bool = True,
        energy_outputs: bool = True,
        deflection_scale: float = 1e-6,
        te1: float = 0.0,
        te2: float = 0.0,
        transmission_error: bool | None = None,
    ):
        super().__init__(name)
        check_external_pair(f"{name}.geometry", geometry)
        self.geometry = geometry
        self.z1, self.z2 = geometry.z1, geometry.z2
        if table is None:
            table = generate_mesh_stiffness(geometry, loads_N)
        self.mesh = GearMesh(
            f"{name}.mesh",
            geometry,
            table,
            phase=phase,
            own_load_key=own_load_key,
            D=D,
            scale=scale,
            backlash=backlash,
            energy_outputs=energy_outputs,
            deflection_scale=deflection_scale,
            te1=te1,
            te2=te2,
            transmission_error=transmission_error,
        )
        self.housing = Fixed(f"{name}.housing")

    @property
    def ratio(self) -> float:
        """``w2 / w1 = −z1 / z2`` (−)."""
        return speed_ratio(self.z1, self.z2)

    def members(self):
        return [self.mesh, self.housing]

    def flanges(self):
        return [Flange("gear1", f"gear 1 ({self.z1} teeth)"), Flange("gear2", f"gear 2 ({self.z2} teeth)")]

    def outputs(self):
        return [
            Port("force", "N", doc="normal tooth force (> 0 on the drive flank)"),
            Port("contact", "1", doc="+1 drive flank, -1 back flank, 0 in the backlash"),
            Port("F_t", "N", doc="tangential tooth force on gear 2"),
            Port("F_r", "N", doc="radial tooth force on gear 2, away from gear 1"),
            Port("F_a", "N", doc="axial tooth force on gear 2"),
        ]

    def connections(self):
        n = self.name
        return [
            (f"{n}.gear1", f"{n}.mesh.wheel"),
            (f"{n}.gear2", f"{n}.mesh.planet"),
            (f"{n}.mesh.carrier", f"{n}.housing.flange"),
            *((f"{n}.mesh.{o}", f"{n}.{o}") for o in ("force", "contact", "F_t", "F_r", "F_a")),
        ]
