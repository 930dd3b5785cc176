"""
KinelectricDrive start-up with its spectrogram
==============================================

The paper's start-up (IM with field-oriented speed control on the sun, PMSM with torque
control on the ring, 16 kHz digital control, dynamic gear), shortened for the gallery, and
the spectrogram of the carrier torque with the mesh and cogging orders of the PMSM speed.
"""

import os

import matplotlib.pyplot as plt
import numpy as np

from problems.kinelectric import startup_problem
from workbench import signals
from workbench.plots.spectra import plot_spectrogram

t_end = 0.5 if os.environ.get("WORKBENCH_DOCS_SHORT") else 2.0
problem = startup_problem()
res = problem.run("dynamic", t_end=t_end, fs=16000.0)
print(f"{t_end} s simulated in {res.meta['stats']['wall_time_s']:.2f} s of wall time")
spec = signals.spectrogram(res.t, res["carrier.torque"], window_s=0.04, overlap=0.75, unit="N m")
fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
_ = plot_spectrogram(
    spec,
    ax=ax,
    order_lines=(res.t, np.abs(res["ring.speed"]), (60, 95, 120)),
    f_max=2000.0,
    title="Carrier torque: orders 60 and 120 (cogging), 95 (mesh)",
)

plt.show()
