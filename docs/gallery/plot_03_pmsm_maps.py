"""
PMSM maps and a torque-control step
===================================

The synthetic, energy-consistent maps of the KinelectricDrive's ring PMSM (the paper publishes
none): the torque over the dq currents at one rotor angle, and the torque ripple over the
rotor angle at one operating point. Then the drive (maps, average inverter on a 48 V DC link,
digital current control at 16 kHz with hold and one sample of delay) follows a torque
reference ramping to 10 N m in 2 ms.
"""

import matplotlib.pyplot as plt
import numpy as np

from problems.kinelectric.drives import DriveSettings, pmsm_maps
from workbench import System, simulate
from workbench.components.drives import PmsmDrive
from workbench.components.inverter import DcLink
from workbench.components.mechanics import Inertia
from workbench.control.pmsm_control import PmsmCurrentControlDesign
from workbench.control.references import TorqueReference
from workbench.solvers import RK4, Sampled

maps = pmsm_maps(DriveSettings())
print(f"{maps.name}: {maps.shape} grid (i_d x i_q x rotor angle), {maps.pole_pairs} pole pairs")
fig, ax = plt.subplots(1, 3, figsize=(14, 3.8), constrained_layout=True)
T = np.asarray(maps.T)  # N m over (i_d, i_q, theta)
im = ax[0].contourf(maps.i_q, maps.i_d, T[:, :, 0], 20)
fig.colorbar(im, ax=ax[0], label="torque in N m")
ax[0].set_xlabel("i_q in A")
ax[0].set_ylabel("i_d in A")
ax[0].set_title("torque map at rotor angle 0")
k_d, k_q = np.argmin(np.abs(maps.i_d)), len(maps.i_q) * 3 // 4
ax[1].plot(np.degrees(maps.theta), T[k_d, k_q, :])
ax[1].set_xlabel("rotor angle in degrees (electrical period of the map)")
ax[1].set_ylabel("torque in N m")
ax[1].set_title(f"ripple at i_d = {maps.i_d[k_d]:.0f} A, i_q = {maps.i_q[k_q]:.0f} A")


settings = DriveSettings()
design = PmsmCurrentControlDesign.from_maps(
    maps, settings.pmsm_R_s, settings.pmsm_current_bandwidth, sample_time=1 / settings.control_rate
)
drive = System(
    [
        Inertia("rotor", J=0.2),
        PmsmDrive("pmsm", maps, settings.pmsm_R_s, design, digital=True, method="linear"),
        DcLink("dc", U0=48.0),
        TorqueReference("ref", 10.0, 0.002),
    ],
    [("ref.torque", "pmsm.torque_ref"), ("dc.dc", "pmsm.dc"), ("pmsm.shaft", "rotor.flange")],
)
res = simulate(drive, 0.02, 16000.0, solver=Sampled(rate=settings.control_rate, inner=RK4(max_step=12.5e-6)))
print(f"torque after 20 ms: {res['pmsm.torque'][-1]:.3f} N m (reference {res['ref.torque'][-1]:.1f} N m)")
ax[2].plot(1e3 * res.t, res["ref.torque"], "k--", label="reference")
ax[2].plot(1e3 * res.t, res["pmsm.torque"], label="air-gap torque")
ax[2].set_xlabel("time t in ms")
ax[2].set_ylabel("torque in N m")
ax[2].set_title("torque-control step (16 kHz digital control)")
ax[2].legend()
plt.show()
