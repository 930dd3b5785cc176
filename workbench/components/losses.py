"""Drag and load-dependent losses on a shaft, with their dissipated power for energy balances.

Both act at one flange against its rotation (ω its speed, rad/s), with a
smooth sign ``tanh(ω / w_eps)`` so the loss is differentiable through
standstill (within ``|ω| ≲ w_eps`` the loss torque is smaller than its law;
say so where it matters):

* :class:`Drag`, speed-dependent (bearing, seal and churning losses)::

      T_loss = T_c tanh(ω / w_eps) + c_v ω + c_q ω |ω|

  or, with ``table=(speeds, torques)``, ``T_loss = sign(ω) T_tab(|ω|)`` (a
  loss table over speed, linearly interpolated, the end values held).
* :class:`LoadLoss`, load-dependent (tooth-friction mesh loss of a stage
  of efficiency η), keyed by the torque the stage transmits (input ``load``,
  N m, e.g. a motor torque or a mesh force times its base radius)::

      T_loss = (1 − η) |load| tanh(ω / w_eps)

Output ``power_loss`` = T_loss ω ≥ 0 (W); the flange receives ``T_loss``
(the loss brakes the node).
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from workbench.block import Block, Equations, Flange, Parameter, Port, Symbols
from workbench.checks import is_positive, is_real
from workbench.errors import InputError
from workbench.maps.axes import check_axis, check_values, piecewise_linear


def loss_outputs() -> list[Port]:
    """The outputs of every loss block: its torque and the power it dissipates."""
    return [
        Port("torque", "N m", doc="loss torque against the rotation"),
        Port("power_loss", "W", doc="dissipated (>= 0)"),
    ]


def _smooth_sign(w, w_eps):
    return ca.tanh(w / w_eps)


class Drag(Block):
    """Speed-dependent drag torque at flange ``flange`` (module docstring).

    Parameters
    ----------
    name : str
    T_c : float
        Coulomb-like constant drag, N m (>= 0).
    c_v : float
        Viscous drag, N m s/rad (>= 0).
    c_q : float
        Quadratic (churning, windage) drag, N m s²/rad² (>= 0).
    w_eps : float
        Speed of the smooth sign, rad/s (> 0).
    table : (speeds, torques), optional
        Loss torque (N m, >= 0) over speed (rad/s, >= 0, strictly increasing), instead of the law.
    """

    def __init__(
        self,
        name: str,
        T_c: float = 0.0,
        c_v: float = 0.0,
        c_q: float = 0.0,
        *,
        w_eps: float = 1.0,
        table: tuple[Sequence[float], Sequence[float]] | None = None,
    ):
        for field, v in (("T_c", T_c), ("c_v", c_v), ("c_q", c_q)):
            if not is_real(v) or v < 0:
                raise InputError(f"{name}.{field}", f"drag coefficient must be >= 0, got {v!r}")
        if not is_positive(w_eps):
            raise InputError(f"{name}.w_eps", f"smoothing speed must be > 0 rad/s, got {w_eps!r}")
        self.table = None
        if table is not None:
            w = check_axis(f"{name}.table", table[0])
            T = check_values(f"{name}.table", table[1], w.shape)
            if w[0] < 0:
                raise InputError(f"{name}.table", f"speeds must be >= 0 rad/s, got {w[0]!r}")
            if np.any(T < 0):
                raise InputError(f"{name}.table", "loss torques must be >= 0 N m")
            self.table = (w, T)
        super().__init__(name, T_c=T_c, c_v=c_v, c_q=c_q, w_eps=w_eps)

    def flanges(self):
        return [Flange("flange", "the braked shaft")]

    def parameters(self):
        return [
            Parameter("T_c", 0.0, "N m", 0.0, 1e6, "constant drag"),
            Parameter("c_v", 0.0, "N m s/rad", 0.0, 1e6, "viscous drag"),
            Parameter("c_q", 0.0, "N m s^2/rad^2", 0.0, 1e6, "quadratic drag"),
            Parameter("w_eps", 1.0, "rad/s", 1e-9, 1e6, "speed of the smooth sign"),
        ]

    def outputs(self):
        return loss_outputs()

    def equations(self, s: Symbols) -> Equations:
        p, w = s.p, s.flange("flange").speed
        sgn = _smooth_sign(w, p["w_eps"])
        if self.table is None:
            T = p["T_c"] * sgn + p["c_v"] * w + p["c_q"] * w * ca.fabs(w)
        else:
            speeds, torques = self.table
            held = ca.fmin(ca.fmax(ca.fabs(w), speeds[0]), speeds[-1])  # the end values hold
            T = sgn * piecewise_linear(held, speeds, torques)
        return Equations(torque={"flange": T}, out={"torque": T, "power_loss": T * w})


class LoadLoss(Block):
    """Load-dependent loss ``(1 − η) |load| tanh(ω / w_eps)`` at flange ``flange`` (module docstring).

    Parameters
    ----------
    name : str
    efficiency : float
        η of the stage, in (0, 1].
    w_eps : float
        Speed of the smooth sign, rad/s (> 0).
    """

    def __init__(self, name: str, efficiency: float, *, w_eps: float = 1.0):
        if not is_real(efficiency) or not 0 < efficiency <= 1:
            raise InputError(f"{name}.efficiency", f"efficiency must be in (0, 1], got {efficiency!r}")
        if not is_positive(w_eps):
            raise InputError(f"{name}.w_eps", f"smoothing speed must be > 0 rad/s, got {w_eps!r}")
        super().__init__(name, efficiency=efficiency, w_eps=w_eps)

    def flanges(self):
        return [Flange("flange", "the shaft of the stage")]

    def parameters(self):
        return [
            Parameter("efficiency", 0.98, "1", 1e-3, 1.0, "efficiency of the stage"),
            Parameter("w_eps", 1.0, "rad/s", 1e-9, 1e6, "speed of the smooth sign"),
        ]

    def inputs(self):
        return [Port("load", "N m", doc="torque the stage transmits")]

    def outputs(self):
        return loss_outputs()

    def equations(self, s: Symbols) -> Equations:
        p, w = s.p, s.flange("flange").speed
        T = (1 - p["efficiency"]) * ca.fabs(s.u["load"]) * _smooth_sign(w, p["w_eps"])
        return Equations(torque={"flange": T}, out={"torque": T, "power_loss": T * w})
