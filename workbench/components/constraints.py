"""Rigid kinematic couplings: speed conditions imposed with Lagrange multipliers (ideal gears, differentials).

A condition ``C = Σ_f g_f ω_f = 0`` over flanges ``f`` (coefficients ``g_f``: radii,
±1, ...) gets a multiplier λ (an algebraic variable of the block). λ acts on the
bodies as the generalised torques ``g_f λ`` (so the constraint does no work,
``λ Σ g_f ω_f = 0``) and the condition is imposed on acceleration level with
Baumgarte stabilisation::

    Σ g_f a_f + κ Σ g_f ω_f = 0

which keeps the DAE index 1; a drift of the speed condition decays at rate κ (1/s).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import casadi as ca

from workbench.block import Symbols

Row = tuple[str, str, Mapping[str, float]]
"""(multiplier name, residual name, {local flange: coefficient}) of one condition."""


def speed_constraints(s: Symbols, rows: Iterable[Row], kappa: float, flanges: Iterable[str]):
    """The torques the multipliers put on ``flanges`` (0 where a flange is in no row) and the residuals.

    Returns ``(on, alg)``: ``on[f]`` the torque of the coupling on the body at ``f``
    (N m; the block *receives* ``-on[f]``), ``alg`` the residuals by name.
    """
    on = {f: 0 for f in flanges}
    alg: dict[str, ca.MX] = {}
    for lam_name, residual, row in rows:
        lam = s.z[lam_name]
        fl = {f: s.flange(f) for f in row}
        for f, g in row.items():
            on[f] = on[f] + g * lam
        speed = sum(g * fl[f].speed for f, g in row.items())
        accel = sum(g * fl[f].accel for f, g in row.items())
        alg[residual] = ca.MX(accel + kappa * speed)
    return on, alg
