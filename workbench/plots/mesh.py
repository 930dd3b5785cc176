"""Plot of a gear-mesh stiffness table (like Fig. 8 of Franck et al., Energies 2021).

Draws on a given matplotlib ``Axes`` (or a new figure) and returns
``(fig, ax)``; never calls ``plt.show`` and uses no pyplot state, so it works
with the Agg backend. Mesh phase in degrees (converted with
:mod:`workbench.units`), stiffness in N/m.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import InputError
from workbench.maps.mesh_stiffness import MeshStiffnessTable
from workbench.units import rad_to_deg


def _axes(ax):
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(8, 4.5), constrained_layout=True)
        return fig, fig.add_subplot()
    return ax.figure, ax


def _default_loads(table: MeshStiffnessTable, n: int = 5) -> np.ndarray:
    """Up to ``n`` loads of the table's axis, spread evenly over its index."""
    idx = np.unique(np.linspace(0, table.load.size - 1, min(n, table.load.size)).round().astype(int))
    return table.load[idx]


def plot_mesh_stiffness(table: MeshStiffnessTable, ax=None, loads=None, n_points: int = 721, title: str | None = None):
    """Stiffness curves over one mesh period for several loads.

    Parameters
    ----------
    table : MeshStiffnessTable
        The table to show.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default a new figure.
    loads : array_like, optional
        Normal loads [N] of the curves; default up to five loads of the
        table's axis.
    n_points : int
        Points per curve over the period (the table is interpolated).
    title : str, optional
        Axes title (default "Mesh stiffness over one mesh period").

    Returns
    -------
    fig, ax
    """
    if loads is None:
        loads = _default_loads(table)
    loads = np.atleast_1d(np.asarray(loads, dtype=float))
    if loads.size == 0:
        raise InputError("loads", "give at least one load to plot")
    fig, ax = _axes(ax)
    phi = np.linspace(0.0, table.period, int(n_points))
    for f in loads:
        ax.plot(rad_to_deg(phi), table.evaluate(phi, f), label=f"F_N = {f:.4g} N")
    ax.set_xlim(0.0, rad_to_deg(table.period))
    ax.set_xlabel("mesh phase (deg, 360 deg = one mesh period)")
    ax.set_ylabel("mesh stiffness along line of action (N/m)")
    ax.set_title(title or "Mesh stiffness over one mesh period")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, title="normal load", title_fontsize=8)
    return fig, ax
