"""
A parameter sweep on Dask
=========================

A spec file of a two-inertia drivetrain, swept over the shaft's damping on a local Dask
cluster of two workers; the peak shaft torque after a torque step falls with the damping.
"""

import json
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from workbench.sweep import sweep

here = Path(tempfile.mkdtemp(prefix="gallery-sweep-"))
spec = here / "two-inertia.toml"
spec.write_text(
    """
title = "Two-inertia drivetrain for the gallery sweep"
connections = [["drive.flange", "motor.flange"], ["motor.flange", "shaft.a"], ["shaft.b", "load.flange"]]

[components.motor]
type = "Inertia"
J = 0.01

[components.shaft]
type = "SpringDamper"
c = 500.0
d = 0.05

[components.load]
type = "Inertia"
J = 0.5

[components.drive]
type = "TorqueRamp"
torque = 2.0
rise_time = 0.001

[run]
t_end = "0.5 s"
fs = "2 kHz"
solver = "rk4"
"""
)
values = [0.05, 0.2, 0.5, 1.0]
summary = sweep(str(spec), [f"shaft.d={','.join(map(str, values))}"], workers=2, out=here / "out")
points = summary["points"]
peaks = [p["metrics"]["two-inertia.torque_Nm_peak_abs.shaft.torque"] for p in points]  # <case>.<summary key>
print(json.dumps([{"d": p["params"], "status": p["status"]} for p in points]))
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(values, peaks, "o-")
ax.set_xlabel("shaft damping d in N m s/rad")
ax.set_ylabel("peak |shaft torque| in N m")
ax.set_title(f"{len(points)} points on {summary['workers']} Dask workers")

plt.show()
