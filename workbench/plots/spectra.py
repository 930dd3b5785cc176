"""Spectrogram and Campbell diagram plots.

Both functions draw on a given matplotlib ``Axes`` (or a new figure) and return
``(fig, ax)``; they never call ``plt.show``. Time in s, frequency in Hz, speed
in rpm on the axes (converted with :mod:`workbench.units`).
"""

from __future__ import annotations

import numpy as np

from workbench import signals
from workbench.errors import InputError
from workbench.units import rad_s_to_rpm


def _axes(ax):
    if ax is None:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
        return fig, ax
    return ax.figure, ax


def _label_line(ax, x, y, text, x_max, y_max, color):
    """Write ``text`` at the last point of a line that lies inside the plot."""
    inside = np.nonzero((y <= y_max) & (x <= x_max) & np.isfinite(y))[0]
    if inside.size:
        i = inside[-1]
        ax.annotate(
            text,
            (x[i], y[i]),
            xytext=(-3, 3),
            textcoords="offset points",
            color=color,
            fontsize=8,
            ha="right",
            va="bottom",
        )


MAX_LINE_POINTS = 20000
"""Most points an order line of a spectrogram figure is drawn with."""
MAX_COLUMNS = 2000
"""Most time columns a spectrogram figure draws (more than a figure has pixels across)."""


def display_grid(t_s, f_Hz, db, f_top: float, max_columns: int = MAX_COLUMNS):
    """What a spectrogram figure draws: the rows up to ``f_top`` (one beyond, so the band is filled) and, for a
    long run, at most ``max_columns`` columns, each the peak (dB) of the columns it stands for (a peak stays
    visible). A figure's memory then does not grow with the run's length."""
    rows = min(len(f_Hz), int(np.searchsorted(f_Hz, f_top, "right")) + 1)
    f_Hz, db = f_Hz[:rows], db[:rows]
    n = len(t_s)
    if n > max_columns:
        group = -(-n // max_columns)
        m = n // group * group
        t_s = t_s[:m].reshape(-1, group).mean(axis=1)
        db = db[:, :m].reshape(rows, -1, group).max(axis=2)
    return t_s, f_Hz, db


def plot_spectrogram(
    spec: signals.Spectrogram,
    ax=None,
    order_lines=None,
    f_max=None,
    title=None,
    dynamic_range_dB: float = 80.0,
    cmap: str = "viridis",
):
    """Plot a spectrogram in dB: time (s) on x, frequency (Hz) on y.

    Parameters
    ----------
    spec : Spectrogram
        From :func:`workbench.signals.spectrogram`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default a new figure.
    order_lines : (t_s, speed_rad_s, orders), optional
        Shaft time (s), speed (rad/s) and the orders whose lines
        ``f = order |omega| / (2 pi)`` are drawn and labelled.
    f_max : float, optional
        Upper frequency limit, Hz (default the top of the spectrogram).
    title : str, optional
        Axes title.
    dynamic_range_dB : float
        Colour scale spans this many dB below the maximum.
    cmap : str
        Colour map.

    Returns
    -------
    fig, ax
    """
    if not isinstance(spec, signals.Spectrogram):
        raise InputError("spec", f"expected a Spectrogram, got {type(spec).__name__}")
    f_top = float(spec.f_Hz[-1]) if f_max is None else float(f_max)
    if not f_top > 0:
        raise InputError("f_max", f"expected a positive frequency in Hz, got {f_max!r}")
    fig, ax = _axes(ax)
    db = spec.db()
    v_max = float(np.max(db))
    t_s, f_Hz, db = display_grid(spec.t_s, spec.f_Hz, db, f_top)
    mesh = ax.pcolormesh(
        t_s,
        f_Hz,
        db,
        shading="nearest",
        cmap=cmap,
        vmin=v_max - dynamic_range_dB,
        vmax=v_max,
        rasterized=True,
    )
    unit = spec.unit or "unit"
    cbar = fig.colorbar(mesh, ax=ax)
    cbar.set_label(f"{spec.scaling} amplitude, dB re {spec.db_ref:g} {unit}")
    if order_lines is not None:
        try:
            t_o, w_o, orders = order_lines
        except (TypeError, ValueError):
            raise InputError("order_lines", "expected a tuple (t_s, speed_rad_s, orders)") from None
        t_o = np.asarray(t_o, dtype=float)
        orders = np.atleast_1d(np.asarray(orders, dtype=float))
        lines = signals.order_lines(w_o, orders)
        if lines.shape[1] != t_o.size:
            raise InputError("order_lines", "expected t_s and speed_rad_s of the same length")
        step = max(1, t_o.size // MAX_LINE_POINTS)  # a line of a long run: every step-th point is plenty
        for k, f in zip(orders, lines):
            ax.plot(t_o[::step], f[::step], color="w", lw=0.8, ls="--", alpha=0.9)
            _label_line(ax, t_o, f, f"{k:g}", spec.t_s[-1], f_top, "w")
    ax.set_xlim(spec.t_s[0], spec.t_s[-1])
    ax.set_ylim(0.0, f_top)
    ax.set_xlabel("time, s")
    ax.set_ylabel("frequency, Hz")
    if title:
        ax.set_title(title)
    return fig, ax


def plot_campbell(camp: signals.Campbell, ax=None, title=None, f_max=None, mark_crossings: bool = True):
    """Plot a Campbell diagram: frequency (Hz) over shaft speed (rpm).

    Parameters
    ----------
    camp : Campbell
        From :func:`workbench.signals.campbell`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default a new figure.
    title : str, optional
        Axes title.
    f_max : float, optional
        Upper frequency limit, Hz (default 1.5 x the top of the eigenfrequency band).
    mark_crossings : bool
        Mark and annotate the predicted crossings (speed in rpm).

    Returns
    -------
    fig, ax
    """
    if not isinstance(camp, signals.Campbell):
        raise InputError("camp", f"expected a Campbell, got {type(camp).__name__}")
    fig, ax = _axes(ax)
    n_rpm = rad_s_to_rpm(camp.speeds_rad_s)
    f_top = 1.5 * float(np.max(camp.f0_high_Hz)) if f_max is None else float(f_max)
    if camp.is_band:
        ax.fill_between(n_rpm, camp.f0_low_Hz, camp.f0_high_Hz, color="tab:red", alpha=0.2, label="eigenfrequency band")
    else:
        ax.plot(n_rpm, camp.f0_low_Hz, color="tab:red", lw=1.5, label="eigenfrequency")
    for k, f in zip(camp.orders, camp.f_Hz):
        (line,) = ax.plot(n_rpm, f, lw=1.0)
        x_end = n_rpm[-1] if n_rpm[-1] > n_rpm[0] else n_rpm[0]
        order_sel = np.argsort(n_rpm)
        _label_line(ax, n_rpm[order_sel], f[order_sel], f"{k:g}", x_end, f_top, line.get_color())
    if mark_crossings and camp.crossings:
        xs = [rad_s_to_rpm(c.speed_rad_s) for c in camp.crossings]
        ys = [c.f_Hz for c in camp.crossings]
        ax.plot(xs, ys, "o", mfc="none", color="k", ms=6, label="crossings")
        for c, x, y in zip(camp.crossings, xs, ys):
            ax.annotate(
                f"{c.order:g}: {x:.0f} rpm",
                (x, y),
                xytext=(0, 6),
                textcoords="offset points",
                fontsize=7,
                rotation=90,
                ha="center",
                va="bottom",
            )
    ax.set_xlim(min(n_rpm[0], n_rpm[-1]), max(n_rpm[0], n_rpm[-1]))
    ax.set_ylim(0.0, f_top)
    ax.set_xlabel("shaft speed, rpm")
    ax.set_ylabel("frequency, Hz")
    ax.legend(loc="lower right", fontsize=8)
    if title:
        ax.set_title(title)
    return fig, ax
