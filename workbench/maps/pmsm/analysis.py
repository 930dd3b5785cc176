"""Torque over one revolution from PMSM maps: order spectrum, ripple, mean torque, current for a torque."""

from __future__ import annotations

import math

import numpy as np

from workbench.errors import InputError
from workbench.maps.pmsm.table import PmsmMaps


def periods_per_revolution(maps: PmsmMaps) -> int:
    """Number of map periods in one mechanical revolution (60 for p = 10)."""
    n = 2.0 * math.pi / maps.period
    if abs(n - round(n)) > 1e-6:
        raise InputError("period", f"one revolution is {n:.6g} map periods, not an integer")
    return int(round(n))


def torque_spectrum(maps: PmsmMaps, i_d: float, i_q: float, *, method: str = "linear", n_samples: int | None = None):
    """Order spectrum of T over one mechanical revolution at fixed currents.

    T is sampled at the map's own angles (``method="linear"``: interpolation in the
    currents only, so the angle samples are the table values; the axis must then be
    uniform) or at ``n_samples`` equidistant angles of one period with the chosen
    interpolation, and repeated over the revolution.

    Returns
    -------
    orders : numpy.ndarray
        Orders per mechanical revolution (0, N, 2N, ... with N map periods a rev).
    amplitudes : numpy.ndarray
        Single-sided peak amplitudes [N m]; ``amplitudes[0]`` is the mean torque.
    phases : numpy.ndarray
        Phase [rad] of ``amplitudes * cos(order * theta + phase)``, theta measured
        from ``maps.theta[0]``.
    """
    nper = periods_per_revolution(maps)
    if n_samples is None:
        steps = np.diff(np.concatenate((maps.theta, [maps.theta0 + maps.period])))
        if np.max(steps) - np.min(steps) > 1e-9 * maps.period:
            n_samples = 4 * maps.theta.size
    if n_samples is None:
        th = maps.theta
    else:
        th = maps.theta0 + maps.period * np.arange(n_samples) / n_samples
    T = maps.evaluate(i_d, i_q, th, method=method)["T"]
    n = th.size
    C = np.fft.rfft(T) / n
    amp = np.abs(C) * 2.0
    amp[0] = np.abs(C[0])
    if n % 2 == 0:
        amp[-1] = np.abs(C[-1])
    orders = np.arange(C.size) * nper
    return orders, amp, np.angle(C)


def torque_ripple(maps: PmsmMaps, i_d: float, i_q: float, **kw) -> dict:
    """Torque ripple at fixed currents.

    Returns a dict with ``mean`` [N m], ``peak_to_peak`` [N m] (of the trigonometric
    interpolant of the samples, evaluated 16 times finer), ``half_pp_rel`` =
    peak_to_peak / 2 / |mean| [-] (the ripple figure used for the paper's "0.5 %"),
    ``rms_rel`` = RMS of the alternating part / |mean| [-], and ``orders``,
    ``amplitudes`` [N m] as :func:`torque_spectrum`.
    """
    orders, amp, ph = torque_spectrum(maps, i_d, i_q, **kw)
    x = np.linspace(0.0, 2.0 * math.pi, 16 * 2 * orders.size, endpoint=False)
    k = np.arange(orders.size)
    wave = (amp[1:, None] * np.cos(k[1:, None] * x[None, :] + ph[1:, None])).sum(axis=0)
    mean = float(amp[0] * np.sign(np.cos(ph[0])))
    pp = float(np.max(wave) - np.min(wave))
    rms = float(np.sqrt(np.mean(wave**2)))
    return {
        "mean": mean,
        "peak_to_peak": pp,
        "half_pp_rel": pp / 2.0 / abs(mean),
        "rms_rel": rms / abs(mean),
        "orders": orders,
        "amplitudes": amp,
    }


def mean_torque(maps: PmsmMaps, i_d: float, i_q: float) -> float:
    """Angle-averaged torque [N m] at fixed currents (linear interpolation in i)."""
    return float(np.mean(maps.evaluate(i_d, i_q, maps.theta, method="linear")["T"]))


def iq_for_torque(maps: PmsmMaps, torque: float, i_d: float = 0.0) -> float:
    """q current [A] whose angle-averaged table torque at ``i_d`` is ``torque`` [N m]."""
    from scipy.optimize import brentq

    f = lambda iq: mean_torque(maps, i_d, iq) - torque  # noqa: E731
    lo, hi = float(maps.i_q[0]), float(maps.i_q[-1])
    if f(lo) * f(hi) > 0:
        raise InputError("torque", f"{torque!r} N m is not reached inside i_q = [{lo:g}, {hi:g}] A")
    return float(brentq(f, lo, hi, xtol=1e-10))
