"""Reference generators for controllers (functions of time, SI units)."""

from __future__ import annotations

import math

import casadi as ca

from workbench.block import Block, Equations, Parameter, Port, Symbols
from workbench.checks import is_positive
from workbench.errors import InputError


class SpeedRamp(Block):
    """Speed reference that ramps with constant slope to a target and holds it::

        ω_ref(t) = sign(target) · min(slope · max(t − t_start, 0), |target|)      (rad/s)

    Parameters
    ----------
    name : str
    slope : float
        Ramp slope, rad/s² (> 0).
    target : float
        Final speed, rad/s (its sign gives the direction).
    t_start : float
        Start of the ramp, s.
    """

    def __init__(self, name: str, slope: float, target: float, t_start: float = 0.0):
        if not is_positive(slope, allow_inf=True):
            raise InputError(f"{name}.slope", f"ramp slope must be > 0 rad/s^2, got {slope!r}")
        super().__init__(name, slope=slope, target=target, t_start=t_start)

    def parameters(self):
        return [
            Parameter("slope", 1.0, "rad/s^2", 1e-12, 1e9, "ramp slope"),
            Parameter("target", 0.0, "rad/s", doc="final speed"),
            Parameter("t_start", 0.0, "s", 0.0, 1e9, "start of the ramp"),
        ]

    def outputs(self):
        return [Port("speed", "rad/s", doc="speed reference")]

    def equations(self, s: Symbols) -> Equations:
        p = s.p
        ramp = ca.fmin(p["slope"] * ca.fmax(s.t - p["t_start"], 0.0), ca.fabs(p["target"]))
        return Equations(out={"speed": ca.sign(p["target"]) * ramp})

    def end_time(self) -> float:
        """Time (s) at which the ramp reaches its target (from the default parameters)."""
        return self.value("t_start") + abs(self.value("target")) / self.value("slope")


class TorqueReference(Block):
    """Torque reference that ramps linearly from 0 to ``torque`` in ``rise_time``, then holds (a signal)::

    T_ref(t) = torque · min(t / rise_time, 1)        (N m)
    """

    def __init__(self, name: str, torque: float, rise_time: float):
        if not is_positive(rise_time):
            raise InputError(f"{name}.rise_time", f"rise time must be > 0 s, got {rise_time!r}")
        super().__init__(name, torque=torque, rise_time=rise_time)

    def parameters(self):
        return [
            Parameter("torque", 0.0, "N m", doc="final torque"),
            Parameter("rise_time", 0.2, "s", 1e-9, 1e6, "time to reach the final torque"),
        ]

    def outputs(self):
        return [Port("torque", "N m", doc="torque reference")]

    def equations(self, s: Symbols) -> Equations:
        return Equations(out={"torque": s.p["torque"] * ca.fmin(ca.fmax(s.t / s.p["rise_time"], 0.0), 1.0)})


class Profile(Block):
    """A scripted signal through points ``(t_i, y_i)``: linear between them or held from each (a signal).

    ::

        linear: y(t) = y_i + (y_{i+1} − y_i)(t − t_i)/(t_{i+1} − t_i)  on [t_i, t_{i+1}]
        hold:   y(t) = y_i                                             on [t_i, t_{i+1})

    Before ``t_0`` the first value holds, after the last point the last.
    ``scale`` (symbolic) multiplies the whole profile, so a sweep over the
    amplitude needs no rebuild. Output ``value`` in ``unit``.

    Parameters
    ----------
    name : str
    points : sequence of (t, y)
        Times in s (strictly increasing), values in ``unit``.
    unit : str
        Unit of the values, e.g. ``"N m"``.
    interpolation : str
        ``"linear"`` or ``"hold"``.
    """

    def __init__(self, name: str, points, unit: str = "N m", *, interpolation: str = "linear"):
        pts = [tuple(p) for p in points] if points is not None else []
        if len(pts) < 1 or any(len(p) != 2 for p in pts):
            raise InputError(f"{name}.points", f"expected a list of (t, value) pairs, got {points!r}")
        t = [float(p[0]) for p in pts]
        y = [float(p[1]) for p in pts]
        if not all(math.isfinite(v) for v in t + y):
            raise InputError(f"{name}.points", "times and values must be finite numbers")
        if any(b <= a for a, b in zip(t, t[1:])):
            raise InputError(f"{name}.points", f"times must be strictly increasing, got {t}")
        if interpolation not in ("linear", "hold"):
            raise InputError(f"{name}.interpolation", f"expected 'linear' or 'hold', got {interpolation!r}")
        self.t, self.y, self.interpolation, self.unit = t, y, interpolation, unit
        super().__init__(name, scale=1.0)

    def parameters(self):
        return [Parameter("scale", 1.0, "1", doc="factor on the whole profile")]

    def outputs(self):
        return [Port("value", self.unit, doc="the scripted signal")]

    def equations(self, s: Symbols) -> Equations:
        t, ts, ys = s.t, self.t, self.y
        y = ys[0] + 0 * t
        for i in range(1, len(ts)):
            if self.interpolation == "hold":
                y = y + (ys[i] - ys[i - 1]) * ca.if_else(t >= ts[i], 1.0, 0.0)
            else:
                slope = (ys[i] - ys[i - 1]) / (ts[i] - ts[i - 1])
                y = y + slope * (ca.fmin(ca.fmax(t, ts[i - 1]), ts[i]) - ts[i - 1])
        return Equations(out={"value": s.p["scale"] * y})
