"""Validation of tabulated data: grid axes and table values.

Shared by every table the workbench reads or generates (mesh stiffness over
mesh angle and load, PMSM flux and torque maps over i_d, i_q and rotor angle),
so that bad data always fails the same way, naming the field.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from workbench.errors import InputError


def check_axis(name: str, values, *, min_points: int = 2, period: float | None = None) -> np.ndarray:
    """Return ``values`` as a float array after checking it is a valid grid axis.

    Parameters
    ----------
    name : str
        Field name used in the error message (e.g. ``"mesh_stiffness.angle"``).
    values : array_like
        1-D axis values, strictly increasing, finite.
    min_points : int
        Smallest number of grid points accepted.
    period : float, optional
        If given, the axis must cover one period: it starts at ``values[0]``
        and its last point is ``values[0] + period`` (the periodic end point,
        whose table row must equal the first) or lies inside
        ``[values[0], values[0] + period)``.

    Raises
    ------
    InputError
        If the axis is not 1-D, too short, not finite, not strictly
        increasing, or does not fit the period.
    """
    a = np.asarray(values, dtype=float)
    if a.ndim != 1:
        raise InputError(name, f"axis must be 1-D, got shape {a.shape}")
    if a.size < min_points:
        raise InputError(name, f"axis needs at least {min_points} points, got {a.size}")
    if not np.all(np.isfinite(a)):
        raise InputError(name, "axis holds NaN or infinite values")
    steps = np.diff(a)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0))
        raise InputError(
            name,
            f"axis must be strictly increasing; value {a[k + 1]!r} at index {k + 1} follows {a[k]!r}",
        )
    if period is not None:
        if period <= 0:
            raise InputError(name, f"period must be > 0, got {period!r}")
        span = a[-1] - a[0]
        if span > period * (1.0 + 1e-9):
            raise InputError(name, f"periodic axis spans {span!r}, more than one period {period!r}")
    return a


def check_values(name: str, values, shape: tuple[int, ...]) -> np.ndarray:
    """Return table ``values`` as a float array after checking shape and finiteness.

    Raises
    ------
    InputError
        If the shape differs from ``shape`` (the lengths of the axes, in
        order) or any value is NaN or infinite.
    """
    v = np.asarray(values, dtype=float)
    if v.shape != tuple(shape):
        raise InputError(name, f"table has shape {v.shape}, expected {tuple(shape)} (axis lengths)")
    bad = ~np.isfinite(v)
    if np.any(bad):
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(name, f"table holds {int(bad.sum())} NaN or infinite values (first at index {idx})")
    return v


def periodic_key(x, period: float):
    """``x`` wrapped into ``[0, period)`` (CasADi), for a periodic table's look-up or a reported angle.

    ``x − period·floor(x / period)``, moved by one period where rounding left it a hair outside
    (two selects): one inlined floor instead of the two exact ``fmod`` calls of
    ``fmod(fmod(x, P) + P, P)``, whose cost in glibc grows with |x| / P (a mesh phase passes 1e5 rad
    within seconds of a run; the calls were 4.5 % of the start-up's compiled time,
    docs/performance.md). It differs from the exact remainder by a rounding error of x itself
    (≈ 1e-16 |x|).
    """
    r = x - period * ca.floor(x / period)
    r = ca.if_else(r < 0, r + period, r)
    return ca.if_else(r >= period, r - period, r)


def lookup_modes(*axes) -> list[str]:
    """CasADi interpolant ``lookup_mode`` per axis: ``"exact"`` (O(1) floored division) for
    uniform axes, ``"binary"`` search otherwise. CasADi's default for short axes is a
    linear scan, which dominated the cost of the drivetrain's right-hand side."""
    modes = []
    for a in axes:
        a = np.asarray(a, dtype=float)
        d = np.diff(a)
        modes.append("exact" if d.size and np.allclose(d, d[0], rtol=1e-9, atol=0.0) else "binary")
    return modes


def piecewise_linear(x, xs: np.ndarray, ys: np.ndarray):
    """The line through ``(xs, ys)`` at ``x`` (CasADi), extended beyond the ends with the end slopes.

    Written as a sum of ramps, ``y_0 + s_0 (x − x_0) + Σ_i (s_i − s_{i−1}) max(x − x_i, 0)``:
    exact at the points, no lookup, and it generates plain C. Clamp ``x`` first to hold the
    end values instead. ``xs`` strictly increasing (:func:`check_axis`), ``ys`` of its length.
    """
    slopes = np.diff(ys) / np.diff(xs)
    y = ys[0] + slopes[0] * (x - xs[0])
    for i in range(1, len(slopes)):
        y = y + (slopes[i] - slopes[i - 1]) * ca.fmax(x - xs[i], 0.0)
    return y
