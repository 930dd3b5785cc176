"""The component types and factories a spec file can name.

A ``[components.<name>]`` table with ``type = "SpringDamper"`` is the constructor call
``SpringDamper("<name>", **arguments)`` of the class registered under that type name in
:data:`COMPONENT_TYPES`; a table (or inline table) with ``factory = "gear_pair"`` anywhere a
value goes is the call of the function registered in :data:`FACTORIES`. The registry says,
per constructor, what the spec cannot read from the signature:

* ``units``: the unit of each argument that is not a block :class:`~workbench.block.Parameter`
  (a scale, a module, a helix angle, a factory's numbers); a block's parameters declare their
  unit themselves and are checked after the block is built;
* ``extra``: the keywords a ``**kwargs`` passes on (the dynamic gear's mesh options);
* ``exclude``: arguments a spec cannot give (Python callables);
* ``paths``: arguments that name files, read relative to the spec file;
* ``mappings``: arguments that take a plain table (a dict of names), not a factory call.

How to add a type (a new component: ``Shaft``, ``GearPair``, ``Differential``, ``Wheel``,
``Vehicle``, ...): add one line to :func:`builtin_components` below::

    "Shaft": Constructor(Shaft, units={"twist_scale": "rad"}),

(the constructor's first argument must be the name; everything else is a keyword the spec
table gives), or, from another package, call :func:`register_component` (or
:func:`register_factory`) from a function registered under the entry-point group
``workbench.spec`` (``pyproject.toml``: ``[project.entry-points."workbench.spec"]``,
``my-types = "mypackage.spec_types:register"``); the registry loads those on first use, so
the engine never imports the package. Document the type in ``docs/spec.md``.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import metadata

from workbench.block import Block
from workbench.components.differential import Differential
from workbench.components.drives import InductionDrive, PmsmDrive
from workbench.components.gear_geometry import GearGeometry
from workbench.components.gear_pair import GearPair, IdealGearPair
from workbench.components.induction import InductionMachine, InductionMachineParams
from workbench.components.inverter import AverageInverter, DcLink
from workbench.components.losses import Drag, LoadLoss
from workbench.components.mechanics import (
    Damper,
    Fixed,
    Inertia,
    MotionTarget,
    SpringDamper,
    TorqueActuator,
    TorqueRamp,
)
from workbench.components.mesh import GearMesh
from workbench.components.planetary import DynamicPlanetaryGear, IdealPlanetaryGear, PlanetBearing
from workbench.components.pmsm import PmsmEdq
from workbench.components.shaft import Shaft
from workbench.components.vehicle import Vehicle, Wheel
from workbench.control.active_damping import ActiveDamping
from workbench.control.anti_jerk import AntiJerk
from workbench.control.basic import Gain, Input, Integrator
from workbench.control.delay import PadeDelay
from workbench.control.im_foc import InductionFoc, InductionFocDesign
from workbench.control.pi import SpeedPI
from workbench.control.pmsm_control import PmsmCurrentControlDesign, PmsmTorqueControl
from workbench.control.references import Profile, SpeedRamp, TorqueReference
from workbench.control.sample_hold import SampleHold
from workbench.errors import InputError
from workbench.maps.mesh_stiffness import MeshStiffnessTable, generate_mesh_stiffness
from workbench.maps.pmsm import SyntheticPmsmParams, linear_pmsm_maps, read_pmsm_maps, synthetic_pmsm_maps

ENTRY_POINT_GROUP = "workbench.spec"
"""Entry points: functions ``register()`` that add types with :func:`register_component` / :func:`register_factory`."""


@dataclass(frozen=True)
class Constructor:
    """A class or function a spec can call, with what its signature does not say (module docstring)."""

    make: Callable
    units: Mapping[str, str] = field(default_factory=dict)
    extra: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()
    paths: tuple[str, ...] = ()
    mappings: tuple[str, ...] = ()
    doc: str = ""

    def signature(self, skip_name: bool) -> tuple[list[str], list[str], bool]:
        """(valid argument names, required ones, open: any keyword is passed on to the constructor)."""
        params = list(inspect.signature(self.make).parameters.values())
        if skip_name and params:
            params = params[1:]
        names, required, open_kw = [], [], False
        for p in params:
            if p.kind is p.VAR_KEYWORD:
                if self.extra:
                    names += [e for e in self.extra if e not in names]
                elif isinstance(self.make, type) and issubclass(self.make, Block):
                    try:  # a block without its own constructor takes its parameters as keywords
                        names += [q.name for q in self.make("probe").parameters()]
                    except Exception:  # a block that needs arguments: its constructor checks them
                        open_kw = True
                else:
                    open_kw = True
            elif p.kind is not p.VAR_POSITIONAL and p.name not in self.exclude:
                names.append(p.name)
                if p.default is p.empty:
                    required.append(p.name)
        return names, required, open_kw


def _synthetic_maps(**kw):
    grid = {k: kw.pop(k) for k in ("n_id", "n_iq", "n_theta") if k in kw}
    values = {k: tuple(v) if isinstance(v, list | tuple) else v for k, v in kw.items()}
    return synthetic_pmsm_maps(SyntheticPmsmParams(**values), **grid)


_synthetic_maps.__signature__ = inspect.Signature(  # type: ignore[attr-defined]
    [inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY) for f in dataclasses.fields(SyntheticPmsmParams)]
    + [
        inspect.Parameter(k, inspect.Parameter.KEYWORD_ONLY, default=v)
        for k, v in (("n_id", 30), ("n_iq", 30), ("n_theta", 60))
    ]
)
_synthetic_maps.__doc__ = "synthetic_pmsm_maps(SyntheticPmsmParams(**fields), n_id, n_iq, n_theta)"


def _pmsm_from_maps(maps, R_s, bandwidth, reference="id0", i_max=None, n_table=201, **kw):
    return PmsmCurrentControlDesign.from_maps(maps, R_s, bandwidth, reference, i_max, n_table, **kw)


def _mesh_csv(path, angle_unit="rad", load_unit="N"):
    return MeshStiffnessTable.from_csv(path, angle_unit, load_unit)


def _mesh_npz(path):
    return MeshStiffnessTable.from_npz(path)


SCALES = {"angle_scale": "rad", "speed_scale": "rad/s", "planet_angle_scale": "rad", "planet_speed_scale": "rad/s"}
MESH_OPTIONS = {"D": "1", "scale": "1", "backlash": "m", "te1": "m", "te2": "m", "deflection_scale": "m"}


def builtin_components() -> dict[str, Constructor]:
    """The engine's component types (type name → constructor). Add new types here (module docstring)."""
    return {
        # ---- mechanics
        "Inertia": Constructor(Inertia, units={"J": "kg m^2", **SCALES}),
        "MotionTarget": Constructor(MotionTarget, units={"J": "kg m^2", "speed": "rad/s"}, exclude=("profile",)),
        "Fixed": Constructor(Fixed),
        "TorqueActuator": Constructor(TorqueActuator),
        "TorqueRamp": Constructor(TorqueRamp, units={"torque": "N m", "rise_time": "s"}),
        "SpringDamper": Constructor(SpringDamper, units={"c": "N m/rad", "d": "N m s/rad", "twist_scale": "rad"}),
        "Damper": Constructor(Damper, units={"d": "N m s/rad"}),
        # ---- gears
        "IdealPlanetaryGear": Constructor(
            IdealPlanetaryGear,
            units={"m_n": "m", "beta": "rad", "J_planet": "kg m^2", "m_planet": "kg", "baumgarte": "1/s", **SCALES},
        ),
        "DynamicPlanetaryGear": Constructor(
            DynamicPlanetaryGear,
            units={
                "J_planet": "kg m^2",
                "m_planet": "kg",
                "planet_angles": "rad",
                "tangential_errors": "m",
                "radial_errors": "m",
                **SCALES,
                **MESH_OPTIONS,
            },
            extra=(*MESH_OPTIONS, "energy_outputs", "transmission_error"),
        ),
        "GearMesh": Constructor(GearMesh, units={"deflection_scale": "m", "te1": "m", "te2": "m"}),
        "PlanetBearing": Constructor(PlanetBearing, units={"r_carrier": "m", "m_planet": "kg"}),
        # ---- machines, inverters, drives
        "PmsmEdq": Constructor(
            PmsmEdq, units={"R_s": "Ohm", "current_scale": "A", "J_rotor": "kg m^2"}, exclude=("magnetic_energy",)
        ),
        "InductionMachine": Constructor(InductionMachine, units={"current_scale": "A", "flux_scale": "Wb"}),
        "AverageInverter": Constructor(AverageInverter),
        "DcLink": Constructor(DcLink, units={"U0": "V", "R_source": "Ohm", "C": "F"}),
        "PmsmDrive": Constructor(PmsmDrive, units={"R_s": "Ohm", "J_rotor": "kg m^2"}),
        "InductionDrive": Constructor(InductionDrive),
        # ---- control and signals
        "SpeedPI": Constructor(SpeedPI),
        "SpeedRamp": Constructor(SpeedRamp),
        "TorqueReference": Constructor(TorqueReference),
        "Profile": Constructor(Profile, doc="points: [[t, value], ...] as plain numbers (s, and the profile's unit)"),
        "InductionFoc": Constructor(InductionFoc),
        "PmsmTorqueControl": Constructor(PmsmTorqueControl),
        "ActiveDamping": Constructor(ActiveDamping, units={"speed_scale": "rad/s"}),
        "PadeDelay": Constructor(PadeDelay),
        "SampleHold": Constructor(SampleHold),
        "Gain": Constructor(Gain),
        "Input": Constructor(Input),
        "Integrator": Constructor(Integrator),
        # ---- driveline
        "Shaft": Constructor(Shaft, units={"twist0": "rad", "twist_scale": "rad"}),
        "IdealGearPair": Constructor(IdealGearPair, units={"m_n": "m", "beta": "rad", "baumgarte": "1/s"}),
        "GearPair": Constructor(
            GearPair,
            units={"loads_N": "N", "backlash": "m", "phase": "rad", "deflection_scale": "m", "te1": "m", "te2": "m"},
        ),
        "Differential": Constructor(Differential, units={"baumgarte": "1/s"}),
        "Drag": Constructor(Drag, units={"T_c": "N m", "c_v": "N m s/rad", "c_q": "N m s^2/rad^2", "w_eps": "rad/s"}),
        "LoadLoss": Constructor(LoadLoss, units={"w_eps": "rad/s"}),
        "Wheel": Constructor(Wheel, units={"angle_scale": "rad", "speed_scale": "rad/s", "deflection_scale": "m"}),
        "Vehicle": Constructor(Vehicle, units={"x_scale": "m", "v_scale": "m/s"}),
        "AntiJerk": Constructor(AntiJerk, units={"compliance": "rad/(N m)", "tau": "s"}),
    }


def builtin_factories() -> dict[str, Constructor]:
    """Factories for arguments that are objects (tables, maps, designs, geometry): name → constructor."""
    return {
        "gear_pair": Constructor(
            GearGeometry,
            units={"m_n": "m", "alpha_n": "rad", "beta": "rad", "b": "m", "centre_distance": "m"},
            doc="a cylindrical involute gear pair's geometry (workbench.components.gear_geometry.GearGeometry)",
        ),
        "iso6336_mesh_stiffness": Constructor(
            generate_mesh_stiffness,
            units={"loads_N": "N", "line_load_floor": "N/m"},
            exclude=("tooth_profile",),
            doc="mesh stiffness table over phase and load from a gear pair by ISO 6336-1 (generate_mesh_stiffness)",
        ),
        "mesh_stiffness_csv": Constructor(_mesh_csv, paths=("path",), doc="MeshStiffnessTable.from_csv"),
        "mesh_stiffness_npz": Constructor(_mesh_npz, paths=("path",), doc="MeshStiffnessTable.from_npz"),
        "synthetic_pmsm_maps": Constructor(
            _synthetic_maps,
            units={
                "psi_f": "Wb",
                "L_d": "H",
                "L_q": "H",
                "L_sigma": "H",
                "R_s": "Ohm",
                "u_dc": "V",
                "n_max_rpm": "rpm",
                "i_d_range": "A",
                "i_q_range": "A",
                "ripple_ref_torque": "N m",
                "ripple_amplitudes": "N m",
                "ripple_phases": "rad",
                "cogging_amplitude": "N m",
                "cogging_phase": "rad",
            },
            doc="energy-consistent synthetic PMSM maps (SyntheticPmsmParams fields + grid n_id, n_iq, n_theta)",
        ),
        "linear_pmsm_maps": Constructor(
            linear_pmsm_maps,
            units={"psi_f": "Wb", "L_d": "H", "L_q": "H", "i_d_range": "A", "i_q_range": "A", "period": "rad"},
            doc="constant-inductance PMSM maps",
        ),
        "pmsm_maps_file": Constructor(
            read_pmsm_maps,
            units={"period": "rad"},
            paths=("path",),
            mappings=("names",),
            doc="PMSM maps from NPZ, MAT or CSV",
        ),
        "induction_machine": Constructor(
            InductionMachineParams,
            units={
                "R_s": "Ohm",
                "R_R": "Ohm",
                "L_sigma": "H",
                "L_M": "H",
                "psi_R_rated": "Wb",
                "torque_max": "N m",
                "current_max": "A",
                "n_max_rpm": "rpm",
                "power_max": "W",
                "u_dc": "V",
            },
            doc="inverse-Gamma induction machine parameters (InductionMachineParams)",
        ),
        "pmsm_current_control": Constructor(
            PmsmCurrentControlDesign,
            units=PMSM_CONTROL_UNITS | {"R_s": "Ohm", "L_d": "H", "L_q": "H", "psi_f": "Wb", "i_max": "A"},
            exclude=("torque_table",),
            doc="PMSM current-loop design from explicit model values (PmsmCurrentControlDesign)",
        ),
        "pmsm_current_control_from_maps": Constructor(
            _pmsm_from_maps,
            units=PMSM_CONTROL_UNITS | {"R_s": "Ohm", "i_max": "A"},
            extra=("sample_time", "delay_samples", "t_aw", "kp_d", "ki_d", "kp_q", "ki_q"),
            doc="PMSM current-loop design from maps (PmsmCurrentControlDesign.from_maps)",
        ),
        "induction_foc": Constructor(
            InductionFocDesign,
            units={
                "current_bandwidth": "rad/s",
                "speed_kp": "N m s/rad",
                "speed_ki": "N m/rad",
                "torque_max": "N m",
                "t_mag": "s",
                "w_fw": "rad/s",
                "psi_min": "Wb",
                "speed_t_aw": "s",
                "current_t_aw": "s",
                "sample_time": "s",
            },
            doc="induction-machine field-oriented control design (InductionFocDesign)",
        ),
    }


PMSM_CONTROL_UNITS = {
    "bandwidth": "rad/s",
    "sample_time": "s",
    "t_aw": "s",
    "kp_d": "V/A",
    "kp_q": "V/A",
    "ki_d": "V/(A s)",
    "ki_q": "V/(A s)",
}

COMPONENT_TYPES: dict[str, Constructor] = {}
"""Type name → constructor of the component tables (filled on first use: built-ins, then entry points)."""
FACTORIES: dict[str, Constructor] = {}
"""Factory name → constructor of the ``factory = ...`` tables."""
_loaded = False


def _load() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    COMPONENT_TYPES.update({k: v for k, v in builtin_components().items() if k not in COMPONENT_TYPES})
    FACTORIES.update({k: v for k, v in builtin_factories().items() if k not in FACTORIES})
    for ep in sorted(metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        ep.load()()


def component_types() -> dict[str, Constructor]:
    """The registered component types (built-ins and those added through entry points)."""
    _load()
    return COMPONENT_TYPES


def factories() -> dict[str, Constructor]:
    """The registered factories."""
    _load()
    return FACTORIES


def _as_constructor(make, kw) -> Constructor:
    return make if isinstance(make, Constructor) else Constructor(make, **kw)


def register_component(type_name: str, make: Callable | Constructor, **kw) -> None:
    """Add a component type: ``register_component("Shaft", Shaft, units={"twist_scale": "rad"})``.

    Raises
    ------
    InputError
        ``type_name`` if a different constructor is registered under that name.
    """
    _load()
    c = _as_constructor(make, kw)
    if type_name in COMPONENT_TYPES and COMPONENT_TYPES[type_name].make is not c.make:
        raise InputError(type_name, "a different component type is registered under this name")
    COMPONENT_TYPES[type_name] = c


def register_factory(name: str, make: Callable | Constructor, **kw) -> None:
    """Add a factory (``factory = "<name>"`` in a spec)."""
    _load()
    c = _as_constructor(make, kw)
    if name in FACTORIES and FACTORIES[name].make is not c.make:
        raise InputError(name, "a different factory is registered under this name")
    FACTORIES[name] = c
