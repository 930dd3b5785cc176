"""Active damping of a torsional mode: a speed-feedback term added to a torque reference.

:class:`ActiveDamping` sits between a torque reference and a torque
controller (e.g. between ``pmsm_ref.torque`` and ``pmsm_ctrl.torque_ref``)::

    torque_ref_out = torque_ref_in - K * w_f + inject

    w_f = high-pass(speed) = s / (s + w_hp) * speed,   w_hp = 2 pi f_hp
    state: x_lp = low-pass(speed), d x_lp/dt = w_hp (speed - x_lp),  w_f = speed - x_lp

``K`` (N m s/rad) is the damping gain: for K > 0 the added torque opposes the
oscillating part of the measured speed (a viscous damper acting only above
the corner, so the mean speed and the load torque are untouched).
``f_hp`` (Hz) is the corner of the first-order high-pass; near the mode it
also sets the phase lead that offsets the lag of the current loop and the
sampling delay. ``inject`` (N m, parameter, default 0) is an additive test
input at the output summing point: the linearisation takes the Jacobian
w.r.t. it to obtain the loop's sensitivity ``S = d(torque_ref_out)/d(inject)``.

Units: speed rad/s, torques N m, K N m s/rad, f_hp Hz. With K = 0 the block
is a pass-through.
"""

from __future__ import annotations

import math

from workbench.block import Block, Equations, Parameter, Port, Symbols, Variable


class ActiveDamping(Block):
    """``torque_ref_out = torque_ref_in - K * highpass(speed; f_hp) + inject`` (module docstring).

    Parameters
    ----------
    name : str
    K : float
        Damping gain, N m s/rad (default 0: pass-through).
    f_hp : float
        High-pass corner, Hz (> 0).
    speed_scale : float
        Nominal speed magnitude for the filter state's scaling, rad/s.
    digital : bool
        Runs sampled with the drive's digital control.
    """

    def __init__(
        self, name: str, K: float = 0.0, f_hp: float = 100.0, *, speed_scale: float = 250.0, digital: bool = False
    ):
        self._speed_scale = speed_scale
        self.digital = bool(digital)
        super().__init__(name, K=K, f_hp=f_hp)

    def states(self):
        return [
            Variable(
                "x_lp",
                "rad/s",
                0.0,
                self._speed_scale,
                "low-passed speed (the high-pass is speed - x_lp)",
                kind="control",
            )
        ]

    def parameters(self):
        return [
            Parameter("K", 0.0, "N m s/rad", -1e3, 1e3, "active-damping gain"),
            Parameter("f_hp", 100.0, "Hz", 1e-3, 1e5, "high-pass corner of the speed feedback"),
            Parameter("inject", 0.0, "N m", doc="additive test input at the output (0 in normal use)"),
        ]

    def inputs(self):
        return [
            Port("torque_ref_in", "N m", doc="torque reference before active damping"),
            Port("speed", "rad/s", doc="measured speed of the body whose vibration is damped"),
        ]

    def outputs(self):
        return [
            Port("torque_ref_out", "N m", doc="torque reference with the damping term"),
            Port("damping_torque", "N m", doc="the added term -K * highpass(speed)"),
        ]

    def equations(self, s: Symbols) -> Equations:
        K, w_hp = s.p["K"], 2.0 * math.pi * s.p["f_hp"]
        w, x = s.u["speed"], s.x["x_lp"]
        damping = -K * (w - x)
        return Equations(
            ode={"x_lp": w_hp * (w - x)},
            out={"torque_ref_out": s.u["torque_ref_in"] + damping + s.p["inject"], "damping_torque": damping},
        )
