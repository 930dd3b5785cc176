r"""Flux-linkage and torque maps of a PMSM over (i_d, i_q, theta): the table and its interpolation.

The edq model (paper Sec. 3, eqs. 5-7) reads the machine from tables over d
current, q current and rotor angle, as an electromagnetic FEM exports them, and
from the precomputed partial derivatives of the flux linkages.
Table layout (Simscape "FEM-Parameterized PMSM" style)
------------------------------------------------------
Three axes, all strictly increasing:

* ``i_d`` [A], length ``n_id`` -- d-axis current (amplitude-invariant dq transform),
* ``i_q`` [A], length ``n_iq`` -- q-axis current,
* ``theta`` [rad], length ``n_theta`` -- **mechanical** rotor angle over one period
  of the map. The default period is 60 deg electrical, ``2*pi/(6*p)`` mechanical
  (p pole pairs; 20 poles: p = 10, period 6 deg mechanical). The d axis is aligned
  with the magnet flux, and the electrical angle is ``theta_el = p * theta``.

and three tables of shape ``(n_id, n_iq, n_theta)`` (index order = axis order, i.e.
``psi_d[i, j, k] = psi_d(i_d[i], i_q[j], theta[k])``):

* ``psi_d`` [Wb], ``psi_q`` [Wb] -- dq flux linkages (amplitude-invariant),
* ``T`` [N m] -- electromagnetic torque on the rotor, positive in the direction of
  increasing ``theta`` (motor convention).

The angle axis may be open (``theta[-1] < theta[0] + period``; the table then
continues periodically) or closed (``theta[-1] == theta[0] + period``, whose last
layer must equal the first; it is dropped on loading). Inside a
:class:`PmsmMaps` the angle axis is always stored open.

Partial-derivative tables (paper eq. 6)
---------------------------------------
With ``psi = psi(i_d, i_q, theta)`` the voltage equation
``u = R i + d psi/dt + omega_el A psi`` becomes

    u = R i + L_diff di/dt + dpsi/dtheta * omega + omega_el A psi,
    L_diff = [[dpsi_d/di_d, dpsi_d/di_q], [dpsi_q/di_d, dpsi_q/di_q]],

so ``di/dt = L_diff^-1 (u - R i - omega_el A psi - dpsi/dtheta * omega)`` with
``A = [[0, -1], [1, 0]]`` and ``omega = dtheta/dt`` (mechanical, rad/s),
``omega_el = p * omega``. The six partials are computed once on the grid by
central differences (``numpy.gradient``: second-order central differences inside,
second-order one-sided at the current-axis ends, non-uniform spacing allowed); along
``theta`` the table is extended periodically by one layer on each side, so the
difference is central everywhere. ``dpsi/dtheta`` is per mechanical radian [Wb/rad].
A user may pass exact partial tables instead (``partials=``).

Interpolation
-------------
:meth:`PmsmMaps.casadi` and :meth:`PmsmMaps.casadi_function` evaluate all nine tables
with one CasADi B-spline (``method="bspline"``, cubic, not-a-knot along the
currents, *periodic* along theta, coefficients fitted by scipy -- identical to
``casadi.interpolant(..., "bspline")`` but built in milliseconds instead of minutes)
or with ``casadi.interpolant(..., "linear")``. A B-spline is zero outside its knots,
so the currents are always clamped to the grid (``fmin``/``fmax``) and theta is
wrapped into ``[theta[0], theta[0] + period)`` (:func:`~workbench.maps.axes.periodic_key`, correct for
negative angles). The clamp distances ``clamp_id = i_d - clamp(i_d)`` and ``clamp_iq`` [A]
(signed; zero inside the grid) are returned so that a caller can count clamping.
:meth:`PmsmMaps.evaluate` is the numpy/scipy reference of the same interpolation.

"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np
from scipy.interpolate import NdBSpline, RegularGridInterpolator, make_interp_spline

from workbench.errors import InputError
from workbench.maps.axes import check_axis, check_values, lookup_modes, periodic_key

TABLE_NAMES = ("psi_d", "psi_q", "T")
"""Names of the tabulated quantities (Wb, Wb, N m)."""

PARTIAL_NAMES = (
    "dpsid_did",
    "dpsid_diq",
    "dpsiq_did",
    "dpsiq_diq",
    "dpsid_dtheta",
    "dpsiq_dtheta",
)
"""Names of the partial-derivative tables (H, H, H, H, Wb/rad, Wb/rad)."""

OUTPUT_NAMES = TABLE_NAMES + PARTIAL_NAMES
"""Interpolated outputs of :meth:`PmsmMaps.casadi` / :meth:`PmsmMaps.evaluate`."""

CLAMP_NAMES = ("clamp_id", "clamp_iq")
"""Signed clamp distances (A) also returned by the evaluation methods."""

_METHODS = ("bspline", "linear")


def default_period(pole_pairs: int) -> float:
    """Map period [rad mechanical]: 60 deg electrical = ``2*pi/(6*p)``."""
    return 2.0 * math.pi / (6.0 * pole_pairs)


def check_pole_pairs(p) -> int:
    """``p`` as a whole number of pole pairs in 1 ... :data:`MAX_POLE_PAIRS`, or an :class:`InputError`."""
    if isinstance(p, bool):
        raise InputError("pole_pairs", f"must be a positive integer, got {p!r}")
    try:
        pi = int(p)
    except (TypeError, ValueError, OverflowError):
        raise InputError("pole_pairs", f"must be a positive integer, got {p!r}") from None
    if pi != p or not 1 <= pi <= MAX_POLE_PAIRS:
        raise InputError("pole_pairs", f"must be a whole number in 1 ... {MAX_POLE_PAIRS}, got {p!r}")
    return pi


MAX_POLE_PAIRS = 1000
"""Far above any machine (a large direct-drive generator has some hundred); beyond it a value is a mistake."""


def _wrap_np(theta, theta0: float, period: float) -> np.ndarray:
    r = np.fmod(np.asarray(theta, dtype=float) - theta0, period)
    r = np.fmod(r + period, period)
    return theta0 + r


def _grad_periodic(values: np.ndarray, theta: np.ndarray, period: float) -> np.ndarray:
    """Central differences along the last axis of a periodic table (open axis)."""
    th = np.concatenate(([theta[-1] - period], theta, [theta[0] + period]))
    v = np.concatenate((values[..., -1:], values, values[..., :1]), axis=-1)
    return np.gradient(v, th, axis=-1)[..., 1:-1]


class PmsmMaps:
    """Flux-linkage and torque tables of a PMSM over (i_d, i_q, theta).

    Parameters
    ----------
    i_d, i_q : array_like
        Current axes [A], strictly increasing, at least 2 points.
    theta : array_like
        Mechanical rotor angle axis [rad] over one map period, open or closed
        (see module docstring).
    psi_d, psi_q : array_like
        d/q flux linkage tables [Wb], shape ``(len(i_d), len(i_q), len(theta))``.
    T : array_like
        Torque table [N m], same shape.
    pole_pairs : int
        Number of pole pairs p (20 poles: 10).
    period : float, optional
        Map period [rad mechanical]; default ``2*pi/(6*p)`` (60 deg electrical).
    partials : dict, optional
        Exact partial-derivative tables (keys :data:`PARTIAL_NAMES`, same shape as
        the tables after the angle axis is opened); default central differences.
    name : str
        Field prefix used in error messages.

    Attributes
    ----------
    i_d, i_q, theta : numpy.ndarray
        Axes (theta open: ``theta[-1] < theta[0] + period``).
    psi_d, psi_q, T : numpy.ndarray
        Tables, shape :attr:`shape`.
    partials : dict[str, numpy.ndarray]
        The six partial-derivative tables (:data:`PARTIAL_NAMES`).
    pole_pairs : int
    period : float
    """

    def __init__(
        self, i_d, i_q, theta, psi_d, psi_q, T, pole_pairs, period=None, *, partials=None, name: str = "pmsm_maps"
    ):
        self.name = name
        self.pole_pairs = check_pole_pairs(pole_pairs)
        if period is None:
            period = default_period(self.pole_pairs)
        try:
            period = float(period)
        except (TypeError, ValueError):
            raise InputError(f"{name}.period", f"must be a number, got {period!r}") from None
        if not (math.isfinite(period) and period > 0):
            raise InputError(f"{name}.period", f"must be finite and > 0, got {period!r}")
        self.period = period
        self.i_d = check_axis(f"{name}.i_d", i_d, min_points=2)
        self.i_q = check_axis(f"{name}.i_q", i_q, min_points=2)
        th = check_axis(f"{name}.theta", theta, min_points=2, period=period)
        shape = (self.i_d.size, self.i_q.size, th.size)
        tabs = {k: check_values(f"{name}.{k}", v, shape) for k, v in (("psi_d", psi_d), ("psi_q", psi_q), ("T", T))}
        closed = abs(th[-1] - th[0] - period) <= 1e-9 * period
        if closed:
            if th.size < 3:
                raise InputError(f"{name}.theta", "a closed periodic axis needs at least 3 points")
            for k, v in tabs.items():
                scale = max(float(np.max(np.abs(v))), 1e-300)
                err = float(np.max(np.abs(v[..., -1] - v[..., 0])))
                if err > 1e-6 * scale:
                    raise InputError(
                        f"{name}.{k}",
                        f"theta axis is closed (last point = first + period) but the last "
                        f"angle layer differs from the first by up to {err:.3g} "
                        f"({err / scale:.2g} of the table's maximum); it must repeat it",
                    )
            th = th[:-1]
            tabs = {k: v[..., :-1] for k, v in tabs.items()}
        gap = th[0] + period - th[-1]
        max_step = float(np.max(np.diff(th))) if th.size > 1 else period
        if gap > 2.0 * max_step * (1.0 + 1e-9):
            raise InputError(
                f"{name}.theta",
                f"axis does not cover one period {period!r} rad: the wrap-around step "
                f"{gap!r} is more than twice the largest step {max_step!r}",
            )
        self.theta = th
        self.psi_d = tabs["psi_d"]
        self.psi_q = tabs["psi_q"]
        self.T = tabs["T"]
        if partials is None:
            self.partials = self._central_partials()
        else:
            missing = [k for k in PARTIAL_NAMES if k not in partials]
            if missing:
                raise InputError(f"{name}.partials", f"missing tables {missing}")
            self.partials = {k: check_values(f"{name}.partials.{k}", partials[k], self.shape) for k in PARTIAL_NAMES}
        self._functions: dict[str, ca.Function] = {}
        self._np_interp: dict[str, Any] = {}

    # ------------------------------------------------------------------ basics
    @property
    def shape(self) -> tuple[int, int, int]:
        """``(n_id, n_iq, n_theta)`` with the open angle axis."""
        return (self.i_d.size, self.i_q.size, self.theta.size)

    @property
    def theta0(self) -> float:
        """First angle of the map [rad]."""
        return float(self.theta[0])

    def tables(self) -> dict[str, np.ndarray]:
        """All nine tables (:data:`OUTPUT_NAMES`) as a dict."""
        out = {"psi_d": self.psi_d, "psi_q": self.psi_q, "T": self.T}
        out.update(self.partials)
        return out

    def wrap_theta(self, theta) -> np.ndarray:
        """Wrap mechanical angles [rad] into ``[theta[0], theta[0] + period)``."""
        return _wrap_np(theta, self.theta0, self.period)

    def _central_partials(self) -> dict[str, np.ndarray]:
        g = {}
        for k, v in (("psid", self.psi_d), ("psiq", self.psi_q)):
            g[f"d{k}_did"] = np.gradient(v, self.i_d, axis=0, edge_order=2 if self.i_d.size > 2 else 1)
            g[f"d{k}_diq"] = np.gradient(v, self.i_q, axis=1, edge_order=2 if self.i_q.size > 2 else 1)
            g[f"d{k}_dtheta"] = _grad_periodic(v, self.theta, self.period)
        return {k: g[k] for k in PARTIAL_NAMES}

    def __repr__(self) -> str:
        return (
            f"PmsmMaps(shape={self.shape}, i_d=[{self.i_d[0]:g}, {self.i_d[-1]:g}] A, "
            f"i_q=[{self.i_q[0]:g}, {self.i_q[-1]:g}] A, period={self.period:.6g} rad, "
            f"pole_pairs={self.pole_pairs})"
        )

    # ----------------------------------------------------------- interpolation
    def _stack(self) -> np.ndarray:
        t = self.tables()
        return np.stack([t[k] for k in OUTPUT_NAMES], axis=0)  # (9, n_id, n_iq, n_theta)

    def _closed_theta(self):
        th = np.concatenate((self.theta, [self.theta0 + self.period]))
        v = self._stack()
        return th, np.concatenate((v, v[..., :1]), axis=-1)

    def _spline(self):
        """Tensor-product B-spline data: knots, degrees, coefficients (9, n1, n2, n3)."""
        if "spline" not in self._np_interp:
            th, c = self._closed_theta()
            knots, degrees = [], []
            for ax, grid in enumerate((self.i_d, self.i_q)):
                k = int(min(3, grid.size - 1))
                s = make_interp_spline(grid, c, k=k, axis=ax + 1)  # not-a-knot
                c = np.moveaxis(s.c, 0, ax + 1)
                knots.append(np.asarray(s.t, dtype=float))
                degrees.append(k)
            # Periodic along theta. scipy's periodic fit is slow for many columns, so
            # fit the unit vectors once (the fit is linear in the data) and apply
            # that coefficient operator to all columns.
            n = self.theta.size
            k = int(min(3, n - 1))
            eye = np.eye(n)
            s = make_interp_spline(th, np.vstack((eye, eye[:1])), k=k, bc_type="periodic")
            c = np.tensordot(c[..., :n], s.c, axes=([3], [1]))  # (9, n1, n2, n_coef)
            knots.append(np.asarray(s.t, dtype=float))
            degrees.append(k)
            self._np_interp["spline"] = (knots, degrees, np.ascontiguousarray(c))
        return self._np_interp["spline"]

    def _hi_eff(self, axis: np.ndarray, method: str) -> float:
        # A B-spline is zero AT its last knot (half-open support): stay inside.
        if method == "bspline":
            return float(axis[-1] - 1e-12 * (axis[-1] - axis[0]))
        return float(axis[-1])

    def casadi_function(self, method: str = "bspline") -> ca.Function:
        """CasADi Function ``(i_d [A], i_q [A], theta [rad]) -> tables``.

        Outputs (scalars, in this order): :data:`OUTPUT_NAMES` (``psi_d``, ``psi_q`` [Wb],
        ``T`` [N m], ``dpsid_did``, ``dpsid_diq``, ``dpsiq_did``, ``dpsiq_diq`` [H],
        ``dpsid_dtheta``, ``dpsiq_dtheta`` [Wb/rad]) then :data:`CLAMP_NAMES`
        (``clamp_id``, ``clamp_iq`` [A]: input minus clamped input). Built once per
        method and cached; it holds an MX B-spline node (do not ``expand``).

        Parameters
        ----------
        method : {"bspline", "linear"}
        """
        if method not in _METHODS:
            raise InputError("method", f"must be one of {_METHODS}, got {method!r}")
        if method in self._functions:
            return self._functions[method]
        i_d = ca.MX.sym("i_d")
        i_q = ca.MX.sym("i_q")
        theta = ca.MX.sym("theta")
        d_lo, d_hi = float(self.i_d[0]), float(self.i_d[-1])
        q_lo, q_hi = float(self.i_q[0]), float(self.i_q[-1])
        id_c = ca.fmin(ca.fmax(i_d, d_lo), self._hi_eff(self.i_d, method))
        iq_c = ca.fmin(ca.fmax(i_q, q_lo), self._hi_eff(self.i_q, method))
        clamp_id = i_d - ca.fmin(ca.fmax(i_d, d_lo), d_hi)
        clamp_iq = i_q - ca.fmin(ca.fmax(i_q, q_lo), q_hi)
        P = self.period
        th_w = self.theta0 + periodic_key(theta - self.theta0, P)
        x = ca.vertcat(id_c, iq_c, th_w)
        m = len(OUTPUT_NAMES)
        if method == "bspline":
            knots, degrees, c = self._spline()
            y = ca.bspline(x, ca.DM(c.ravel(order="F")), [list(k) for k in knots], degrees, m, {})
        else:
            th, v = self._closed_theta()
            f = ca.interpolant(
                f"{self.name}_lin",
                "linear",
                [self.i_d, self.i_q, th],
                v.ravel(order="F"),
                {"lookup_mode": lookup_modes(self.i_d, self.i_q, th)},
            )
            y = f(x)
        outs = [y[i] for i in range(m)] + [clamp_id, clamp_iq]
        fun = ca.Function(
            f"{self.name}_{method}", [i_d, i_q, theta], outs, ["i_d", "i_q", "theta"], list(OUTPUT_NAMES + CLAMP_NAMES)
        )
        self._functions[method] = fun
        return fun

    def casadi(self, i_d, i_q, theta, method: str = "bspline") -> dict:
        """Interpolated tables as CasADi expressions.

        Parameters
        ----------
        i_d, i_q : MX or float
            Currents [A] (clamped to the grid inside).
        theta : MX or float
            Mechanical rotor angle [rad], any value (wrapped inside).
        method : {"bspline", "linear"}

        Returns
        -------
        dict
            Keys :data:`OUTPUT_NAMES` and :data:`CLAMP_NAMES`, values MX (or DM for
            numeric inputs).
        """
        fun = self.casadi_function(method)
        res = fun(i_d, i_q, theta)
        return {k: res[i] for i, k in enumerate(OUTPUT_NAMES + CLAMP_NAMES)}

    def evaluate(self, i_d, i_q, theta, method: str = "linear") -> dict[str, np.ndarray]:
        """Numpy/scipy reference of :meth:`casadi` (same clamping, wrapping, spline).

        Inputs broadcast against each other; returns a dict of arrays of the
        broadcast shape with keys :data:`OUTPUT_NAMES` and :data:`CLAMP_NAMES`.
        """
        if method not in _METHODS:
            raise InputError("method", f"must be one of {_METHODS}, got {method!r}")
        a, b, t = np.broadcast_arrays(np.asarray(i_d, float), np.asarray(i_q, float), np.asarray(theta, float))
        shp = a.shape
        a, b, t = a.ravel(), b.ravel(), t.ravel()
        a_c = np.clip(a, self.i_d[0], self._hi_eff(self.i_d, method))
        b_c = np.clip(b, self.i_q[0], self._hi_eff(self.i_q, method))
        t_w = self.wrap_theta(t)
        pts = np.column_stack((a_c, b_c, t_w))
        if method == "bspline":
            if "nd" not in self._np_interp:
                knots, degrees, c = self._spline()
                self._np_interp["nd"] = NdBSpline(
                    tuple(knots), np.moveaxis(c, 0, -1), tuple(degrees), extrapolate=False
                )
            vals = self._np_interp["nd"](pts)
        else:
            if "lin" not in self._np_interp:
                th, v = self._closed_theta()
                self._np_interp["lin"] = RegularGridInterpolator(
                    (self.i_d, self.i_q, th), np.moveaxis(v, 0, -1), method="linear"
                )
            vals = self._np_interp["lin"](pts)
        out = {k: vals[:, i].reshape(shp) for i, k in enumerate(OUTPUT_NAMES)}
        out["clamp_id"] = (a - np.clip(a, self.i_d[0], self.i_d[-1])).reshape(shp)
        out["clamp_iq"] = (b - np.clip(b, self.i_q[0], self.i_q[-1])).reshape(shp)
        return out

    def arrays(self) -> dict:
        """The axes, tables, ``pole_pairs`` and ``period`` (SI) as a dict (what the files hold)."""
        return {
            "i_d": self.i_d,
            "i_q": self.i_q,
            "theta": self.theta,
            "psi_d": self.psi_d,
            "psi_q": self.psi_q,
            "T": self.T,
            "pole_pairs": self.pole_pairs,
            "period": self.period,
        }
