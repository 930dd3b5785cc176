"""
Two-inertia shaft and its mode
==============================

A motor drives a flywheel through a torsional shaft. The transient run's free oscillation
and the linearised model give the shaft mode; both are checked against the closed form
``f = sqrt(c (1/J1 + 1/J2)) / (2 pi)``.
"""

import matplotlib.pyplot as plt
import numpy as np

from linearize import linearize, snapshot
from workbench import System, simulate
from workbench.components.mechanics import Inertia, SpringDamper, TorqueRamp

J1, J2, c = 0.01, 0.5, 500.0
system = System(
    [
        Inertia("motor", J=J1),
        SpringDamper("shaft", c=c, d=0.02),
        Inertia("flywheel", J=J2),
        TorqueRamp("drive", torque=2.0, rise_time=0.01),
    ],
    [("drive.flange", "motor.flange"), ("motor.flange", "shaft.a"), ("shaft.b", "flywheel.flange")],
)
res = simulate(system, t_end=0.5, fs=5000.0)
model = linearize(system, snapshot(system, res, 0.5))
f_linear = max(m.frequency_Hz for m in model.modes())
f_exact = np.sqrt(c * (1 / J1 + 1 / J2)) / (2 * np.pi)
print(f"shaft mode: linearised {f_linear:.3f} Hz, closed form {f_exact:.3f} Hz")

fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(res.t, res["motor.speed"], label="motor")
ax.plot(res.t, res["flywheel.speed"], label="flywheel")
ax.set_xlabel("time t in s")
ax.set_ylabel("speed in rad/s")
ax.set_title(f"Two-inertia shaft: mode at {f_linear:.1f} Hz (closed form {f_exact:.1f} Hz)")
ax.legend()

plt.show()
