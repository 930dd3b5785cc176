"""
PMSM flux and torque maps
=========================

The synthetic, energy-consistent maps of the KinelectricDrive's ring PMSM (the paper publishes
none): the torque over the dq currents at one rotor angle, and the torque ripple over the
rotor angle at one operating point.
"""

import matplotlib.pyplot as plt
import numpy as np

from problems.kinelectric.drives import DriveSettings, pmsm_maps

maps = pmsm_maps(DriveSettings())
print(f"{maps.name}: {maps.shape} grid (i_d x i_q x rotor angle), {maps.pole_pairs} pole pairs")
fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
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

plt.show()
