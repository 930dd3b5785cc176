"""Anti-jerk control: active damping of the driveline shuffle on the motor torque request.

:class:`AntiJerk` sits between the driver's torque request and the motor's
torque control::

    torque_ref_out = torque_ref_in − K (w_motor / i − w_wheels − compliance · d(torque_ref_in)/dt)

with ``w_wheels`` the mean of the wheel speeds (rad/s) wired to the summing
input ``wheel_speed`` (divided by ``n_wheels``) and ``i`` the total reduction.
The bracket is the twist rate of the driveline between motor and wheels,
referred to the wheels: zero in steady driving (so the mean torque is
untouched) and large in the shuffle mode, where the motor swings against
the vehicle. For ``K > 0`` (N m s/rad, on the motor torque) the term is a
damper across the half-shafts that the motor supplies. With ``K = 0`` the
block passes the request through.

A tip-in winds the half-shafts up on purpose: twist = i T / k (k the
shafts' stiffness at the cage), so during the ramp the twist rate is
``compliance · dT/dt`` with ``compliance = i / k`` (rad per N m, referred as
above). That expected rate is subtracted (a feed-forward from the request),
so the feedback opposes the oscillation, not the wind-up, and the torque
rise is not slowed. ``dT/dt`` is estimated by a first-order filter of time
constant ``tau``: state ``x_f``, ``dx_f/dt = (T_in − x_f)/tau``,
``dT/dt ≈ (T_in − x_f)/tau``. With ``compliance = 0`` it is plain feedback.
"""

from __future__ import annotations

import math

from workbench.block import Block, Equations, Parameter, Port, Symbols, Variable
from workbench.checks import is_real
from workbench.errors import InputError


class AntiJerk(Block):
    """``torque_ref_out = torque_ref_in − K (w_motor / ratio − mean wheel speed)`` (module docstring).

    Parameters
    ----------
    name : str
    ratio : float
        Total reduction motor / wheel (−), e.g. 9.586.
    K : float
        Damping gain, N m s/rad (>= 0).
    n_wheels : int
        Number of wheel speeds summed at ``wheel_speed``.
    digital : bool
        Runs sampled with the drive's digital control.
    """

    def __init__(
        self,
        name: str,
        ratio: float,
        K: float = 0.0,
        *,
        compliance: float = 0.0,
        tau: float = 2e-3,
        n_wheels: int = 2,
        digital: bool = False,
    ):
        if not (is_real(ratio) and math.isfinite(ratio) and ratio != 0):
            raise InputError(f"{name}.ratio", f"reduction must be a non-zero number, got {ratio!r}")
        if not isinstance(n_wheels, int) or n_wheels < 1:
            raise InputError(f"{name}.n_wheels", f"expected a whole number >= 1, got {n_wheels!r}")
        if not (is_real(K) and math.isfinite(K) and K >= 0):
            raise InputError(f"{name}.K", f"damping gain must be >= 0 N m s/rad, got {K!r}")
        if not (is_real(compliance) and math.isfinite(compliance) and compliance >= 0):
            raise InputError(f"{name}.compliance", f"expected a compliance >= 0 rad/(N m), got {compliance!r}")
        if not (is_real(tau) and math.isfinite(tau) and tau > 0):
            raise InputError(f"{name}.tau", f"filter time constant must be > 0 s, got {tau!r}")
        self.n_wheels = n_wheels
        self.digital = bool(digital)
        super().__init__(name, ratio=float(ratio), K=K, compliance=compliance, tau=tau)

    def parameters(self):
        return [
            Parameter("ratio", 10.0, "1", -1e4, 1e4, "total reduction motor / wheels"),
            Parameter("K", 0.0, "N m s/rad", 0.0, 1e6, "damping gain on the motor torque"),
            Parameter("compliance", 0.0, "rad/(N m)", 0.0, 1.0, "feed-forward: wind-up twist per N m of request"),
            Parameter("tau", 2e-3, "s", 1e-6, 10.0, "time constant of the request's derivative filter"),
        ]

    def states(self):
        return [Variable("x_f", "N m", 0.0, 100.0, "filtered torque request")]

    def inputs(self):
        return [
            Port("torque_ref_in", "N m", doc="driver's torque request"),
            Port("motor_speed", "rad/s", doc="motor speed"),
            Port("wheel_speed", "rad/s", many=True, doc="wheel speeds (summed)"),
        ]

    def outputs(self):
        return [
            Port("torque_ref_out", "N m", doc="torque reference to the motor control"),
            Port("twist_rate", "rad/s", doc="w_motor / ratio - mean wheel speed"),
        ]

    def equations(self, s: Symbols) -> Equations:
        p, u = s.p, s.u
        rate = u["motor_speed"] / p["ratio"] - u["wheel_speed"] / self.n_wheels
        d_request = (u["torque_ref_in"] - s.x["x_f"]) / p["tau"]
        deviation = rate - p["compliance"] * d_request
        return Equations(
            ode={"x_f": d_request},
            out={"torque_ref_out": u["torque_ref_in"] - p["K"] * deviation, "twist_rate": rate},
        )
