"""Time-series figures of transient results (speeds in rpm and torques in N m at the edge)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from workbench.results import Results  # noqa: E402
from workbench.units import rad_s_to_rpm  # noqa: E402


def plot_channels(
    results: Results,
    channels: dict[str, str],
    *,
    ax=None,
    ylabel: str,
    title: str,
    to_rpm: bool = False,
    max_points: int = 20000,
):
    """Plot channels over time.

    Parameters
    ----------
    results : Results
    channels : dict
        Channel name → legend label.
    ylabel, title : str
        Axis label (with unit) and title.
    to_rpm : bool
        Convert rad/s to rpm for display.
    max_points : int
        Decimate long records for drawing (every k-th sample; min/max
        envelopes are not needed for these smooth drawings).
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.5))
    for name, label in channels.items():
        y, t = results[name], results.time(name)  # a channel stored at a lower rate has its own times
        step = max(1, len(t) // max_points)
        ax.plot(t[::step], (rad_s_to_rpm(y) if to_rpm else y)[::step], label=label, lw=1.0)
    ax.set_xlabel("time t in s")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return ax


def save_figure(fig, path) -> None:
    """Save and close a figure (PNG, 130 dpi); tight layout unless it has a layout engine of its own."""
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def figure(n_rows: int = 1, n_cols: int = 1, size=(7.5, 3.5)):
    """A new figure with a grid of axes, sized per axis."""
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(size[0] * n_cols, size[1] * n_rows), squeeze=False)
    return fig, np.ravel(axes)
