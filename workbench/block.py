"""The block protocol: one small interface for every component.

A block declares, by name,

* its **states** (differential variables) and **algebraic variables**, each a
  :class:`Variable` with unit, start value and a *scale* (the integrator works
  on ``value / scale``, so tolerances mean the same for a µm deflection and a
  thousand-radian angle),
* its **parameters** (:class:`Parameter`: default, unit, allowed range), which
  become entries of the system's symbolic parameter vector ``p`` so that a
  sweep or an optimisation needs no rebuild,
* its signal **inputs** and **outputs** (:class:`Port`), wired by name,
* its rotational **flanges** (:class:`Flange`): connection points that the
  :class:`~workbench.system.System` joins with ``connect("a.flange", "b.flange")``,
  making their angles equal and their torques sum to zero,
* its electrical **connectors** (:class:`PowerPort`): groups of voltage and
  current ports joined by one connection (inverter ↔ machine, DC link ↔ inverter),

and returns CasADi ``MX`` expressions from :meth:`Block.equations`: state
derivatives, algebraic residuals, outputs, and per flange the torque the block
*receives* there (Modelica's cut torque ``flange.tau``), the inertia it
attaches there, or the motion it prescribes there.

Flange sign convention (as Modelica.Mechanics.Rotational): every angle and
torque is positive in the one common sense of rotation; ``torque[f]`` is the
torque acting *on the block* through flange ``f``; the block acts on whatever
is connected there with ``-torque[f]``. A torsional spring-damper between
flanges a and b is therefore::

    tau = c * twist + d * (w_b - w_a);   torque = {"a": -tau, "b": tau}

Protocols that other parts of the workbench read (nothing is found by name
or by type):

* :meth:`Block.bodies` -- :class:`Body`: the block carries a rigid body at a
  flange; the node's angle and speed become states named after it.
* :meth:`Block.elastic` -- :class:`Elastic`: a deflection state and the force
  (or torque) it produces; :mod:`linearize` takes the tangent stiffness from
  them and labels modes by elastic energy.
* :meth:`Block.storages` -- :class:`Storage`: other stored energy (magnetic)
  for the energy shares of modes.
* ``Block.digital`` -- the block is a digital controller whose states are
  sampled by the sampled-data backend.

A new component is one subclass; no solver code changes.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import casadi as ca

from workbench.errors import InputError, unknown_name
from workbench.units import dimension

KINDS = ("", "mechanical", "electrical", "control")
"""Kinds of a state (:attr:`Variable.kind`); linearisation groups modes by them."""


def check_name(field_name: str, name: str, *, dotted: bool = False) -> str:
    """A valid (local) name: a non-empty string; dots only where ``dotted`` (block names)."""
    if not isinstance(name, str) or not name:
        raise InputError(field_name, f"expected a non-empty name, got {name!r}")
    if dotted:
        if any(not part for part in name.split(".")):
            raise InputError(
                field_name, f"block name must be a non-empty string without empty dotted parts, got {name!r}"
            )
    elif "." in name:
        raise InputError(field_name, f"local names hold no dots, got {name!r}")
    return name


def _check_unit(field_name: str, unit: str) -> str:
    try:
        dimension(unit)
    except InputError as e:
        raise InputError(field_name, str(e).split(": ", 1)[-1]) from None
    return unit


@dataclass(frozen=True)
class Variable:
    """A state or algebraic variable of a block.

    Attributes
    ----------
    name : str
        Local name (no dots), e.g. ``"deflection"``.
    unit : str
        SI unit, e.g. ``"m"``.
    start : float or str
        Start value in ``unit``, or the local name of a parameter of the same
        block whose value (at run time) is the start value.
    scale : float
        Nominal magnitude in ``unit``; the solver integrates ``value / scale``.
    doc : str
        One line saying what it is.
    kind : str
        ``"mechanical"``, ``"electrical"``, ``"control"`` or ``""`` (one of
        :data:`KINDS`); body angles and speeds and elastic deflections are
        mechanical whatever is declared here.
    """

    name: str
    unit: str
    start: float | str = 0.0
    scale: float = 1.0
    doc: str = ""
    kind: str = ""

    def __post_init__(self):
        check_name("variable", self.name)
        _check_unit(self.name, self.unit)
        if not (isinstance(self.scale, (int, float)) and math.isfinite(self.scale) and self.scale > 0):
            raise InputError(self.name, f"scale must be a finite number > 0 {self.unit}, got {self.scale!r}")
        if self.kind not in KINDS:
            raise InputError(
                self.name, f"unknown kind '{self.kind}'; valid kinds are: {', '.join(repr(k) for k in KINDS)}"
            )


@dataclass(frozen=True)
class Parameter:
    """A numeric parameter of a block with its allowed closed range ``[low, high]``.

    ``build_time=True`` marks a value that was used when the block was built
    (a table, a structure) and cannot change at run time: overriding it is an
    error that says so.
    """

    name: str
    default: float
    unit: str
    low: float = -math.inf
    high: float = math.inf
    doc: str = ""
    build_time: bool = False

    def __post_init__(self):
        check_name("parameter", self.name)
        _check_unit(self.name, self.unit)

    def check(self, qualified: str, value) -> float:
        """Return ``value`` as float, or raise :class:`InputError` naming ``qualified``."""
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise InputError(qualified, f"expected a number in {self.unit}, got {value!r}") from None
        if not math.isfinite(v):
            raise InputError(qualified, f"expected a finite number in {self.unit}, got {v!r}")
        if not (self.low <= v <= self.high):
            raise InputError(
                qualified,
                f"value {v!r} {self.unit} is outside the allowed range [{self.low!r}, {self.high!r}] {self.unit}",
            )
        return v


@dataclass(frozen=True)
class Port:
    """A signal input or output of a block.

    Attributes
    ----------
    name : str
        Local name (no dots).
    unit : str
        SI unit; a connection's two ends must have the same dimension.
    default : float
        For inputs declared external: the value when the run gives none.
    many : bool
        For inputs: several sources may be connected and are summed (none:
        the empty sum, 0). Otherwise exactly one source.
    doc : str
        One line saying what it is.
    kind : str
        For outputs: ``"clamp"`` marks a table-clamping monitor (how far an
        input lies outside a table's grid, >= 0); runs report how long and
        how far each was active.
    external : bool
        For inputs: the input is an external input of the system by design
        (e.g. the held value of a sample-and-hold, driven by the sampled
        backend); unconnected it is not an error.
    """

    name: str
    unit: str
    default: float = 0.0
    many: bool = False
    doc: str = ""
    kind: str = ""
    external: bool = False

    def __post_init__(self):
        check_name("port", self.name)
        _check_unit(self.name, self.unit)


@dataclass(frozen=True)
class Flange:
    """A rotational connection point: angle (rad), speed (rad/s) and the torque received there (N m).

    ``motion=True`` marks a flange whose motion the block prescribes (a motion
    source: :class:`~workbench.components.mechanics.Fixed`,
    :class:`~workbench.components.mechanics.MotionTarget`); the block then
    gives ``Equations.motion`` for it instead of a torque.
    """

    name: str
    doc: str = ""
    motion: bool = False

    def __post_init__(self):
        check_name("flange", self.name)


@dataclass(frozen=True)
class Body:
    """A rigid body the block carries at one of its flanges (the :meth:`Block.bodies` protocol).

    The node the flange belongs to gets the states ``<name>.angle`` (rad)
    and ``<name>.speed`` (rad/s) after the first body declared on it, and the
    output ``<name>.accel`` (rad/s²). Its inertia is the sum of what every
    block attaches there (``Equations.inertia``).

    Attributes
    ----------
    flange : str
        Local flange name.
    name : str
        Qualified name of the body (``"sun"``, ``"gear.planet1"``).
    angle_scale, speed_scale : float
        Nominal magnitudes for the solver's error control (rad, rad/s).
    tags : tuple of str
        Roles other parts read, e.g. ``("planet",)``.
    """

    flange: str
    name: str
    angle_scale: float = 1.0e3
    speed_scale: float = 1.0e3
    tags: tuple[str, ...] = ()


@dataclass(frozen=True)
class Elastic:
    """A compliant element of a block (the :meth:`Block.elastic` protocol).

    Attributes
    ----------
    state : str
        Local name of the deflection state (m or rad).
    force : str
        Local name of the output with the elastic force (N) or torque (N m)
        it produces; ``d force / d state`` is the tangent stiffness.
    kind : str
        What it is, for mode labels: ``"mesh"``, ``"shaft"``, ...
    angle_flanges : tuple of str
        Flanges whose angle enters the stiffness (a gear mesh's phase); the
        frozen-stiffness linearisation holds these angles fixed.
    phase_parameter : str or None
        Local parameter that shifts the stiffness over one period (2π rad),
        for the period-averaged linearisation.
    """

    state: str
    force: str
    kind: str = "spring"
    angle_flanges: tuple[str, ...] = ()
    phase_parameter: str | None = None


@dataclass(frozen=True)
class Storage:
    """Stored energy of a block besides bodies and elastic elements (the :meth:`Block.storages` protocol).

    Either ``energy`` names an output holding the stored energy (J); the
    linearisation takes its Hessian with respect to the states. Or the energy
    is the quadratic form ``E = ½ factor Σ δi_k (∂ψ_k/∂i_l) δi_l`` of the
    ``currents`` (states, A) and the ``fluxes`` (outputs, Wb) they link:
    ``½ L i²`` with the incremental inductance matrix of a saturated machine
    (``factor`` 1.5 for amplitude-invariant dq quantities).
    """

    kind: str
    energy: str | None = None
    currents: tuple[str, ...] = ()
    fluxes: tuple[str, ...] = ()
    factor: float = 1.0


IMPOSES = ("voltage", "current")


@dataclass(frozen=True)
class PowerPort:
    """An electrical connector: voltage and current ports joined by one connection.

    The side that imposes the voltage (an inverter's AC side, a DC link)
    gives its ``voltage`` ports as outputs and takes its ``current`` ports as
    inputs; the other side (a machine, an inverter's DC side) the reverse.
    ``connect("inv.ac", "pmsm.ac")`` wires every voltage and current pair.

    Attributes
    ----------
    name : str
        Local connector name.
    kind : str
        ``"dq"`` (space-vector components) or ``"dc"``; both ends must match.
    voltage, current : tuple of str
        Local port names, in corresponding order on both ends.
    imposes : str
        ``"voltage"`` or ``"current"``.
    """

    name: str
    kind: str
    voltage: tuple[str, ...]
    current: tuple[str, ...]
    imposes: str

    def __post_init__(self):
        check_name("connector", self.name)
        if self.imposes not in IMPOSES:
            raise InputError(self.name, f"imposes must be one of {IMPOSES}, got {self.imposes!r}")


def dq_port(name: str = "ac", *, imposes: str, voltage=("u_d", "u_q"), current=("i_d", "i_q")) -> PowerPort:
    """A dq power connector (default ports ``u_d, u_q`` and ``i_d, i_q``)."""
    return PowerPort(name, "dq", tuple(voltage), tuple(current), imposes)


def dc_port(name: str = "dc", *, imposes: str, voltage: str = "u_dc", current: str = "i_dc") -> PowerPort:
    """A DC power connector (ports ``u_dc`` and ``i_dc``)."""
    return PowerPort(name, "dc", (voltage,), (current,), imposes)


Motion = tuple  # (angle, speed, accel) expressions


@dataclass
class Equations:
    """What :meth:`Block.equations` returns (all values CasADi ``MX``, SI units).

    Attributes
    ----------
    ode : dict
        State name → time derivative (unit of the state per second).
    alg : dict
        Residual name → algebraic residual (``0 = residual``). There must be as
        many residuals as algebraic variables across the whole system.
    out : dict
        Output name → expression.
    torque : dict
        Flange name → torque the block receives through it, N m (Modelica's
        cut torque; see the module docstring for the sign).
    inertia : dict
        Flange name → moment of inertia rigidly attached there, kg m² (an
        expression of parameters).
    motion : dict
        Flange name → ``(angle, speed, accel)`` the block prescribes there
        (rad, rad/s, rad/s²): a motion source; its reaction is the block's
        to compute from :attr:`FlangeSymbols.torque_others`.
    """

    ode: dict[str, ca.MX] = field(default_factory=dict)
    alg: dict[str, ca.MX] = field(default_factory=dict)
    out: dict[str, ca.MX] = field(default_factory=dict)
    torque: dict[str, ca.MX] = field(default_factory=dict)
    inertia: dict[str, ca.MX] = field(default_factory=dict)
    motion: dict[str, Motion] = field(default_factory=dict)


@dataclass(frozen=True)
class FlangeSymbols:
    """The kinematics of the node a flange belongs to, as the block sees them.

    Attributes
    ----------
    angle, speed, accel : MX
        Of the node (rad, rad/s, rad/s²).
    inertia : MX
        Total inertia at the node, kg m² (what all blocks attach there).
    torque_others : MX
        Sum of the torques all *other* blocks at the node apply to it, N m
        (a motion source's reaction is ``inertia * accel - torque_others``).
    prescribed : bool
        The node's motion is prescribed by a motion source (known when the
        equations are built).
    """

    angle: ca.MX
    speed: ca.MX
    accel: ca.MX
    inertia: ca.MX
    torque_others: ca.MX
    prescribed: bool


class _Lookup(Mapping):
    """A read-only mapping whose missing keys raise an error listing the valid names."""

    def __init__(self, block: str, kind: str, d: Mapping):
        self._block, self._kind, self._d = block, kind, d

    def __getitem__(self, key):
        try:
            return self._d[key]
        except KeyError:
            raise unknown_name(self._kind, f"{self._block}.{key}", (f"{self._block}.{k}" for k in self._d)) from None

    def __iter__(self) -> Iterator:
        return iter(self._d)

    def __len__(self) -> int:
        return len(self._d)


class Symbols:
    """The symbols a block writes its equations with.

    ``s.x["deflection"]``, ``s.z["force"]``, ``s.p["J"]``, ``s.u["torque_ref"]``,
    ``s.flange("wheel").speed`` and the time ``s.t`` (s). States and
    algebraic variables are in physical units (the scaling is applied by the
    system).
    """

    def __init__(self, block: str, t, x, z, p, u, flanges: Mapping[str, FlangeSymbols] | None = None):
        self.block = block
        self.t = t
        self.x = _Lookup(block, "state", x)
        self.z = _Lookup(block, "algebraic variable", z)
        self.p = _Lookup(block, "parameter", p)
        self.u = _Lookup(block, "input", u)
        self._flanges = _Lookup(block, "flange", flanges or {})

    def flange(self, name: str) -> FlangeSymbols:
        """The kinematics of the node flange ``name`` is connected to."""
        return self._flanges[name]


class Block:
    """Base class of all components.

    Subclasses override the declaration methods below and implement
    :meth:`equations`. Parameter values given to the constructor become the
    defaults of the system's symbolic parameters.

    Parameters
    ----------
    name : str
        Instance name, the prefix of every signal: ``"sun"`` gives
        ``sun.speed``; a composite prefixes its members' names with its own
        (``"gear.sp1"`` gives ``gear.sp1.force``). Local names of states,
        parameters, ports and flanges hold no dots.
    **values
        Parameter defaults, by local name, in the parameter's unit.
    """

    digital: bool = False
    """True for a digital controller: the sampled-data backend samples its states."""

    kind: ClassVar[str | None] = None
    """The component kind users think in (``"mesh"``, ``"shaft"``, ``"inertia"``, ...), or None.

    It gives every parameter of the block a second, kind-qualified name,
    ``<kind>.<block name>.<local name>`` (a mesh ``gear.sp1``'s ``D`` is also
    ``mesh.gear.sp1.D``), which parameter patterns are matched against besides
    the qualified name (``workbench sweep --param 'mesh.*.D=...'``, docs/sweeps.md).
    A kind is a single name without dots; a subclass inherits its parent's kind
    unless it sets its own.
    """

    def __init__(self, name: str, **values):
        self.name = check_name("name", name, dotted=True)
        self._values: dict[str, float] = {}
        declared = {prm.name: prm for prm in self.parameters()}
        for key, val in values.items():
            if key not in declared:
                raise unknown_name("parameter", f"{name}.{key}", (f"{name}.{k}" for k in declared))
            self._values[key] = declared[key].check(f"{name}.{key}", val)

    # -- declarations (override) ------------------------------------------
    def states(self) -> list[Variable]:
        return []

    def algebraics(self) -> list[Variable]:
        return []

    def parameters(self) -> list[Parameter]:
        return []

    def inputs(self) -> list[Port]:
        return []

    def outputs(self) -> list[Port]:
        return []

    def flanges(self) -> list[Flange]:
        return []

    def connectors(self) -> list[PowerPort]:
        return []

    def bodies(self) -> list[Body]:
        return []

    def elastic(self) -> list[Elastic]:
        return []

    def storages(self) -> list[Storage]:
        return []

    def equations(self, s: Symbols) -> Equations:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- helpers ----------------------------------------------------------
    def value(self, name: str) -> float:
        """Default value of parameter ``name`` (constructor value or declared default)."""
        if name in self._values:
            return self._values[name]
        for prm in self.parameters():
            if prm.name == name:
                return prm.default
        raise unknown_name("parameter", f"{self.name}.{name}", (f"{self.name}.{p.name}" for p in self.parameters()))

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r})"
