"""PI controllers with output limit and anti-windup (continuous time).

The sampled (digital) forms with zero-order hold and computation delay come
with the drive controls; this continuous form is what a torque-source stand-in
for a speed-controlled machine needs.
"""

from __future__ import annotations

import casadi as ca

from workbench.block import Block, Equations, Parameter, Port, Symbols, Variable
from workbench.errors import InputError


class SpeedPI(Block):
    """Speed controller: PI on the speed error, torque limit, back-calculation anti-windup.

    Equations (e = ω_ref − ω in rad/s, torques in N m)::

        T_pi  = kp e + I
        T     = min(max(T_pi, −T_max), T_max)
        dI/dt = ki e + (T − T_pi) / T_aw

    The back-calculation term bleeds the integrator while the output is
    limited (time constant ``T_aw``), so the controller leaves the limit
    without a long windup overshoot.

    Parameters
    ----------
    name : str
    kp : float
        Proportional gain, N m s/rad (>= 0).
    ki : float
        Integral gain, N m/rad (>= 0).
    torque_max : float
        Torque limit, N m (> 0).
    t_aw : float
        Anti-windup time constant, s (> 0).
    digital : bool
        Runs sampled (with the sampled-data backend and a hold on its torque).
    """

    def __init__(
        self, name: str, kp: float, ki: float, torque_max: float, t_aw: float = 0.01, *, digital: bool = False
    ):
        for field, v, ok in (
            ("kp", kp, kp >= 0),
            ("ki", ki, ki >= 0),
            ("torque_max", torque_max, torque_max > 0),
            ("t_aw", t_aw, t_aw > 0),
        ):
            if not ok:
                raise InputError(f"{name}.{field}", f"must be {'>= 0' if field in ('kp', 'ki') else '> 0'}, got {v!r}")
        self.digital = bool(digital)
        super().__init__(name, kp=kp, ki=ki, torque_max=torque_max, t_aw=t_aw)

    def states(self):
        return [Variable("integral", "N m", 0.0, 10.0, "integrator state of the PI", kind="control")]

    def parameters(self):
        return [
            Parameter("kp", 0.0, "N m s/rad", 0.0, 1e9, "proportional gain"),
            Parameter("ki", 0.0, "N m/rad", 0.0, 1e12, "integral gain"),
            Parameter("torque_max", 1.0, "N m", 1e-12, 1e9, "torque limit (symmetric)"),
            Parameter("t_aw", 0.01, "s", 1e-9, 1e9, "anti-windup time constant"),
        ]

    def inputs(self):
        return [Port("reference", "rad/s", doc="speed reference"), Port("speed", "rad/s", doc="measured speed")]

    def outputs(self):
        return [Port("torque", "N m", doc="torque command (limited)"), Port("error", "rad/s", doc="speed error")]

    def equations(self, s: Symbols) -> Equations:
        p = s.p
        e = s.u["reference"] - s.u["speed"]
        t_pi = p["kp"] * e + s.x["integral"]
        t_lim = ca.fmin(ca.fmax(t_pi, -p["torque_max"]), p["torque_max"])
        return Equations(
            ode={"integral": p["ki"] * e + (t_lim - t_pi) / p["t_aw"]},
            out={"torque": t_lim, "error": e},
        )
