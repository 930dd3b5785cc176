"""Headline figures of a start-up run that need more than one line: torque ripple and the carrier-torque oscillation."""

from __future__ import annotations

import math

import numpy as np

from workbench.errors import InputError
from workbench.results import Results
from workbench.signals import dominant_orders


def torque_ripple_pct(t, x, trend_s: float = 0.01) -> float:
    """Torque ripple, %: half the peak-to-peak of ``x`` about its 10 ms running mean, relative to its mean.

    The running mean takes out the slow changes of the operating point (the
    speed loop settling after the ramp), which are not ripple; the cogging and
    mesh orders (kHz at 2400 rpm) stay in.
    """
    fs = (len(t) - 1) / (t[-1] - t[0])
    n = max(1, int(round(trend_s * fs)))
    if len(x) < 3 * n or not np.mean(x):
        return math.nan
    trend = np.convolve(x, np.ones(n) / n, mode="same")
    r = (x - trend)[n:-n]
    return float(100.0 * 0.5 * np.ptp(r) / abs(np.mean(x)))


def carrier_oscillation(res: Results, window_s: float = 0.02, n_orders: int = 4) -> dict:
    """Largest carrier-torque oscillation and the strongest orders of the carrier torque.

    ``carrier_torque_Nm_p2p_max``: the largest peak-to-peak of the carrier
    torque in any ``window_s`` window (after 0.25 s, once the load has
    settled); ``resonance_time_s``: the centre of that window;
    ``dominant_orders_carrier``: the ``n_orders`` strongest orders of the
    carrier torque with respect to the PMSM (ring) speed, from computed
    order tracking over the run (order 0 and slow orders < 5 left out).
    """
    t, x = res.time("carrier.torque"), res["carrier.torque"]
    fs = (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 else 0.0
    n = max(2, int(round(window_s * fs)))
    start = int(np.searchsorted(t, 0.25))
    if len(t) - start < 2 * n:
        return {}
    w = np.lib.stride_tricks.sliding_window_view(x[start:], n)[:: max(1, n // 4)]
    p2p = np.ptp(w, axis=1)
    k = int(np.argmax(p2p))
    out: dict[str, object] = {
        "carrier_torque_Nm_p2p_max": float(p2p[k]),
        "resonance_time_s": float(t[start + k * max(1, n // 4) + n // 2]),
    }
    try:
        angle = res.on_grid_of("ring.angle", "carrier.torque")
        orders, _ = dominant_orders(t, x - np.mean(x), angle, n=n_orders, min_order=5.0)
        out["dominant_orders_carrier"] = [float(round(o, 1)) for o in orders]
    except InputError:
        pass
    return out
