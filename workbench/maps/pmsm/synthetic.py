"""Generated PMSM maps: constant-inductance maps for analytic tests and energy-consistent synthetic maps.

:func:`synthetic_pmsm_maps` derives ``psi_d``, ``psi_q`` and ``T`` of a
surface-magnet machine from ONE co-energy function, so the tables create no
power (see :func:`synthetic_coenergy` for the derivation); its parameters
(:class:`SyntheticPmsmParams`) are all required: a problem states its machine.
:func:`linear_pmsm_maps` gives constant-inductance maps for analytic tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.checks import is_real
from workbench.errors import InputError
from workbench.maps.pmsm.table import PARTIAL_NAMES, PmsmMaps, check_pole_pairs, default_period


def linear_pmsm_maps(
    psi_f: float,
    L_d: float,
    L_q: float,
    p: int,
    *,
    i_d_range=(-300.0, 300.0),
    i_q_range=(-300.0, 300.0),
    n_id: int = 7,
    n_iq: int = 7,
    n_theta: int = 12,
    period: float | None = None,
) -> PmsmMaps:
    """Constant-inductance maps without harmonics (analytic tests).

    ``psi_d = L_d i_d + psi_f``, ``psi_q = L_q i_q``,
    ``T = 1.5 p (psi_f i_q + (L_d - L_q) i_d i_q)``; psi_f [Wb], L_d, L_q [H],
    currents [A]. Both interpolations reproduce these (bi)linear functions exactly.
    """
    p = check_pole_pairs(p)
    for field, v in (("psi_f", psi_f), ("L_d", L_d), ("L_q", L_q)):
        if not (is_real(v) and math.isfinite(v)):
            raise InputError(field, f"expected a finite number (Wb or H), got {v!r}")
    period = default_period(p) if period is None else float(period)
    i_d = np.linspace(i_d_range[0], i_d_range[1], n_id)
    i_q = np.linspace(i_q_range[0], i_q_range[1], n_iq)
    th = period * np.arange(n_theta) / n_theta
    I, Q, _ = np.meshgrid(i_d, i_q, th, indexing="ij")
    with np.errstate(over="ignore", invalid="ignore"):  # refused below, by name, instead of a numpy warning
        psi_d = L_d * I + psi_f
        psi_q = L_q * Q
        T = 1.5 * p * (psi_f * Q + (L_d - L_q) * I * Q)
    for field, table in (("L_d", psi_d), ("L_q", psi_q), ("psi_f", T)):
        if not np.all(np.isfinite(table)):
            raise InputError(
                field,
                f"the maps overflow the float range over the current ranges {i_d_range!r}, {i_q_range!r} A "
                f"(psi_f = {psi_f!r} Wb, L_d = {L_d!r} H, L_q = {L_q!r} H)",
            )
    return PmsmMaps(i_d, i_q, th, psi_d, psi_q, T, p, period, name="linear_pmsm_maps")


@dataclass(frozen=True)
class SyntheticPmsmParams:
    """Parameters of a synthetic surface-magnet PMSM (the co-energy of :func:`synthetic_coenergy`).

    Attributes
    ----------
    pole_pairs : int
        p [-].
    slots : int
        Stator slots [-]; cogging order per revolution = lcm(slots, 2 p).
    psi_f : float
        PM flux linkage at zero current [Wb] (dq amplitude-invariant).
    L_d, L_q : float
        Differential d/q inductances at zero current [H].
    L_sigma : float
        Unsaturable leakage part of L_d and L_q [H].
    sat_u_f : float
        Saturation level of the main path at no load [-] (>0). The main-path
        co-energy is ``E (sqrt(1 + u) - 1)`` with ``u = (L_md (i_d + i_f)^2 +
        L_mq i_q^2) / E``; ``u = sat_u_f`` at zero current.
    cross_fraction : float
        Fraction of ``L_q - L_sigma`` that lies in the saturating main path [-];
        sets the cross saturation (q current reducing psi_d).
    R_s : float
        Phase resistance [Ohm] (for the edq model; not in the maps).
    u_dc : float
        DC-link voltage [V] (for the model; not in the maps).
    n_max_rpm : float
        Maximum speed [rpm] (documentation only).
    i_d_range, i_q_range : tuple of float
        Map range of the currents [A].
    ripple_ref_torque : float
        Torque [N m] of the reference point (i_d = 0) where the ripple is sized.
    ripple_orders : tuple of int
        Orders per mechanical revolution of the current-dependent ripple terms; each
        must be a multiple of 6 p (6k-th electrical harmonics).
    ripple_amplitudes : tuple of float
        Peak amplitude [N m] of each order in T at the reference point, cogging
        included (design values, met exactly by the continuous function).
    ripple_phases : tuple of float
        Phase [rad] of each ripple term in the co-energy.
    ripple_beta : float
        Weight of the d-current part of each ripple term [-] (gives psi_d
        6k-harmonics, i.e. 5th/7th back-EMF harmonics, at no load).
    cogging_amplitude : float
        Peak cogging torque at zero current [N m], at the cogging order.
    cogging_phase : float
        Phase of the cogging term [rad].
    """

    pole_pairs: int
    slots: int
    psi_f: float
    L_d: float
    L_q: float
    L_sigma: float
    sat_u_f: float
    cross_fraction: float
    R_s: float
    u_dc: float
    n_max_rpm: float
    i_d_range: tuple
    i_q_range: tuple
    ripple_ref_torque: float
    ripple_orders: tuple
    ripple_amplitudes: tuple
    ripple_phases: tuple
    ripple_beta: float
    cogging_amplitude: float
    cogging_phase: float

    @property
    def cogging_order(self) -> int:
        """Cogging fundamental order per revolution, lcm(slots, 2 p)."""
        return math.lcm(int(self.slots), 2 * int(self.pole_pairs))

    def main_path(self) -> dict:
        """Derived constants of the main-path co-energy (SI): L_md, L_mq [H], i_f [A],
        E [J], L_dl, L_ql [H] (linear d/q parts)."""
        u = self.sat_u_f
        if not u > 0:
            raise InputError("sat_u_f", f"must be > 0, got {u!r}")
        if not self.L_d > self.L_sigma >= 0 or not self.L_q > self.L_sigma:
            raise InputError("L_sigma", "need 0 <= L_sigma < L_d and L_sigma < L_q")
        if not 0 <= self.cross_fraction <= 1:
            raise InputError("cross_fraction", f"must be in [0, 1], got {self.cross_fraction!r}")
        L_md = (self.L_d - self.L_sigma) * (1 + u) ** 1.5
        i_f = self.psi_f * math.sqrt(1 + u) / L_md
        E = L_md * i_f**2 / u
        L_mq = self.cross_fraction * (self.L_q - self.L_sigma) * math.sqrt(1 + u)
        L_ql = (1 - self.cross_fraction) * (self.L_q - self.L_sigma) + self.L_sigma
        return {"L_md": L_md, "L_mq": L_mq, "i_f": i_f, "E": E, "L_dl": self.L_sigma, "L_ql": L_ql}


def _coenergy_sx(params: SyntheticPmsmParams, psi_k, W_c):
    """Symbolic dq co-energy W'_dq(i_d, i_q, theta) [J] (SX) and its inputs."""
    p = params.pole_pairs
    c = params.main_path()
    i_d, i_q, th = ca.SX.sym("i_d"), ca.SX.sym("i_q"), ca.SX.sym("theta")
    th_el = p * th
    u = (c["L_md"] * (i_d + c["i_f"]) ** 2 + c["L_mq"] * i_q**2) / c["E"]
    m = ca.sqrt((1 + params.sat_u_f) / (1 + u))
    W = 0.5 * c["L_dl"] * i_d**2 + 0.5 * c["L_ql"] * i_q**2 + c["E"] * (ca.sqrt(1 + u) - ca.sqrt(1 + params.sat_u_f))
    for order, phase, ak in zip(params.ripple_orders, params.ripple_phases, psi_k):
        # order per revolution nu = 6k p: electrical harmonic 6k of theta_el = p theta
        arg = (order / p) * th_el + phase
        W = W + ak * m * (i_q * ca.cos(arg) + params.ripple_beta * i_d * ca.sin(arg))
    W = W + W_c * ca.cos(params.cogging_order * th + params.cogging_phase)
    return W, i_d, i_q, th


def _coenergy_function(params: SyntheticPmsmParams, psi_k, W_c) -> ca.Function:
    W, i_d, i_q, th = _coenergy_sx(params, psi_k, W_c)
    p = params.pole_pairs
    psi_d = ca.gradient(W, i_d)
    psi_q = ca.gradient(W, i_q)
    T = 1.5 * (ca.gradient(W, th) + p * (psi_d * i_q - psi_q * i_d))
    W_mag = 1.5 * (i_d * psi_d + i_q * psi_q) - 1.5 * W  # stored magnetic energy [J]
    outs = [
        W,
        psi_d,
        psi_q,
        T,
        ca.gradient(psi_d, i_d),
        ca.gradient(psi_d, i_q),
        ca.gradient(psi_q, i_d),
        ca.gradient(psi_q, i_q),
        ca.gradient(psi_d, th),
        ca.gradient(psi_q, th),
        W_mag,
    ]
    names = ["W_dq", "psi_d", "psi_q", "T", *PARTIAL_NAMES, "W_mag"]
    return ca.Function("synthetic_pmsm", [i_d, i_q, th], outs, ["i_d", "i_q", "theta"], names)


def _validate_ripple(params: SyntheticPmsmParams):
    base = 6 * params.pole_pairs
    n = len(params.ripple_orders)
    if len(params.ripple_amplitudes) != n or len(params.ripple_phases) != n:
        raise InputError("ripple_amplitudes", "ripple_orders, ripple_amplitudes and ripple_phases need equal lengths")
    for o in params.ripple_orders:
        if int(o) != o or o <= 0 or o % base:
            raise InputError("ripple_orders", f"order {o!r} is not a positive multiple of 6 p = {base}")
    if params.cogging_order % base:
        raise InputError("slots", f"cogging order {params.cogging_order} is not a multiple of 6 p = {base}")
    if len(set(params.ripple_orders)) != n:
        raise InputError("ripple_orders", "orders must be distinct")


def _reference_iq(params: SyntheticPmsmParams) -> float:
    from scipy.optimize import brentq

    f0 = _coenergy_function(params, [0.0] * len(params.ripple_orders), 0.0)
    f = lambda iq: float(f0(0.0, iq, 0.0)[3]) - params.ripple_ref_torque  # noqa: E731
    lo, hi = 0.0, float(params.i_q_range[1])
    if params.ripple_ref_torque < 0:
        lo, hi = float(params.i_q_range[0]), 0.0
    if f(lo) * f(hi) > 0:
        raise InputError(
            "ripple_ref_torque", f"{params.ripple_ref_torque!r} N m is not reached inside i_q_range at i_d = 0"
        )
    return float(brentq(f, lo, hi, xtol=1e-12))


def synthetic_ripple_coefficients(params: SyntheticPmsmParams):
    """Co-energy coefficients sized to ``ripple_amplitudes`` at the reference point.

    Returns ``(psi_k, W_c, i_q_ref)``: ripple flux coefficients [Wb] (one per order),
    cogging co-energy coefficient [J] and the reference q current [A] (mean torque
    ``ripple_ref_torque`` at i_d = 0). T is linear in the coefficients, and each term
    feeds only its own order, so each amplitude is met exactly by solving
    ``|a + x b| = A`` (a: cogging contribution, b: unit-term contribution).
    """
    _validate_ripple(params)
    p = params.pole_pairs
    nper = 6 * p
    W_c = params.cogging_amplitude / (1.5 * params.cogging_order)
    iq_ref = _reference_iq(params)
    n = 64 * max(max(params.ripple_orders), params.cogging_order) // nper
    th = np.arange(n) / n * (2 * math.pi / nper)
    zeros = [0.0] * len(params.ripple_orders)

    def coef(psi_k, wc, order):
        f = _coenergy_function(params, psi_k, wc).map(n)
        T = np.asarray(f(np.zeros(n), np.full(n, iq_ref), th)[3]).ravel()
        C = np.fft.fft(T) / n
        return 2.0 * C[order // nper]

    psi_k = []
    for j, (order, A) in enumerate(zip(params.ripple_orders, params.ripple_amplitudes)):
        a = coef(zeros, W_c, order) if order == params.cogging_order else 0.0
        unit = list(zeros)
        unit[j] = 1.0
        b = coef(unit, 0.0, order)
        # |a + x b|^2 = A^2
        bb = abs(b) ** 2
        ab = (a * np.conj(b)).real
        disc = ab**2 - bb * (abs(a) ** 2 - A**2)
        if disc < 0:
            raise InputError(
                "ripple_amplitudes", f"order {order}: amplitude {A!r} N m is below what cogging alone gives"
            )
        psi_k.append(float((-ab + math.sqrt(disc)) / bb))
    return psi_k, W_c, iq_ref


def synthetic_coenergy(params: SyntheticPmsmParams) -> ca.Function:
    r"""Continuous synthetic machine as a CasADi Function of (i_d [A], i_q [A], theta [rad]).

    Outputs ``W_dq`` [J], ``psi_d``, ``psi_q`` [Wb], ``T`` [N m], the six partials of
    :data:`PARTIAL_NAMES` and ``W_mag`` [J], all exact (algorithmic differentiation of
    the one symbolic co-energy, no finite differences).

    Convention and derivation
    -------------------------
    Amplitude-invariant Park transform, d axis on the magnet, ``theta_el = p theta``.
    Electrical input power ``P = 1.5 (u_d i_d + u_q i_q)`` and
    ``u_d = R i_d + dpsi_d/dt - omega_el psi_q``, ``u_q = R i_q + dpsi_q/dt + omega_el psi_d``.
    Define the *dq co-energy* ``W'_dq(i_d, i_q, theta)`` [J] with

        psi_d = dW'_dq/di_d,   psi_q = dW'_dq/di_q

    (the physical co-energy is ``W' = 1.5 W'_dq``, because ``sum_abc i psi =
    1.5 (i_d psi_d + i_q psi_q)``). The stored magnetic energy is
    ``W = 1.5 (i_d psi_d + i_q psi_q) - 1.5 W'_dq``, so

        dW/dt = 1.5 (i_d dpsi_d/dt + i_q dpsi_q/dt) - 1.5 dW'_dq/dtheta * omega.

    Subtracting from ``P - 1.5 R (i_d^2 + i_q^2)`` leaves ``T omega`` with

        T = 1.5 (dW'_dq/dtheta + p (psi_d i_q - psi_q i_d))     [N m],

    i.e. ``P = copper loss + dW/dt + T omega`` exactly for any trajectory. (T is the
    derivative of W' with respect to theta at constant *phase* currents, since
    ``di_d/dtheta_el = i_q`` and ``di_q/dtheta_el = -i_d`` then.)

    Co-energy of the synthetic machine (constants from
    :meth:`SyntheticPmsmParams.main_path`)::

        W'_dq = 1/2 L_dl i_d^2 + 1/2 L_ql i_q^2 + E (sqrt(1 + u) - sqrt(1 + u_f))
              + m(u) sum_k psi_k (i_q cos(nu_k theta + phi_k) + beta i_d sin(nu_k theta + phi_k))
              + W_c cos(nu_c theta + phi_c),
        u = (L_md (i_d + i_f)^2 + L_mq i_q^2) / E,  m(u) = sqrt((1 + u_f) / (1 + u))

    The main-path term gives ``psi_d = L_dl i_d + m' L_md (i_d + i_f)`` and
    ``psi_q = L_ql i_q + m' L_mq i_q`` with the common saturation factor
    ``m' = 1/sqrt(1 + u)``: self saturation (bounded flux), cross saturation (q
    current lowers psi_d) and reciprocal differential inductances; its Hessian is
    positive definite. ``nu_k`` are the ripple orders per revolution (6k-th electrical
    harmonics), ``nu_c = lcm(slots, 2 p)`` the cogging order. The ripple terms scale
    with saturation through ``m(u)``.
    """
    psi_k, W_c, _ = synthetic_ripple_coefficients(params)
    return _coenergy_function(params, psi_k, W_c)


def synthetic_pmsm_maps(params: SyntheticPmsmParams, n_id: int = 30, n_iq: int = 30, n_theta: int = 60) -> PmsmMaps:
    """Energy-consistent synthetic maps sampled on a FEM-like grid (default the paper's 30 x 30 x 60).

    ``n_id`` x ``n_iq`` equidistant currents over ``params.i_d_range`` /
    ``params.i_q_range`` and ``n_theta`` angles over one 60-deg-electrical period
    (open axis; 60 points = 0.1 deg mechanical for p = 10). psi_d, psi_q and T are
    sampled from :func:`synthetic_coenergy` (exact values, no numerical
    differentiation); the partial tables are then computed from the psi tables by
    central differences, exactly as for FEM data.
    """
    for k, v in (("n_id", n_id), ("n_iq", n_iq), ("n_theta", n_theta)):
        if int(v) != v or v < 4:
            raise InputError(k, f"must be an integer >= 4, got {v!r}")
    f = synthetic_coenergy(params)
    p = params.pole_pairs
    period = default_period(p)
    i_d = np.linspace(params.i_d_range[0], params.i_d_range[1], int(n_id))
    i_q = np.linspace(params.i_q_range[0], params.i_q_range[1], int(n_iq))
    th = period * np.arange(int(n_theta)) / int(n_theta)
    I, Q, TH = np.meshgrid(i_d, i_q, th, indexing="ij")
    N = I.size
    res = f.map(N)(I.ravel(), Q.ravel(), TH.ravel())
    psi_d, psi_q, T = (np.asarray(res[k]).reshape(I.shape) for k in (1, 2, 3))
    return PmsmMaps(i_d, i_q, th, psi_d, psi_q, T, p, period, name="synthetic_pmsm_maps")
