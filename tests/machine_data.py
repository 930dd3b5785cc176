"""Machines the engine tests run: plausible 48 V machines of the tests' own (not the KinelectricDrive's)."""

from workbench.components.induction import InductionMachineParams
from workbench.maps.pmsm import SyntheticPmsmParams

TEST_IM = InductionMachineParams(
    pole_pairs=2,
    R_s=4.0e-3,
    R_R=3.0e-3,
    L_sigma=8.0e-6,
    L_M=100.0e-6,
    psi_R_rated=20.0e-3,
    torque_max=12.0,
    current_max=650.0,
    n_max_rpm=20000.0,
    power_max=18000.0,
    u_dc=48.0,
)
"""A 2-pole-pair, 48 V induction machine (rotor time constant 33 ms)."""

TEST_PMSM = SyntheticPmsmParams(
    pole_pairs=10,
    slots=24,
    psi_f=9.0e-3,
    L_d=50.0e-6,
    L_q=65.0e-6,
    L_sigma=12.0e-6,
    sat_u_f=0.2,
    cross_fraction=0.5,
    R_s=12.0e-3,
    u_dc=48.0,
    n_max_rpm=3000.0,
    i_d_range=(-300.0, 300.0),
    i_q_range=(-300.0, 300.0),
    ripple_ref_torque=8.0,
    ripple_orders=(60, 120, 180, 240),
    ripple_amplitudes=(0.03, 0.02, 0.004, 0.002),
    ripple_phases=(0.3, 1.0, 2.0, 0.2),
    ripple_beta=0.4,
    cogging_amplitude=0.01,
    cogging_phase=0.5,
)
"""A salient 20-pole, 24-slot synthetic PMSM (cogging order 120, ripple orders 60-240)."""
