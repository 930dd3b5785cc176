"""
Linearisation and the Campbell diagram
======================================

The dynamic-gear start-up linearised at 0.2 s (mesh stiffness averaged over a mesh period):
its gear mode, and the Campbell diagram of the PMSM orders against that mode's frequency.
"""

import matplotlib.pyplot as plt
import numpy as np

from linearize import linearize, snapshot
from problems.kinelectric import startup_problem
from problems.kinelectric.parameters import GEAR_MODE_WHEELS
from workbench import signals
from workbench.plots.spectra import plot_campbell

problem = startup_problem()
res = problem.run("dynamic", t_end=0.25, fs=16000.0)
system = problem.system("dynamic")
model = linearize(system, snapshot(system, res, 0.2), stiffness="mesh-average")
mode = model.gear_mode(GEAR_MODE_WHEELS)
print(f"gear mode at 0.2 s: {mode.frequency_Hz:.1f} Hz, damping ratio {mode.damping_ratio:.4f}")
speeds = np.linspace(0.0, 2 * np.pi * 2400 / 60, 200)
camp = signals.campbell(speeds, [60, 95, 120, 190], (mode.frequency_Hz, mode.frequency_Hz))
fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
_ = plot_campbell(camp, ax=ax, title=f"Campbell diagram, gear mode {mode.frequency_Hz:.0f} Hz (paper: 468 Hz)")

plt.show()
