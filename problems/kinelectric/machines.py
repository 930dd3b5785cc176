"""The KinelectricDrive's two machines: SYNTHETIC parameters (the paper publishes neither machine's data).

* :data:`FLYWHEEL_IM`: inverse-Gamma parameters of a plausible 15 kW,
  45,000 rpm, 48 V, 1-pole-pair induction machine for the flywheel (sun).
* :data:`RING_PMSM`: a plausible 48 V, 24-slot 20-pole surface-magnet PMSM for
  the ring, as parameters of the engine's energy-consistent synthetic maps
  (:func:`workbench.maps.pmsm.synthetic_pmsm_maps`).
"""

from __future__ import annotations

from workbench.components.induction import InductionMachineParams
from workbench.maps.pmsm import SyntheticPmsmParams

FLYWHEEL_IM = InductionMachineParams(
    pole_pairs=1,
    R_s=3.0e-3,
    R_R=2.5e-3,
    L_sigma=6.0e-6,
    L_M=80.0e-6,
    psi_R_rated=16.0e-3,
    torque_max=10.5,
    current_max=600.0,
    n_max_rpm=45000.0,
    power_max=15000.0,
    u_dc=48.0,
)
"""Synthetic IM of the KinelectricDrive flywheel (SYNTHETIC, not from the paper).

Design targets: 15 kW short-term, 45,000 rpm maximum, 48 V DC link
(linear-modulation limit 48/sqrt(3) = 27.7 V phase peak), 1 pole pair
(750 Hz at 45,000 rpm), maximum torque 10.5 N m (paper). Base speed where
15 kW meets 10.5 N m: 1430 rad/s = 13,600 rpm; there, at rated flux and
10.5 N m, |psi_s| w_el + R_s |i_s| is about 27 V, just inside the voltage
limit, so the paper's start-up to 12,000 rpm needs no field weakening.
Derived figures at 10.5 N m, rated flux: i_sd = 200 A, i_sq = 437 A
(|i_s| = 480 A peak, 340 A rms), slip speed 68 rad/s (4.8 % at base speed),
rotor time constant L_M / R_R = 32 ms, copper losses about 0.7 kW (stator)
+ 0.7 kW (rotor)."""

RING_PMSM = SyntheticPmsmParams(
    pole_pairs=10,
    slots=24,
    psi_f=8.0e-3,
    L_d=55.0e-6,
    L_q=55.0e-6,
    L_sigma=10.0e-6,
    sat_u_f=0.15,
    cross_fraction=0.6,
    R_s=10.0e-3,
    u_dc=48.0,
    n_max_rpm=3000.0,
    i_d_range=(-300.0, 300.0),
    i_q_range=(-300.0, 300.0),
    ripple_ref_torque=10.0,
    ripple_orders=(60, 120, 180, 240),
    ripple_amplitudes=(0.035, 0.024, 0.005, 0.003),
    ripple_phases=(0.0, 0.9, 2.1, 0.4),
    ripple_beta=0.5,
    cogging_amplitude=0.012,
    cogging_phase=0.0,
)
"""Synthetic ring-machine PMSM (SYNTHETIC, not the paper's FEM).

A plausible 48 V, 24-slot 20-pole surface-magnet machine for the ring gear of
the KinelectricDrive: 10 N m continuous at i_q of about 84 A, about 30 N m peak
near 275 A, 2400 rpm at 10 N m inside the voltage limit (|psi| omega_el about
23 V against 48 V / sqrt(3) = 27.7 V), field weakening towards 3000 rpm. MTPA
is at i_d about 0 A up to 20 N m (L_d = L_q, mild saturation). Cogging order
per revolution lcm(24, 20) = 120; ripple orders 60, 120, 180, 240 with the
amplitudes sized at 10 N m (0.5 % of the mean, as the paper's Fig. 9b)."""
