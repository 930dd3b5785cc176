"""Gear mesh stiffness: ISO 6336-1 method B values, the mesh-period shape and the 2-D table.

The paper's stiffness table (Franck et al. 2021, Fig. 8) is not published, so
it is generated from the gear geometry:

1. **ISO 6336-1:2019, method B** (clause 9, identical in the 2006 edition)
   gives the single stiffness ``c'`` of one tooth pair and the mean mesh
   stiffness ``c_gamma_alpha`` per unit face width, with the low-load law
   below 100 N/mm.
2. **Shape over one mesh period**: the total length of the contact lines of
   the pair (exact for a helical pair from ``eps_alpha`` and ``eps_beta``),
   scaled so that its mean over the period is the ISO mean mesh stiffness.
3. :class:`MeshStiffnessTable`: values over (mesh phase, load), linearly
   interpolated, in numpy (reference) and in CasADi (for the models).

Units: SI inside. Stiffness per unit face width is in N/m² (N per m of face
width per m of deflection); ISO prints N/(mm µm) = 1e9 N/m² (see
:data:`N_PER_MM_UM`). The total mesh stiffness along the line of action is
``c * b`` in N/m.

Mesh phase ``phi``: one mesh period (one base pitch of travel along the line
of action) is ``2 pi`` of mesh phase; ``phi = 0`` when a tooth pair enters
contact at the start of the path of contact (point A) at the front end of the
face width.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from workbench.checks import is_real
from workbench.components.gear_geometry import GearGeometry
from workbench.errors import InputError, check_magic, reading
from workbench.maps.axes import check_axis, check_values, lookup_modes, periodic_key
from workbench.units import DEG_TO_RAD, RAD_TO_DEG

N_PER_MM_UM = 1.0e9
"""1 N/(mm µm), the ISO 6336 unit of stiffness per face width, in N/m²."""

REFERENCE_LINE_LOAD = 1.0e5
"""100 N/mm in N/m: above this line load ``F_t K_A / b`` ISO uses the full stiffness."""

MESH_PERIOD = 2.0 * math.pi
"""One mesh period in mesh phase [rad]."""

# ISO 6336-1:2019, Table 8 (2006: Table 9): coefficients C1..C9 of q' [mm µm/N].
ISO_Q_COEFFICIENTS = (
    0.04723,  # C1
    0.15551,  # C2 / z_n1
    0.25791,  # C3 / z_n2
    -0.00635,  # C4 x1
    -0.11654,  # C5 x1 / z_n1
    -0.00193,  # C6 x2
    -0.24188,  # C7 x2 / z_n2
    0.00529,  # C8 x1^2
    0.00182,  # C9 x2^2
)

MESH_STIFFNESS_CORRECTION = 0.8
"""C_M, ISO 6336-1 correction factor (theory vs. measurement) for solid gears."""


# --------------------------------------------------------------------------
# ISO 6336-1 method B
# --------------------------------------------------------------------------
def _pinion_first(pair: GearGeometry) -> tuple[float, float, float, float]:
    """``(z_n1, z_n2, x1, x2)`` in ISO order: 1 = pinion (smaller gear).

    For an internal pair the pinion is the external gear and ``z_n2 = inf``
    (see :func:`theoretical_single_stiffness`).
    """
    if pair.internal:
        return pair.virtual_teeth1, math.inf, pair.x1, pair.x2
    if pair.z1 <= pair.z2:
        return pair.virtual_teeth1, pair.virtual_teeth2, pair.x1, pair.x2
    return pair.virtual_teeth2, pair.virtual_teeth1, pair.x2, pair.x1


def minimum_flexibility(z_n1: float, z_n2: float, x1: float, x2: float) -> float:
    """ISO 6336-1 ``q'``, minimum flexibility of a tooth pair [mm µm/N].

    ::

        q' = C1 + C2/z_n1 + C3/z_n2 + C4 x1 + C5 x1/z_n1
             + C6 x2 + C7 x2/z_n2 + C8 x1^2 + C9 x2^2

    with the coefficients :data:`ISO_Q_COEFFICIENTS` (ISO 6336-1:2019,
    method B, Table 8). Gear 1 is the pinion. ``z_n2 = inf`` drops the
    ``1/z_n2`` terms (internal gear, or a rack).
    """
    c1, c2, c3, c4, c5, c6, c7, c8, c9 = ISO_Q_COEFFICIENTS
    inv_zn2 = 0.0 if math.isinf(z_n2) else 1.0 / z_n2
    return (
        c1 + c2 / z_n1 + c3 * inv_zn2 + c4 * x1 + c5 * x1 / z_n1 + c6 * x2 + c7 * x2 * inv_zn2 + c8 * x1**2 + c9 * x2**2
    )


def theoretical_single_stiffness(pair: GearGeometry) -> float:
    """Theoretical single stiffness ``c'_th = 1 / q'`` [N/m²].

    ISO 6336-1:2019 method B, for solid steel spur gears with the basic rack
    of ISO 53, evaluated at the virtual tooth numbers
    ``z_n = z / (cos^2(beta_b) cos(beta))`` of the pinion (gear 1, fewer
    teeth) and wheel.

    Internal gears: ISO 6336-1 says to evaluate the formula with
    ``z_n2 = infinity`` for the internal gear (the ring tooth is treated like a
    rack tooth), keeping its profile shift ``x2`` (ISO 21771 sign) in the
    ``C6`` and ``C9`` terms. This is what is done here, and it reproduces the
    KISSsoft report used in the tests (planet–ring c' = 13.289 N/(mm µm),
    ours 13.284) whereas the signed ``z_n2 = -56`` would give 15.3.
    """
    z_n1, z_n2, x1, x2 = _pinion_first(pair)
    q = minimum_flexibility(z_n1, z_n2, x1, x2)
    if q <= 0.0:
        raise InputError("gear_pair", f"ISO 6336 flexibility q' = {q!r} <= 0: outside the formula's range")
    return N_PER_MM_UM / q


def basic_rack_factor(alpha_n: float, dedendum: float = 1.25) -> float:
    """ISO 6336-1 basic rack factor ``C_B`` [-].

    ``C_B = (1 + 0.5 (1.2 - h_fP/m_n)) (1 - 0.02 (20° - alpha_Pn)[°])``;
    for the standard rack (``h_fP/m_n = 1.25``, 20°) ``C_B = 0.975``.

    Parameters
    ----------
    alpha_n : float
        Normal pressure angle of the basic rack [rad].
    dedendum : float
        Dedendum coefficient ``h_fP/m_n`` of the basic rack [-].
    """
    alpha_deg = alpha_n * RAD_TO_DEG
    return (1.0 + 0.5 * (1.2 - dedendum)) * (1.0 - 0.02 * (20.0 - alpha_deg))


ISO_LOAD_EXPONENT = 0.25
"""ISO 6336-1's exponent of the low-load law."""


def low_load_factor(line_load: float, floor: float = 1.0e3, exponent=ISO_LOAD_EXPONENT):
    """Low-load factor on the stiffness [-]: ``min(1, (max(w, floor) / 100 N/mm)^a)``.

    ISO 6336-1 gives ``a = 0.25`` for ``w = F_t K_A / b < 100 N/mm``; a
    calibration may free ``a`` (a measured map's steeper or flatter light-load
    stiffness). ``exponent`` may be a CasADi symbol (the line load is a number),
    so a calibration NLP can differentiate the law.

    Parameters
    ----------
    line_load : float
        ``w = F_t K_A / b`` [N/m] (``F_t``: transverse tangential load at the
        reference circle).
    floor : float
        Smallest line load used in the law [N/m] (default 1 N/mm, factor
        0.316 for ISO's exponent). ISO gives no lower limit; without one the
        stiffness would vanish at zero load, which no table or model can use.
        This floor is an assumption of the workbench, not of ISO.
    exponent : float or casadi symbol
        ``a`` (ISO: 0.25), in [0, 1).
    """
    if floor <= 0.0:
        raise InputError("line_load_floor", f"must be > 0 N/m, got {floor!r}")
    if is_real(exponent) and not 0.0 <= exponent < 1.0:
        raise InputError("load_exponent", f"expected a number in [0, 1) (ISO: 0.25), got {exponent!r}")
    w = max(float(line_load), floor)
    if w >= REFERENCE_LINE_LOAD:
        return 1.0 + 0.0 * exponent
    return (w / REFERENCE_LINE_LOAD) ** exponent


def single_stiffness(
    pair: GearGeometry,
    *,
    C_M: float = MESH_STIFFNESS_CORRECTION,
    C_R: float = 1.0,
    C_B: float | None = None,
    dedendum: float = 1.25,
) -> float:
    """Single stiffness ``c' = c'_th C_M C_R C_B cos(beta)`` [N/m²] (full load, >= 100 N/mm).

    ISO 6336-1:2019 method B. ``C_M = 0.8`` (correction factor), ``C_R = 1``
    for solid gear blanks (give ISO's rim value for thin rims), ``C_B`` from
    :func:`basic_rack_factor` unless given.
    """
    if C_B is None:
        C_B = basic_rack_factor(pair.alpha_n, dedendum)
    for name, v in (("C_M", C_M), ("C_R", C_R), ("C_B", C_B)):
        if not (math.isfinite(v) and v > 0.0):
            raise InputError(name, f"must be a finite number > 0, got {v!r}")
    return theoretical_single_stiffness(pair) * C_M * C_R * C_B * math.cos(pair.beta)


def mesh_stiffness_from_single(c_single: float, eps_alpha: float) -> float:
    """Mean mesh stiffness ``c_gamma_alpha = c' (0.75 eps_alpha + 0.25)`` [units of ``c_single``].

    ISO 6336-1:2019 method B (stated for ``eps_alpha >= 1.2``; ISO allows up
    to 10 % less for spur gears with ``eps_alpha < 1.2``, not applied here).
    """
    return c_single * (0.75 * eps_alpha + 0.25)


def mesh_stiffness(pair: GearGeometry, **factors) -> float:
    """Mean mesh stiffness per unit face width ``c_gamma_alpha`` [N/m²] at full load.

    ``factors`` go to :func:`single_stiffness` (``C_M``, ``C_R``, ``C_B``,
    ``dedendum``).
    """
    return mesh_stiffness_from_single(single_stiffness(pair, **factors), pair.eps_alpha)


def total_stiffness(c_per_width: float, b: float) -> float:
    """Stiffness along the line of action [N/m] from a value per face width: ``c b``."""
    return c_per_width * b


def tangential_load(normal_load, pair: GearGeometry):
    """Transverse tangential load at the reference circle ``F_t = F_N cos(alpha_n) cos(beta)`` [N]."""
    return np.asarray(normal_load, dtype=float) * math.cos(pair.alpha_n) * math.cos(pair.beta)


def normal_load(tangential, pair: GearGeometry):
    """Normal load along the line of action ``F_N = F_t / (cos(alpha_n) cos(beta))`` [N]."""
    return np.asarray(tangential, dtype=float) / (math.cos(pair.alpha_n) * math.cos(pair.beta))


# --------------------------------------------------------------------------
# Shape over one mesh period
# --------------------------------------------------------------------------
def contact_line_length(
    phi,
    eps_alpha: float,
    eps_beta: float,
    b: float = 1.0,
    beta_b: float = 0.0,
    tooth_profile: Callable | None = None,
    n_face: int = 400,
):
    """Total length of the contact lines of a helical pair over the mesh phase [m].

    In the plane of action (coordinates: ``u`` along the path of contact in
    base pitches, ``y`` across the face width as a fraction of ``b``) tooth
    pair ``j`` touches along the line ``u = theta + j - eps_beta y`` with
    ``theta = phi / 2pi``; it is in contact where ``0 <= u <= eps_alpha``.
    Its length is ``b / cos(beta_b)`` times the part of ``y in [0, 1]``
    inside, so::

        L(phi) = b / cos(beta_b) * sum_j | {y in [0,1] : 0 <= theta + j - eps_beta y <= eps_alpha} |

    The mean over a period is ``eps_alpha b / cos(beta_b)`` exactly. For a
    spur pair (``eps_beta = 0``) ``L`` is a square wave between
    ``floor(eps_alpha)`` and ``ceil(eps_alpha)`` tooth pairs.

    Parameters
    ----------
    phi : array_like
        Mesh phase [rad].
    eps_alpha, eps_beta : float
        Transverse contact ratio and overlap ratio [-].
    b : float
        Face width [m]; ``beta_b`` base helix angle [rad].
    tooth_profile : callable, optional
        Weight ``f(s)`` of a contact line element at the relative position
        ``s = u / eps_alpha`` in [0, 1] along the path of contact (e.g. a
        single-tooth stiffness that is lower at tip and root). Default: 1
        (analytic). With a profile the face width is integrated with the
        midpoint rule on ``n_face`` points.
    """
    theta = np.mod(np.asarray(phi, dtype=float) / MESH_PERIOD, 1.0)
    teeth = range(-1, int(math.ceil(eps_alpha + eps_beta)) + 2)  # pairs that can touch
    total = np.zeros_like(theta)
    if tooth_profile is None:
        for j in teeth:
            u = theta + j
            if eps_beta > 0.0:
                lo = np.clip((u - eps_alpha) / eps_beta, 0.0, 1.0)
                hi = np.clip(u / eps_beta, 0.0, 1.0)
                total += hi - lo
            else:
                total += ((u >= 0.0) & (u < eps_alpha)).astype(float)
    else:
        y = (np.arange(n_face) + 0.5) / n_face
        for j in teeth:
            u = theta[..., None] + j - eps_beta * y
            inside = (u >= 0.0) & (u < eps_alpha)
            s = np.clip(u / eps_alpha, 0.0, 1.0)
            total += np.where(inside, np.asarray(tooth_profile(s), dtype=float), 0.0).mean(axis=-1)
    return total * b / math.cos(beta_b)


def stiffness_shape(phi, pair: GearGeometry, tooth_profile: Callable | None = None):
    """Angle shape of the mesh stiffness, normalised to mean 1 over one period [-].

    ``L(phi) / mean(L)`` with ``L`` from :func:`contact_line_length`. The
    mean of a weighted profile is taken on a fine grid (4096 points).
    """
    args = (pair.eps_alpha, pair.eps_beta, pair.b, pair.beta_b, tooth_profile)
    if tooth_profile is None:
        mean = pair.eps_alpha * pair.b / math.cos(pair.beta_b)
    else:
        fine = np.arange(4096) * MESH_PERIOD / 4096
        mean = float(np.mean(contact_line_length(fine, *args)))
    return contact_line_length(phi, *args) / mean


# --------------------------------------------------------------------------
# The table
# --------------------------------------------------------------------------
class MeshStiffnessTable:
    """Mesh stiffness over (mesh phase, load), one mesh period, linearly interpolated.

    Parameters
    ----------
    angle : array_like, shape (n_angle,)
        Mesh phase [rad], strictly increasing, starting at 0, covering one
        period ``2 pi``: either without the end point (last < 2 pi) or with it
        (last = 2 pi, and then the last row must equal the first).
    load : array_like, shape (n_load,)
        Normal load per mesh along the line of action ``F_N`` [N], strictly
        increasing, >= 0, at least 2 points.
    values : array_like, shape (n_angle, n_load)
        Stiffness along the line of action [N/m], finite and > 0.

    Raises
    ------
    InputError
        Field ``mesh_stiffness.angle``, ``mesh_stiffness.load`` or
        ``mesh_stiffness.values`` for a bad axis, a bad shape, a value that is
        not finite or not > 0, or a non-periodic table.

    Notes
    -----
    Interpolation is bilinear on the grid; the angle is wrapped into
    ``[0, 2 pi)`` and the load is clamped to ``[load[0], load[-1]]``.
    """

    period = MESH_PERIOD

    def __init__(self, angle, load, values):
        a = check_axis("mesh_stiffness.angle", angle, period=self.period)
        if abs(a[0]) > 1e-12:
            raise InputError("mesh_stiffness.angle", f"angle axis must start at 0 rad, got {a[0]!r}")
        load_axis = check_axis("mesh_stiffness.load", load)
        if load_axis[0] < 0.0:
            raise InputError("mesh_stiffness.load", f"load axis must be >= 0 N, got {load_axis[0]!r}")
        v = check_values("mesh_stiffness.values", values, (a.size, load_axis.size))
        if np.any(v <= 0.0):
            idx = tuple(int(i) for i in np.argwhere(v <= 0.0)[0])
            raise InputError(
                "mesh_stiffness.values",
                f"stiffness must be > 0 N/m; {int((v <= 0).sum())} values are not (first at index {idx})",
            )
        self._includes_end = abs(a[-1] - self.period) <= 1e-9 * self.period
        if self._includes_end:
            a[-1] = self.period
            if not np.allclose(v[0], v[-1], rtol=1e-9, atol=0.0):
                k = int(np.argmax(~np.isclose(v[0], v[-1], rtol=1e-9, atol=0.0)))
                raise InputError(
                    "mesh_stiffness.values",
                    "table is not periodic: the angle axis includes the end point 2*pi but the "
                    f"last row differs from the first (load index {k}: {v[-1, k]!r} vs {v[0, k]!r})",
                )
        self.angle = a
        self.load = load_axis
        self.values = v
        self._interpolant = None

    # ------------------------------------------------------------- helpers
    @property
    def includes_end_point(self) -> bool:
        """True if the angle axis ends at 2 pi (its row repeating the first)."""
        return self._includes_end

    def _closed(self) -> tuple[np.ndarray, np.ndarray]:
        """Angle axis ending at 2 pi and the values with the periodic row appended."""
        if self._includes_end:
            return self.angle, self.values
        return np.append(self.angle, self.period), np.vstack([self.values, self.values[:1]])

    def wrap(self, phi):
        """Mesh phase wrapped into ``[0, 2 pi)`` (numpy)."""
        w = np.mod(np.asarray(phi, dtype=float), self.period)
        return np.where(w >= self.period, 0.0, w)

    # ------------------------------------------------------------- numpy
    def evaluate(self, phi, load):
        """Stiffness [N/m] at mesh phase ``phi`` [rad] and load [N] (numpy reference).

        Bilinear interpolation; ``phi`` is wrapped, ``load`` clamped. Inputs
        broadcast against each other.
        """
        ang, val = self._closed()
        phi_w, f = np.broadcast_arrays(self.wrap(phi), np.clip(np.asarray(load, float), self.load[0], self.load[-1]))
        i = np.clip(np.searchsorted(ang, phi_w, side="right") - 1, 0, ang.size - 2)
        k = np.clip(np.searchsorted(self.load, f, side="right") - 1, 0, self.load.size - 2)
        ta = (phi_w - ang[i]) / (ang[i + 1] - ang[i])
        tl = (f - self.load[k]) / (self.load[k + 1] - self.load[k])
        return (
            (1 - ta) * (1 - tl) * val[i, k]
            + ta * (1 - tl) * val[i + 1, k]
            + (1 - ta) * tl * val[i, k + 1]
            + ta * tl * val[i + 1, k + 1]
        )

    def mean_stiffness(self, load):
        """Mesh-period average of the stiffness at ``load`` [N] (load clamped) [N/m].

        Exact mean of the piecewise-linear interpolant over one period
        (trapezoidal rule on the closed angle grid).
        """
        ang, val = self._closed()
        column_means = np.trapezoid(val, ang, axis=0) / self.period
        f = np.clip(np.asarray(load, dtype=float), self.load[0], self.load[-1])
        return np.interp(f, self.load, column_means)

    # ------------------------------------------------------------- casadi
    def _casadi_interpolant(self):
        if self._interpolant is None:
            import casadi as ca

            ang, val = self._closed()
            self._interpolant = ca.interpolant(
                "mesh_stiffness",
                "linear",
                [ang.tolist(), self.load.tolist()],
                val.ravel(order="F").tolist(),
                {"lookup_mode": lookup_modes(ang, self.load)},
            )
        return self._interpolant

    def casadi(self, phi, load):
        """CasADi expressions for the stiffness at ``(phi, load)``.

        Parameters
        ----------
        phi, load : casadi.MX (scalar) or float
            Mesh phase [rad] (any value, wrapped into one period with
            :func:`~workbench.maps.axes.periodic_key`, correct for negative
            angles) and load [N] (clamped to the grid with ``fmin``/``fmax``).

        Returns
        -------
        (c, clamp_low, clamp_high) : casadi.MX
            ``c`` stiffness [N/m] from ``casadi.interpolant(..., 'linear')``;
            ``clamp_low = max(load[0] - load, 0)`` and
            ``clamp_high = max(load - load[-1], 0)`` [N], how far the load lies
            outside the grid, so a caller can count clamping.
        """
        import casadi as ca

        p = self.period
        phi_w = periodic_key(phi, p)
        load_c = ca.fmin(ca.fmax(load, float(self.load[0])), float(self.load[-1]))
        c = self._casadi_interpolant()(ca.vertcat(phi_w, load_c))
        clamp_low = ca.fmax(float(self.load[0]) - load, 0.0)
        clamp_high = ca.fmax(load - float(self.load[-1]), 0.0)
        return c, clamp_low, clamp_high

    def _column_interpolant(self):
        """CasADi 1-D interpolant over the mesh phase giving the whole load row: c(φ, load[i]) for every i."""
        if getattr(self, "_columns", None) is None:
            import casadi as ca

            ang, val = self._closed()
            self._columns = ca.interpolant(
                "mesh_stiffness_rows",
                "linear",
                [ang.tolist()],
                val.ravel(order="C").tolist(),
                {"lookup_mode": lookup_modes(ang)},
            )
        return self._columns

    def check_own_load_keying(self) -> None:
        """Check that the table can be keyed by the mesh's own force.

        With ``F = c(φ, F) δ`` the force must grow with the deflection: the
        deflection at each load grid point, ``load[i] / c(φ, load[i])``, must
        increase with ``i`` at every grid phase (true for the ISO low-load
        law, c ∝ F^0.25).

        Raises
        ------
        InputError
            ``mesh_stiffness.values`` if it does not (the stiffness grows too
            fast with the load for a unique force–deflection law).
        """
        defl = self.load[None, :] / self.values
        bad = np.diff(defl, axis=1) <= 0.0
        if np.any(bad):
            i, k = (int(v) for v in np.argwhere(bad)[0])
            raise InputError(
                "mesh_stiffness.values",
                "stiffness grows too fast with the load to key the table by the mesh's own force: "
                f"load/stiffness must increase with the load, but at angle index {i} it does not between "
                f"loads {self.load[k]!r} and {self.load[k + 1]!r} N",
            )

    def own_load_force(self, phi, compression):
        """Elastic force solving ``F = c(φ, F) · compression`` (numpy reference of :meth:`casadi_own_load`).

        ``compression`` in m (>= 0), F in N. Exact for the bilinear table:
        on the load segment i, c is linear in F, so F = (c_i − s_i F_i) δ /
        (1 − s_i δ). Beyond the load axis the stiffness is clamped.
        """
        phi_w, d = np.broadcast_arrays(self.wrap(phi), np.asarray(compression, dtype=float))
        ang, val = self._closed()
        rows = np.stack([np.interp(phi_w, ang, val[:, i]) for i in range(self.load.size)], axis=-1)
        return self._solve_own_load(rows, d)[0]

    def casadi_own_load(self, phi, compression):
        """CasADi form of :meth:`own_load_force`: (F, clamp) with the clamp distance in N.

        ``phi`` is wrapped into one period; ``compression`` (m) must be >= 0.
        The clamp is how far F lies outside the load axis (the stiffness is
        then the one at the nearest end of the axis).
        """

        return self.casadi_own_load_secant(phi, compression)[::2]

    def casadi_own_load_secant(self, phi, compression):
        """As :meth:`casadi_own_load`, also giving the secant stiffness F / compression (N/m).

        Returns (F, secant, clamp). At zero compression the secant is the
        stiffness at the first load point (its limit), so no second table
        look-up is needed.
        """
        import casadi as ca

        key = periodic_key(phi, self.period)
        rows = self._column_interpolant()(key)
        rows = [rows[i] for i in range(self.load.size)]
        force, clamp = self._solve_own_load_counted(rows, key, compression)
        secant = ca.if_else(compression > 0, force / ca.fmax(compression, 1e-300), rows[0])
        return force, secant, clamp

    def _solve_own_load_counted(self, rows, key, d):
        """The CasADi form of :meth:`_solve_own_load`: the load segment counted, its coefficients looked up.

        On load segment i the force is ``a_i d / (1 − b_i d)`` with ``b_i`` the slope dc/dF and
        ``a_i = c_i − b_i F_i`` (below the axis a = c_0, above it a = c_last, b = 0: the clamped
        stiffness). Segment i holds from the deflection ``F_i / c_i`` on, tested as ``d c_i >= F_i``
        (c_i > 0, ``rows``: c at the phase ``key`` and each load point). Those deflections grow with
        i at every phase (:meth:`check_own_load_keying` at the grid phases, and between them both
        sides of ``F_i c_{i+1} < F_{i+1} c_i`` are linear in φ), so the segment is the number k of
        tests that hold. a and b are linear in φ between grid phases, as c is: they are interpolated
        from their own table, one block per k (:meth:`_coefficient_interpolant`), at ``k L + key``.
        Selecting them segment by segment with CasADi's ``if_else`` (both branches evaluated) took
        115 operations more per mesh (docs/performance.md).
        """
        import casadi as ca

        F = self.load
        k = 0.0 * d
        for i in range(F.size):
            k = k + (d * rows[i] >= F[i])
        interp, block = self._coefficient_interpolant()
        ab = interp(k * block + key)
        force = ab[0] * d / (1.0 - ab[1] * d)
        clamp = ca.fmax(F[0] - force, 0.0) * (d > 0) + ca.fmax(force - F[-1], 0.0)
        return force, clamp

    def own_load_coefficients(self) -> np.ndarray:
        """``(a, b)`` of the own-load force ``a d / (1 − b d)`` at the closed grid phases, per load segment k.

        Shape (n_load + 1, n_phase, 2): k = 0 below the load axis (a = c_0, b = 0), k = i + 1 on the
        segment from load point i to i + 1 (b = the slope dc/dF, a = c_i − b F_i), k = n_load beyond
        the axis (a = c_last, b = 0)."""
        _, val = self._closed()
        F = self.load
        n = F.size
        out = np.zeros((n + 1, val.shape[0], 2))
        out[0, :, 0] = val[:, 0]
        for i in range(n - 1):
            slope = (val[:, i + 1] - val[:, i]) / (F[i + 1] - F[i])
            out[i + 1, :, 0] = val[:, i] - slope * F[i]
            out[i + 1, :, 1] = slope
        out[n, :, 0] = val[:, n - 1]
        return out

    def _coefficient_interpolant(self):
        """CasADi 1-D interpolant of :meth:`own_load_coefficients` over ``k L + φ`` and the block length L.

        The blocks lie one after the other on one axis, L = the closed phase axis' end plus its
        first step apart, so a uniform phase axis gives a uniform axis (O(1) look-up); a phase in
        [0, period) stays inside its block.

        Raises
        ------
        InputError
            A table that cannot be keyed by its own load (:meth:`check_own_load_keying`): the count
            would not be the segment."""
        if getattr(self, "_coefficients", None) is None:
            import casadi as ca

            self.check_own_load_keying()
            ang, _ = self._closed()
            block = float(ang[-1] + (ang[1] - ang[0]))
            coef = self.own_load_coefficients()
            axis = (np.arange(coef.shape[0])[:, None] * block + ang[None, :]).ravel()
            self._coefficients = (
                ca.interpolant(
                    "mesh_own_load_coefficients",
                    "linear",
                    [axis.tolist()],
                    coef.reshape(-1, 2).ravel(order="C").tolist(),
                    {"lookup_mode": lookup_modes(axis)},
                ),
                block,
            )
        return self._coefficients

    def _solve_own_load(self, rows, d):
        """numpy piecewise solution (the reference of :meth:`_solve_own_load_counted`): every
        segment's force, the last segment reached kept; ``rows`` is c at each load grid point (last axis)."""
        F = self.load
        n = F.size
        c = [rows[..., i] for i in range(n)]
        defl = [F[i] / c[i] for i in range(n)]  # deflection at which the force reaches load[i]
        force = c[0] * d  # below the axis: stiffness of the first load point (clamped)
        for i in range(n - 1):
            s_i = (c[i + 1] - c[i]) / (F[i + 1] - F[i])
            seg = (c[i] - s_i * F[i]) * d / (1.0 - s_i * d)
            force = np.where(d >= defl[i], seg, force)
        force = np.where(d >= defl[n - 1], c[n - 1] * d, force)  # above the axis: clamped
        clamp = np.maximum(F[0] - force, 0.0) * (d > 0) + np.maximum(force - F[-1], 0.0)
        return force, clamp

    def own_load_energy(self, phi, compression):
        """Elastic energy ``V = ∫₀^δ F(φ, s) ds`` (J) of the own-load spring (numpy reference of
        :meth:`casadi_own_load_energy`); ``compression`` δ in m (>= 0)."""
        phi_w, d = np.broadcast_arrays(self.wrap(phi), np.asarray(compression, dtype=float))
        ang, val = self._closed()
        rows = np.stack([np.interp(phi_w, ang, val[:, i]) for i in range(self.load.size)], axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return self._own_load_energy(rows, d, np)

    def casadi_own_load_energy(self, phi, compression):
        """CasADi form of :meth:`own_load_energy`: exact for the bilinear table (closed form per load segment)."""
        import casadi as ca

        p = self.period
        rows = self._column_interpolant()(periodic_key(phi, p))
        return self._own_load_energy([rows[i] for i in range(self.load.size)], compression, ca)

    def _own_load_energy(self, rows, d, lib):
        """``∫₀^d F ds`` piecewise: F = c_0 s below the axis, ``a s / (1 − b s)`` on load segment i
        (``a = c_i − b F_i``, b its slope dc/dF), ``c_last s`` beyond the axis (clamped)."""
        F = self.load
        n = F.size
        c = [rows[..., i] for i in range(n)] if lib is np else rows
        where = np.where if lib is np else (lambda m, a, b: lib.if_else(m, a, b))
        fmin = np.minimum if lib is np else lib.fmin
        fmax = np.maximum if lib is np else lib.fmax
        log1p = np.log1p if lib is np else lib.log1p
        defl = [F[i] / c[i] for i in range(n)]

        def linear(c_, lo, hi):  # ∫ c s ds
            return 0.5 * c_ * (hi**2 - lo**2)

        def rational(a, b, lo, hi):  # ∫ a s / (1 − b s) ds = (a / b²) (−b s − ln(1 − b s)); series for small b s
            small = lib.fabs(b * hi) < 1e-2 if lib is not np else np.abs(b * hi) < 1e-2
            b_log = where(small, 1.0, b)

            def exact(s_):
                return (a / b_log**2) * (-b_log * s_ - log1p(-b_log * s_))

            def series(s_):
                return a * (s_**2 / 2 + b * s_**3 / 3 + b**2 * s_**4 / 4 + b**3 * s_**5 / 5 + b**4 * s_**6 / 6)

            return where(small, series(hi) - series(lo), exact(hi) - exact(lo))

        V = linear(c[0], 0.0 * d, fmin(d, defl[0]))
        for i in range(n - 1):
            b = (c[i + 1] - c[i]) / (F[i + 1] - F[i])
            lo, hi = fmin(d, defl[i]), fmin(d, defl[i + 1])
            V = V + rational(c[i] - b * F[i], b, lo, hi)
        return V + linear(c[n - 1], defl[n - 1], fmax(d, defl[n - 1]))

    # ------------------------------------------------------------- variants and I/O
    def scaled(self, factor: float) -> MeshStiffnessTable:
        """A copy with all stiffness values multiplied by ``factor`` (> 0)."""
        f = float(factor)
        if not (math.isfinite(f) and f > 0.0):
            raise InputError("factor", f"scale factor must be a finite number > 0, got {factor!r}")
        return MeshStiffnessTable(self.angle.copy(), self.load.copy(), self.values * f)

    def save_npz(self, path) -> None:
        """Save as ``.npz`` with arrays ``angle`` [rad], ``load`` [N], ``values`` [N/m]."""
        np.savez(path, angle=self.angle, load=self.load, values=self.values)

    @classmethod
    def from_npz(cls, path) -> MeshStiffnessTable:
        """Load a table saved by :meth:`save_npz` (arrays ``angle``, ``load``, ``values``, SI)."""
        with reading(path, "mesh-stiffness table"):
            check_magic(path, b"PK\x03\x04", "NPZ archive")
            with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as data:
                missing = [k for k in ("angle", "load", "values") if k not in data]
                if missing:
                    raise InputError("mesh_stiffness.npz", f"{path}: missing array(s) {missing}")
                return cls(data["angle"], data["load"], data["values"])

    @classmethod
    def from_csv(cls, path, angle_unit: str = "rad", load_unit: str = "N") -> MeshStiffnessTable:
        """Read a table from a CSV grid.

        Layout (comma separated; lines starting with ``#`` are comments):

        * first row: a label cell (any text), then the load axis in
          ``load_unit`` (``'N'`` or ``'kN'``);
        * every further row: the mesh phase in ``angle_unit`` (``'rad'`` or
          ``'deg'``, of mesh phase: one period = 2 pi rad = 360 deg), then the
          stiffness along the line of action in N/m for each load.

        Example (``angle_unit='deg'``, ``load_unit='N'``)::

            # mesh stiffness [N/m]
            phase_deg\\load_N, 0, 500, 1500
            0,   1.9e8, 2.6e8, 3.3e8
            120, 2.1e8, 2.9e8, 3.6e8
            240, 2.0e8, 2.7e8, 3.4e8
        """
        angle_scale = _unit_scale("angle_unit", angle_unit, {"rad": 1.0, "deg": DEG_TO_RAD})
        load_scale = _unit_scale("load_unit", load_unit, {"N": 1.0, "kN": 1.0e3})
        with reading(path, "mesh-stiffness table"):
            rows = _read_csv_rows(path)
        if len(rows) < 2:
            raise InputError("mesh_stiffness.csv", f"{path}: needs a header row and at least one data row")
        header, body = rows[0], rows[1:]
        load = _parse_numbers("mesh_stiffness.load", header[1:], path, 1)
        width = len(header)
        for n, r in enumerate(body, start=2):
            if len(r) != width:
                raise InputError(
                    "mesh_stiffness.values",
                    f"{path}: data row {n} has {len(r)} cells, the header has {width}",
                )
        table = np.array([_parse_numbers("mesh_stiffness.values", r, path, n) for n, r in enumerate(body, 2)])
        return cls(table[:, 0] * angle_scale, load * load_scale, table[:, 1:])

    def to_csv(self, path, angle_unit: str = "rad", load_unit: str = "N") -> None:
        """Write the table in the layout read by :meth:`from_csv`."""
        angle_scale = _unit_scale("angle_unit", angle_unit, {"rad": 1.0, "deg": DEG_TO_RAD})
        load_scale = _unit_scale("load_unit", load_unit, {"N": 1.0, "kN": 1.0e3})
        with open(path, "w", newline="") as fh:
            fh.write("# mesh stiffness along the line of action [N/m]; rows: mesh phase, columns: load\n")
            w = csv.writer(fh)
            w.writerow([f"phase_{angle_unit}\\load_{load_unit}"] + [repr(float(x)) for x in self.load / load_scale])
            for a, row in zip(self.angle / angle_scale, self.values):
                w.writerow([repr(float(a))] + [repr(float(x)) for x in row])

    def __repr__(self) -> str:
        return (
            f"MeshStiffnessTable(n_angle={self.angle.size}, load=[{self.load[0]:.4g}, "
            f"{self.load[-1]:.4g}] N, stiffness=[{self.values.min():.4g}, {self.values.max():.4g}] N/m)"
        )


def _unit_scale(field: str, unit: str, scales: dict) -> float:
    if unit not in scales:
        raise InputError(field, f"unknown unit {unit!r}; use one of {sorted(scales)}")
    return scales[unit]


def _read_csv_rows(path) -> list[list[str]]:
    text = Path(path).read_text(encoding="utf-8-sig", errors="replace")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    return [[c.strip() for c in row] for row in csv.reader(lines)]


def _parse_numbers(field: str, cells, path, row: int) -> np.ndarray:
    try:
        return np.array([float(c) for c in cells])
    except ValueError as exc:
        raise InputError(field, f"{path}: row {row} holds a cell that is not a number ({exc})") from None


# --------------------------------------------------------------------------
# Generator
# --------------------------------------------------------------------------
def _sampled_shape(angle: np.ndarray, pair: GearGeometry, tooth_profile, include_end_point: bool) -> np.ndarray:
    """Shape on the grid, periodic, with the mean of its linear interpolant equal to 1."""
    shape = stiffness_shape(angle, pair, tooth_profile)
    if include_end_point:
        shape[-1] = shape[0]
        closed_angle, closed = angle, shape
    else:
        closed_angle, closed = np.append(angle, MESH_PERIOD), np.append(shape, shape[0])
    return shape / (np.trapezoid(closed, closed_angle) / MESH_PERIOD)


def generate_mesh_stiffness(
    pair: GearGeometry,
    loads_N,
    n_angle: int = 256,
    *,
    application_factor: float = 1.0,
    C_M: float = MESH_STIFFNESS_CORRECTION,
    C_R: float = 1.0,
    C_B: float | None = None,
    dedendum: float = 1.25,
    tooth_profile: Callable | None = None,
    line_load_floor: float = 1.0e3,
    load_exponent: float = ISO_LOAD_EXPONENT,
    include_end_point: bool = True,
) -> MeshStiffnessTable:
    """Mesh stiffness table over mesh phase and normal load from the gear geometry.

    ::

        k(phi, F_N) = c_gamma_alpha * b * f_low(F_N) * shape(phi)

    * ``c_gamma_alpha = c' (0.75 eps_alpha + 0.25)``, ``c'`` from ISO
      6336-1:2019 method B (:func:`single_stiffness`);
    * ``f_low = (w / 100 N/mm)^a`` below 100 N/mm, 1 above (ISO: a = 0.25;
      :func:`low_load_factor`), with the line load
      ``w = F_t K_A / b`` and ``F_t = F_N cos(alpha_n) cos(beta)``;
    * ``shape`` = contact-line length (:func:`stiffness_shape`) sampled on
      the angle grid and rescaled so that the mean of the *interpolated*
      table over one period (:meth:`MeshStiffnessTable.mean_stiffness`) is
      exactly ``c_gamma_alpha b f_low`` at every load (the rescaling differs
      from 1 only by the sampling error of the steps of a spur pair).

    Parameters
    ----------
    pair : GearGeometry
        The gear pair (one mesh).
    loads_N : array_like
        Load axis ``'load_N'``: the **normal** load per mesh along the line of
        action ``F_N`` [N] (what the mesh force element transmits), strictly
        increasing, >= 0, at least 2 points.
    n_angle : int
        Number of angle points over one period (without the end point).
    application_factor : float
        ``K_A`` in the line load of the low-load law (default 1).
    C_M, C_R, C_B, dedendum
        ISO factors, see :func:`single_stiffness`.
    tooth_profile : callable, optional
        Single-tooth weight along the path of contact, see
        :func:`contact_line_length`.
    line_load_floor : float
        Smallest line load used in the low-load law [N/m] (see
        :func:`low_load_factor`).
    load_exponent : float
        Exponent ``a`` of the low-load law (ISO: 0.25).
    include_end_point : bool
        If True (default) the angle axis ends at 2 pi with the first row repeated.
    """
    if int(n_angle) != n_angle or n_angle < 4:
        raise InputError("n_angle", f"must be a whole number >= 4, got {n_angle!r}")
    if not (math.isfinite(application_factor) and application_factor > 0):
        raise InputError("application_factor", f"must be > 0, got {application_factor!r}")
    load = check_axis("mesh_stiffness.load", loads_N)
    if load[0] < 0.0:
        raise InputError("mesh_stiffness.load", f"loads must be >= 0 N, got {load[0]!r}")
    n = int(n_angle)
    angle = np.arange(n + (1 if include_end_point else 0)) * (MESH_PERIOD / n)
    shape = _sampled_shape(angle, pair, tooth_profile, include_end_point)
    k_mean = total_stiffness(mesh_stiffness(pair, C_M=C_M, C_R=C_R, C_B=C_B, dedendum=dedendum), pair.b)
    line_load = tangential_load(load, pair) * application_factor / pair.b
    f_low = np.array([low_load_factor(w, line_load_floor, float(load_exponent)) for w in line_load])
    return MeshStiffnessTable(angle, load, k_mean * np.outer(shape, f_low))
