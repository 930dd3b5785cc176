"""A torsional shaft with optional backlash (dead zone) and a torque–twist characteristic.

:class:`Shaft` is the driveline's compliant element between two flanges
``a`` and ``b`` (a half-shaft, a spline with play, a torsional damper with
stages). Twist ``θ = ∫ (w_b − w_a) dt`` (rad) is a state. With a total play
``backlash`` (rad) the spring sees only what lies beyond the play::

    δ = θ − b/2   if θ >  b/2          (drive side in contact)
    δ = θ + b/2   if θ < −b/2          (coast side in contact)
    δ = 0         otherwise            (free flight in the play)

Transmitted torque, the damper acting only while in contact and never
pulling the sides together (as Modelica's ``ElastoBacklash``)::

    τ = max(T_e(δ) + d θ', 0)   on the drive side,   min(T_e(δ) + d θ', 0)   on the coast side,   0 in the play

``T_e(δ) = c δ`` for a linear shaft, or a piecewise-linear characteristic
given as points ``(twist_i, torque_i)`` (through the origin, strictly
increasing twist and torque), extrapolated with its end slopes. The elastic
energy ``V = ∫₀^δ T_e`` is exact for both (closed form per segment), so an
energy balance closes to the solver's tolerance. Power that leaves the
bodies: ``τ θ' = dV/dt + damping_power``.

Every traversal of the play ends in an impact; ``contact`` (+1, 0, −1) lets
a run count traversals and find the impact torques.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from workbench.block import Block, Elastic, Equations, Flange, Parameter, Port, Symbols, Variable
from workbench.checks import is_positive, is_real
from workbench.errors import InputError
from workbench.maps.axes import check_axis, check_values, piecewise_linear


class TorqueTwistTable:
    """A piecewise-linear torque–twist characteristic ``T_e(δ)`` (N m over rad), with its exact energy.

    Parameters
    ----------
    field : str
        Name used in error messages.
    twist : sequence of float
        Twist points, rad, strictly increasing, including 0.
    torque : sequence of float
        Torque at each point, N m, strictly increasing, 0 at twist 0.
    """

    def __init__(self, field: str, twist: Sequence[float], torque: Sequence[float]):
        x = check_axis(field, twist)
        y = check_values(field, torque, x.shape)
        if np.any(np.diff(y) <= 0):
            raise InputError(field, "torque must be strictly increasing with twist (a stiffening or softening spring)")
        zero = np.flatnonzero(x == 0.0)
        if zero.size != 1 or y[zero[0]] != 0.0:
            raise InputError(field, "the characteristic must pass through the origin: a point (0 rad, 0 N m)")
        self.twist, self.torque = x, y
        self.slopes = np.diff(y) / np.diff(x)

    def _segments(self):
        """(lower, upper, torque at lower, slope) of each segment, the end segments unbounded."""
        x, y, s = self.twist, self.torque, self.slopes
        n = len(s)
        for i in range(n):
            lo = -np.inf if i == 0 else x[i]
            hi = np.inf if i == n - 1 else x[i + 1]
            yield lo, hi, x[i], y[i], s[i]

    def casadi(self, delta):
        """``(T_e(δ), V(δ), dT_e/dδ)`` as CasADi expressions (N m, J, N m/rad).

        ``V = Σ_segments G(clip(δ)) − G(clip(0))`` with ``G`` an antiderivative
        of the segment's linear torque: the exact integral from 0 to δ.
        """
        V = 0 * delta
        for lo, hi, x0, y0, slope in self._segments():
            u = delta
            if np.isfinite(lo):
                u = ca.fmax(u, lo)
            if np.isfinite(hi):
                u = ca.fmin(u, hi)
            u0 = min(max(0.0, lo), hi)
            V = V + y0 * (u - x0) + 0.5 * slope * (u - x0) ** 2 - (y0 * (u0 - x0) + 0.5 * slope * (u0 - x0) ** 2)
        return piecewise_linear(delta, self.twist, self.torque), V, self._slope_expr(delta)

    def _slope_expr(self, delta):
        x, s = self.twist, self.slopes
        k = s[0] + 0 * delta
        for i in range(1, len(s)):
            k = k + (s[i] - s[i - 1]) * ca.if_else(delta > x[i], 1.0, 0.0)
        return k


class Shaft(Block):
    """Torsional shaft between flanges ``a`` and ``b``, with optional backlash and torque–twist table.

    See the module docstring for the equations. Outputs: ``torque`` (τ, N m,
    transmitted from a to b), ``spring_torque`` (T_e, N m), ``twist`` is the
    state (rad), ``elastic_energy`` (J), ``damping_power`` (W, ≥ 0),
    ``contact`` (+1 drive side, −1 coast side, 0 in the play), ``stiffness``
    (tangent dT_e/dδ, N m/rad, 0 in the play).

    Parameters
    ----------
    name : str
    c : float
        Torsional stiffness, N m/rad (> 0); ignored (and refused) with ``table``.
    d : float
        Torsional damping, N m s/rad (≥ 0).
    backlash : float
        Total angular play, rad (≥ 0; 0: no dead zone).
    table : (twist, torque) or None
        Piecewise-linear characteristic (:class:`TorqueTwistTable`) instead of ``c``.
    twist0 : float
        Start twist, rad.
    twist_scale : float
        Nominal twist for the solver's error control, rad.
    """

    kind = "shaft"

    def __init__(
        self,
        name: str,
        c: float | None = None,
        d: float = 0.0,
        *,
        backlash: float = 0.0,
        table: tuple[Sequence[float], Sequence[float]] | None = None,
        twist0: float = 0.0,
        twist_scale: float = 1e-3,
    ):
        if table is None:
            if c is None or not is_positive(c):
                raise InputError(f"{name}.c", f"torsional stiffness must be > 0 N m/rad, got {c!r}")
        elif c is not None:
            raise InputError(f"{name}.c", "give either a stiffness c or a torque-twist table, not both")
        if not is_real(d) or d < 0:
            raise InputError(f"{name}.d", f"torsional damping must be >= 0 N m s/rad, got {d!r}")
        if not is_real(backlash) or backlash < 0:
            raise InputError(f"{name}.backlash", f"angular play must be >= 0 rad, got {backlash!r}")
        if not is_real(twist0):
            raise InputError(f"{name}.twist0", f"start twist must be a finite number of rad, got {twist0!r}")
        self.table = None if table is None else TorqueTwistTable(f"{name}.table", *table)
        self._scale, self._twist0 = twist_scale, float(twist0)
        values = {"d": d, "backlash": backlash} | ({} if self.table else {"c": c})
        super().__init__(name, **values)

    def flanges(self):
        return [Flange("a", "driving end"), Flange("b", "driven end")]

    def states(self):
        return [Variable("twist", "rad", self._twist0, self._scale, "twist of b against a", kind="mechanical")]

    def parameters(self):
        prm = [
            Parameter("d", 0.0, "N m s/rad", 0.0, 1e9, "torsional damping"),
            Parameter("backlash", 0.0, "rad", 0.0, 10.0, "total angular play"),
        ]
        if self.table is None:
            prm.insert(0, Parameter("c", 1e4, "N m/rad", 1e-6, 1e12, "torsional stiffness"))
        return prm

    def elastic(self):
        return [Elastic("twist", "torque", kind="shaft")]

    def outputs(self):
        return [
            Port("torque", "N m", doc="transmitted torque (0 in the play)"),
            Port("spring_torque", "N m", doc="elastic torque T_e(δ)"),
            Port("elastic_energy", "J", doc="∫ T_e dδ over the spring's deflection"),
            Port("damping_power", "W", doc="power dissipated in the damper (>= 0)"),
            Port("contact", "1", doc="+1 drive side, -1 coast side, 0 in the play"),
            Port("stiffness", "N m/rad", doc="tangent stiffness dT_e/dδ (0 in the play)"),
        ]

    def equations(self, s: Symbols) -> Equations:
        p = s.p
        theta = s.x["twist"]
        rate = s.flange("b").speed - s.flange("a").speed
        half = 0.5 * p["backlash"]
        drive, coast = theta > half, theta < -half
        delta = ca.if_else(drive, theta - half, ca.if_else(coast, theta + half, 0.0))
        if self.table is None:
            T_e, V, k = p["c"] * delta, 0.5 * p["c"] * delta**2, p["c"] + 0 * delta
        else:
            T_e, V, k = self.table.casadi(delta)
        raw = T_e + p["d"] * rate
        tau = ca.if_else(drive, ca.fmax(raw, 0.0), ca.if_else(coast, ca.fmin(raw, 0.0), 0.0))
        in_contact = ca.if_else(drive, 1.0, ca.if_else(coast, -1.0, 0.0))
        return Equations(
            ode={"twist": rate},
            torque={"a": -tau, "b": tau},
            out={
                "torque": tau,
                "spring_torque": T_e,
                "elastic_energy": V,
                "damping_power": (tau - T_e) * rate,
                "contact": in_contact,
                "stiffness": ca.if_else(ca.logic_or(drive, coast), k, 0.0),
            },
        )
