"""Electric drives as composites: machine, average inverter and controller (digital or continuous).

A drive has one flange, ``shaft`` (the machine's rotor), a DC connector
``dc`` (its inverter's DC side: connect it to a
:class:`~workbench.components.inverter.DcLink`) and the command input of its
controller. Members, named after the drive (``"<drive>.machine"``, ...):

* ``machine``: the machine model;
* ``inverter``: :class:`~workbench.components.inverter.AverageInverter`,
  connected to the machine through the dq connectors ``ac``;
* ``control``: the controller, reading the machine's currents and rotor
  speed and the DC voltage;
* with ``digital=True`` the controller is sampled by the sampled-data
  backend and each of its commands reaches the plant through a
  :class:`~workbench.control.sample_hold.SampleHold` (``hold_u_d``, ...).

Two drives of one kind share a system under different names.
"""

from __future__ import annotations

from workbench.block import Block, Flange, Port, dc_port
from workbench.components.induction import InductionMachine, InductionMachineParams
from workbench.components.inverter import AverageInverter
from workbench.components.pmsm import PmsmEdq
from workbench.composite import Composite
from workbench.control.im_foc import InductionFoc, InductionFocDesign
from workbench.control.pmsm_control import PmsmCurrentControlDesign, PmsmTorqueControl
from workbench.control.sample_hold import SampleHold, hold_connections


class _Drive(Composite):
    """What both drives share: inverter, DC connector, shaft, holds between controller and plant."""

    commands: tuple[tuple[str, str, str], ...] = ()
    """(controller output, plant input, unit) of each command."""

    def __init__(self, name: str, digital: bool):
        super().__init__(name)
        self.digital = bool(digital)
        self.inverter = AverageInverter(f"{name}.inverter")
        self.holds = [SampleHold(f"{name}.hold_{c}", unit) for c, _, unit in self.commands] if digital else []

    def flanges(self):
        return [Flange("shaft", "the machine's rotor")]

    def connectors(self):
        return [dc_port("dc", imposes="current")]

    def _common_connections(self) -> list[tuple[str, str]]:
        n = self.name
        conns = [
            (f"{n}.shaft", f"{n}.machine.rotor"),
            (f"{n}.inverter.ac", f"{n}.machine.ac"),
            (f"{n}.machine.i_d", f"{n}.control.i_d"),
            (f"{n}.machine.i_q", f"{n}.control.i_q"),
            (f"{n}.machine.speed", f"{n}.control.speed"),
            (f"{n}.u_dc", f"{n}.inverter.u_dc"),
            (f"{n}.u_dc", f"{n}.control.u_dc"),
            (f"{n}.inverter.i_dc", f"{n}.i_dc"),
        ]
        for c, plant, _ in self.commands:
            if self.digital:
                conns += hold_connections(f"{n}.control.{c}", f"{n}.hold_{c}", f"{n}.{plant}")
            else:
                conns.append((f"{n}.control.{c}", f"{n}.{plant}"))
        return conns

    def _dc_ports(self) -> tuple[list[Port], list[Port]]:
        return ([Port("u_dc", "V", doc="DC-link voltage")], [Port("i_dc", "A", doc="DC current drawn by the inverter")])


class PmsmDrive(_Drive):
    """PMSM (:class:`~workbench.components.pmsm.PmsmEdq`) with torque control.

    Input ``torque_ref`` (N m); outputs ``torque`` (air-gap torque, N m),
    ``current`` (A, |i| peak), ``i_dc`` (A); flange ``shaft``; connector ``dc``.

    Parameters
    ----------
    name : str
    maps : PmsmMaps
    R_s : float
        Phase resistance of the machine, Ohm.
    design : PmsmCurrentControlDesign
    digital : bool
        Controller sampled (with holds on ``u_d``, ``u_q``) or continuous.
    method : str
        Interpolation of the maps (see :class:`~workbench.components.pmsm.PmsmEdq`).
    J_rotor : float
        Rotor inertia, kg m² (0: part of the connected body).
    """

    commands = (("u_d", "inverter.u_d_ref", "V"), ("u_q", "inverter.u_q_ref", "V"))

    def __init__(
        self,
        name: str,
        maps,
        R_s: float,
        design: PmsmCurrentControlDesign,
        *,
        digital: bool = True,
        method: str = "linear",
        J_rotor: float = 0.0,
    ):
        super().__init__(name, digital)
        self.machine = PmsmEdq(f"{name}.machine", maps, R_s, method=method, J_rotor=J_rotor)
        self.control = PmsmTorqueControl(f"{name}.control", design, digital=digital)

    def members(self) -> list[Block | Composite]:
        return [self.control, self.machine, self.inverter, *self.holds]

    def inputs(self):
        return [Port("torque_ref", "N m", doc="torque reference"), *self._dc_ports()[0]]

    def outputs(self):
        return [
            Port("torque", "N m", doc="air-gap torque on the rotor"),
            Port("current", "A", doc="current magnitude"),
            *self._dc_ports()[1],
        ]

    def connections(self):
        n = self.name
        return [
            (f"{n}.torque_ref", f"{n}.control.torque_ref"),
            (f"{n}.machine.torque", f"{n}.torque"),
            (f"{n}.machine.current", f"{n}.current"),
            *self._common_connections(),
        ]


class InductionDrive(_Drive):
    """Induction machine with rotor-flux-oriented speed control, simulated in the controller's flux frame.

    Input ``speed_ref`` (rad/s); outputs ``torque`` (N m), ``flux`` (Wb),
    ``current`` (A), ``torque_ref`` and ``flux_ref`` (the controller's),
    ``i_dc`` (A); flange ``shaft``; connector ``dc``. The controller gives
    the machine its frame speed (held like the voltages when digital).

    Parameters
    ----------
    name : str
    machine : InductionMachineParams
    design : InductionFocDesign
    digital : bool
    """

    commands = (
        ("u_d", "inverter.u_d_ref", "V"),
        ("u_q", "inverter.u_q_ref", "V"),
        ("frame_speed", "machine.frame_speed", "rad/s"),
    )

    def __init__(self, name: str, machine: InductionMachineParams, design: InductionFocDesign, *, digital: bool = True):
        super().__init__(name, digital)
        self.machine = InductionMachine(f"{name}.machine", machine, frame="input")
        self.control = InductionFoc(f"{name}.control", design, frame="flux", digital=digital)

    def members(self) -> list[Block | Composite]:
        return [self.control, self.machine, self.inverter, *self.holds]

    def inputs(self):
        return [Port("speed_ref", "rad/s", doc="speed reference"), *self._dc_ports()[0]]

    def outputs(self):
        return [
            Port("torque", "N m", doc="air-gap torque on the rotor"),
            Port("flux", "Wb", doc="rotor flux magnitude"),
            Port("current", "A", doc="stator current magnitude"),
            Port("torque_ref", "N m", doc="torque reference of the speed controller"),
            Port("flux_ref", "Wb", doc="rotor-flux reference"),
            *self._dc_ports()[1],
        ]

    def connections(self):
        n = self.name
        return [
            (f"{n}.speed_ref", f"{n}.control.speed_ref"),
            (f"{n}.machine.torque", f"{n}.torque"),
            (f"{n}.machine.flux", f"{n}.flux"),
            (f"{n}.machine.current", f"{n}.current"),
            (f"{n}.control.torque_ref", f"{n}.torque_ref"),
            (f"{n}.control.flux_ref", f"{n}.flux_ref"),
            *self._common_connections(),
        ]
