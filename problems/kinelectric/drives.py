"""The KinelectricDrive's two drives: IM with field-oriented speed control on the sun, PMSM with torque control on the ring.

Each drive is an engine composite (:mod:`workbench.components.drives`):
machine + average inverter + digital controller, the controller sampled at
16 kHz with zero-order hold and one-sample computation delay; both inverters
hang on one 48 V DC link (ideal source). Names: the drives ``im`` and
``pmsm`` (``im.torque``, ``pmsm.torque``, ``im.machine.i_d``,
``pmsm.control.u_q``, ...), the speed reference ``speed_ref``, the PMSM torque
reference ``pmsm_ref``, the DC link ``dc``.

Synthetic data, stated: the PMSM's flux/torque maps (30 × 30 × 60, from one
co-energy function) and the IM's parameters are the workbench's own
(:mod:`problems.kinelectric.machines`); the paper publishes neither.

Magnetising: at start. The IM's flux reference ramps from 0 to rated flux in
the first ``t_mag`` = 0.1 s while the speed ramp already runs (the torque the
IM can give grows with its flux; the current limit caps it meanwhile).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

from problems.kinelectric.machines import FLYWHEEL_IM, RING_PMSM
from workbench.block import Block
from workbench.components.drives import InductionDrive, PmsmDrive
from workbench.components.induction import InductionMachineParams
from workbench.components.inverter import DcLink
from workbench.composite import Composite
from workbench.control.im_foc import InductionFocDesign
from workbench.control.pmsm_control import PmsmCurrentControlDesign
from workbench.control.references import SpeedRamp, TorqueReference
from workbench.errors import InputError
from workbench.maps.pmsm import SyntheticPmsmParams, synthetic_pmsm_maps

DC_VOLTAGE = 48.0
"""V, the KinelectricDrive's DC link (paper: a 48 V system)."""


@dataclass(frozen=True)
class DriveSettings:
    """Drive and control settings of the start-up (SI). Workbench choices, not the paper's."""

    control_rate: float = 16e3
    """Hz, both controllers."""
    pmsm_current_bandwidth: float = 2.0 * math.pi * 300.0
    """rad/s."""
    im_current_bandwidth: float = 2.0 * math.pi * 400.0
    """rad/s."""
    im_t_mag: float = 0.1
    """s, magnetising ramp at start."""
    pmsm_R_s: float = 10e-3
    """Ohm (synthetic machine)."""
    pmsm: SyntheticPmsmParams = field(default=RING_PMSM)
    im: InductionMachineParams = field(default=FLYWHEEL_IM)


@lru_cache(maxsize=4)
def pmsm_maps(settings: DriveSettings):
    """The synthetic PMSM maps (cached: generated once per process)."""
    return synthetic_pmsm_maps(settings.pmsm)


REFERENCE_INPUTS = {"im.speed_ref": "speed_ref", "pmsm.torque_ref": "pmsm_ref"}
"""The drives' reference inputs a scenario file may drive → the reference block that feeds them otherwise."""


def drive_blocks(
    scenario, settings: DriveSettings, speed_kp: float, speed_ki: float, external: frozenset[str] = frozenset()
):
    """Blocks and connections of both drives, their references and the DC link.

    ``speed_kp``/``speed_ki``: defaults of the IM speed PI (N m s/rad, N m/rad);
    the start-up derives them from the inertias at run time. The flanges
    ``im.shaft`` and ``pmsm.shaft`` are left to the caller to connect.
    ``external``: reference inputs of :data:`REFERENCE_INPUTS` left unconnected
    (driven by the run: a scenario file); their reference blocks are left out.
    """
    unknown = set(external) - set(REFERENCE_INPUTS)
    if unknown:
        raise InputError(
            "external",
            f"not reference inputs of the drives: {sorted(unknown)}; they are: {', '.join(REFERENCE_INPUTS)}",
        )
    Ts = 1.0 / settings.control_rate
    maps = pmsm_maps(settings)
    pmsm_design = PmsmCurrentControlDesign.from_maps(
        maps, settings.pmsm_R_s, settings.pmsm_current_bandwidth, sample_time=Ts
    )
    im_design = InductionFocDesign(
        machine=settings.im,
        current_bandwidth=settings.im_current_bandwidth,
        speed_kp=speed_kp,
        speed_ki=speed_ki,
        torque_max=scenario.im_torque_max,
        t_mag=settings.im_t_mag,
        sample_time=Ts,
    )
    blocks: list[Block | Composite] = [
        SpeedRamp("speed_ref", scenario.ramp_slope, scenario.target_speed),
        InductionDrive("im", settings.im, im_design, digital=True),
        TorqueReference("pmsm_ref", scenario.load_torque, scenario.load_rise_time),
        PmsmDrive("pmsm", maps, settings.pmsm_R_s, pmsm_design, digital=True, method="linear"),
        DcLink("dc", U0=DC_VOLTAGE),
    ]
    connections = [
        ("speed_ref.speed", "im.speed_ref"),
        ("pmsm_ref.torque", "pmsm.torque_ref"),
        ("dc.dc", "im.dc"),
        ("dc.dc", "pmsm.dc"),
    ]
    dropped = {REFERENCE_INPUTS[name] for name in external}
    blocks = [b for b in blocks if b.name not in dropped]
    connections = [c for c in connections if c[1] not in external]
    return blocks, connections
