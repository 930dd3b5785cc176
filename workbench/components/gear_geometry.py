"""Geometry of involute cylindrical gear pairs (spur and helical, external and internal).

Pure numpy: the numbers here feed the mesh-stiffness generator
(:mod:`workbench.maps.mesh_stiffness`) and the gear-mesh force element.

Conventions
-----------
* Everything is SI: lengths in m, angles in rad.
* Gear 1 is always an external gear. For an internal pair (``internal=True``)
  gear 2 is the ring (internal gear); its tooth number ``z2`` is given as a
  *positive* count. Internally the signed convention of ISO 21771 is used
  (``z2 < 0`` and ``d2 < 0`` for an internal gear), which makes one set of
  formulas serve both kinds of pair.
* Profile shift coefficients follow ISO 21771 as well. For the ring this
  means its tip diameter is ``|d_a2| = |d2| - 2 m_n (h_aP* + x2 + k2)``: a
  *negative* ``x2`` gives the ring a larger tip diameter (shorter teeth),
  as in the usual planetary designs. KISSsoft prints the same sign.

Sources: ISO 21771:2007 (geometry of cylindrical involute gears),
ISO 6336-1:2019 clause 3 symbols, and standard textbook relations
(Niemann/Winter, Maschinenelemente II).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from workbench.errors import InputError

MIN_TEETH = 5
"""Smallest tooth number accepted (below this no practical involute gear exists)."""

MIN_INTERNAL_TOOTH_DIFFERENCE = 10
"""Smallest ``z2 - z1`` accepted for an internal pair.

Rule of thumb for standard 20° teeth (Niemann/Winter, Maschinenelemente II):
below about 10 the pinion tip fouls the ring teeth (tip interference) unless
the teeth are specially modified.
"""


def involute(alpha):
    """Involute function ``inv(alpha) = tan(alpha) - alpha`` (alpha in rad)."""
    return math.tan(alpha) - alpha


def transverse_pressure_angle(alpha_n: float, beta: float = 0.0) -> float:
    """Transverse pressure angle ``alpha_t = atan(tan(alpha_n) / cos(beta))`` [rad] (angles in rad)."""
    return math.atan(math.tan(alpha_n) / math.cos(beta))


def base_helix_angle(alpha_n: float, beta: float) -> float:
    """Base helix angle ``beta_b = atan(tan(beta) cos(alpha_t))`` [rad] (equal to asin(sin(beta) cos(alpha_n)))."""
    return math.atan(math.tan(beta) * math.cos(transverse_pressure_angle(alpha_n, beta)))


def inverse_involute(value: float) -> float:
    """Angle ``alpha`` in (0, pi/2) with ``inv(alpha) = value`` (Newton iteration).

    Raises
    ------
    InputError
        If ``value`` is not positive (no working pressure angle exists).
    """
    if not value > 0.0:
        raise InputError(
            "gear_pair.working_pressure_angle",
            f"involute of the working pressure angle is {value!r} <= 0; the profile "
            "shifts are too negative for this tooth count",
        )
    # Start from the series inverse inv(a) ~ a^3/3, good for small angles.
    alpha = min((3.0 * value) ** (1.0 / 3.0), 1.4)
    for _ in range(60):
        f = involute(alpha) - value
        df = math.tan(alpha) ** 2  # d inv / d alpha
        step = f / df
        alpha = min(max(alpha - step, 1e-9), math.pi / 2 - 1e-9)
        if abs(step) < 1e-15:
            break
    return alpha


def _check_positive(field: str, value: float, unit: str) -> float:
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise InputError(field, f"must be a finite number > 0 {unit}, got {value!r}")
    return v


def _check_teeth(field: str, value) -> int:
    if isinstance(value, bool) or not float(value).is_integer():
        raise InputError(field, f"tooth number must be a whole number, got {value!r}")
    z = int(value)
    if z < MIN_TEETH:
        raise InputError(field, f"tooth number must be >= {MIN_TEETH} (positive count), got {z}")
    return z


def _check_finite(field: str, value) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise InputError(field, f"must be finite, got {value!r}")
    return v


@dataclass(frozen=True)
class GearGeometry:
    """A cylindrical involute gear pair, spur or helical, external or internal.

    Parameters
    ----------
    z1, z2 : int
        Tooth numbers (positive counts, >= 5). For ``internal=True`` gear 2 is
        the ring and ``z2 - z1 >= 10`` is required.
    m_n : float
        Normal module [m].
    alpha_n : float
        Normal pressure angle [rad], ``0 < alpha_n < pi/2``.
    beta : float
        Helix angle at the reference circle [rad], ``0 <= beta < pi/2``
        (the hand does not matter here).
    b : float
        Common (effective) face width [m].
    x1, x2 : float
        Profile shift coefficients (ISO 21771 sign, see module docstring).
    addendum : float
        Addendum coefficient ``h_aP*`` of the basic rack (default 1.0).
    internal : bool
        True for an internal pair (pinion inside a ring).
    k1, k2 : float
        Tip alteration coefficients ``k`` (ISO 21771): the tip radius changes
        by ``k m_n``. Default 0; negative values shorten the teeth (KISSsoft
        prints ``k*mn``).
    centre_distance : float, optional
        Working centre distance [m]. Default: the zero-backlash centre distance
        that follows from the profile shifts (ISO 21771, eq. for
        ``inv alpha_wt``). Give it to model a pair built at another distance.

    Notes
    -----
    Main relations (ISO 21771), with the signed ``z2`` of an internal pair:

    * ``m_t = m_n / cos(beta)``, ``tan(alpha_t) = tan(alpha_n) / cos(beta)``,
      ``tan(beta_b) = tan(beta) cos(alpha_t)``
    * ``r = z m_t / 2``, ``r_b = r cos(alpha_t)``, ``r_a = r + m_n (h_aP* + x + k)``
    * ``inv(alpha_wt) = inv(alpha_t) + 2 tan(alpha_n) (x1 + x2) / (z1 + z2)``
    * ``a_w = (z1 + z2) m_t / 2 * cos(alpha_t) / cos(alpha_wt)``
    * ``p_bt = pi m_t cos(alpha_t)``
    * external: ``g_alpha = sqrt(r_a1^2 - r_b1^2) + sqrt(r_a2^2 - r_b2^2) - a_w sin(alpha_wt)``
    * internal: ``g_alpha = sqrt(r_a1^2 - r_b1^2) - sqrt(r_a2^2 - r_b2^2) + a_w sin(alpha_wt)``
    * ``eps_alpha = g_alpha / p_bt``, ``eps_beta = b sin(beta) / (pi m_n)``,
      ``eps_gamma = eps_alpha + eps_beta``

    The path of contact is limited by the tip circles only (no undercut or
    root-form-circle limit), which is what ISO 6336-1 uses for ``eps_alpha``.
    """

    z1: int
    z2: int
    m_n: float
    alpha_n: float
    beta: float
    b: float
    x1: float = 0.0
    x2: float = 0.0
    addendum: float = 1.0
    internal: bool = False
    k1: float = 0.0
    k2: float = 0.0
    centre_distance: float | None = None

    def __post_init__(self):
        z1 = _check_teeth("z1", self.z1)
        z2 = _check_teeth("z2", self.z2)
        if self.internal and z2 - z1 < MIN_INTERNAL_TOOTH_DIFFERENCE:
            raise InputError(
                "z2",
                f"internal pair needs z2 - z1 >= {MIN_INTERNAL_TOOTH_DIFFERENCE} (ring larger "
                f"than pinion, no tip interference); got z1 = {z1}, z2 = {z2}",
            )
        object.__setattr__(self, "z1", z1)
        object.__setattr__(self, "z2", z2)
        object.__setattr__(self, "m_n", _check_positive("m_n", self.m_n, "m"))
        object.__setattr__(self, "b", _check_positive("b", self.b, "m"))
        alpha_n = _check_finite("alpha_n", self.alpha_n)
        if not 0.0 < alpha_n < math.pi / 2:
            raise InputError("alpha_n", f"normal pressure angle must lie in (0, pi/2) rad, got {alpha_n!r}")
        beta = _check_finite("beta", self.beta)
        if not 0.0 <= beta < math.pi / 2:
            raise InputError("beta", f"helix angle must lie in [0, pi/2) rad, got {beta!r}")
        object.__setattr__(self, "alpha_n", alpha_n)
        object.__setattr__(self, "beta", beta)
        for name in ("x1", "x2", "k1", "k2"):
            object.__setattr__(self, name, _check_finite(name, getattr(self, name)))
        object.__setattr__(self, "addendum", _check_positive("addendum", self.addendum, "(coefficient)"))
        object.__setattr__(self, "internal", bool(self.internal))
        if self.centre_distance is not None:
            object.__setattr__(self, "centre_distance", _check_positive("centre_distance", self.centre_distance, "m"))
            if self.centre_distance <= self.reference_centre_distance * math.cos(self.alpha_t):
                raise InputError(
                    "centre_distance",
                    "centre distance is too small: the base circles would overlap (cos(alpha_wt) > 1)",
                )
        self._check_tips()

    # ------------------------------------------------------------------ basics
    @property
    def _z2_signed(self) -> int:
        return -self.z2 if self.internal else self.z2

    @property
    def _signed_z_sum(self) -> int:
        return self.z1 + self._z2_signed

    @property
    def gear_ratio(self) -> float:
        """Gear ratio ``u = z2 / z1`` (positive count ratio) [-]."""
        return self.z2 / self.z1

    @property
    def transverse_module(self) -> float:
        """Transverse module ``m_t = m_n / cos(beta)`` [m]."""
        return self.m_n / math.cos(self.beta)

    @property
    def alpha_t(self) -> float:
        """Transverse pressure angle ``alpha_t = atan(tan(alpha_n) / cos(beta))`` [rad]."""
        return transverse_pressure_angle(self.alpha_n, self.beta)

    @property
    def beta_b(self) -> float:
        """Base helix angle ``beta_b = atan(tan(beta) cos(alpha_t))`` [rad]."""
        return base_helix_angle(self.alpha_n, self.beta)

    @property
    def pitch_radius1(self) -> float:
        """Reference (pitch) radius of gear 1, ``r1 = z1 m_t / 2`` [m]."""
        return self.z1 * self.transverse_module / 2

    @property
    def pitch_radius2(self) -> float:
        """Reference (pitch) radius of gear 2, ``r2 = z2 m_t / 2`` (positive) [m]."""
        return self.z2 * self.transverse_module / 2

    @property
    def base_radius1(self) -> float:
        """Base radius of gear 1, ``r_b1 = r1 cos(alpha_t)`` [m]."""
        return self.pitch_radius1 * math.cos(self.alpha_t)

    @property
    def base_radius2(self) -> float:
        """Base radius of gear 2, ``r_b2 = r2 cos(alpha_t)`` (positive) [m]."""
        return self.pitch_radius2 * math.cos(self.alpha_t)

    @property
    def tip_radius1(self) -> float:
        """Tip radius of gear 1, ``r_a1 = r1 + m_n (h_aP* + x1 + k1)`` [m]."""
        return self.pitch_radius1 + self.m_n * (self.addendum + self.x1 + self.k1)

    @property
    def tip_radius2(self) -> float:
        """Tip radius of gear 2 (positive) [m].

        External: ``r2 + m_n (h_aP* + x2 + k2)``; internal (ring):
        ``r2 - m_n (h_aP* + x2 + k2)`` (ISO 21771 sign of ``x2``).
        """
        h = self.m_n * (self.addendum + self.x2 + self.k2)
        return self.pitch_radius2 - h if self.internal else self.pitch_radius2 + h

    # ---------------------------------------------------------- centre distance
    @property
    def reference_centre_distance(self) -> float:
        """Reference centre distance ``a_d = |z1 + z2| m_t / 2`` (signed z2) [m]."""
        return abs(self._signed_z_sum) * self.transverse_module / 2

    @property
    def working_pressure_angle(self) -> float:
        """Working transverse pressure angle ``alpha_wt`` [rad].

        From the profile shifts (zero backlash, ISO 21771)::

            inv(alpha_wt) = inv(alpha_t) + 2 tan(alpha_n) (x1 + x2) / (z1 + z2)

        (``z2 < 0`` for an internal pair), or, when ``centre_distance`` is
        given, ``cos(alpha_wt) = a_d cos(alpha_t) / a_w``.
        """
        if self.centre_distance is not None:
            return math.acos(self.reference_centre_distance * math.cos(self.alpha_t) / self.centre_distance)
        inv_wt = involute(self.alpha_t) + 2.0 * math.tan(self.alpha_n) * (self.x1 + self.x2) / self._signed_z_sum
        return inverse_involute(inv_wt)

    @property
    def working_centre_distance(self) -> float:
        """Working centre distance ``a_w = a_d cos(alpha_t) / cos(alpha_wt)`` [m] (positive)."""
        if self.centre_distance is not None:
            return self.centre_distance
        return self.reference_centre_distance * math.cos(self.alpha_t) / math.cos(self.working_pressure_angle)

    # ------------------------------------------------------------ contact ratios
    @property
    def base_pitch_t(self) -> float:
        """Transverse base pitch ``p_bt = pi m_t cos(alpha_t)`` [m]."""
        return math.pi * self.transverse_module * math.cos(self.alpha_t)

    @property
    def path_of_contact(self) -> float:
        """Length of the path of contact ``g_alpha`` in the transverse plane [m].

        See the class notes for the external and internal formulas.
        """
        t1 = math.sqrt(self.tip_radius1**2 - self.base_radius1**2)
        t2 = math.sqrt(self.tip_radius2**2 - self.base_radius2**2)
        aw_sin = self.working_centre_distance * math.sin(self.working_pressure_angle)
        if self.internal:
            return t1 - t2 + aw_sin
        return t1 + t2 - aw_sin

    @property
    def eps_alpha(self) -> float:
        """Transverse contact ratio ``eps_alpha = g_alpha / p_bt`` [-]."""
        return self.path_of_contact / self.base_pitch_t

    @property
    def eps_beta(self) -> float:
        """Overlap ratio ``eps_beta = b sin(beta) / (pi m_n)`` [-]."""
        return self.b * math.sin(self.beta) / (math.pi * self.m_n)

    @property
    def eps_gamma(self) -> float:
        """Total contact ratio ``eps_gamma = eps_alpha + eps_beta`` [-]."""
        return self.eps_alpha + self.eps_beta

    # ------------------------------------------------------ virtual tooth numbers
    @property
    def virtual_teeth1(self) -> float:
        """Virtual tooth number of gear 1, ``z_n1 = z1 / (cos^2(beta_b) cos(beta))`` [-]."""
        return self.z1 / (math.cos(self.beta_b) ** 2 * math.cos(self.beta))

    @property
    def virtual_teeth2(self) -> float:
        """Virtual tooth number of gear 2 (positive count), ``z2 / (cos^2(beta_b) cos(beta))`` [-]."""
        return self.z2 / (math.cos(self.beta_b) ** 2 * math.cos(self.beta))

    # ---------------------------------------------------------------- checks
    def _check_tips(self) -> None:
        if self.tip_radius1 <= self.base_radius1:
            raise InputError("x1", "tip circle of gear 1 lies inside its base circle (no involute flank)")
        if self.internal:
            if self.tip_radius2 <= self.base_radius2:
                raise InputError("x2", "tip circle of the ring lies inside its base circle")
        elif self.tip_radius2 <= self.base_radius2:
            raise InputError("x2", "tip circle of gear 2 lies inside its base circle (no involute flank)")
        if self.path_of_contact <= 0.0 or self.eps_alpha < 1.0:
            raise InputError(
                "gear_pair.eps_alpha",
                f"transverse contact ratio is {self.eps_alpha:.4g} < 1: the pair does not mesh "
                "continuously (check profile shifts, addendum and centre distance)",
            )

    def summary(self) -> dict:
        """The derived quantities as a dict (SI units), for reports."""
        names = (
            "transverse_module",
            "alpha_t",
            "beta_b",
            "pitch_radius1",
            "pitch_radius2",
            "base_radius1",
            "base_radius2",
            "tip_radius1",
            "tip_radius2",
            "working_centre_distance",
            "working_pressure_angle",
            "base_pitch_t",
            "path_of_contact",
            "eps_alpha",
            "eps_beta",
            "eps_gamma",
            "virtual_teeth1",
            "virtual_teeth2",
        )
        return {n: getattr(self, n) for n in names}


def check_planetary_teeth(z_sun: int, z_planet: int, z_ring: int, n_planets: int | None = None) -> None:
    """Check that the tooth numbers mesh and ``n_planets`` equally spaced planets assemble.

    Raises
    ------
    InputError
        ``z_ring`` if z_ring ≠ z_sun + 2 z_planet (standard, unshifted
        centre distance), ``n_planets`` if (z_sun + z_ring) / n_planets is not
        a whole number (equal spacing cannot be assembled; skipped when
        ``n_planets`` is None), and the tooth number itself if it is not a
        whole number >= 5.
    """
    for field, z in (("z_sun", z_sun), ("z_planet", z_planet), ("z_ring", z_ring)):
        if int(z) != z or z < MIN_TEETH:
            raise InputError(field, f"tooth number must be a whole number >= {MIN_TEETH}, got {z!r}")
    if n_planets is not None and (int(n_planets) != n_planets or n_planets < 1):
        raise InputError("n_planets", f"number of planets must be a whole number >= 1, got {n_planets!r}")
    if z_ring != z_sun + 2 * z_planet:
        raise InputError(
            "z_ring",
            f"ring teeth must equal z_sun + 2 z_planet = {z_sun + 2 * z_planet} for the planets to mesh "
            f"with sun and ring at one centre distance, got {z_ring}",
        )
    if n_planets is not None and (z_sun + z_ring) % n_planets:
        raise InputError(
            "n_planets",
            f"{n_planets} equally spaced planets cannot be assembled: (z_sun + z_ring) / n_planets = "
            f"{(z_sun + z_ring) / n_planets:g} is not a whole number",
        )


def planetary_pairs(z_sun, z_planet, z_ring, m_n, alpha_n, beta, b) -> tuple[GearGeometry, GearGeometry]:
    """The two gear pairs of a simple planetary stage without profile shift.

    Parameters
    ----------
    z_sun, z_planet, z_ring : int
        Tooth numbers; coaxiality of sun and ring requires
        ``z_ring = z_sun + 2 z_planet``.
    m_n, alpha_n, beta, b : float
        Normal module [m], normal pressure angle [rad], helix angle [rad],
        face width [m], common to both meshes.

    Returns
    -------
    (GearGeometry, GearGeometry)
        ``(sun_planet, planet_ring)``: the external pair sun (gear 1) –
        planet (gear 2) and the internal pair planet (gear 1) – ring (gear 2).

    Raises
    ------
    InputError
        ``"z_ring"`` if ``z_ring != z_sun + 2 z_planet``, or the errors of
        :class:`GearGeometry`.
    """
    check_planetary_teeth(z_sun, z_planet, z_ring)
    z_s, z_p, z_r = int(z_sun), int(z_planet), int(z_ring)
    sun_planet = GearGeometry(z1=z_s, z2=z_p, m_n=m_n, alpha_n=alpha_n, beta=beta, b=b)
    planet_ring = GearGeometry(z1=z_p, z2=z_r, m_n=m_n, alpha_n=alpha_n, beta=beta, b=b, internal=True)
    return sun_planet, planet_ring
