"""Vehicle longitudinal dynamics: the car body in translation and wheels with a relaxation tyre.

The workbench has rotational flanges and signal ports only, so the wheels and
the vehicle are coupled by signals: every :class:`Wheel` sends its tyre force
to the vehicle's summing input and reads the vehicle speed back::

    connect("wheel.force", "car.force")            # N, summed over the wheels
    connect("car.speed", "wheel.vehicle_speed")    # m/s

The wheel's hub is a flange (a body, like :class:`~workbench.components.mechanics.Inertia`)
that a drive or a gear drives. Sign convention: one positive direction of
travel; a wheel turning with ``ω > 0`` rolls forward; a tyre force ``F > 0``
pushes the vehicle forward and brakes the wheel (the wheel receives ``+F r``
at its hub, see :class:`Wheel`). Lengths in m, speeds in m/s, forces in N,
angles (the road grade) in rad.

The helpers :func:`smooth_abs`, :func:`log_cosh`, :func:`tyre_force` and
:func:`tyre_energy` work on floats, numpy arrays and CasADi expressions alike.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import casadi as ca
import numpy as np

from workbench.block import Block, Body, Elastic, Equations, Flange, Parameter, Port, Symbols, Variable
from workbench.checks import is_positive, is_real
from workbench.errors import InputError

_CASADI_TYPES = (ca.MX, ca.SX, ca.DM)
_CA = SimpleNamespace(tanh=ca.tanh, fabs=ca.fabs, log1p=ca.log1p, exp=ca.exp, sqrt=ca.sqrt)
_NP = SimpleNamespace(tanh=np.tanh, fabs=np.abs, log1p=np.log1p, exp=np.exp, sqrt=np.sqrt)


def _lib(*args) -> SimpleNamespace:
    """CasADi's functions if any argument is a CasADi expression, else numpy's."""
    return _CA if any(isinstance(a, _CASADI_TYPES) for a in args) else _NP


def smooth_abs(v, v_eps):
    """A smooth ``|v|``: ``sqrt(v² + v_eps²)`` (>= v_eps > 0; ``|v| (1 + v_eps²/(2 v²))`` for ``|v| >> v_eps``)."""
    return _lib(v, v_eps).sqrt(v * v + v_eps * v_eps)


def log_cosh(y):
    """``log(cosh(y))`` without overflow: ``|y| + log1p(exp(−2|y|)) − log 2``."""
    m = _lib(y)
    a = m.fabs(y)
    return a + m.log1p(m.exp(-2.0 * a)) - math.log(2.0)


def tyre_force(kappa, C_kappa, F_max):
    """Longitudinal tyre force (N) at slip ``kappa`` (-): ``F_max tanh(C_kappa kappa / F_max)``.

    Slope ``C_kappa`` (N per unit slip) at small slip, limit ``±F_max`` (N) at large slip.
    """
    return F_max * _lib(kappa, C_kappa, F_max).tanh(C_kappa * kappa / F_max)


def tyre_energy(kappa, sigma, C_kappa, F_max):
    """Elastic energy (J) of the contact-patch deflection ``u = sigma kappa``: ``V = ∫ F du``, in closed form::

    V = sigma F_max² / C_kappa · log cosh(C_kappa kappa / F_max)     (≈ ½ (C_kappa/sigma) u² at small slip)
    """
    return sigma * F_max * F_max / C_kappa * log_cosh(C_kappa * kappa / F_max)


def _positive(name: str, field: str, value, what: str, unit: str) -> None:
    if not is_positive(value):
        raise InputError(f"{name}.{field}", f"{what} must be a finite number > 0 {unit}, got {value!r}")


def _non_negative(name: str, field: str, value, what: str, unit: str) -> None:
    if not (is_real(value) and math.isfinite(value) and value >= 0):
        raise InputError(f"{name}.{field}", f"{what} must be a finite number >= 0 {unit}, got {value!r}")


class Vehicle(Block):
    """The vehicle body in longitudinal translation (a point mass on a straight road of constant grade).

    States ``x`` (m, distance travelled) and ``v`` (m/s), with::

        dx/dt = v
        m dv/dt = F_tyres − F_roll − F_drag − m g sin(grade)
        F_roll  = c_rr m g cos(grade) tanh(v / v_eps)          rolling resistance
        F_drag  = ½ rho_air c_d_A v |v|                          aerodynamic drag

    ``F_tyres`` is the summing input ``force`` (N): the tyre forces of the
    wheels (no source: 0, a coasting vehicle). The rolling resistance uses the
    smooth sign ``tanh(v / v_eps)`` instead of ``sign(v)``, so the equations
    stay smooth at standstill: below about ``v_eps`` it acts like a viscous
    drag ``c_rr m g cos(grade) v / v_eps`` (a vehicle left on a slope with
    ``|tan(grade)| < c_rr`` creeps downhill at ``v_eps atanh(tan(grade) / c_rr)``
    instead of standing still); above ``3 v_eps`` it is within 1 % of the
    constant ``c_rr m g cos(grade)``.
    ``grade > 0`` is uphill in the direction of travel.

    Outputs: ``speed`` (v, m/s), ``accel`` (dv/dt, m/s²), ``kinetic_energy``
    (½ m v², J), ``potential_energy`` (m g x sin(grade), J, zero at the
    start position x = 0), ``rolling_power`` (F_roll v, W) and ``drag_power``
    (F_drag v = ½ rho_air c_d_A |v|³, W), both dissipated and >= 0, and
    ``road_load`` (F_roll + F_drag + m g sin(grade), N, the force the tyres
    must supply to hold the speed). Energy: ``d(kinetic + potential)/dt =
    F_tyres v − rolling_power − drag_power``.

    Parameters
    ----------
    name : str
    m : float
        Vehicle mass, kg (> 0): everything that translates (the wheels'
        rotational inertia is the wheels' own).
    c_rr : float
        Rolling resistance coefficient, - (>= 0).
    c_d_A : float
        Drag area Cd · A, m² (>= 0).
    rho_air : float
        Air density, kg/m³ (> 0).
    grade : float
        Road grade angle, rad (|grade| <= π/2; > 0 uphill).
    g : float
        Gravitational acceleration, m/s² (> 0).
    v_eps : float
        Speed of the smooth sign of the rolling resistance, m/s (> 0).
    v0 : float
        Start speed, m/s (the parameter ``v0``, so a run can override it).
    x_scale, v_scale : float
        Nominal distance (m) and speed (m/s) for the solver's error control.
    """

    def __init__(
        self,
        name: str,
        m: float,
        *,
        c_rr: float,
        c_d_A: float,
        rho_air: float = 1.2,
        grade: float = 0.0,
        g: float = 9.81,
        v_eps: float = 0.1,
        v0: float = 0.0,
        x_scale: float = 100.0,
        v_scale: float = 10.0,
    ):
        _positive(name, "m", m, "vehicle mass", "kg")
        _non_negative(name, "c_rr", c_rr, "rolling resistance coefficient", "(dimensionless)")
        _non_negative(name, "c_d_A", c_d_A, "drag area Cd·A", "m²")
        _positive(name, "rho_air", rho_air, "air density", "kg/m³")
        if not (is_real(grade) and abs(grade) <= math.pi / 2):
            raise InputError(f"{name}.grade", f"road grade must be a finite angle in [-π/2, π/2] rad, got {grade!r}")
        _positive(name, "g", g, "gravitational acceleration", "m/s²")
        _positive(name, "v_eps", v_eps, "smoothing speed of the rolling resistance", "m/s")
        if not (is_real(v0) and math.isfinite(v0)):
            raise InputError(f"{name}.v0", f"start speed must be a finite number in m/s, got {v0!r}")
        _positive(name, "x_scale", x_scale, "distance scale", "m")
        _positive(name, "v_scale", v_scale, "speed scale", "m/s")
        self._scales = (float(x_scale), float(v_scale))
        super().__init__(name, m=m, c_rr=c_rr, c_d_A=c_d_A, rho_air=rho_air, grade=grade, g=g, v_eps=v_eps, v0=v0)

    def states(self):
        xs, vs = self._scales
        return [
            Variable("x", "m", 0.0, xs, "distance travelled", kind="mechanical"),
            Variable("v", "m/s", "v0", vs, "vehicle speed", kind="mechanical"),
        ]

    def parameters(self):
        return [
            Parameter("m", 1500.0, "kg", 1e-3, 1e7, "vehicle mass"),
            Parameter("c_rr", 0.01, "1", 0.0, 1.0, "rolling resistance coefficient"),
            Parameter("c_d_A", 0.6, "m^2", 0.0, 100.0, "drag area Cd A"),
            Parameter("rho_air", 1.2, "kg/m^3", 1e-6, 100.0, "air density"),
            Parameter("grade", 0.0, "rad", -math.pi / 2, math.pi / 2, "road grade angle, > 0 uphill"),
            Parameter("g", 9.81, "m/s^2", 1e-3, 100.0, "gravitational acceleration"),
            Parameter("v_eps", 0.1, "m/s", 1e-9, 1e3, "speed of the smooth sign of the rolling resistance"),
            Parameter("v0", 0.0, "m/s", -1e3, 1e3, "start speed"),
        ]

    def inputs(self):
        return [Port("force", "N", many=True, doc="sum of the tyre forces on the vehicle, > 0 forward")]

    def outputs(self):
        return [
            Port("speed", "m/s", doc="vehicle speed"),
            Port("accel", "m/s^2", doc="vehicle acceleration"),
            Port("kinetic_energy", "J", doc="m v^2 / 2"),
            Port("potential_energy", "J", doc="m g x sin(grade), zero at x = 0"),
            Port("rolling_power", "W", doc="power dissipated by rolling resistance, >= 0"),
            Port("drag_power", "W", doc="power dissipated by aerodynamic drag, >= 0"),
            Port("road_load", "N", doc="rolling resistance + drag + grade force"),
        ]

    def equations(self, s: Symbols) -> Equations:
        p = s.p
        m, g, grade = p["m"], p["g"], p["grade"]
        x, v = s.x["x"], s.x["v"]
        f_roll = p["c_rr"] * m * g * ca.cos(grade) * ca.tanh(v / p["v_eps"])
        f_drag = 0.5 * p["rho_air"] * p["c_d_A"] * v * ca.fabs(v)
        f_grade = m * g * ca.sin(grade)
        load = f_roll + f_drag + f_grade
        accel = (s.u["force"] - load) / m
        return Equations(
            ode={"x": v, "v": accel},
            out={
                "speed": v,
                "accel": accel,
                "kinetic_energy": 0.5 * m * v**2,
                "potential_energy": f_grade * x,
                "rolling_power": f_roll * v,
                "drag_power": f_drag * v,
                "road_load": load,
            },
        )


class Wheel(Block):
    """A wheel (rigid body at flange ``hub``) with a first-order relaxation tyre in deflection form.

    The hub's node is a body (states ``<name>.angle``, rad, and
    ``<name>.speed`` = ω, rad/s; output ``<name>.accel``), with this ``J``
    attached. The contact patch deflects longitudinally by ``u`` (m, state)::

        du/dt = (ω r − v) − |v|_s u / sigma,       |v|_s = sqrt(v² + v_eps²)
        kappa = u / sigma                          longitudinal slip, -
        F     = F_max tanh(C_kappa kappa / F_max)  tyre force on the vehicle, N

    with ``v`` the input ``vehicle_speed`` (m/s). ``|v|_s`` is a smooth
    ``|v|`` that stays >= v_eps, so the equations are regular at standstill
    (there the tyre is a spring of stiffness ``C_kappa/sigma`` N/m in series
    with a damper ``C_kappa/|v|_s`` N s/m). In steady state::

        kappa = (ω r − v) / |v|_s        (the usual slip (ω r − v)/|v| for |v| >> v_eps)

    and ``F`` rises towards it with the relaxation length ``sigma``
    (time constant ``sigma/|v|_s``). ``F`` is slope ``C_kappa`` at small slip
    and saturates at ``±F_max`` (a Pacejka-like curve without the peak).

    Sign convention: ``ω > 0`` rolls forward, ``F > 0`` drives the vehicle
    forward and brakes the wheel: the wheel receives the torque ``+F r`` at
    its hub (``Equations.torque``), so ``J_node dω/dt = T_drive − F r``.

    Energy: the tyre stores ``V(u) = ∫ F du = sigma F_max²/C_kappa · log
    cosh(C_kappa kappa / F_max)`` (``tyre_elastic_energy``, J); the contact
    patch receives ``F (ω r − v)`` and dissipates::

        slip_power = F (ω r − v) − dV/dt = F |v|_s u / sigma = F |v|_s kappa  >= 0

    Outputs: ``force`` (F, N), ``slip`` (kappa, -), ``kinetic_energy``
    (½ J ω², J, of this body), ``tyre_elastic_energy`` (V, J), ``slip_power`` (W).

    Parameters
    ----------
    name : str
    J : float
        Moment of inertia of the wheel about its axle, kg m² (> 0).
    r : float
        Rolling radius, m (> 0).
    C_kappa : float
        Longitudinal slip stiffness, N per unit slip (> 0).
    F_max : float
        Saturation force, N (> 0; e.g. μ times the wheel load).
    sigma : float
        Relaxation length, m (> 0).
    v_eps : float
        Speed of the smooth ``|v|``, m/s (> 0).
    angle_scale, speed_scale, deflection_scale : float
        Nominal angle (rad), speed (rad/s) and deflection (m) for the
        solver's error control (defaults: a car at ~10 m/s with r ~ 0.3 m
        over ~100 m, and a few % slip on sigma ~ 0.3 m).
    tags : tuple of str
        Roles other parts of the workbench read.
    """

    def __init__(
        self,
        name: str,
        J: float,
        r: float,
        *,
        C_kappa: float,
        F_max: float,
        sigma: float,
        v_eps: float = 0.1,
        angle_scale: float = 300.0,
        speed_scale: float = 30.0,
        deflection_scale: float = 1e-2,
        tags: tuple[str, ...] = (),
    ):
        _positive(name, "J", J, "moment of inertia", "kg m²")
        _positive(name, "r", r, "rolling radius", "m")
        _positive(name, "C_kappa", C_kappa, "longitudinal slip stiffness", "N per unit slip")
        _positive(name, "F_max", F_max, "saturation force", "N")
        _positive(name, "sigma", sigma, "relaxation length", "m")
        _positive(name, "v_eps", v_eps, "smoothing speed of |v|", "m/s")
        _positive(name, "angle_scale", angle_scale, "angle scale", "rad")
        _positive(name, "speed_scale", speed_scale, "speed scale", "rad/s")
        _positive(name, "deflection_scale", deflection_scale, "deflection scale", "m")
        self._body = (float(angle_scale), float(speed_scale), tuple(tags))
        self._u_scale = float(deflection_scale)
        super().__init__(name, J=J, r=r, C_kappa=C_kappa, F_max=F_max, sigma=sigma, v_eps=v_eps)

    def flanges(self):
        return [Flange("hub", "the wheel body (rim and tyre)")]

    def bodies(self):
        a, w, tags = self._body
        return [Body("hub", self.name, a, w, tags)]

    def states(self):
        return [
            Variable("u", "m", 0.0, self._u_scale, "longitudinal deflection of the contact patch", kind="mechanical")
        ]

    def elastic(self):
        return [Elastic("u", "force", kind="tyre")]

    def parameters(self):
        return [
            Parameter("J", 1.0, "kg m^2", 1e-9, 1e6, "moment of inertia of the wheel"),
            Parameter("r", 0.3, "m", 1e-4, 100.0, "rolling radius"),
            Parameter("C_kappa", 1e5, "N", 1e-6, 1e10, "longitudinal slip stiffness (per unit slip)"),
            Parameter("F_max", 5e3, "N", 1e-6, 1e10, "saturation force"),
            Parameter("sigma", 0.3, "m", 1e-6, 100.0, "relaxation length"),
            Parameter("v_eps", 0.1, "m/s", 1e-9, 1e3, "speed of the smooth |v|"),
        ]

    def inputs(self):
        return [Port("vehicle_speed", "m/s", doc="speed of the vehicle (of the axle over the road)")]

    def outputs(self):
        return [
            Port("force", "N", doc="longitudinal tyre force on the vehicle, > 0 forward"),
            Port("slip", "1", doc="longitudinal slip u / sigma"),
            Port("kinetic_energy", "J", doc="J speed^2 / 2 of this body"),
            Port("tyre_elastic_energy", "J", doc="energy stored in the contact-patch deflection"),
            Port("slip_power", "W", doc="power dissipated in the contact patch, >= 0"),
        ]

    def equations(self, s: Symbols) -> Equations:
        p = s.p
        J, r, sigma = p["J"], p["r"], p["sigma"]
        hub = s.flange("hub")
        v, u = s.u["vehicle_speed"], s.x["u"]
        v_abs = smooth_abs(v, p["v_eps"])
        kappa = u / sigma
        F = tyre_force(kappa, p["C_kappa"], p["F_max"])
        return Equations(
            ode={"u": hub.speed * r - v - v_abs * kappa},
            torque={"hub": F * r},
            inertia={"hub": J},
            out={
                "force": F,
                "slip": kappa,
                "kinetic_energy": 0.5 * J * hub.speed**2,
                "tyre_elastic_energy": tyre_energy(kappa, sigma, p["C_kappa"], p["F_max"]),
                "slip_power": F * v_abs * kappa,
            },
        )
