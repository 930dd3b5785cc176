"""Plots of PMSM flux/torque maps, like the paper's Fig. 7.

* :func:`plot_torque_map` -- |T| over i_d and mechanical rotor angle at a fixed i_q
  (Fig. 7a),
* :func:`plot_torque_orders` -- Fourier decomposition of T over one mechanical
  revolution at fixed currents, orders per revolution on the x axis (Fig. 7b).

Both draw on a given matplotlib ``Axes`` (or a new figure) and return ``(fig, ax)``;
they never call ``plt.show``. Currents in A, torque in N m, angles shown in degrees
mechanical (converted with :mod:`workbench.units`).
"""

from __future__ import annotations

import numpy as np

from workbench.maps.pmsm import PmsmMaps, torque_spectrum
from workbench.units import rad_to_deg


def _axes(ax):
    if ax is None:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
        return fig, ax
    return ax.figure, ax


def plot_torque_map(
    maps: PmsmMaps,
    i_q: float,
    ax=None,
    *,
    normalise: bool = False,
    periods: int = 1,
    cmap: str = "viridis",
    title: str | None = None,
):
    """|T| over i_d (x) and mechanical rotor angle (y) at a fixed q current.

    Parameters
    ----------
    maps : PmsmMaps
    i_q : float
        q current [A] (interpolated linearly between the map's i_q points).
    ax : matplotlib Axes, optional
    normalise : bool
        Show i_d / max|i_d| and |T| / max|T| (as the paper's normalised figure).
    periods : int
        Number of map periods to show along the angle.
    """
    fig, ax = _axes(ax)
    n = maps.theta.size
    th = maps.theta0 + maps.period * np.arange(periods * n + 1) / n
    I, TH = np.meshgrid(maps.i_d, th, indexing="ij")
    T = np.abs(maps.evaluate(I, i_q, TH, method="linear")["T"])
    x = maps.i_d
    xlabel = r"$i_\mathrm{d}$ in A"
    clabel = r"$|T|$ in N m"
    if normalise:
        x = x / np.max(np.abs(maps.i_d))
        T = T / max(float(np.max(T)), 1e-300)
        xlabel = r"$i_\mathrm{d}\,/\,\max|i_\mathrm{d}|$"
        clabel = r"$|T|\,/\,\max|T|$"
    mesh = ax.pcolormesh(x, rad_to_deg(th), T.T, shading="gouraud", cmap=cmap)
    fig.colorbar(mesh, ax=ax, label=clabel)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("mechanical rotor angle in deg")
    ax.set_title(title if title is not None else f"PMSM torque at i_q = {i_q:g} A")
    return fig, ax


def plot_torque_orders(
    maps: PmsmMaps,
    i_d: float,
    i_q: float,
    ax=None,
    *,
    max_order: int | None = None,
    include_mean: bool = False,
    relative: bool = False,
    log: bool = False,
    title: str | None = None,
):
    """Order spectrum of T over one mechanical revolution at fixed currents.

    Bars of single-sided peak amplitudes [N m] (or relative to the mean with
    ``relative=True``) over orders per revolution; the mean (order 0) is left out
    unless ``include_mean``. See :func:`workbench.maps.pmsm.torque_spectrum`.
    """
    fig, ax = _axes(ax)
    orders, amp, _ = torque_spectrum(maps, i_d, i_q)
    mean = amp[0]
    sel = np.ones(orders.size, bool) if include_mean else orders > 0
    if max_order is not None:
        sel &= orders <= max_order
    o, a = orders[sel], amp[sel]
    ylabel = "amplitude in N m"
    if relative:
        a = a / max(mean, 1e-300) * 100.0
        ylabel = "amplitude in % of mean torque"
    step = orders[1] - orders[0] if orders.size > 1 else 1
    ax.bar(o, a, width=0.6 * step)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("order per mechanical revolution")
    ax.set_ylabel(ylabel)
    ax.set_title(
        title if title is not None else f"PMSM torque orders at i_d = {i_d:g} A, i_q = {i_q:g} A (mean {mean:.4g} N m)"
    )
    return fig, ax
