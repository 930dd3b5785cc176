"""
A planetary stage in its layouts
================================

The ideal planetary gear with the ring held (sun in, carrier out: ratio ``1 + z_r / z_s``) and
with the carrier held (sun in, ring out backwards: ratio ``-z_r / z_s``), driven by the same
torque ramp. The speed ratios of the runs are the Willis equation's.
"""

import matplotlib.pyplot as plt

from workbench import System, simulate
from workbench.components.mechanics import Fixed, Inertia, TorqueRamp
from workbench.components.planetary import IdealPlanetaryGear

z_s, z_p, z_r = 19, 38, 95


def stage(held):
    free = [m for m in ("ring", "carrier") if m != held]
    blocks = [
        Inertia("motor", J=0.01),
        IdealPlanetaryGear("gear", z_s, z_p, z_r, 3),
        Fixed(held),
        Inertia(free[0], J=0.2),
        TorqueRamp("drive", torque=1.0, rise_time=0.05),
    ]
    conns = [
        ("drive.flange", "motor.flange"),
        ("motor.flange", "gear.sun"),
        (f"{held}.flange", f"gear.{held}"),
        (f"{free[0]}.flange", f"gear.{free[0]}"),
    ]
    return System(blocks, conns), free[0]


fig, ax = plt.subplots(figsize=(7, 3.5))
for held in ("ring", "carrier"):
    system, out = stage(held)
    res = simulate(system, t_end=0.5, fs=1000.0)
    ratio = res["motor.speed"][-1] / res[f"{out}.speed"][-1]
    print(f"{held} held: sun / {out} speed ratio {ratio:.4f}")
    ax.plot(res.t, res[f"{out}.speed"], label=f"{held} held: {out} (ratio {ratio:.3f})")
ax.set_xlabel("time t in s")
ax.set_ylabel("output speed in rad/s")
ax.set_title(f"Willis: {1 + z_r / z_s:.3f} (ring held), {-z_r / z_s:.3f} (carrier held)")
ax.legend()

plt.show()
