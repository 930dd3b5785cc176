"""The closed-form gear mode of the KinelectricDrive's planetary (carrier held): the model the calibration NLP differentiates.

The gear mode of a planetary set with the **carrier held** and **in-phase,
equally loaded planets** is one of the two elastic rotational modes of a
3-DOF model, whose eigenvalues have a closed form. That closed form, written
in CasADi, is the model the NLP differentiates (exact derivatives, no
finite differences, no eigen-solver inside the NLP).

Reduced model (:class:`CarrierHeldRotationalModel`)
    Coordinates: sun angle θ_s, ring angle θ_r and one angle θ_p shared by
    all N planets (rotational modes: the planets move alike). Mesh
    deflections along the normal line of action (as in
    :class:`~workbench.components.mesh.GearMesh`)::

        δ_sp = cos β_b (r_b,s θ_s + r_b,p θ_p),     δ_rp = cos β_b (r_b,r θ_r − r_b,p θ_p)

    ``M = diag(J_s, J_r, N J_p)``, ``K = N Gᵀ diag(k_sp, k_rp) G`` (G the 2×3
    matrix above). One rigid motion (rolling); the two elastic eigenvalues
    are those of the 2×2 matrix ``N diag(k) W`` with ``W = G M⁻¹ Gᵀ`` (the
    inverse mass seen by the two deflections)::

        tr = N (k_sp W_11 + k_rp W_22),   det = N² k_sp k_rp (W_11 W_22 − W_12²)
        ω_gear² = 2 det / (tr + sqrt(tr² − 4 det))         (the lower root, in a stable form)

    This is exact for the rotational modes of the carrier-held, torsional
    (rigid bearings) model with equal sun–planet and equal ring–planet
    stiffnesses; the machines' control loops are left out (they act at a
    few rad/s). The workbench's full :func:`~linearize.linearization.linearize`
    result is the check (the report lists both).

Modal damping of mesh dampers ``k_i = 2 D sqrt(k_i m_ref,i)``
    ``ζ = Σ_i e_i ω / ω_i`` · D (:meth:`CarrierHeldRotationalModel.damping_ratio`),
    with ``e_i`` the share of the mode's elastic energy in mesh i and
    ``ω_i = sqrt(k_i / m_ref,i)`` the mesh's own pair frequency: a mode
    that is much slower than the meshes' own frequencies gets far less than
    D of damping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.errors import InputError

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class CarrierHeldRotationalModel:
    """Closed-form rotational modes of a planetary set with the carrier held (module docstring).

    Attributes
    ----------
    J_sun, J_ring, J_planet : float
        Inertias, kg m² (sun and ring including what turns with them).
    n_planets : int
    r_b_sun, r_b_planet, r_b_ring : float
        Base radii, m (transverse).
    beta_b : float
        Base helix angle, rad.
    """

    J_sun: float
    J_ring: float
    J_planet: float
    n_planets: int
    r_b_sun: float
    r_b_planet: float
    r_b_ring: float
    beta_b: float = 0.0

    @classmethod
    def from_pairs(cls, pair_sp, pair_rp, n_planets: int, J_sun: float, J_ring: float, J_planet: float):
        """From the workbench's :class:`~workbench.components.gear_geometry.GearGeometry` objects."""
        return cls(
            J_sun,
            J_ring,
            J_planet,
            int(n_planets),
            pair_sp.base_radius1,
            pair_sp.base_radius2,
            abs(pair_rp.base_radius2),
            pair_sp.beta_b,
        )

    # ----------------------------------------------------------- matrices
    @property
    def G(self) -> np.ndarray:
        c = math.cos(self.beta_b)
        return c * np.array([[self.r_b_sun, 0.0, self.r_b_planet], [0.0, self.r_b_ring, -self.r_b_planet]])

    @property
    def M(self) -> np.ndarray:
        return np.diag([self.J_sun, self.J_ring, self.n_planets * self.J_planet])

    @property
    def W(self) -> np.ndarray:
        """``G M⁻¹ Gᵀ`` (1/kg): the inverse mass seen by the deflections (δ_sp, δ_rp)."""
        return self.G @ np.linalg.solve(self.M, self.G.T)

    def mesh_reference_masses(self) -> tuple[float, float]:
        """``m_ref`` of one sun–planet and one ring–planet mesh (as in GearMesh), kg."""
        c = math.cos(self.beta_b)

        def red(J1, r1, J2, r2):
            m1, m2 = J1 / (r1 * c) ** 2, J2 / (r2 * c) ** 2
            return m1 * m2 / (m1 + m2)

        return red(self.J_sun, self.r_b_sun, self.J_planet, self.r_b_planet), red(
            self.J_ring, self.r_b_ring, self.J_planet, self.r_b_planet
        )

    # ----------------------------------------------------------- frequencies
    def omega_squared(self, k_sp, k_rp, which: str = "gear"):
        """ω² (rad²/s²) of the gear mode (``'gear'``, the lower) or the planet mode (``'planet'``).

        ``k_sp``, ``k_rp``: stiffness of one mesh along the normal line of
        action, N/m; floats, numpy arrays or CasADi expressions.
        """
        W, N = self.W, self.n_planets
        lib = ca if isinstance(k_sp, (ca.SX, ca.MX, ca.DM)) or isinstance(k_rp, (ca.SX, ca.MX, ca.DM)) else np
        tr = N * (k_sp * W[0, 0] + k_rp * W[1, 1])
        det = N**2 * k_sp * k_rp * (W[0, 0] * W[1, 1] - W[0, 1] ** 2)
        root = lib.sqrt(tr**2 - 4.0 * det)
        if which == "gear":
            return 2.0 * det / (tr + root)
        if which == "planet":
            return 0.5 * (tr + root)
        raise InputError("which", f"expected 'gear' or 'planet', got {which!r}")

    def frequency_Hz(self, k_sp, k_rp, which: str = "gear"):
        """Undamped natural frequency (Hz) of the gear (or planet) mode; CasADi-friendly."""
        w2 = self.omega_squared(k_sp, k_rp, which)
        lib = ca if isinstance(w2, (ca.SX, ca.MX, ca.DM)) else np
        return lib.sqrt(w2) / _TWO_PI

    def mode(self, k_sp: float, k_rp: float, which: str = "gear") -> dict:
        """Numbers of one mode: frequency, shape (θ_s, θ_r, θ_p, ring = 1), kinetic and elastic energy shares."""
        K = self.n_planets * self.G.T @ np.diag([k_sp, k_rp]) @ self.G
        import scipy.linalg

        lam, V = scipy.linalg.eigh(K, self.M)
        k = 1 if which == "gear" else 2  # 0 is the rigid rolling motion
        v = V[:, k]
        v = v / v[1] if abs(v[1]) > 1e-12 * np.max(np.abs(v)) else v / v[np.argmax(np.abs(v))]
        ke = np.diag(self.M) * v**2
        d = self.G @ v
        pe = self.n_planets * np.array([k_sp, k_rp]) * d**2
        return {
            "frequency_Hz": math.sqrt(max(lam[k], 0.0)) / _TWO_PI,
            "shape": {"sun": v[0], "ring": v[1], "planets": v[2]},
            "kinetic_energy_share": dict(zip(("sun", "ring", "planets"), ke / ke.sum())),
            "elastic_energy_share": dict(zip(("sun-planet", "ring-planet"), pe / pe.sum())),
        }

    def damping_ratio(
        self, k_sp: float, k_rp: float, D: float, which: str = "gear", secant_ratio: tuple[float, float] = (1.0, 1.0)
    ) -> float:
        """Modal damping ratio from mesh dampers ``2 D sqrt(c m_ref)`` on each mesh's own reference mass.

        ``ζ = D Σ_i e_i (ω / ω_i) sqrt(c_i / k_i)`` (module docstring), first
        order in D; ``k_i`` the tangent stiffness, ``c_i`` the secant stiffness
        the damper is computed from (``secant_ratio`` = c_i / k_i per mesh
        kind: 1 for a table keyed by a signal, about 1 − a for a table keyed
        by the mesh's own force with a low-load exponent a).
        """
        m = self.mode(k_sp, k_rp, which)
        w = _TWO_PI * m["frequency_Hz"]
        m_sp, m_rp = self.mesh_reference_masses()
        e = m["elastic_energy_share"]
        r_sp, r_rp = (math.sqrt(r) for r in secant_ratio)
        return float(
            D
            * (
                e["sun-planet"] * r_sp * w / math.sqrt(k_sp / m_sp)
                + e["ring-planet"] * r_rp * w / math.sqrt(k_rp / m_rp)
            )
        )
