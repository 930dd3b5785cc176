"""Parameters of the reference e-axle (ILLUSTRATIVE: typical published values for a mid-size EV, not a specific car).

Layout (one positive sense of rotation per shaft; the gear stages reverse it):
PMSM rotor → stage 1 (helical, 23:71) → intermediate shaft → stage 2
(helical, 19:59) → differential cage → open differential → two half-shafts
(unequal lengths: 8 and 15 kN m/rad) → wheels (r = 0.33 m, relaxation tyre)
→ vehicle (1800 kg, rolling resistance, aerodynamic drag).

Why two helical parallel-axis stages and not a planetary with the ring held:
most production e-axles of this size (150 kW, 9–10:1) use two parallel stages,
a single planetary stage reaches 9:1 only with a very small sun; and the
stages exercise the dynamic :class:`~workbench.components.gear_pair.GearPair`
(mesh stiffness from ISO 6336, backlash, contact loss), whose backlash gives
the clunk. Total ratio 71/23 · 59/19 = 9.586.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from workbench.maps.pmsm import SyntheticPmsmParams

EAXLE_PMSM = SyntheticPmsmParams(
    pole_pairs=4,
    slots=48,
    psi_f=0.075,
    L_d=0.12e-3,
    L_q=0.12e-3,
    L_sigma=0.02e-3,
    sat_u_f=0.15,
    cross_fraction=0.6,
    R_s=8.0e-3,
    u_dc=400.0,
    n_max_rpm=15000.0,
    i_d_range=(-900.0, 900.0),
    i_q_range=(-900.0, 900.0),
    ripple_ref_torque=250.0,
    ripple_orders=(24, 48),
    ripple_amplitudes=(1.5, 1.0),
    ripple_phases=(0.0, 0.9),
    ripple_beta=0.5,
    cogging_amplitude=0.3,
    cogging_phase=0.0,
)
"""Synthetic 150 kW, 300 N m, 400 V, 48-slot 8-pole surface-magnet PMSM (SYNTHETIC, scaled from the
generator's energy-consistent co-energy model): 300 N m at i_q ≈ 670 A (1.5 p ψ_f = 0.45 N m/A), base
speed ≈ 4800 rpm at 400 V (|ψ| ω_el ≈ 220 V against 400/√3 = 231 V); torque ripple of orders 24 and 48
per revolution, sized at 250 N m (0.6 % and 0.4 %)."""


@dataclass(frozen=True)
class EaxleParams:
    """The e-axle's parameters (SI). ILLUSTRATIVE typical values, see the module docstring."""

    z_stage1: tuple[int, int] = (23, 71)
    z_stage2: tuple[int, int] = (19, 59)
    m_n_stage1: float = 2.0e-3
    """Normal module of stage 1, m."""
    m_n_stage2: float = 3.0e-3
    alpha_n: float = math.radians(20.0)
    beta_stage1: float = math.radians(25.0)
    beta_stage2: float = math.radians(20.0)
    b_stage1: float = 0.030
    """Face width, m."""
    b_stage2: float = 0.040
    backlash_stage1: float = 60e-6
    """Normal backlash of the mesh, m (along the line of action)."""
    backlash_stage2: float = 80e-6
    mesh_D: float = 0.05
    """Mesh damping factor (-)."""
    J_rotor: float = 0.045
    """PMSM rotor with stage-1 pinion, kg m²."""
    J_intermediate: float = 0.012
    """Intermediate shaft: stage-1 wheel and stage-2 pinion, kg m²."""
    J_cage: float = 0.12
    """Stage-2 wheel, differential cage and spiders, kg m²."""
    J_side: float = 0.004
    """Each side gear with the inner half-shaft joint, kg m²."""
    c_shaft_left: float = 8.0e3
    """Left (long) half-shaft stiffness, N m/rad."""
    c_shaft_right: float = 15.0e3
    """Right (short) half-shaft stiffness, N m/rad."""
    d_shaft: float = 5.0
    """Half-shaft damping, N m s/rad."""
    J_wheel: float = 1.1
    """Wheel with tyre and hub, kg m²."""
    r_wheel: float = 0.33
    C_kappa: float = 9.0e4
    """Longitudinal slip stiffness per tyre, N (per unit slip)."""
    F_max: float = 6.5e3
    """Saturation force per tyre (≈ μ F_z), N."""
    sigma: float = 0.25
    """Relaxation length, m."""
    m_vehicle: float = 1800.0
    c_rr: float = 0.009
    c_d_A: float = 0.62
    """Drag coefficient times frontal area, m²."""
    drag_T_c: float = 0.4
    """Constant drag at the rotor (bearings, seals), N m."""
    drag_c_v: float = 2.0e-4
    """Viscous drag at the rotor, N m s/rad."""
    stage_efficiency: float = 0.985
    """Tooth-friction efficiency per stage; both stages' load loss applied at the rotor."""
    control_rate: float = 10e3
    """Hz, the PMSM's digital torque control."""
    current_bandwidth: float = 2 * math.pi * 400.0
    """rad/s, the PMSM current loops."""
    u_dc: float = 400.0
    pmsm: SyntheticPmsmParams = field(default=EAXLE_PMSM)

    @property
    def ratio(self) -> float:
        """Total reduction (motor speed / cage speed), 9.586."""
        (a, b), (c, d) = self.z_stage1, self.z_stage2
        return (b / a) * (d / c)
